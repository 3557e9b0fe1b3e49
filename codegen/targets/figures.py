"""The figures a firmware engineer asks first, for one image: instructions, flash, RAM, stack.

:func:`collect_figures` gathers them for the code under test alone (the
objects of ``controller_sources``, without the harness or the C library), and
:func:`figures_table` prints rows of them as a Markdown table. Instruction
counts come from QEMU ``-icount`` (see :mod:`codegen.targets.qemu`): executed
instructions, not cycles.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from collections.abc import Iterable, Sequence

from codegen.targets.image import Image
from codegen.targets.qemu import measure
from codegen.targets.sizes import fma_instructions, image_sizes, object_sizes, stack_usage
from codegen.targets.stack import stack_depth

__all__ = ["Figures", "collect_figures", "figures_table"]


@dataclass(frozen=True)
class Figures:
    """Measured and static figures of the code under test on one part and opt level.

    Sizes in bytes; instructions per ``trace_step`` call.
    """

    part: str
    machine: str
    opt: str
    label: str
    records: int
    instructions_mean: float
    instructions_min: int
    instructions_max: int
    text: int
    rodata: int
    data: int
    bss: int
    stack_frame: int
    stack_depth: int
    stack_unknown: tuple[str, ...]
    fused_multiply_adds: int
    image_flash: int
    image_ram: int

    def as_dict(self) -> dict:
        """Plain, JSON-serialisable data."""
        d = asdict(self)
        d["stack_unknown"] = list(self.stack_unknown)
        return d


def collect_figures(
    image: Image,
    input_bytes: bytes,
    controller_sources: Sequence[str | os.PathLike],
    step_function: str,
    *,
    label: str = "",
    timeout: float = 120.0,
) -> Figures:
    """Figures of ``controller_sources`` inside ``image`` over one input trace.

    Parameters
    ----------
    image : Image
        Built with :func:`codegen.targets.build_image`.
    input_bytes : bytes
        The trace to step (instructions are averaged over it).
    controller_sources : sequence of path
        The sources whose objects are the code under test (sizes summed over them).
    step_function : str
        The function whose frame (``-fstack-usage``) and depth with callees are reported.
    label : str
        Free text for the table, for example the numeric type (``"float32"``).
    """
    counts = measure(image, input_bytes, timeout=timeout)
    totals = {"text": 0, "rodata": 0, "data": 0, "bss": 0, "other": 0}
    fused = 0
    frame = None
    for src in controller_sources:
        obj = image.object_for(src)
        for key, value in object_sizes(obj).items():
            if key in totals:
                totals[key] += value
        fused += len(fma_instructions(obj))
        try:
            frame = stack_usage(image.su_file_for(src), step_function)
        except KeyError:
            pass
    if frame is None:
        raise KeyError(f"{step_function!r} is not defined in {list(map(str, controller_sources))}")
    depth = stack_depth(image.ci_files(), step_function)
    whole = image_sizes(image.elf)
    return Figures(
        part=image.part.name,
        machine=image.part.machine.name,
        opt=image.opt,
        label=label,
        records=int(counts.per_step.size),
        instructions_mean=counts.mean,
        instructions_min=counts.min if counts.per_step.size else 0,
        instructions_max=counts.max if counts.per_step.size else 0,
        text=totals["text"] + totals["other"],
        rodata=totals["rodata"],
        data=totals["data"],
        bss=totals["bss"],
        stack_frame=frame,
        stack_depth=depth.bytes,
        stack_unknown=depth.unknown,
        fused_multiply_adds=fused,
        image_flash=whole["flash"],
        image_ram=whole["ram"],
    )


_COLUMNS = (
    ("part", "part"),
    ("machine", "QEMU machine"),
    ("label", "code"),
    ("opt", "opt"),
    ("instructions_mean", "instr/step (mean)"),
    ("instructions_min", "min"),
    ("instructions_max", "max"),
    ("text", "code B"),
    ("rodata", "const B"),
    ("data", "data B"),
    ("bss", "bss B"),
    ("stack_frame", "step frame B"),
    ("stack_depth", "step depth B"),
)


def figures_table(rows: Iterable[Figures]) -> str:
    """A Markdown table of figures, one row per part and opt level."""
    lines = ["| " + " | ".join(h for _, h in _COLUMNS) + " |",
             "|" + "|".join("---" for _ in _COLUMNS) + "|"]
    for row in rows:
        cells = []
        for key, _ in _COLUMNS:
            value = getattr(row, key)
            if key == "instructions_mean":
                cells.append(f"{value:.1f}")
            elif key == "stack_depth" and row.stack_unknown:
                cells.append(f"{value}+ ({', '.join(row.stack_unknown)})")
            else:
                cells.append(str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
