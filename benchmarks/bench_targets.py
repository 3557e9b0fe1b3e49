"""Flash, RAM, stack and instructions per control step of the generated controller on
emulated Cortex-M parts, beside the paper's dense shift-register shaper.

Run:  python benchmarks/bench_targets.py [--json] [--steps 5000]

For every numeric target on its part (float32: Cortex-M4F, float64: Cortex-M7,
q31/q15: Cortex-M3 and Cortex-M0), at -O2 and -Os, with the design's shaper
period and at the paper's 10 ms: QEMU ``-icount`` counts executed instructions
(QEMU models no pipeline or memory timing: instructions, not cycles), averaged
over the steps of a recorded closed-loop run (a shaped 0.3 m square wave), with
the trace adapter's own record handling subtracted. Sizes are the controller's
objects alone (generated file + runtime), the state struct separately;
stack is the deepest path of the step function with its callees. The dense
baseline is measured the same way, as a ratio (on the Cortex-M0 it runs on
``m0-an385``, the same ARMv6-M code with more RAM than the micro:bit's 16 KiB,
which QEMU counts identically). At the design's own shaper period the hand-written floor of
``benchmarks/handwritten/`` (what a careful engineer writes by hand for this design on that
target, with the same arithmetic) is measured the same way, after its outputs are checked equal
to the Python reference record for record, and the ratio generated / hand-written is printed.
Then the forms and layouts of the shaper at the design's own period, at -O2 on every part:
the exact-grid cascade and the nearest-grid sparse form (27 taps), each in the compact layout
and in the mirrored one (``shaper.layout = "mirrored"``: every delay line stored twice, no index
wrap), with the state's RAM, so that the RAM-for-speed trade is read off one table.
Then the scheduled shaper (``[shaper.schedule]``: one table of taps per grid value, the point an
input): the shipped gantry crane (5 cable lengths) and the pendulum scheduled on its payload (5
masses), each beside the same design's fixed shaper, at -O2 on every part, with flash, const and RAM
(``--schedule-only`` prints just this table).
Prints Markdown tables (or JSON with ``--json``).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from dataclasses import replace
from pathlib import Path

from codegen.design import load_design
from codegen.errors import ToolchainError
from codegen.emit.render import TARGETS
from codegen.numeric import numeric_target
from codegen.tables import controller_tables
from codegen.proof.cortex_m import (
    measure_figures,
    measurement_trace,
    ram_bytes,
    record_trace,
)


HAND = Path(__file__).resolve().parent / "handwritten"


def hand_source(design, target: str, layout: str = "compact") -> str | None:
    """The hand-written floor of ``design`` on ``target`` in a shaper layout, if there is one (written for
    the design's own shaper period and form, ``<name>_<sfx>.c``; a floor that has the mirrored layout's
    variant selects it with ``<NAME>_HAND_MIRRORED``)."""
    path = HAND / f"{design.name}_{numeric_target(target).suffix}.c"
    if not path.is_file():
        return None
    text = path.read_text()
    if layout == "compact":
        return text
    switch = f"{design.name.upper()}_HAND_{layout.upper()}"
    return f"#define {switch} 1\n{text}" if switch in text else None


def _with_shaper_period(design, period_s: float):
    dec = int(round(period_s / design.sampling.control_period_s))
    return replace(design, shaper=replace(design.shaper, period_s=period_s, decimation=dec))


# (shaper.structure, shaper.grid_method, shaper.layout): the forms the layout table compares.
FORMS = (("cascade", "exact", "compact"), ("cascade", "exact", "mirrored"),
         ("sparse", "nearest", "compact"), ("sparse", "nearest", "mirrored"))


def _with_form(design, structure: str, grid: str, layout: str):
    d = replace(design, shaper=replace(design.shaper, structure=structure, grid_method=grid, layout="compact"))
    need = 2 * controller_tables(d).shaper.buffer_samples   # the guard lifted to what the layout stores
    return replace(d, shaper=replace(d.shaper, layout=layout,
                                     max_buffer_samples=max(need, design.shaper.max_buffer_samples)))


def _layout_rows(base, steps: int, tmp: Path) -> list[dict]:
    rows = []
    for structure, grid, layout in FORMS:
        design = _with_form(base, structure, grid, layout)
        for target in TARGETS:
            trace = measurement_trace(record_trace(design, target, duration_s=max(12.0, steps / 1000 + 2),
                                                   only=("square shaped",)), steps=steps)
            for machine in numeric_target(target).parts:
                work = tmp / f"form-{structure}-{grid}-{layout}-{target}-{machine}"
                gen = measure_figures(design, target, machine, "-O2", trace, work / "g")
                own_form = (structure, grid) == (base.shaper.structure, base.shaper.grid_method)
                hand_src = hand_source(base, target, layout) if own_form else None
                hand = (measure_figures(design, target, machine, "-O2", trace, work / "h", variant="hand",
                                        hand_source=hand_src) if hand_src is not None else None)
                rows.append({"structure": structure, "grid_method": grid, "layout": layout, "part_asked": machine,
                             "taps": controller_tables(design).shaper.taps, **_figures(gen, hand)})
    # keyed by the part asked for: a mirrored state too large for the micro:bit runs on m0-an385 (same code)
    compact = {(r["structure"], r["target"], r["part_asked"]): r["instructions_per_step"]
               for r in rows if r["layout"] == "compact"}
    for r in rows:
        r["over_compact"] = r["instructions_per_step"] / compact[(r["structure"], r["target"], r["part_asked"])]
    return rows


# The scheduled designs of the schedule table: (design, parameter, grid); None keeps the design's own.
SCHEDULED = (("gantry_crane", None), ("pendulum", ("mp", [0.1, 0.15, 0.2, 0.25, 0.3])))


def _scheduled_pair(name: str, schedule):
    """(fixed, scheduled) versions of ``builtin:<name>``."""
    from importlib import resources

    from codegen.design import load_design_text
    from codegen.design.shaper_section import ScheduleSpec

    base = load_design(f"builtin:{name}")
    if schedule is None:
        return replace(base, shaper=replace(base.shaper, schedule=None)), base
    text = (resources.files("codegen.design") / "builtin" / f"{name}.toml").read_text()
    text += f'\n[shaper.schedule]\nparameter = "{schedule[0]}"\nvalues = {schedule[1]!r}\n'
    scheduled = load_design_text(text.encode(), f"{name}_scheduled.toml")
    assert scheduled.shaper.schedule == ScheduleSpec(schedule[0], tuple(schedule[1]))
    return base, scheduled


def _schedule_rows(steps: int, tmp: Path) -> list[dict]:
    rows = []
    for name, schedule in SCHEDULED:
        fixed, scheduled = _scheduled_pair(name, schedule)
        for target in TARGETS:
            pair = {}
            for kind, design in (("fixed", fixed), ("scheduled", scheduled)):
                trace = measurement_trace(record_trace(design, target, duration_s=max(12.0, steps / 1000 + 2),
                                                       only=("square shaped",)), steps=steps)
                for machine in numeric_target(target).parts:
                    work = tmp / f"schedule-{name}-{kind}-{target}-{machine}"
                    try:
                        gen = measure_figures(design, target, machine, "-O2", trace, work)
                    except ToolchainError as exc:   # a state too large for the part's RAM: the row says so
                        pair[(kind, machine)] = {"error": str(exc).splitlines()[0][:80]}
                        continue
                    pair[(kind, machine)] = {**gen.to_dict(), "ram_bytes": ram_bytes(gen)}
            for machine in numeric_target(target).parts:
                f, sch = pair[("fixed", machine)], pair[("scheduled", machine)]
                tables = controller_tables(scheduled).shaper
                rows.append({"design": name, "parameter": tables.schedule.parameter,
                             "points": len(tables.schedule.values), "taps_per_point": len(tables.stages[0].delays)
                             if len(tables.stages) == 1 else sum(len(st.delays) for st in tables.stages),
                             "target": target, "machine": machine, "fixed": f, "scheduled": sch})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--steps", type=int, default=5000, help="steps of the measurement trace")
    ap.add_argument("--schedule-only", action="store_true", help="only the scheduled shaper's table")
    args = ap.parse_args()
    from codegen import targets

    ok, why = targets.toolchain_available()
    if not ok:
        raise SystemExit(f"bench_targets: {why}")
    if args.schedule_only:
        with tempfile.TemporaryDirectory(prefix="bench-targets-") as tmp:
            sched = _schedule_rows(args.steps, Path(tmp))
        if args.json:
            print(json.dumps({"schedule": sched}, indent=2))
        else:
            _schedule_table(sched)
        return
    base = load_design()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-targets-") as tmp:
        for period in (base.shaper.period_s, 0.01):
            design = _with_shaper_period(base, period)
            for target in TARGETS:
                trace = measurement_trace(record_trace(design, target, duration_s=max(12.0, args.steps / 1000 + 2),
                                                       only=("square shaped",)), steps=args.steps)
                for machine in numeric_target(target).parts:
                    for opt in ("-O2", "-Os"):
                        work = Path(tmp) / f"{period}-{target}-{machine}{opt}"
                        gen = measure_figures(design, target, machine, opt, trace, work / "g")
                        # The dense baseline's second delay line does not fit the micro:bit's 16 KiB beside the
                        # generated state: it runs the same ARMv6-M code on the AN385 (same instruction counts).
                        dense_machine = "m0-an385" if machine == "m0" else machine
                        dense = measure_figures(design, target, dense_machine, opt, trace, work / "d", variant="dense")
                        hand_src = hand_source(base, target) if period == base.shaper.period_s else None
                        hand = (measure_figures(design, target, machine, opt, trace, work / "h", variant="hand",
                                                hand_source=hand_src) if hand_src is not None else None)
                        rows.append({"shaper_period_s": period, **_figures(gen, hand),
                                     "dense_instructions_per_step": dense.instructions_per_step,
                                     "dense_flash_bytes": dense.flash_bytes, "dense_ram_bytes": ram_bytes(dense),
                                     "dense_over_generated": dense.instructions_per_step / gen.instructions_per_step})
        forms = _layout_rows(base, args.steps, Path(tmp))
        sched = _schedule_rows(args.steps, Path(tmp))
    if args.json:
        print(json.dumps({"rows": rows, "layouts": forms, "schedule": sched}, indent=2))
        return
    _table("| target | part | opt | shaper period | instr/step mean (min-max) | hand-written instr/step | "
           "generated / hand-written | flash B | const B | RAM B (state) | stack B | dense baseline instr/step | "
           "dense / generated | dense RAM B |",
           [f"| {r['target']} | {r['machine']} | {r['opt']} | {r['shaper_period_s'] * 1e3:g} ms | {_cost(r)} | "
            f"{_hand_cells(r)} | {r['flash_bytes']} | {r['const_bytes']} | {r['ram_bytes']} | {r['stack_bytes']} | "
            f"{r['dense_instructions_per_step']:.0f} | {r['dense_over_generated']:.1f} | {r['dense_ram_bytes']} |"
            for r in rows])
    print()
    _table("| shaper form | taps | layout | target | part | instr/step mean (min-max), -O2 | / compact | "
           "hand-written instr/step | generated / hand-written | RAM B (state) | flash B | stack B |",
           [f"| {r['grid_method']}-grid {r['structure']} | {r['taps']} | {r['layout']} | {r['target']} | "
            f"{r['machine']} | {_cost(r)} | {r['over_compact']:.3f} | {_hand_cells(r)} | {r['ram_bytes']} | "
            f"{r['flash_bytes']} | {r['stack_bytes']} |" for r in forms])
    print()
    _schedule_table(sched)


def _schedule_table(rows: list[dict]) -> None:
    def cells(f: dict) -> str:
        if "error" in f:
            return f"{f['error']} | - | - | -"
        return f"{_cost(f)} | {f['flash_bytes']} | {f['const_bytes']} | {f['ram_bytes']}"

    _table("| design | scheduled on | points | target | part | fixed instr/step (min-max) | fixed flash B | "
           "fixed const B | fixed RAM B | scheduled instr/step (min-max) | scheduled flash B | scheduled const B | "
           "scheduled RAM B | scheduled / fixed instr |",
           [f"| {r['design']} | {r['parameter']} | {r['points']} | {r['target']} | {r['machine']} | "
            f"{cells(r['fixed'])} | {cells(r['scheduled'])} | "
            + (f"{r['scheduled']['instructions_per_step'] / r['fixed']['instructions_per_step']:.3f} |"
               if "error" not in r["fixed"] and "error" not in r["scheduled"] else "- |")
            for r in rows])


def _figures(gen, hand) -> dict:
    """A row's figures of the generated step, and of the hand-written floor when there is one."""
    return {**gen.to_dict(), "ram_bytes": ram_bytes(gen),
            "hand_instructions_per_step": hand.instructions_per_step if hand else None,
            "generated_over_hand": gen.instructions_per_step / hand.instructions_per_step if hand else None}


def _cost(r: dict) -> str:
    return f"{r['instructions_per_step']:.1f} ({r['instructions_min']}-{r['instructions_max']})"


def _hand_cells(r: dict) -> str:
    if r["hand_instructions_per_step"] is None:
        return "- | -"
    return f"{r['hand_instructions_per_step']:.1f} | {r['generated_over_hand']:.3f}"


def _table(head: str, lines: list[str]) -> None:
    print(head)
    print("|" + "|".join("---" for _ in range(head.count("|") - 1)) + "|")
    print("\n".join(lines))

if __name__ == "__main__":
    main()
