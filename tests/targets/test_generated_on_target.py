"""The generated controller on emulated Cortex-M parts: bit-identical to the host and to
the Python reference over the recorded closed-loop trace, a negative control that
shows the comparison can fail, no fused multiply-add in release objects, and figures."""

from __future__ import annotations

import pytest

from codegen import targets
from codegen.numeric import numeric_target
from codegen.proof.cortex_m import (
    build_target_image,
    measure_figures,
    measurement_trace,
    record_trace,
    replay_reference,
    run_on_target,
)

pytestmark = pytest.mark.qemu

FLOAT = ("float32", "float64")
ALL = ("float32", "float64", "q31", "q15")
DURATION_S = 10.0   # per closed-loop run; `codegen verify --on qemu` uses 60 s


@pytest.fixture(scope="module")
def traces(design):
    """``traces(target)``: the recorded closed-loop trace and the reference's outputs, recorded on first use
    (each costs seconds, and the fast lane uses one of the four)."""
    out = {}

    def get(target):
        if target not in out:
            trace = record_trace(design, target, DURATION_S)
            out[target] = (trace, replay_reference(design, trace))
        return out[target]
    return get


# The fast lane: float32 at -O2 (the fixed-point arithmetic on the parts is in test_equivalence.py's fast
# lane); the full run: every target at both levels.
@pytest.mark.parametrize("target", ["float32", *(pytest.param(t, marks=pytest.mark.slow) for t in ALL[1:])])
@pytest.mark.parametrize("opt", ["-O2", pytest.param("-Os", marks=pytest.mark.slow)])
def test_emulated_target_is_bit_identical(design, traces, tmp_path, target, opt):
    trace, expected = traces(target)
    assert trace.steps == 10 * int(DURATION_S * 1000)
    for machine in numeric_target(target).parts:
        run = run_on_target(design, target, machine, opt, trace, expected, tmp_path / machine)
        assert run.steps == trace.steps
        assert run.mismatches_vs_reference == 0, run
        assert run.mismatches_vs_host == 0, run


def test_negative_control_contraction_on_the_m4f_differs(design, traces, tmp_path):
    trace, expected = traces("float32")
    run = run_on_target(design, "float32", "m4f", "-O2", trace, expected, tmp_path / "fused",
                        extra_cflags=("-ffp-contract=fast",))
    assert run.mismatches_vs_reference > 0, "a contracted build must be caught"
    image, _, controller, _ = build_target_image(design, "float32", "m4f", "-O2", tmp_path / "fused-obj",
                                                 extra_cflags=("-ffp-contract=fast",))
    assert sum(len(targets.fma_instructions(image.object_for(src))) for src in controller) > 0


@pytest.mark.parametrize("target", ["float32", *(pytest.param(t, marks=pytest.mark.slow) for t in ("float64", "q31")),
                                    "q15"])
@pytest.mark.parametrize("opt", ["-O2", pytest.param("-Os", marks=pytest.mark.slow)])
def test_release_objects_hold_no_fused_multiply_add(design, tmp_path, target, opt):
    machine = numeric_target(target).parts[0]
    image, _, controller, _ = build_target_image(design, target, machine, opt, tmp_path)
    for src in controller:
        assert targets.fma_instructions(image.object_for(src)) == [], src


@pytest.mark.slow   # instruction counts on every part are in the fast lane (test_instructions.py)
@pytest.mark.parametrize("target,machine", [("float32", "m4f"), ("q31", "m3")])
def test_figures_and_the_dense_baseline(design, traces, tmp_path, target, machine):
    trace, _ = traces(target)
    mt = measurement_trace(trace, steps=3000)
    gen = measure_figures(design, target, machine, "-O2", mt, tmp_path / "gen")
    dense = measure_figures(design, target, machine, "-O2", mt, tmp_path / "dense", variant="dense")
    again = measure_figures(design, target, machine, "-O2", mt, tmp_path / "again")
    assert gen.instructions_per_step == again.instructions_per_step, "instruction counts must be repeatable"
    assert gen.static_ram_bytes == 0, "the generated code keeps no state of its own"
    assert gen.fused_multiply_adds == 0 and gen.stack_bytes > 0
    # At a 1 ms shaper period the dense shift register costs far more than the sparse stages.
    assert dense.instructions_per_step > 10 * gen.instructions_per_step
