"""The controller's numbers: everything the generated C and the Python reference execute.

:func:`controller_tables` turns a validated design into one immutable
:class:`ControllerTables` value (float64): discretized prefilter and controller
sections, steady-state preload vectors for ``reset``, the shaper's taps on the
sample grid, the sensor's and actuator's scale factors and the input limits
(in the design's units: measured units for the reference and the measured
value, plant-input units for the command). The float
targets round these to their type; the fixed-point targets quantize them. No
other module computes a number the C uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.design import Design
from codegen.design.antiwindup import resolve_anti_windup
from codegen.discrete import DiscreteSystem, Section, discretize, integrator_count, split_integrator
from codegen.errors import BuildError

__all__ = ["ShaperStage", "ShaperSchedule", "ShaperTables", "stored_samples", "line_copies", "AntiWindup",
           "ControllerTables",
           "controller_tables", "steady_state", "STATUS_BITS", "EVENT_COUNTERS"]

# Bits of the status word returned by the generated step (and the reference's .status).
STATUS_BITS = {
    "FORCE_SATURATED": 1 << 0,      # the command was clipped to +-actuator.limit this step
    "REFERENCE_REJECTED": 1 << 1,   # the reference was not finite; the last valid one was used
    "REFERENCE_CLAMPED": 1 << 2,    # the reference was outside limits.reference_range and was clamped
    "POSITION_CLAMPED": 1 << 3,     # the measured value was outside limits.measured_range and was clamped
    "SHAPER_ON": 1 << 4,            # the shaped reference drove the loop this step
    "SHAPER_TRANSIENT": 1 << 6,     # the shaper's output still moves (its input changed within its span)
}

# The status bits that are events, each counted by the step in a state member that only the step
# writes (``events_<name>``): a monitor reads the counters whenever it likes and compares them with
# its last reading; nothing is cleared, so nothing is lost to a race. (SHAPER_ON and
# SHAPER_TRANSIENT are states, not events.) The fixed-point targets add NODE_SATURATED.
EVENT_COUNTERS = {
    "FORCE_SATURATED": "events_command_saturated",
    "REFERENCE_REJECTED": "events_reference_rejected",
    "REFERENCE_CLAMPED": "events_reference_clamped",
    "POSITION_CLAMPED": "events_measured_clamped",
}


@dataclass(frozen=True)
class ShaperStage:
    """One sparse FIR on the shaper's sample grid.

    Attributes
    ----------
    delays : tuple of int
        Tap delays in shaper samples, strictly increasing, starting at 0 or more.
    amplitudes : tuple of float
        Tap weights (-), summing to 1.
    line_length : int
        A delay line longer than the taps need (samples), 0 for none: a scheduled shaper's stage
        keeps one line across its tables, as long as the longest of them needs.
    """

    delays: tuple[int, ...]
    amplitudes: tuple[float, ...]
    line_length: int = 0

    @property
    def length(self) -> int:
        """Delay-line length (samples): largest delay + 1, or ``line_length`` when that is longer."""
        return max(self.delays[-1] + 1, self.line_length)


def line_copies(layout: str) -> int:
    """How many times the generated C stores each delay-line sample in ``layout``: 2 when mirrored."""
    return 2 if layout == "mirrored" else 1


def stored_samples(shaper) -> int:
    """Samples the generated C's delay lines occupy for ``shaper`` (a :class:`ShaperTables` or
    :class:`~codegen.tables.fixed.FixedShaper`): each stage's length, twice it when mirrored."""
    return line_copies(shaper.layout) * shaper.buffer_samples


@dataclass(frozen=True)
class ShaperSchedule:
    """The tables of a shaper that follows a plant parameter (``[shaper.schedule]``).

    Attributes
    ----------
    parameter : str
        The plant parameter followed.
    unit : str
        Its unit.
    values : tuple of float
        The grid (``unit``), strictly increasing.
    points : tuple of tuple of ShaperStage
        The stages at each value; stage k has the same ``length`` at every point (the delay line
        is one, the taps change).
    initial : int
        The point ``init`` selects: the value nearest the parameter's nominal one.
    """

    parameter: str
    unit: str
    values: tuple[float, ...]
    points: tuple[tuple[ShaperStage, ...], ...]
    initial: int

    @property
    def l1_gain(self) -> float:
        """The in-motion bound's G (-): :func:`codegen.shaper.schedule.schedule_l1_gain` of these taps (1 for
        positive ones). At rest (R = 0) a change of point moves nothing at all, exactly, by the kernels'
        construction."""
        from codegen.shaper.schedule import schedule_l1_gain

        return schedule_l1_gain([[st.amplitudes for st in pt] for pt in self.points])


@dataclass(frozen=True)
class ShaperTables:
    """The shaper as the C runs it.

    Attributes
    ----------
    decimation : int
        Shaper period / control period (>= 1).
    structure : str
        ``"sparse"`` (one stage holding the convolved taps) or ``"cascade"`` (one stage per mode).
    stages : tuple of ShaperStage
    layout : str
        ``"compact"`` or ``"mirrored"``: how the C stores the delay lines
        (:data:`codegen.design.shaper_section.LAYOUTS`).
    schedule : ShaperSchedule or None
        The per-value tables of a scheduled shaper (``stages`` is then its initial point's).
    """

    decimation: int
    structure: str
    stages: tuple[ShaperStage, ...]
    layout: str = "compact"
    schedule: ShaperSchedule | None = None

    @property
    def taps(self) -> int:
        """Taps of the stages (of every point, for a scheduled shaper: the tables in flash)."""
        if self.schedule is not None:
            return sum(len(s.delays) for pt in self.schedule.points for s in pt)
        return sum(len(s.delays) for s in self.stages)

    @property
    def buffer_samples(self) -> int:
        """Samples of delay history: the sum of the stages' lengths."""
        return sum(s.length for s in self.stages)

    @property
    def memory_samples(self) -> int:
        """Samples the C's delay lines occupy: ``buffer_samples``, twice that when mirrored."""
        return stored_samples(self)

    @property
    def span_samples(self) -> int:
        """Shaper samples for which the output still moves after the input last changed: the
        sum of the stages' largest delays (the SHAPER_TRANSIENT status bit's duration); for a
        scheduled shaper, the largest over its points of each stage's."""
        if self.schedule is not None:
            return sum(max(pt[k].delays[-1] for pt in self.schedule.points) for k in range(len(self.stages)))
        return sum(max(s.delays) for s in self.stages)


@dataclass(frozen=True)
class AntiWindup:
    """How the integrator of G is limited (``[controller] anti_windup``).

    G(z) = R(z) / (1 - z^-1) is realized as the sections of R followed by the integrator section
    (:func:`codegen.discrete.split_integrator`), so with ``v`` the output of R and ``w`` the
    integrator's state (plant-input units), every step computes, in this order:

    1. ``u = w + v``: the command before the limit;
    2. ``u_sat = u`` clipped to ``[-limit, +limit]`` (FORCE_SATURATED when it clips);
    3. the new state:

       - ``"clamp"``: conditional integration, ``w' = w`` when ``u_sat != u`` and ``v`` has the
         sign of ``u - u_sat`` (integrating would deepen the saturation), else ``w' = u``; then
         ``w'`` is clipped to ``[-state_limit, +state_limit]``;
       - ``"back_calculation"``: ``w' = u + gain * (u_sat - u)``;

    4. the step returns ``u_sat``.

    ``state_limit`` is the range of states that can hold the command at its limit: at rest
    (``v = 0``) the command is ``w`` times the DC gain of the sections after the integrator,
    and there are none (the integrator is last: gain 1), so ``state_limit = limit / 1 = limit``.
    A state beyond it would only be windup: a command the actuator cannot give, to be integrated
    away before the command leaves the limit. (With the integrator last, conditional integration
    alone already keeps ``|w| <= limit``: ``u`` beyond the limit needs ``v`` pushing that way, and
    then the state holds; the clip of the state states the bound the fixed-point range analysis
    uses instead of leaving it to that argument.) Back-calculation needs no clamp: out of the limit
    ``|w'| <= (1 - gain) |u| + gain * limit``, a contraction that keeps ``|w| <= limit + (1 - gain) /
    gain * max |v|`` (the fixed-point range analysis uses that bound, :mod:`codegen.tables.fixed`).

    Attributes
    ----------
    mode : {"clamp", "back_calculation"}
    gain : float
        Back-calculation tracking gain per sample (-), in (0, 1] (1.0 under ``"clamp"``, unused).
    limit : float
        The command limit (plant-input units).
    state_limit : float
        Bound of the integrator state under ``"clamp"`` (plant-input units).
    """

    mode: str
    gain: float
    limit: float
    state_limit: float

    @property
    def code(self) -> int:
        """The mode as the C runtime's CG_AW_* value."""
        return AW_CODES[self.mode]


AW_CODES = {"clamp": 1, "back_calculation": 2}   # CG_AW_CLAMP, CG_AW_BACK_CALCULATION (cg_runtime.h)


@dataclass(frozen=True)
class ControllerTables:
    """Every number of the generated block, in float64 (see module docstring).

    Attributes
    ----------
    name : str
    period_s : float
        Control period (s).
    sensor_kind : str
        ``"encoder"``, ``"encoder_speed"`` or ``"adc"`` (:class:`codegen.design.SensorSpec`).
    counter_bits : int
        Width of the encoder's hardware counter (bits; 16 for an ADC, unused).
    units_per_count : float
        Measured units per raw step: per encoder count (encoder), per count of change in one period
        (encoder_speed: units per count / T), per ADC code (adc).
    units_at_code0 : float
        Measured units of ADC code 0 (adc; 0 otherwise).
    adc_max_code : int
        Largest ADC code (adc; 0 otherwise).
    reference_range, measured_range : tuple of float
        Measured units.
    command_limit : float
        Symmetric saturation of the command (plant-input units).
    actuator_kind : str
        ``"dac"`` or ``"pwm"``.
    sign_bit : bool
        PWM with a direction output: the code is the magnitude's.
    codes_per_unit : float
        Output codes per plant-input unit of command.
    zero_code : int
        Output code of a zero command.
    max_code : int
    prefilter, controller : DiscreteSystem
    prefilter_steady, controller_steady : tuple of (z1, z2) per section
        DF2T states per unit of constant input at steady state (for reset).
    prefilter_dc, controller_dc : float
        Steady-state gain of each cascade.
    shaper : ShaperTables or None
    anti_windup : AntiWindup or None
        Set when G has an integrator and ``[controller] anti_windup`` is not ``"none"``: then the
        last of ``controller.sections`` is the integrator (:data:`codegen.discrete.INTEGRATOR`),
        which the block runs with the anti-windup (see :class:`AntiWindup`), not as a plain section.
    """

    name: str
    period_s: float
    sensor_kind: str
    counter_bits: int
    units_per_count: float
    units_at_code0: float
    adc_max_code: int
    reference_range: tuple[float, float]
    measured_range: tuple[float, float]
    command_limit: float
    actuator_kind: str
    sign_bit: bool
    codes_per_unit: float
    zero_code: int
    max_code: int
    prefilter: DiscreteSystem
    controller: DiscreteSystem
    prefilter_steady: tuple[tuple[float, float], ...]
    prefilter_dc: float
    controller_steady: tuple[tuple[float, float], ...]
    controller_dc: float
    shaper: ShaperTables | None
    anti_windup: AntiWindup | None = None

    @property
    def controller_rest(self) -> tuple[Section, ...]:
        """The sections the cascade kernel runs: all of G's, or those before the integrator."""
        secs = self.controller.sections
        return secs[:-1] if self.anti_windup is not None else secs


def steady_state(sections: tuple[Section, ...]) -> tuple[tuple[tuple[float, float], ...], float]:
    """DF2T states (z1, z2) per section, per unit constant input, and the cascade's DC gain.

    A section with a pole at z = 1 (an integrator) has no steady state under a
    nonzero input; its states, and those after it, are preloaded to zero and
    the cascade's gain is reported as 0 so that reset starts it from rest.
    """
    states: list[tuple[float, float]] = []
    gain = 1.0
    for s in sections:
        denom = 1.0 - s.a1 - s.a2
        if abs(denom) < 1e-12:
            states.extend([(0.0, 0.0)] * (len(sections) - len(states)))
            return tuple(states), 0.0
        g = (s.b0 + s.b1 + s.b2) / denom
        z2 = s.b2 + s.a2 * g
        z1 = s.b1 + s.a1 * g + z2
        states.append((z1 * gain, z2 * gain))
        gain *= g
    return tuple(states), gain


def _shaper_tables(design: Design) -> ShaperTables | None:
    if design.shaper is None:
        return None
    from codegen.shaper import design_shaper

    structure = design.shaper.structure
    if design.shaper.schedule is not None:      # its points' shapers, not the nominal one
        return _scheduled_tables(design, structure, design.shaper.decimation)
    sd = design_shaper(design)
    return ShaperTables(int(sd.discrete.decimation), structure, _stages_of(sd), design.shaper.layout)


def _stages_of(sd) -> tuple[ShaperStage, ...]:
    return tuple(ShaperStage(tuple(int(t.delay_samples) for t in d.taps), tuple(float(t.amplitude) for t in d.taps))
                 for d in sd.c_stages)


def _scheduled_tables(design: Design, structure: str, decimation: int) -> ShaperTables:
    from codegen.errors import DesignError
    from codegen.shaper.schedule import scheduled_shaper

    assert design.shaper is not None        # only called for a design with a [shaper]
    if design.shaper.layout != "compact":     # a Design built with dataclasses.replace skips the file's check
        from codegen.design.shaper_section import COMPACT_ONLY

        raise DesignError.single("shaper.layout", design.shaper.layout, COMPACT_ONLY)
    spec = design.shaper
    sched = scheduled_shaper(design)
    assert sched is not None            # the design has a [shaper.schedule]
    raw = [_stages_of(d) for d in sched.designs]
    lengths = [max(pt[k].length for pt in raw) for k in range(len(raw[0]))]
    points = tuple(tuple(ShaperStage(st.delays, st.amplitudes, lengths[k]) for k, st in enumerate(pt)) for pt in raw)
    need = sum(lengths)
    if need > spec.max_buffer_samples:
        longest = sched.values[int(np.argmax([sum(s.length for s in p) for p in raw]))]
        raise DesignError.single(
            "shaper.max_buffer_samples", spec.max_buffer_samples,
            f"at least {need} samples: the scheduled {structure} shaper's delay lines are as long as its longest "
            f"point needs ({sched.parameter} = {longest:g} {sched.unit}); raise the limit, lengthen "
            f"shaper.period_s or narrow shaper.schedule.values")
    schedule = ShaperSchedule(sched.parameter, sched.unit, sched.values, points, sched.initial)
    return ShaperTables(decimation, structure, points[sched.initial], spec.layout, schedule)


def controller_tables(design: Design) -> ControllerTables:
    """Discretize and collect the numbers of a design's generated block."""
    if design.controller is None or design.prefilter is None:
        raise ValueError("controller tables need a design with a [controller] (and its prefilter)")
    T = design.sampling.control_period_s
    method = design.sampling.method
    pre = discretize(design.prefilter, T, method, design.sampling.prewarp_rad_s)
    ctl = discretize(design.controller, T, method, design.sampling.prewarp_rad_s)
    act = design.actuator
    anti_windup = _anti_windup(design, act.limit)
    if anti_windup is not None:
        ctl = split_integrator(ctl)
    pre_ss, pre_dc = steady_state(pre.sections)
    ctl_ss, ctl_dc = steady_state(ctl.sections)
    sen = design.sensor
    if sen.kind == "adc":
        per_step, code0, adc_max, bits = sen.units_per_code, sen.units_at_code0, sen.adc_max_code, 16
    elif sen.kind == "encoder_speed":
        per_step, code0, adc_max, bits = sen.units_per_count / T, 0.0, 0, sen.counter_bits
    else:
        per_step, code0, adc_max, bits = sen.units_per_count, 0.0, 0, sen.counter_bits
    return ControllerTables(
        name=design.name, period_s=T, sensor_kind=sen.kind, counter_bits=bits, units_per_count=per_step,
        units_at_code0=code0, adc_max_code=adc_max,
        reference_range=design.limits.reference_range, measured_range=design.limits.measured_range,
        command_limit=act.limit, actuator_kind=act.kind, sign_bit=act.sign_bit, codes_per_unit=act.codes_per_unit,
        zero_code=act.zero_code, max_code=act.max_code,
        prefilter=pre, controller=ctl, prefilter_steady=pre_ss, prefilter_dc=pre_dc,
        controller_steady=ctl_ss, controller_dc=ctl_dc, shaper=_shaper_tables(design), anti_windup=anti_windup,
    )


def _anti_windup(design: Design, limit: float) -> AntiWindup | None:
    """The anti-windup of an integrating G, None for G without an integrator or with ``anti_windup = "none"``."""
    assert design.controller is not None
    n = integrator_count(design.controller)
    if n > 1:
        if design.anti_windup.mode in (None, "none"):
            return None                         # today's plain cascade (float targets)
        raise BuildError(f"controller.anti_windup: got {design.anti_windup.mode!r}, expected 'none': G has {n} poles "
                         f"at s = 0 and an anti-windup limits one integrator")
    mode, gain = resolve_anti_windup(design.anti_windup, n == 1)
    if mode == "none":
        return None
    return AntiWindup(mode=mode, gain=gain, limit=float(limit), state_limit=float(limit))
