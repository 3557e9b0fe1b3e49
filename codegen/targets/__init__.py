"""Bare-metal Cortex-M parts: build a test image, run it under QEMU, measure it.

The pieces, each in its own module:

* :mod:`~codegen.targets.machines`: the part table (core, FPU, float ABI,
  QEMU machine, memory map);
* :mod:`~codegen.targets.toolchain`: finding arm-none-eabi-gcc and qemu-system-arm;
* :mod:`~codegen.targets.image`: :func:`build_image` (compile and link with the
  hand-written harness in ``templates/baremetal``);
* :mod:`~codegen.targets.qemu`: :func:`run_trace` and :func:`measure_instructions`;
* :mod:`~codegen.targets.sizes`: :func:`object_sizes`, :func:`stack_usage`,
  :func:`fma_instructions`;
* :mod:`~codegen.targets.stack`: :func:`stack_depth` (frames along the call graph);
* :mod:`~codegen.targets.figures`: :func:`collect_figures` (instructions, sizes,
  stack of the code under test) and :func:`figures_table`;
* :mod:`~codegen.targets.host`: the host twin of the image, for bit-for-bit
  comparison.

Typical use::

    from codegen import targets
    ok, why = targets.toolchain_available()
    image = targets.build_image("m4f", ["controller.c", "adapter.c"], ["include"], opt="-O2")
    out = targets.run_trace(image, records)               # bytes, one record per input
    n = targets.measure_instructions(image, records)      # instructions per step
    sizes = targets.object_sizes(image.object_for("controller.c"))
    frame = targets.stack_usage(image.su_file_for("controller.c"), "ctl_step")
    depth = targets.stack_depth(image.ci_files(), "ctl_step")   # with callees
    assert targets.fma_instructions(image.object_for("controller.c")) == []
"""

from codegen.targets.figures import Figures, collect_figures, figures_table
from codegen.targets.host import HostImage, build_host, run_trace_host
from codegen.targets.image import (
    HARNESS_SOURCES,
    MANDATORY_CFLAGS,
    Image,
    build_image,
    write_image_sources,
)
from codegen.targets.machines import MACHINES, PARTS, Machine, Part, get_part, part_names, part_with_room
from codegen.targets.qemu import (
    ICOUNT_SHIFT,
    EmulatorError,
    EmulatorTimeout,
    InstructionCounts,
    RunResult,
    measure,
    measure_instructions,
    run_image,
    run_trace,
)
from codegen.targets.stack import StackDepth, stack_depth
from codegen.targets.sizes import (
    Symbol,
    fma_instructions,
    image_sizes,
    object_sizes,
    stack_usage,
    symbols,
)
from codegen.targets.toolchain import DEBIAN_PACKAGES, baremetal_dir, toolchain_available, versions

__all__ = [
    "DEBIAN_PACKAGES",
    "HARNESS_SOURCES",
    "ICOUNT_SHIFT",
    "MACHINES",
    "MANDATORY_CFLAGS",
    "PARTS",
    "EmulatorError",
    "Figures",
    "EmulatorTimeout",
    "HostImage",
    "Image",
    "InstructionCounts",
    "Machine",
    "RunResult",
    "StackDepth",
    "Symbol",
    "Part",
    "baremetal_dir",
    "build_host",
    "build_image",
    "collect_figures",
    "figures_table",
    "fma_instructions",
    "get_part",
    "image_sizes",
    "measure",
    "measure_instructions",
    "object_sizes",
    "run_image",
    "run_trace",
    "run_trace_host",
    "stack_depth",
    "stack_usage",
    "symbols",
    "part_names",
    "part_with_room",
    "toolchain_available",
    "versions",
    "write_image_sources",
]
