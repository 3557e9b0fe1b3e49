"""Closed-loop equivalence: the compiled C against the Python reference, bit for bit.

Both drive the same nonlinear plant through the same encoder and DAC models,
each in its own run. Every DAC code, every force command (compared as
integer views of its bits) and every plant state must be identical. The runs
cover the step, square-wave and operator scenarios, shaped and unshaped, the
operator trace with the shaper switched off and on mid-run, and runs whose
encoder counter wraps around during the motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.design import Design
from codegen.numeric import numeric_target
from firmware_sim.harness import simulate
from firmware_sim.scenarios import make_scenario

__all__ = ["RunComparison", "equivalence_runs", "compare_runs", "bit_view"]


@dataclass(frozen=True)
class RunComparison:
    """The verdict of one pair of runs.

    Attributes
    ----------
    name : str
        Scenario, shaper setting and counter start, e.g. ``"square shaped wrap"``.
    steps : int
        Control steps compared.
    code_mismatches, force_mismatches, state_mismatches : int
        Steps where the DAC code, the force command's bits or the plant state differ.
    first_mismatch : int or None
        First differing step.
    """

    name: str
    steps: int
    code_mismatches: int
    force_mismatches: int
    state_mismatches: int
    first_mismatch: int | None

    @property
    def identical(self) -> bool:
        return self.code_mismatches == 0 and self.force_mismatches == 0 and self.state_mismatches == 0

    def to_dict(self) -> dict:
        return {"name": self.name, "steps": self.steps, "code_mismatches": self.code_mismatches,
                "force_mismatches": self.force_mismatches, "state_mismatches": self.state_mismatches,
                "first_mismatch": self.first_mismatch}


def bit_view(values: np.ndarray, target: str) -> np.ndarray:
    """Integer view of force values as the target's type holds them.

    q31/q15: the force is an integer times 2^-frac_bits, held exactly in binary64
    (|integer| < 2^53), so its binary64 bit pattern is an injective view of the integer.
    """
    t = numeric_target(target, "target")
    if t.ieee == "binary32":
        return np.asarray(values, dtype=np.float64).astype(np.float32).view(np.uint32)
    # binary64, and the fixed-point forces (exact in binary64)
    return np.asarray(values, dtype=np.float64).view(np.uint64)


def compare_runs(name: str, a, b, target: str) -> RunComparison:
    """Compare two :class:`~firmware_sim.harness.SimResult` step by step."""
    codes = a.codes != b.codes
    forces = bit_view(a.force_command_n, target) != bit_view(b.force_command_n, target)
    states = np.any(a.states != b.states, axis=1)
    any_diff = codes | forces | states
    first = int(np.argmax(any_diff)) if any_diff.any() else None
    return RunComparison(name, int(a.codes.size), int(codes.sum()), int(forces.sum()), int(states.sum()), first)


def equivalence_runs(design: Design, duration_s: float = 60.0):
    """The (name, scenario, shaper, start_count) runs that make up the check."""
    T = design.sampling.control_period_s
    A = design.simulation.amplitude
    sensor = design.sensor
    # Start the counter so that it wraps halfway through the first move (a position encoder's;
    # a speed encoder's counter wraps at its own pace, an ADC has none).
    wrap_start = ((1 << sensor.counter_bits) - int(round(0.5 * A * sensor.counts_per_unit))
                  if sensor.kind == "encoder" else None)
    base = design.simulation.encoder_start_count
    shaped = (False, True) if design.shaper is not None else (False,)
    runs = []
    for name in ("step", "square", "operator"):
        sc = make_scenario(name, period_s=T, duration_s=duration_s, amplitude_m=A,
                           square_period_s=design.simulation.square_period_s)
        for sh in shaped:
            runs.append((f"{name} {'shaped' if sh else 'unshaped'}", sc, sh, base))
        if wrap_start is not None:
            runs.append((f"{name} {'shaped' if shaped[-1] else 'unshaped'} counter-wrap", sc, shaped[-1], wrap_start))
    if design.shaper is not None:
        sc = make_scenario("operator", period_s=T, duration_s=duration_s, amplitude_m=A, toggle_shaper=True)
        runs.append(("operator shaper-toggled", sc, True, base))
    if design.shaper is not None and design.shaper.schedule is not None:
        runs += scheduled_runs(design, duration_s)
    if _integrates(design):
        # The largest step the block accepts, to the top of the reference range and back (a square wave
        # of half the run): the command saturates longest here, and the anti-windup acts on both edges.
        top = design.limits.reference_range[1]
        sc = make_scenario("square", period_s=T, duration_s=duration_s, amplitude_m=top, square_period_s=duration_s)
        runs.append(("square saturating (reference range)", sc, False, base))
    return runs


def point_changes(n_points: int, times_s) -> tuple[tuple[float, int], ...]:
    """(time s, grid point) changes that visit every point of a scheduled shaper: up the grid from its
    first point to its last, then down again, one change per time."""
    order = list(range(n_points)) + list(range(n_points - 2, 0, -1))
    return tuple((float(t), order[i % len(order)]) for i, t in enumerate(times_s))


def scheduled_runs(design: Design, duration_s: float):
    """The runs of a scheduled shaper: its point changed while the shaper is at rest (the square wave's
    holds, each change halfway between the shaper settling and the next edge: the shaped reference must
    not move), and while it moves (the operator trace, a change every 1/12 of the run, mid-move included).
    A shaper whose span does not fit in a hold gets its "rest" changes at 0.9 of each hold, in motion."""
    from dataclasses import replace

    from codegen.tables import controller_tables

    T = design.sampling.control_period_s
    A = design.simulation.amplitude
    assert design.shaper is not None and design.shaper.schedule is not None     # a scheduled design
    n = len(design.shaper.schedule.values)
    half = design.simulation.square_period_s / 2.0
    square = make_scenario("square", period_s=T, duration_s=duration_s, amplitude_m=A,
                           square_period_s=design.simulation.square_period_s)
    shaper = controller_tables(design).shaper
    assert shaper is not None
    settle_s = (shaper.span_samples + 1) * shaper.decimation * T
    late = 0.5 * (settle_s + half) if settle_s < half else 0.9 * half
    rest = [half * k + late for k in range(int(duration_s / half) + 1) if half * k + late < duration_s]
    operator = make_scenario("operator", period_s=T, duration_s=duration_s, amplitude_m=A)
    moving = [duration_s * k / 12.0 for k in range(1, 12)]
    return [("square schedule-at-rest", replace(square, point_schedule=point_changes(n, rest)), True,
             design.simulation.encoder_start_count),
            ("operator schedule-moving", replace(operator, point_schedule=point_changes(n, moving)), True,
             design.simulation.encoder_start_count)]


def _integrates(design: Design) -> bool:
    """Whether G has a pole at s = 0 (the saturating run proves its anti-windup, or the windup of 'none')."""
    from codegen.discrete import integrator_count

    return design.controller is not None and integrator_count(design.controller) > 0


def run_equivalence(design: Design, make_reference, make_c, target: str, duration_s: float = 60.0,
                    progress=None) -> list[RunComparison]:
    """Run every equivalence case with fresh controllers from the two factories."""
    out = []
    for name, sc, shaper, start in equivalence_runs(design, duration_s):
        ref = simulate(design, make_reference(), sc, shaper=shaper, start_count=start)
        c = simulate(design, make_c(), sc, shaper=shaper, start_count=start)
        cmp = compare_runs(name, ref, c, target)
        out.append(cmp)
        if progress is not None:
            progress(cmp)
    return out
