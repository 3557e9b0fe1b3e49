"""Instruction counts under QEMU -icount: repeatable, and they scale with the work.

These are executed instructions: QEMU models no pipeline, wait states or
multiply latency, so they are not cycles.
"""

from __future__ import annotations

import numpy as np
import pytest

from codegen import targets

from . import stand_in

pytestmark = pytest.mark.qemu

RECORDS = 2000
CASES = [("m4f", "f32"), ("m7", "f64"), ("m3", "q31"), ("m0", "q31")]


@pytest.mark.parametrize("target,variant", CASES)
def test_counts_are_repeatable(build, target, variant):
    image = build(target, variant, 2, "-O2")
    x = stand_in.inputs(variant, n=RECORDS).tobytes()
    first = targets.measure(image, x)
    second = targets.measure(image, x)
    assert np.array_equal(first.per_step, second.per_step)
    assert first.overhead == second.overhead
    assert first.mean == targets.measure_instructions(image, x)


@pytest.mark.parametrize("opt", ["-O2", pytest.param("-Os", marks=pytest.mark.slow)])   # fast lane: -O2 on every part
@pytest.mark.parametrize("target,variant", CASES)
def test_two_sections_cost_more_than_one(build, target, variant, opt):
    x = stand_in.inputs(variant, n=RECORDS).tobytes()
    one = targets.measure(build(target, variant, 1, opt), x)
    two = targets.measure(build(target, variant, 2, opt), x)
    assert two.mean > one.mean + 5
    # A section costs at least its 5 multiplies and state moves.
    assert two.mean - one.mean >= 10


def test_float_step_is_straight_line(build):
    """The float32 kernel has no data-dependent branch: every step costs the same."""
    counts = targets.measure(build("m4f", "f32", 2, "-O2"), stand_in.inputs("f32", n=RECORDS).tobytes())
    assert counts.min == counts.max
    assert 20 < counts.mean < 200


def test_null_step_costs_one_instruction(tmp_path):
    """The driver's own overhead cancels: a step that is a bare return counts 1."""
    src = tmp_path / "null_adapter.c"
    src.write_text(
        '#include "trace_adapter.h"\n'
        "void trace_init(void) {}\n"
        "void trace_step(const void *in_record, void *out_record)\n"
        "{ (void)in_record; (void)out_record; }\n"
    )
    (tmp_path / "trace_adapter.h").write_text(
        "#define TRACE_IN_BYTES 4\n#define TRACE_OUT_BYTES 4\n"
        "void trace_init(void);\nvoid trace_step(const void *in_record, void *out_record);\n"
    )
    for target in ("m4f", "m0"):
        image = targets.build_image(target, [src], [tmp_path], opt="-O2", build_dir=tmp_path / target)
        counts = targets.measure(image, bytes(4 * 100))
        assert counts.min == counts.max == 1


def test_same_code_counts_the_same_on_two_machines(build):
    """ARMv6-M code counts alike on the micro:bit's M0 and on the AN385's M3 (QEMU counts
    instructions, not cycles), so m0-an385 stands in for images too big for 16 KiB."""
    x = stand_in.inputs("q31", n=RECORDS).tobytes()
    a = targets.measure(build("m0", "q31", 2, "-O2"), x)
    b = targets.measure(build("m0-an385", "q31", 2, "-O2"), x)
    assert np.array_equal(a.per_step, b.per_step)


@pytest.mark.parametrize("target", ["m4f", "m0", "m3", "m7"])
def test_known_instruction_count_is_exact(tmp_path, target):
    """A step of exactly 37 nops and a return counts 38, on every call, on every machine."""
    (tmp_path / "trace_adapter.h").write_text("#define TRACE_IN_BYTES 4\n#define TRACE_OUT_BYTES 4\n")
    asm = tmp_path / "step.S"
    asm.write_text(
        "    .syntax unified\n    .thumb\n    .text\n"
        "    .globl trace_init\n    .thumb_func\ntrace_init:\n    bx lr\n"
        "    .globl trace_step\n    .thumb_func\ntrace_step:\n"
        "    .rept 37\n    nop\n    .endr\n    bx lr\n"
    )
    image = targets.build_image(target, [asm], [tmp_path], build_dir=tmp_path / "b")
    counts = targets.measure(image, bytes(4 * 500))
    assert counts.min == counts.max == 38
