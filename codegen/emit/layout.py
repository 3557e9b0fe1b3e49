"""C struct layout of the generated state, computed in Python.

The manifest states the RAM size of the state and the generated C checks it
with a static assertion, so the two cannot disagree. Natural alignment (each
type aligned to its size) holds on every target this project builds for
(x86-64 SysV, AArch32 AAPCS).
"""

from __future__ import annotations

from dataclasses import dataclass

from codegen.errors import BuildError

__all__ = ["Field", "SIZES", "order_fields", "struct_size", "SHAPER_INDEX_MAX", "check_shaper_fits", "stage_taps",
           "layout_context", "schedule_context", "BUFFER_NOTE"]

SHAPER_INDEX_MAX = (1 << 16) - 1
"""Largest shaper tick count, delay, delay-line length and offset: the state's ``shaper_tick`` and
``shaper_head`` and the runtime's ``cg_shaper_stage_t`` and delay tables are ``uint16_t``."""

SIZES = {"float": 4, "double": 8, "bool": 1, "uint8_t": 1, "int8_t": 1, "uint16_t": 2, "int16_t": 2,
         "uint32_t": 4, "int32_t": 4, "uint64_t": 8, "int64_t": 8}


@dataclass(frozen=True)
class Field:
    """One member of the state struct.

    Attributes
    ----------
    ctype : str
    name : str
    count : int
        Number of elements.
    comment : str
        What it holds, with units.
    array : bool
        Declared as an array (even of one element) rather than a scalar.
    """

    ctype: str
    name: str
    count: int
    comment: str
    array: bool = False

    @property
    def size(self) -> int:
        return SIZES[self.ctype] * self.count

    @property
    def align(self) -> int:
        return SIZES[self.ctype]

    @property
    def decl(self) -> str:
        return f"{self.ctype} {self.name}[{self.count}]" if self.array else f"{self.ctype} {self.name}"

    @property
    def zero(self) -> str:
        """The C literal of zero in the member's type (``init`` assigns it)."""
        return _ZEROS.get(self.ctype) or ("0u" if self.ctype.startswith("uint") else "0")

    def to_dict(self) -> dict:
        return {"ctype": self.ctype, "name": self.name, "count": self.count, "comment": self.comment,
                "decl": self.decl, "array": "[" in self.decl, "zero": self.zero}


_ZEROS = {"float": "0.0f", "double": "0.0", "bool": "false"}


def order_fields(fields: list[Field]) -> list[Field]:
    """Small members first, largest alignment first among them, then the large arrays.

    Descending alignment leaves no padding between members; keeping the large delay
    lines last keeps every scalar within a short load offset of the struct's start.
    """
    return sorted(fields, key=lambda f: (f.size > 64, -f.align))


def struct_size(fields: list[Field]) -> int:
    """sizeof of a struct with these members in this order."""
    offset = 0
    align = 1
    for f in fields:
        offset = (offset + f.align - 1) // f.align * f.align
        offset += f.size
        align = max(align, f.align)
    return (offset + align - 1) // align * align


def check_shaper_fits(design, shaper, control_period_s: float) -> None:
    """Refuse a shaper whose counters or indices would not fit the generated C's ``uint16_t``.

    Parameters
    ----------
    design : Design
        For the design-file values the message quotes.
    shaper : ShaperTables or FixedShaper
        ``decimation`` (control periods per shaper sample), ``stages`` (each with
        ``delays`` and ``length``, in shaper samples) and ``taps`` (every point's).
    control_period_s : float
        The control period (s).

    Raises
    ------
    BuildError
        ``shaper.period_s`` when a shaper sample spans more than 65535 control periods,
        ``shaper.max_buffer_samples`` when the delay lines need more than 65535 samples.
        The templates check every integer again (``|fits``); this names the design's field.
    """
    top = SHAPER_INDEX_MAX
    if shaper.decimation > top:
        raise BuildError(f"shaper.period_s: got {design.shaper.period_s:g}, expected at most {top} control periods of "
                         f"sampling.control_period_s = {control_period_s:g} s ({top * control_period_s:g} s): the "
                         f"generated C counts them in a uint16_t, this is {shaper.decimation}")
    buffer = shaper.memory_samples
    taps = shaper.taps              # every grid point's, for a scheduled shaper
    longest = max((max(st.delays, default=0) for st in shaper.stages), default=0)
    if max(buffer, taps, longest) > top:
        raise BuildError(f"shaper.max_buffer_samples: got {design.shaper.max_buffer_samples}, expected at most {top}: "
                         f"this shaper needs {buffer} samples of delay line and the generated C indexes them with "
                         f"uint16_t; lengthen shaper.period_s"
                         + (" or choose shaper.layout = 'compact' (half the samples)"
                            if shaper.layout == "mirrored" else ""))


BUFFER_NOTE = {"compact": "", "mirrored": "; mirrored: each stage's samples twice"}
"""What the state member's comment adds for a delay-line layout."""


def stage_taps(first: int, delays, length: int) -> list[dict]:
    """A stage's taps as the templates unroll them: ``k`` (index into the delay and amplitude
    tables), ``delay`` and ``wrap`` = ``length - delay`` (the compact layout's wrapped index, the
    mirrored layout's offset from ``head``), in shaper samples."""
    return [{"k": first + j, "delay": int(d), "wrap": length - int(d)} for j, d in enumerate(delays)]


def layout_context(shaper) -> dict:
    """The delay-line layout's part of a shaper context, the same for the float and fixed targets:
    the runtime kernels that run it and the summary's note."""
    from codegen.tables.controller import line_copies

    mirrored = shaper.layout == "mirrored"
    suffix = "_mirrored" if mirrored else ""
    return {"layout": shaper.layout, "mirrored": mirrored, "copies": line_copies(shaper.layout),
            "kernel": f"cg_shaper_step{suffix}", "fill": f"cg_shaper_fill{suffix}",
            "note": " (mirrored layout: each sample stored twice, no index wrap)" if mirrored else ""}


def schedule_context(shaper, n_stages: int, summary: dict) -> dict:
    """A scheduled shaper's part of a shaper context, the same for the float and fixed targets: the point
    count, the initial point, the grid as comment text, the binary32 midpoints of ``shaper_point``, the C
    expressions of the current point's stage table and (fixed point) shifts, and the summary line.
    ``shaper`` is the :class:`codegen.tables.ShaperTables` with its ``schedule``; ``summary`` holds the
    summary's figures (``taps``, ``buffer``, ``period_ms``)."""
    from codegen.emit.ctext import comment_text
    from codegen.emit.literals import c_real
    from codegen.shaper.schedule import point_thresholds

    schedule = shaper.schedule
    unit = comment_text(schedule.unit)
    lines = [f"{i}: {schedule.parameter} = {v:g} {unit}" for i, v in enumerate(schedule.values)]
    mids = [c_real(t, "float", "shaper.schedule.values") for t in point_thresholds(schedule.values)]
    return {"points": len(schedule.values), "initial_point": schedule.initial,
            "parameter": comment_text(schedule.parameter), "unit": unit, "point_lines": lines,
            "thresholds": mids,
            # read once per shaper sample into a local, through a volatile lvalue: a monitor context may
            # store it meanwhile (one 16-bit store), and the stage and shift tables must be one point's
            "point_local": "const uint32_t point = (uint32_t)*(const volatile uint16_t *)&s->shaper_point;",
            "stage_table": f"&shaper_stages[point * {n_stages}u]",
            "shift_table": f"&shaper_shifts[point * {n_stages}u]",
            "summary": (f"{shaper.structure}, {n_stages} stage(s) scheduled on {schedule.parameter} over "
                        f"{len(schedule.values)} points, {summary['taps']} taps in all, a sample every "
                        f"{shaper.decimation} control period(s) ({summary['period_ms']:g} ms), {summary['buffer']} "
                        f"samples of delay line")}
