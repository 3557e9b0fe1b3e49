"""Bit-for-bit: every target's emulator run equals the host build and the Python reference.

The stand-in workload (two biquad sections, see stand_in.py) runs over 12,000
records; float32 on the M4F (and the M7), float64 on the M7's double-precision
FPU, the saturating q31 kernel on the M3 and M0. Compared as integer views, so
a sign of zero or a subnormal that flushed would count as a mismatch.
"""

from __future__ import annotations

import numpy as np
import pytest

from codegen import targets

from . import stand_in

pytestmark = pytest.mark.qemu

CASES = [
    ("m4f", "f32"),
    ("m7", "f64"),
    ("m7", "f32"),
    ("m3", "q31"),
    ("m0", "q31"),
    ("m0-an385", "q31"),
    # Software floating point (libgcc): float64 on the single-precision M4F, float32 on the M0.
    ("m4f", "f64"),
    ("m0", "f32"),
]


def _mismatch_report(got: np.ndarray, want: np.ndarray) -> str:
    bad = np.flatnonzero(stand_in.as_bits(got) != stand_in.as_bits(want))
    if bad.size == 0:
        return "identical"
    i = int(bad[0])
    return f"{bad.size} of {want.size} records differ, first at {i}: {got[i]!r} != {want[i]!r}"


@pytest.mark.parametrize("opt", ["-O2", pytest.param("-Os", marks=pytest.mark.slow)])   # fast lane: -O2 on every part
@pytest.mark.parametrize("target,variant", CASES)
def test_target_matches_host_and_reference(build, host_output, reference_output, target, variant, opt):
    x = stand_in.inputs(variant)
    assert x.size >= 10_000
    image = build(target, variant, 2, opt)
    got = np.frombuffer(targets.run_trace(image, x.tobytes()), dtype=x.dtype)
    ref = reference_output(variant)
    host = host_output(variant, 2, opt)
    assert got.size == x.size
    assert np.array_equal(stand_in.as_bits(host), stand_in.as_bits(ref)), _mismatch_report(host, ref)
    assert np.array_equal(stand_in.as_bits(got), stand_in.as_bits(ref)), _mismatch_report(got, ref)


def test_trace_exercises_the_edges(reference_output):
    """The trace reaches what it is meant to: subnormal float states, q31 saturation."""
    f32 = reference_output("f32")
    tiny = np.abs(f32[f32 != 0]).min()
    assert tiny < np.finfo(np.float32).tiny, "no subnormal float32 output in the trace"
    # The zero-input tail: the resonant section sits in a limit cycle of subnormals.
    assert np.abs(f32[-100:]).max() < np.finfo(np.float32).tiny
    q31 = reference_output("q31")
    assert (q31 == stand_in.INT32_MAX).sum() > 100 and (q31 == stand_in.INT32_MIN).sum() > 100


def test_reference_is_not_trivially_equal_to_float64():
    """The float32 reference really rounds to float32 (it differs from float64)."""
    x = stand_in.inputs("f32")[:2000]
    r32 = stand_in.reference_float(stand_in.coefficients("f32", 2), x)
    r64 = stand_in.reference_float(stand_in.coefficients("f32", 2).astype(np.float64), x)
    assert not np.array_equal(r32.astype(np.float64), r64)


# CPUID part numbers (bits 15:4) and the FPU each machine reports.
CPU_PART = {"cortex-m0": 0xC20, "cortex-m3": 0xC23, "cortex-m4": 0xC24, "cortex-m7": 0xC27}


@pytest.mark.parametrize("target", targets.part_names())
def test_machine_is_what_the_table_says(build, target):
    tgt = targets.get_part(target)
    variant = "f32" if tgt.fpu else "q31"
    image = build(target, variant, 1, "-O2")
    counts = targets.measure(image, stand_in.inputs(variant, n=64).tobytes())
    assert (counts.cpuid >> 4) & 0xFFF == CPU_PART[tgt.machine.cpu]
    single = (counts.mvfr0 >> 4) & 0xF
    double = (counts.mvfr0 >> 8) & 0xF
    if tgt.fpu is None:
        assert counts.mvfr0 == 0
    elif tgt.fpu == "fpv4-sp-d16":
        assert (single, double) == (2, 0)  # single precision only
    else:
        assert (single, double) == (2, 2)  # QEMU's M7 has the double-precision FPv5
    assert counts.calibration == pytest.approx(counts.ticks_per_instruction, rel=0.01)


def test_m7_float64_runs_on_the_fpu(build):
    """float64 on the M7 compiles to VFP double instructions, not software calls.

    GCC uses the chained VMLA.F64 (multiply, round, add, round: the same result as
    separate instructions) where it can, so look for any .f64 arithmetic."""
    image = build("m7", "f64", 2, "-O2")
    text = targets.toolchain.run_tool(
        [targets.toolchain.tool("objdump"), "-d", str(image.object_for("biquad_f64.c"))]
    ).stdout
    assert "vmul.f64" in text and "vmla.f64" in text
    assert "__aeabi_d" not in text
