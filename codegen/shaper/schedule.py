"""The scheduled shaper: one shaper per value of a plant parameter, designed at the modes there.

``[shaper.schedule]`` names a plant parameter (the pendulum's payload mass ``mp``, a crane's cable
length ``L``) and a grid of its values. At each value the closed-loop modes of the linearized plant
with G are computed and tracked from the nominal point outwards (the robustness study's
continuation, :func:`codegen.shaper.robustness.payload_modes` and
:func:`~codegen.shaper.robustness.parameter_modes`, so that mode k is the same physical mode at every
value), and the design's shaper types and options are designed at them (:func:`design_from_modes`).
The generated C holds the per-value taps and takes the value's index as an input.

Units: the parameter's own (kg for ``mp``); frequencies rad/s; times s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from codegen.errors import DesignError
from codegen.shaper.design import ShaperDesign, design_from_modes
from codegen.shaper.modes import ShaperMode, design_modes, pendulum_loop

__all__ = ["ScheduledShaper", "scheduled_shaper", "schedule_modes", "nearest_point", "point_thresholds",
           "point_for_value", "schedule_l1_gain", "ScheduleVibration",
           "schedule_vibration", "SWEEP_SAMPLES"]

SWEEP_SAMPLES = 61
"""Values of the scheduled parameter the residual-vibration comparison sweeps (evenly over its range)."""


def nearest_point(values: Sequence[float], value: float) -> int:
    """Index of the grid value nearest ``value`` (the lower one on a tie), in exact arithmetic."""
    v = np.asarray(values, dtype=float)
    return int(np.argmin(np.abs(v - float(value))))


def schedule_l1_gain(points) -> float:
    """The l1 gain G (-) of a scheduled cascade over any sequence of points: the product over its stages of
    each stage's largest sum of |taps| over the points. ``points``: per point, per stage, the amplitudes.

    Each stage's taps sum to 1, so whichever points its stages ran at (after a change, stage 2 at the new
    point reads what stage 1 made at the old one), the shaped reference is a combination of the
    reference's last ``span + 1`` samples with weights summing to 1 and l1 norm at most G: over a window
    where the reference spans R = max - min, it stays within [min - (G - 1) R / 2, max + (G - 1) R / 2],
    and a change of point moves it by at most G R against the same run without the change (rounding
    aside). G = 1 for positive taps (every shipped type's)."""
    n_stages = len(points[0])
    return float(np.prod([max(sum(abs(float(a)) for a in pt[k]) for pt in points) for k in range(n_stages)]))


def point_thresholds(values: Sequence[float]) -> tuple[float, ...]:
    """The midpoints between neighbouring grid values, rounded to binary32 (the generated C's
    ``<prefix>_shaper_point`` table): ``(values[i] + values[i + 1]) / 2`` (the parameter's unit)."""
    v = [float(x) for x in values]
    return tuple(float(np.float32((a + b) / 2.0)) for a, b in zip(v, v[1:]))


def point_for_value(values: Sequence[float], value: float) -> int:
    """The grid point for a measured ``value`` (the parameter's unit), the rule of the generated C's
    ``<prefix>_shaper_point``: the value rounded to binary32 (the C takes a ``float``), then the number
    of :func:`point_thresholds` it is above; a value beyond the grid gets its end point, and NaN gets
    ``len(values)``, the point ``set_shaper_point`` refuses (the shaper keeps its point). It is
    :func:`nearest_point` except within binary32 rounding of a midpoint."""
    x = np.float32(value)
    if np.isnan(x):
        return len(values)
    return sum(1 for t in point_thresholds(values) if x > np.float32(t))


@dataclass(frozen=True)
class ScheduledShaper:
    """One designed shaper per grid value of the scheduled parameter.

    Attributes
    ----------
    parameter : str
        The plant parameter followed (``"mp"``: the pendulum's payload mass).
    unit : str
        Its unit (``"kg"`` for ``mp``).
    values : tuple of float
        The grid (``unit``), strictly increasing.
    nominal : float
        The parameter's nominal value (``unit``).
    designs : tuple of ShaperDesign
        The shaper designed at each value's tracked modes (the design's types and options).
    initial : int
        The point the C starts at: the value nearest ``nominal``.
    """

    parameter: str
    unit: str
    values: tuple[float, ...]
    nominal: float
    designs: tuple[ShaperDesign, ...]
    initial: int

    @property
    def l1_gain(self) -> float:
        """The in-motion bound's G (-) of the taps on the grid (what the C runs): :func:`schedule_l1_gain`."""
        return schedule_l1_gain([[[t.amplitude for t in s.taps] for s in d.c_stages] for d in self.designs])

    def point_for(self, value: float) -> int:
        """The grid point for ``value`` (``unit``): the nearest one, by the generated C's own rule
        (``<prefix>_shaper_point``, :func:`point_for_value`)."""
        return point_for_value(self.values, value)

    def to_dict(self) -> dict:
        return {"parameter": self.parameter, "unit": self.unit, "values": list(self.values),
                "nominal": self.nominal, "initial_point": self.initial, "l1_gain": self.l1_gain,
                "points": [{"value": v, "modes": [m.to_dict() for m in d.modes], "duration_s": d.duration_s,
                            "taps": sum(len(s.taps) for s in d.c_stages)}
                           for v, d in zip(self.values, self.designs)]}


def _parameter(design) -> tuple[str, float, float, float]:
    """The scheduled parameter's ``(unit, nominal, min, max)``: the pendulum's payload mass (kg, over
    ``plant.payload.mass_range_kg``) for its own loop, else the plant kind's parameter."""
    if pendulum_loop(design):
        lo, hi = design.plant.payload.mass_range_kg
        return "kg", float(design.plant.parameters.mp), float(lo), float(hi)
    par = design.plant_model.parameter(design.shaper.schedule.parameter)
    return par.unit or "-", float(par.nominal), float(par.min), float(par.max)


def schedule_modes(design, values: Sequence[float] | np.ndarray,
                   nominal_modes: Sequence[ShaperMode] | None = None) -> tuple[str, float, list[list[ShaperMode]]]:
    """The closed-loop modes at each value of the design's scheduled parameter: ``(unit, nominal, modes)``.

    Each value's modes are matched one to one to those of the nearest value already matched, from the
    nominal point outwards (the robustness study's continuation, :func:`codegen.shaper.robustness.track_modes`),
    so that column k is one physical mode. ``nominal_modes``: the design's (computed when not given).

    Raises
    ------
    DesignError
        ``shaper.schedule.values``: a value where G does not stabilize the linearized loop, or where
        the number of underdamped modes differs from the nominal point's.
    """
    from codegen.shaper.robustness import track_modes

    sch = design.shaper.schedule
    unit, nominal, _, _ = _parameter(design)
    reference = list(nominal_modes) if nominal_modes is not None else design_modes(design, design.shaper)
    vals = [float(v) for v in values]
    field = "shaper.schedule.values"
    found = []
    for v in vals:      # every value: a stable loop, and as many underdamped modes as at the nominal point
        poles, modes = _loop_at(design, v)
        worst = max(poles, key=lambda p: p.real)
        if worst.real >= 0.0:
            raise DesignError.single(field, vals, f"values at which G stabilizes the linearized loop (at "
                                                  f"{sch.parameter} = {v:g} a closed-loop pole is at "
                                                  f"{worst.real:.4g}{worst.imag:+.4g}j rad/s)")
        if len(modes) != len(reference):
            raise DesignError.single(field, vals, f"values over which the closed loop keeps its {len(reference)} "
                                                  f"underdamped mode(s) (at {sch.parameter} = {v:g} it has "
                                                  f"{len(modes)})")
        found.append(modes)
    tracked: dict[int, list] = {}
    for i in sorted(range(len(vals)), key=lambda i: abs(vals[i] - nominal)):
        near = min(tracked, key=lambda j: abs(vals[j] - vals[i]), default=None)
        tracked[i] = track_modes(reference if near is None else tracked[near], found[i])
    modes = [[ShaperMode(float(m.wn), float(m.zeta), "computed") for m in tracked[i]] for i in range(len(vals))]
    return unit, nominal, modes


def _loop_at(design, value: float):
    """(closed-loop poles, underdamped modes) of the linearized loop with the scheduled parameter at ``value``."""
    from codegen.models import closed_loop_poles
    from codegen.models.closed_loop import linear_closed_loop_poles
    from codegen.models.linear import linear_model
    from codegen.shaper.modes import computed_modes, kind_modes

    name = design.shaper.schedule.parameter
    if pendulum_loop(design):
        scale = design.plant.payload.inertia_scales_with_mass if design.plant.payload else True
        params = design.plant.parameters.with_payload(value, scale_inertia=scale)
        poles = closed_loop_poles(linear_model(params, design.plant.variant), design.controller)
        return poles, computed_modes(params, design.plant.variant, design.controller)
    model, output = design.plant_model, design.signals.measured.name
    poles = linear_closed_loop_poles(model.linearize({name: value}), design.controller, output)
    return poles, kind_modes(model, design.controller, output, {name: value})


def scheduled_shaper(design) -> ScheduledShaper | None:
    """The per-value shapers of a design with ``[shaper.schedule]``, or None without one.

    Raises
    ------
    DesignError
        The modes cannot be computed or tracked, a ``type`` list of the wrong length, or ``exact``
        grid placement impossible at a value.
    """
    spec = design.shaper
    if spec is None or spec.schedule is None:
        return None
    nominal_modes = design_modes(design, spec)          # the same checks as the fixed shaper's
    types = spec.types_for(len(nominal_modes))
    if types is None:
        raise DesignError.single("shaper.type", list(spec.types),
                                 f"one type, or a list of {len(nominal_modes)} types (one per computed mode)")
    unit, nominal, per_point = schedule_modes(design, spec.schedule.values, nominal_modes)
    designs = tuple(design_from_modes(m, types, spec.options, control_period_s=design.sampling.control_period_s,
                                      decimation=spec.decimation, grid_method=spec.grid_method,
                                      structure=spec.structure, layout=spec.layout)
                    for m in per_point)
    return ScheduledShaper(spec.schedule.parameter, unit, tuple(spec.schedule.values), nominal, designs,
                           nearest_point(spec.schedule.values, nominal))


@dataclass(frozen=True)
class ScheduleVibration:
    """Residual vibration over the scheduled parameter's range: the scheduled shaper beside fixed ones.

    At each swept value the closed-loop modes are computed (tracked as for the schedule) and each
    shaper's worst residual vibration over them is taken (the product of its discrete stages' V at
    each mode, as the C runs them): the scheduled shaper at the grid point nearest the value
    (:meth:`ScheduledShaper.point_for`, what firmware given the value would select), and the fixed
    shapers designed at the nominal modes: the design's own types and the robust ZVD and EI.

    Attributes
    ----------
    parameter, unit : str
    values : ndarray
        Swept values (``unit``).
    points : tuple of float
        The schedule's grid (``unit``).
    nominal : float
    curves : dict of str to ndarray
        Worst V (-) at each swept value, by shaper: ``"scheduled"``, ``"fixed <types>"``, ``"zvd"``, ``"ei"``.
    durations_s : dict of str to float
        Each shaper's duration (s): the scheduled one's longest point.
    tolerance : float
        The design's robustness tolerance (-), drawn on the plot.
    """

    parameter: str
    unit: str
    values: np.ndarray
    points: tuple[float, ...]
    nominal: float
    curves: dict
    durations_s: dict
    tolerance: float

    def worst(self, name: str) -> float:
        return float(np.max(self.curves[name]))

    def to_dict(self) -> dict:
        return {"parameter": self.parameter, "unit": self.unit, "values": self.values.tolist(),
                "points": list(self.points), "nominal": self.nominal, "tolerance": self.tolerance,
                "curves": {k: {"vibration": v.tolist(), "worst_vibration": float(np.max(v)),
                               "duration_s": self.durations_s[k]} for k, v in self.curves.items()}}

    def plot(self, path) -> None:
        """PNG: each shaper's worst residual vibration against the scheduled parameter."""
        from codegen.shaper.plots import plot_schedule_vibration

        plot_schedule_vibration(self, path)


def _worst_v(stages, wn: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Worst over the modes of the product over the stages of each stage's V: shape (values,)."""
    v = np.prod(np.stack([s.residual_vibration(wn, zeta) for s in stages]), axis=0)
    return np.max(v, axis=1)


def schedule_vibration(design, scheduled: ScheduledShaper | None = None, *,
                       samples: int = SWEEP_SAMPLES) -> ScheduleVibration:
    """The residual-vibration comparison of :class:`ScheduleVibration` for a design with ``[shaper.schedule]``."""
    from codegen.shaper.design import design_shaper

    sched = scheduled or scheduled_shaper(design)
    if sched is None:
        raise ValueError("schedule_vibration: the design has no [shaper.schedule]")
    spec = design.shaper
    _, _, lo, hi = _parameter(design)
    values = np.union1d(np.linspace(lo, hi, samples), np.asarray(sched.values, dtype=float))
    own = design_shaper(design)
    _, _, per_value = schedule_modes(design, values, own.modes)
    wn = np.array([[m.wn for m in row] for row in per_value])
    zeta = np.array([[m.zeta for m in row] for row in per_value])
    nearest = [sched.point_for(v) for v in values]
    scheduled_v = np.array([_worst_v(sched.designs[p].c_stages, wn[i:i + 1], zeta[i:i + 1])[0]
                            for i, p in enumerate(nearest)])
    fixed_name = f"fixed {'+'.join(dict.fromkeys(own.types))}"
    curves = {"scheduled": scheduled_v, fixed_name: _worst_v(own.c_stages, wn, zeta)}
    durations = {"scheduled": max(d.duration_s for d in sched.designs), fixed_name: own.duration_s}
    for t in ("zvd", "ei"):
        if t in curves or own.types == (t,) * len(own.types):
            continue
        fixed = design_from_modes(own.modes, (t,) * len(own.modes), spec.options,
                                  control_period_s=design.sampling.control_period_s, decimation=spec.decimation,
                                  grid_method=spec.grid_method, structure=spec.structure)
        curves[t] = _worst_v(fixed.c_stages, wn, zeta)
        durations[t] = fixed.duration_s
    return ScheduleVibration(sched.parameter, sched.unit, values, sched.values, sched.nominal, curves, durations,
                             float(spec.robustness.vibration_tolerance))
