"""The generated controller on emulated Cortex-M parts: traces, adapters, verdicts, figures.

A *trace* is the input the controller saw in host closed-loop simulations
(the equivalence runs of :mod:`codegen.proof.equivalence`: every scenario,
shaped and unshaped, counter wrap, shaper toggled), recorded as fixed-size
records: ``kind`` (0 step, 1 reset, 2 shaper off, 3 shaper on, 4 a scheduled shaper's grid point, the
point in the count word), the raw encoder
count and the reference in the target's type. Replaying the records through
the Python reference gives the expected outputs (DAC code, status, force);
the bare-metal image on QEMU and its host twin must produce the same bytes.
Since the plant's response depends only on those outputs, identical outputs
mean identical closed loops.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from codegen.version import __version__
from codegen.design import Design
from codegen.emit.literals import c_real
from codegen.emit.render import generate, render_context
from codegen.emit.writer import write_tree
from codegen.numeric import numeric_target
from codegen.reference import FixedReference, reference_for
from codegen.reference.float_ref import SCALARS
from codegen.resources import templates_dir
from codegen.tables import ControllerTables, controller_tables

__all__ = ["Trace", "record_trace", "replay_reference", "adapter_files", "TargetRun",
           "run_on_target", "dense_taps", "ControllerFigures", "measure_figures", "measurement_trace",
           "build_target_image", "ram_bytes", "VARIANTS"]


STEP, RESET, SHAPER_OFF, SHAPER_ON, SHAPER_POINT = 0, 1, 2, 3, 4
DIRECTION_BIT = 31
"""Bit of an output record's status word that carries a sign-bit PWM's direction output (trace records only)."""


@dataclass(frozen=True)
class Trace:
    """Records for the trace driver.

    Attributes
    ----------
    target : str
    records : list of (kind, count, reference)
    runs : list of (name, first record index)
    """

    target: str
    records: list
    runs: list

    @property
    def record_format(self) -> str:
        """:mod:`struct` format of an input record (kind, count, reference) and of an output record
        (DAC code, status, force): two words and a value in the target's type (fixed point: int32). A sign-bit
        PWM's direction output is bit :data:`DIRECTION_BIT` of the status word."""
        return "<II" + numeric_target(self.target, "target").trace_code

    def input_bytes(self) -> bytes:
        fmt = struct.Struct(self.record_format)
        return b"".join(fmt.pack(k, c, r) for k, c, r in self.records)

    @property
    def steps(self) -> int:
        return sum(1 for k, _, _ in self.records if k == STEP)


class _Recorder:
    """Wraps a controller and records what the closed loop asks of it."""

    def __init__(self, inner, records: list):
        self.inner = inner
        self.records = records

    @property
    def command(self):
        return self.inner.command

    @property
    def direction(self):
        return self.inner.direction

    @property
    def status(self):
        return self.inner.status

    def reset(self, reference, raw):
        self.records.append((RESET, int(raw), float(reference)))
        self.inner.reset(reference, raw)

    def set_shaper(self, enabled):
        self.records.append((SHAPER_ON if enabled else SHAPER_OFF, 0, 0.0))
        self.inner.set_shaper(enabled)

    def set_shaper_point(self, point):
        self.records.append((SHAPER_POINT, int(point), 0.0))
        return self.inner.set_shaper_point(point)

    def step(self, reference, raw):
        self.records.append((STEP, int(raw), float(reference)))
        return self.inner.step(reference, raw)


def record_trace(design: Design, target: str, duration_s: float = 60.0, only: tuple[str, ...] | None = None) -> Trace:
    """Record the controller inputs of every equivalence run (host closed loop, Python reference).

    ``only``: record just the runs with these names (for example ``("square shaped",)``).
    """
    from codegen.proof.controllers import make_controller
    from codegen.proof.equivalence import equivalence_runs
    from firmware_sim.harness import simulate

    records: list = []
    runs = []
    for name, sc, shaper, start in equivalence_runs(design, duration_s):
        if only is not None and name not in only:
            continue
        runs.append((name, len(records)))
        simulate(design, _Recorder(make_controller(design, target=target), records), sc, shaper=shaper,
                 start_count=start)
    # The reference in the record is the value the target's type holds (what its C receives).
    t = numeric_target(target, "target")
    if t.ieee is not None:
        scalar = SCALARS[t.ieee]
        records = [(k, c, float(scalar(r))) for k, c, r in records]
    elif t.fixed:
        from codegen.fixed.interface import reference_code
        from codegen.tables.fixed import fixed_tables

        ft = fixed_tables(design, target)
        records = [(k, c, reference_code(ft, r) if k in (STEP, RESET) else 0) for k, c, r in records]
    return Trace(target, records, runs)


def replay_reference(design: Design, trace: Trace, tables: ControllerTables | None = None) -> bytes:
    """The expected output records: the trace replayed through the Python reference."""
    tables = tables or controller_tables(design)
    fmt = struct.Struct(trace.record_format)
    # The fixed reference takes and gives codes, the float one metres and newtons: one record format.
    ref = reference_for(design, trace.target, tables)
    step: Callable[[Any, int], int]
    reset: Callable[[Any, int], None]
    force: Callable[[], float]
    zero: tuple[int, int, float]
    if isinstance(ref, FixedReference):
        fixed_ref = ref
        step, reset, force = fixed_ref.step_code, fixed_ref.reset_code, (lambda: fixed_ref.force)
        zero = (0, 0, 0)
    else:
        float_ref = ref
        step, reset, force = float_ref.step, float_ref.reset, (lambda: float(float_ref.command))
        zero = (0, 0, 0.0)
    out = []
    # A sign-bit PWM's direction output is compared too: bit 31 of the record's status word (no status bit
    # of the firmware is that high).
    dir_shift = DIRECTION_BIT if tables.sign_bit else None
    for kind, count, r in trace.records:
        if kind == STEP:
            code = step(r, count)
            status = ref.status if dir_shift is None else ref.status | (ref.direction << dir_shift)
            out.append(fmt.pack(code, status, force()))
        else:
            if kind == RESET:
                reset(r, count)
            elif kind == SHAPER_POINT:
                ref.set_shaper_point(count)
            else:
                ref.set_shaper(kind == SHAPER_ON)
            out.append(fmt.pack(*zero))
    return b"".join(out)


@cache
def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(templates_dir() / "targets")),
                              undefined=jinja2.StrictUndefined, keep_trailing_newline=True, autoescape=False)


def _dense_fixed(design: Design, target: str, base: dict) -> str:
    """dense_baseline.c for a fixed-point target: the sparse shaper's quantized taps laid out densely."""
    from dataclasses import replace

    from codegen.emit.literals import c_int
    from codegen.tables.fixed import fixed_tables

    assert design.shaper is not None        # the dense baseline exists only for a design with a shaper
    sparse = replace(design, shaper=replace(design.shaper, structure="sparse"))
    ft = fixed_tables(sparse, target)
    assert ft.shaper is not None            # the dense baseline exists only for a design with a shaper
    stage = ft.shaper.stages[0]
    dense = [0] * (stage.delays[-1] + 1)
    for d, a in zip(stage.delays, stage.amps):
        dense[d] += int(a)
    dtype = base["ctype"]
    lits = [c_int(v, dtype) for v in dense]
    rows = [", ".join(lits[i:i + 10]) + ("," if i + 10 < len(lits) else "") for i in range(0, len(lits), 10)]
    t = numeric_target(target, "target", family="fixed")
    acc, asr = t.acc_t, f"cg_asr{t.acc_bits}"
    return _env().get_template("dense_baseline_fixed.c.j2").render(
        **base, dense_len=len(dense), dense_rows=rows, decimation=ft.shaper.decimation, shift=stage.shift,
        acc=acc, asr=asr)


def dense_taps(design: Design) -> np.ndarray:
    """The convolved shaper on its grid as a dense coefficient array (zeros included)."""
    from codegen.shaper import design_shaper

    taps = design_shaper(design).discrete.taps
    dense = np.zeros(max(t.delay_samples for t in taps) + 1)
    for t in taps:
        dense[t.delay_samples] += t.amplitude
    return dense


VARIANTS = ("generated", "dense", "null", "hand")

_NULL_STEP = """
/* Record handling only: the cost of the adapter, subtracted from the other variants' counts. */
static uint32_t __attribute__((noinline)) null_step({state_type} *s, {ctype} reference_m, uint32_t encoder_count)
{{
    (void)s;
    (void)reference_m;
    (void)encoder_count;
    return 0u;
}}
"""


HAND_SOURCE = "hand_step.c"
"""The file a ``"hand"`` variant's C is written to: it replaces the generated source in the build
(it includes that source for its tables, state, init and reset) and defines ``hand_step``."""


def adapter_files(design: Design, target: str, *, variant: str = "generated",
                  tables: ControllerTables | None = None, hand_source: str | None = None) -> dict[str, str]:
    """``trace_adapter.h`` and ``trace_adapter.c`` for a float target.

    ``variant``: ``"generated"`` steps the generated block, ``"dense"`` the same block
    with the paper's dense shift-register shaper instead of the generated one (the cost
    baseline), ``"null"`` only unpacks the records (the adapter's own cost), ``"hand"`` a
    hand-written step given as C text in ``hand_source`` (the floor the generated step is
    compared with: ``benchmarks/handwritten/``).
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant: got {variant!r}, expected one of {VARIANTS}")
    if (variant == "hand") != (hand_source is not None):
        raise ValueError("hand_source: the C text of the hand-written step goes with variant 'hand' only")
    dense_baseline = variant == "dense"
    tables = tables or controller_tables(design)
    ctx = render_context(design, target, tables)
    fixed = numeric_target(target, "target").fixed
    if fixed:
        dtype = ctx["dtype"]
        base = {"ref_ctype": dtype, "force_ctype": "int32_t", "in_bytes": 12, "out_bytes": 12,
                "read_reference": f"int32_t ref32;\n    memcpy(&ref32, in + 8, 4);\n    reference = ({dtype})ref32;",
                "read_force": f"force = (int32_t)state.{ctx['command']};"}
        ctype = dtype
    else:
        ctype = ctx["ctype"]
        size = 4 if ctype == "float" else 8
        base = {"ref_ctype": ctype, "force_ctype": ctype, "in_bytes": 8 + size, "out_bytes": 8 + size,
                "read_reference": "memcpy(&reference, in + 8, sizeof reference);",
                "read_force": f"force = state.{ctx['command']};"}
    base["read_direction"] = (f"status |= (uint32_t)state.direction << {DIRECTION_BIT};" if tables.sign_bit
                              else "")
    base.update({"generator_version": __version__, "file_h": ctx["file_h"], "state_type": ctx["state_type"],
                 "prefix": ctx["prefix"], "sfx": ctx["sfx"], "ctype": ctype, "command": ctx["command"],
                 "shaper_scheduled": bool(ctx["shaper_scheduled"]) and variant == "generated"})
    if dense_baseline and fixed:
        if tables.shaper is None:
            raise ValueError("the dense baseline needs a design with a shaper")
        dense_c = _dense_fixed(design, target, base)
        baseline = (f"uint32_t dense_step({ctx['state_type']} *s, {ctype} reference, uint32_t encoder_count);"
                    " /* dense_baseline.c */\n")
        doc = "Variant: the paper's dense shift-register shaper in place of the generated one (cost baseline)."
        step_call = "dense_step"
    elif dense_baseline:
        if tables.shaper is None:
            raise ValueError("the dense baseline needs a design with a shaper")
        dense = dense_taps(design)
        lits = [c_real(v, ctype) for v in dense]
        rows = [", ".join(lits[i:i + 6]) + ("," if i + 6 < len(lits) else "") for i in range(0, len(lits), 6)]
        dense_c = _env().get_template("dense_baseline.c.j2").render(
            **base, dense_len=len(dense), dense_rows=rows, decimation=tables.shaper.decimation, zero=c_real(0, ctype),
            force_lo=c_real(-tables.command_limit, ctype), force_hi=c_real(tables.command_limit, ctype),
            cpn=c_real(tables.codes_per_unit, ctype), zch=c_real(tables.zero_code + 0.5, ctype),
            max_code=tables.max_code)
        baseline = (f"uint32_t dense_step({ctx['state_type']} *s, {ctype} reference_m, uint32_t encoder_count);"
                    " /* dense_baseline.c */\n")
        doc = "Variant: the paper's dense shift-register shaper in place of the generated one (cost baseline)."
        step_call = "dense_step"
    elif variant == "hand":
        baseline = (f"uint32_t hand_step({ctx['state_type']} *s, {ctype} reference, uint32_t raw);"
                    f" /* {HAND_SOURCE} */\n")
        doc = "Variant: the hand-written step (the floor of the generated one)."
        step_call = "hand_step"
    elif variant == "null":
        baseline = _NULL_STEP.format(state_type=ctx["state_type"], ctype=ctype)
        doc = "Variant: records unpacked, nothing stepped (the adapter's own instruction count)."
        step_call = "null_step"
    else:
        baseline = ""
        doc = "Variant: the generated step."
        step_call = f"{ctx['prefix']}_step_{ctx['sfx']}"
    c = _env().get_template("trace_adapter.c.j2").render(**base, baseline_code=baseline, variant_doc=doc,
                                                         step_call=step_call)
    h = _env().get_template("trace_adapter.h.j2").render(**base)
    out = {"trace_adapter.h": h, "trace_adapter.c": c}
    if dense_baseline:
        out["dense_baseline.c"] = dense_c
    if hand_source is not None:
        out[HAND_SOURCE] = hand_source
    return out


@dataclass(frozen=True)
class ControllerFigures:
    """What a firmware engineer asks first, for the code under test alone.

    Attributes
    ----------
    machine : str
        The part measured (``m0-an385`` stands in for ``m0`` when the state does not fit the
        micro:bit: the same ARMv6-M code, the same counts).
    instructions_per_step : float
        Mean executed instructions of one control step (QEMU ``-icount``: instructions,
        not cycles), the adapter's record handling subtracted.
    instructions_min, instructions_max : int
    adapter_instructions : float
        The record handling that was subtracted (measured with the null variant).
    flash_bytes : int
        Code, constants and initialized data of the controller's objects (generated + runtime).
    const_bytes : int
        Their read-only data (the coefficient and tap tables).
    static_ram_bytes : int
        Their .data + .bss (0 for the generated code: the state is the caller's; the
        dense baseline's shift register).
    state_bytes : int
        sizeof the caller-owned state struct (RAM); for the dense baseline without the
        generated shaper's delay lines, which it does not use.
    stack_bytes : int
        Deepest stack of the step function with its callees (-fstack-usage, call graph).
    fused_multiply_adds : int
        Fused multiply-add instructions in the controller's objects (must be 0).
    """

    target: str
    machine: str
    opt: str
    variant: str
    instructions_per_step: float
    instructions_min: int
    instructions_max: int
    adapter_instructions: float
    flash_bytes: int
    const_bytes: int
    static_ram_bytes: int
    state_bytes: int
    stack_bytes: int
    fused_multiply_adds: int

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


@dataclass(frozen=True)
class TargetRun:
    """The verdict of one target, machine and optimization level over a trace.

    Attributes
    ----------
    machine : str
        The part that ran the trace: the one asked for, or ``m0-an385`` when the state does not
        fit the micro:bit's 16 KiB (:func:`codegen.targets.part_with_room`; same code and counts).
    records, steps : int
    mismatches_vs_reference, mismatches_vs_host : int
        Output records that differ from the Python reference's and from the host twin's.
    """

    target: str
    machine: str
    opt: str
    records: int
    steps: int
    mismatches_vs_reference: int
    mismatches_vs_host: int

    @property
    def identical(self) -> bool:
        return self.mismatches_vs_reference == 0 and self.mismatches_vs_host == 0

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return {**asdict(self), "identical": self.identical}


def _count_mismatches(a: bytes, b: bytes, size: int) -> int:
    if len(a) != len(b):
        return max(len(a), len(b)) // size
    x = np.frombuffer(a, dtype=np.uint8).reshape(-1, size)
    y = np.frombuffer(b, dtype=np.uint8).reshape(-1, size)
    return int(np.any(x != y, axis=1).sum())


def build_target_image(design: Design, target: str, machine: str, opt: str, work: Path, *,
                       variant: str = "generated", extra_cflags: tuple[str, ...] = (),
                       tables: ControllerTables | None = None, hand_source: str | None = None):
    """Write the generated files and an adapter into ``work/src`` and build the image.

    Returns (image, sources, controller sources, render context). For the ``"hand"``
    variant the hand-written source takes the generated source's place among the controller's.
    """
    from codegen import targets

    tables = tables or controller_tables(design)
    files = generate(design, target, tables)
    ctx = render_context(design, target, tables)
    for name, text in adapter_files(design, target, variant=variant, tables=tables,
                                    hand_source=hand_source).items():
        files[name] = text.encode()
    src_dir = Path(work) / "src"
    write_tree(src_dir, files)
    controller = [src_dir / (HAND_SOURCE if variant == "hand" and f == ctx["file_c"] else f) for f in ctx["c_files"]]
    sources = controller + [src_dir / "trace_adapter.c"]
    if variant == "dense":
        sources.append(src_dir / "dense_baseline.c")
    # a state too large for the part's board (the micro:bit's 16 KiB) runs the same code on a roomier one
    machine = targets.part_with_room(machine, ctx["state_bytes"])
    image = targets.build_image(machine, sources, [src_dir], opt=opt, extra_cflags=extra_cflags,
                                build_dir=Path(work) / "build")
    return image, sources, controller, ctx


def run_on_target(design: Design, target: str, machine: str, opt: str, trace: Trace, expected: bytes,
                  work: Path, *, extra_cflags: tuple[str, ...] = ()) -> TargetRun:
    """Build the image, run the trace under QEMU and on the host twin, and compare both with ``expected``."""
    from codegen import targets

    image, sources, _, _ = build_target_image(design, target, machine, opt, Path(work), extra_cflags=extra_cflags)
    data = trace.input_bytes()
    got = targets.run_trace(image, data, timeout=900.0)
    host = targets.build_host(sources, [Path(work) / "src"], opt=opt, extra_cflags=extra_cflags)
    host_out = targets.run_trace_host(host, data, timeout=900.0)
    size = struct.calcsize(trace.record_format)
    # image.part: the part that ran it (m0-an385 for a state too large for the micro:bit)
    return TargetRun(target, image.part.name, opt, len(trace.records), trace.steps,
                     _count_mismatches(got, expected, size), _count_mismatches(got, host_out, size))


def measurement_trace(trace: Trace, run: str = "square shaped", steps: int = 20000) -> Trace:
    """A reset followed by ``steps`` step records of one run of ``trace`` (a motion and a hold)."""
    names = [n for n, _ in trace.runs]
    start = dict(trace.runs)[run] if run in names else 0
    recs = trace.records[start:]
    head = [r for r in recs[:4] if r[0] != STEP]
    body = [r for r in recs if r[0] == STEP][:steps]
    return Trace(trace.target, head + body, [(run, 0)])


def measure_figures(design: Design, target: str, machine: str, opt: str, trace: Trace, work: Path,
                    *, variant: str = "generated", hand_source: str | None = None) -> ControllerFigures:
    """Instructions per step under QEMU, sizes and stack of the controller on one target.

    A ``"hand"`` variant's (``hand_source``: its C text) measured run is compared with the Python
    reference record for record; any difference is an error, so its count is the cost of the same
    outputs."""
    from codegen import targets

    data = trace.input_bytes()
    steps = np.array([k == STEP for k, _, _ in trace.records])

    def mean_counts(v: str):
        image, _, controller, ctx = build_target_image(design, target, machine, opt, Path(work) / v, variant=v,
                                                       hand_source=hand_source if v == "hand" else None)
        run = targets.measure(image, data, timeout=900.0)
        return image, controller, ctx, run.per_step[steps], run.output

    _, _, _, null, _ = mean_counts("null")
    image, controller, ctx, counts, output = mean_counts(variant)
    if variant == "hand":
        size = struct.calcsize(trace.record_format)
        bad = _count_mismatches(output, replay_reference(design, trace), size)
        if bad:
            raise ValueError(f"hand_source: the hand-written step differs from the Python reference in {bad} of "
                             f"{len(trace.records)} records on {machine} {opt}; its count would not be a floor")
    adapter = float(null.mean())
    net = counts - null
    sizes = {"text": 0, "rodata": 0, "data": 0, "bss": 0, "other": 0}
    fused = 0
    objs = controller + ([Path(work) / variant / "src" / "dense_baseline.c"] if variant == "dense" else [])
    for src in objs:
        obj = image.object_for(src)
        for key, value in targets.object_sizes(obj).items():
            if key in sizes:
                sizes[key] += value
        fused += len(targets.fma_instructions(obj))
    step_fn = {"dense": "dense_step", "hand": "hand_step"}.get(variant, f"{ctx['prefix']}_step_{ctx['sfx']}")
    depth = targets.stack_depth(image.ci_files(), step_fn)
    state = ctx["state_bytes"]
    if variant == "dense":
        # The baseline's registers (its static RAM) replace the generated shaper's delay lines.
        from codegen.emit.layout import SIZES

        word = SIZES[ctx.get("ctype") or ctx["dtype"]]
        shaper_tables = controller_tables(design).shaper
        assert shaper_tables is not None    # a dense variant is built only for a design with a shaper
        state = state - word * shaper_tables.memory_samples
    return ControllerFigures(
        target=target, machine=image.part.name, opt=opt, variant=variant,
        instructions_per_step=float(net.mean()), instructions_min=int(net.min()), instructions_max=int(net.max()),
        adapter_instructions=adapter,
        flash_bytes=sizes["text"] + sizes["rodata"] + sizes["data"] + sizes["other"], const_bytes=sizes["rodata"],
        static_ram_bytes=sizes["data"] + sizes["bss"], state_bytes=state, stack_bytes=depth.bytes,
        fused_multiply_adds=fused)


def ram_bytes(f: ControllerFigures) -> int:
    """All RAM the controller needs: its state plus its static data."""
    return f.state_bytes + f.static_ram_bytes
