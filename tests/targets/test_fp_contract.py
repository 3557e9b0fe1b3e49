"""Fused multiply-add: the release build has none; the negative control shows the test can fail.

GCC contracts ``a*b + c`` into ``vfma`` on the Cortex-M4F and M7 in its GNU C
modes (the default ``-std=gnu17`` included); in ISO mode (``-std=c99``) it
does not. The build always passes ``-ffp-contract=off`` so that the result does
not depend on the ``-std`` a firmware project happens to use.
"""

from __future__ import annotations

import numpy as np
import pytest

from codegen import targets
from codegen.targets.toolchain import run_tool, tool

from . import stand_in

pytestmark = pytest.mark.qemu

KERNEL = stand_in.WORKLOAD / "biquad_f32.c"


@pytest.mark.parametrize("opt", ["-O2", "-Os"])
@pytest.mark.parametrize("target,variant", [("m4f", "f32"), ("m7", "f64"), ("m7", "f32")])
def test_release_objects_have_no_fused_multiply_add(build, target, variant, opt):
    image = build(target, variant, 2, opt)
    for obj in [*image.objects.values(), *image.harness_objects.values()]:
        assert targets.fma_instructions(obj) == [], obj
    assert targets.fma_instructions(image.elf) == []


@pytest.mark.parametrize("opt", ["-O2", "-Os"])
def test_negative_control_contraction_changes_the_output(build, reference_output, opt):
    """The same float32 build with -ffp-contract=fast (GCC's GNU C default) emits vfma
    on the M4F and its output differs from the reference: the equivalence test can fail."""
    image = build("m4f", "f32", 2, opt, extra_cflags=("-ffp-contract=fast",))
    fused = targets.fma_instructions(image.object_for(KERNEL))
    assert fused, "expected vfma instructions with -ffp-contract=fast"
    assert all(line.split(": ")[1].startswith("vfma.f32") for line in fused)
    x = stand_in.inputs("f32")
    got = np.frombuffer(targets.run_trace(image, x.tobytes()), dtype=x.dtype)
    ref = reference_output("f32")
    mismatches = int((stand_in.as_bits(got) != stand_in.as_bits(ref)).sum())
    assert mismatches > x.size // 2, f"only {mismatches} of {x.size} records differ"


@pytest.mark.parametrize("std,fused", [("-std=c99", False), ("-std=gnu99", True), (None, True)])
def test_gcc_contracts_by_default_in_gnu_modes(tmp_path, std, fused):
    """Why the flag is explicit: without it, GCC's default depends on -std."""
    obj = tmp_path / "k.o"
    argv = [tool("gcc"), *targets.get_part("m4f").arch_flags, "-O2", "-c", str(KERNEL), "-o", str(obj)]
    if std:
        argv.insert(1, std)
    run_tool(argv)
    assert bool(targets.fma_instructions(obj)) is fused
