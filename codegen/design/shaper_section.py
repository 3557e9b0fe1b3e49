"""The ``[shaper]`` section of the design file: fields, defaults, validation.

Fields (units in the names; defaults in brackets)::

    [shaper]
    mode_source = "computed"        # "computed" | "explicit" | "identified"        ["computed"]
    explicit_modes = [{ wn_rad_s = 2.83, zeta = 0.0935 }, ...]
                                    # rad/s, -: used when mode_source = "explicit" or "identified" [none]
    identified_trace_sha256 = "..." # with "identified": the trace codegen identify --write fitted [none]
    type = "zvd"                    # one type for every mode, or a list, one per mode ["zvd"]
    period_s = 0.001                # s, a whole multiple of sampling.control_period_s [control period]
    grid_method = "exact"           # "nearest" | "linear" | "exact"                 ["exact"]
    structure = "cascade"           # "sparse" (convolved taps) | "cascade" (per-mode stages) ["cascade"]
    layout = "compact"              # "compact" (one delay line per stage, index wrap per tap) |
                                    # "mirrored" (each sample stored twice: no wrap, 2x the RAM) ["compact"]
    max_buffer_samples = 4096       # samples of delay-line memory the shaper may use [4096]

    [shaper.options]                # parameters of the types that have any
    ei_vibration_tolerance = 0.05   # -, EI family: vibration tolerated at the mode  [0.05]
    zvdn_order = 3                  # type "zvdn": number of zero derivatives        [3]
    si_band_width = 0.4             # -, type "si": band width relative to wn        [0.4]
    si_vibration_tolerance = 0.05   # -, type "si": vibration allowed over the band   [0.05]

    [shaper.schedule]               # a shaper that follows a plant parameter at run time [none]
    parameter = "L"                 # the parameter it follows: an uncertain plant parameter, or the
                                    # pendulum's payload mass "mp" (plant.payload.mass_range_kg)
    values = [0.4, 0.5, 0.6]        # the grid, in the parameter's unit: 2 to 32 values, strictly
                                    # increasing, within the parameter's [min, max]

    [shaper.robustness]             # payload sweep (needs plant.payload)
    vibration_tolerance = 0.05      # -, worst-case V a recommended type must stay under [0.05]
    payload_samples = 50            # payload masses over plant.payload.mass_range_kg [50]
    candidate_types = ["zv", "mzv", "zvd", "ei", "zvdd", "2hump_ei", "3hump_ei"]

Every bad field is one problem ``shaper.<field>: got X, expected Y``. Two checks
need the designed shaper and are made by :func:`codegen.shaper.design_shaper`:
a ``type`` list whose length differs from the number of computed modes, and a
shaper that needs more than ``max_buffer_samples``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from codegen.design.reader import Reader
from codegen.errors import Problem
from codegen.shaper.family import TYPE_NAMES, ShaperOptions
from codegen.shaper.grid import GRID_METHODS
from codegen.shaper.modes import MODE_SOURCES, ShaperMode

__all__ = ["ShaperSpec", "RobustnessSpec", "ScheduleSpec", "parse_shaper", "check_schedule", "MAX_SCHEDULE_POINTS",
           "COMPACT_ONLY",
           "STRUCTURES", "LAYOUTS", "DEFAULT_CANDIDATES",
           "PERIOD_RELATIVE_TOLERANCE"]

STRUCTURES = ("sparse", "cascade")
LAYOUTS = ("compact", "mirrored")
"""How the generated C stores a stage's delay line of ``length`` samples: ``"compact"`` in
``length`` samples, each tap's index wrapped at ``length``; ``"mirrored"`` in ``2 * length``
samples, every input written at ``head`` and ``head + length`` so that every tap reads
``head + length - delay`` with no wrap (RAM for speed; the arithmetic and outputs are the same)."""
DEFAULT_CANDIDATES = ("zv", "mzv", "zvd", "ei", "zvdd", "2hump_ei", "3hump_ei")
PERIOD_RELATIVE_TOLERANCE = 1e-9
"""period_s / control_period_s may differ from a whole number by this fraction of it (-)."""
COMPACT_ONLY = ("'compact' with a [shaper.schedule] (the scheduled shaper's table-driven kernels run on the "
                "compact delay lines)")
"""What ``shaper.layout`` must be with a schedule (the file's check and the tables' own for a replaced Design)."""
MAX_SCHEDULE_POINTS = 32
"""Grid points of a scheduled shaper at most (each is a table of taps in flash)."""
MAX_EXPLICIT_MODES = 16
"""Explicit modes at most: even two-impulse stages convolve to 2^16 impulses, within the convolution's bound."""


@dataclass(frozen=True)
class RobustnessSpec:
    """Settings of the payload robustness study.

    Attributes
    ----------
    vibration_tolerance : float
        Worst-case residual vibration (-) a recommended shaper must stay at or under.
    payload_samples : int
        Number of payload masses, evenly spaced over ``plant.payload.mass_range_kg``.
    candidate_types : tuple of str
        Shaper types compared (each applied to every mode).
    """

    vibration_tolerance: float = 0.05
    payload_samples: int = 50
    candidate_types: tuple[str, ...] = DEFAULT_CANDIDATES


@dataclass(frozen=True)
class ScheduleSpec:
    """The ``[shaper.schedule]`` table: the plant parameter the shaper follows at run time.

    Attributes
    ----------
    parameter : str
        The parameter's name in the plant (``"mp"``, the payload mass in kg, for the pendulum
        closed on its slider; an uncertain parameter of any other plant kind).
    values : tuple of float
        The grid (the parameter's unit), strictly increasing: the generated C holds one shaper
        table per value, designed at the closed-loop modes there, and takes the point's index as
        an input.
    """

    parameter: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class ShaperSpec:
    """The validated ``[shaper]`` section.

    Attributes
    ----------
    mode_source : str
        ``"computed"``, ``"explicit"`` or ``"identified"`` (written by ``codegen identify --write``).
    explicit_modes : tuple of ShaperMode
        Modes from the design file (wn rad/s, zeta -), source ``"explicit"`` or ``"identified"``.
    types : tuple of str
        The ``type`` field: one type for every mode, or one per mode.
    types_is_list : bool
        Whether ``type`` was a list (one entry per mode) rather than one name.
    options : ShaperOptions
    period_s : float
        Shaper sample period (s).
    decimation : int
        ``period_s / sampling.control_period_s`` (-), a whole number >= 1.
    grid_method : str
        ``"nearest"``, ``"linear"`` or ``"exact"``.
    structure : str
        ``"sparse"`` or ``"cascade"``: the form the code generator emits.
    layout : str
        ``"compact"`` or ``"mirrored"`` (:data:`LAYOUTS`): how the C stores the delay lines.
    max_buffer_samples : int
        Largest delay-line memory (samples) the chosen structure and layout may need (the
        mirrored layout stores each sample twice).
    robustness : RobustnessSpec
    identified_trace_sha256 : str
        With ``mode_source = "identified"``: the SHA-256 of the trace ``codegen identify`` fitted the
        modes to ("" otherwise).
    schedule : ScheduleSpec or None
        The parameter the shaper follows at run time (``[shaper.schedule]``), or None for a fixed shaper.
    """

    period_s: float
    decimation: int
    mode_source: str = "computed"
    explicit_modes: tuple[ShaperMode, ...] = ()
    types: tuple[str, ...] = ("zvd",)
    types_is_list: bool = False
    options: ShaperOptions = field(default_factory=ShaperOptions)
    grid_method: str = "exact"
    structure: str = "cascade"
    layout: str = "compact"
    max_buffer_samples: int = 4096
    robustness: RobustnessSpec = field(default_factory=RobustnessSpec)
    identified_trace_sha256: str = ""
    schedule: ScheduleSpec | None = None

    @property
    def control_period_s(self) -> float:
        """The control period (s) the shaper period is a multiple of."""
        return self.period_s / self.decimation

    def types_for(self, count: int) -> tuple[str, ...] | None:
        """The type of each of ``count`` modes, or None when a type list has another length."""
        if len(self.types) == 1 and not self.types_is_list:
            return self.types * count
        return self.types if len(self.types) == count else None


def _type_list(r: Reader, key: str, default, *, allow_single: bool):
    """A type name or a non-empty list of them; returns (tuple, is_list) or (None, None)."""
    expected = (f"a shaper type or a list of them, each one of {', '.join(repr(t) for t in TYPE_NAMES)}"
                if allow_single
                else f"a non-empty list of shaper types, each one of {', '.join(repr(t) for t in TYPE_NAMES)}")
    value = r.raw(key, default=default, expected=expected)
    if allow_single and isinstance(value, str) and value in TYPE_NAMES:
        return (value,), False
    if isinstance(value, list) and value and all(isinstance(v, str) and v in TYPE_NAMES for v in value):
        return tuple(value), True
    r.problem(key, value, expected)
    return None, None


def _parse_options(r: Reader | None) -> ShaperOptions | None:
    d = ShaperOptions()
    if r is None:
        return d
    ei = r.number("ei_vibration_tolerance", unit="-, fraction of the unshaped vibration",
                  default=d.ei_vibration_tolerance, gt=0, lt=1)
    order = r.integer("zvdn_order", unit="zero derivatives", default=d.zvdn_order, ge=1, le=20)
    band = r.number("si_band_width", unit="-, relative to wn", default=d.si_band_width, gt=0, lt=2)
    si_tol = r.number("si_vibration_tolerance", unit="-, fraction of the unshaped vibration",
                      default=d.si_vibration_tolerance, gt=0, lt=1)
    if ei is None or order is None or band is None or si_tol is None:
        return None
    return ShaperOptions(ei, order, band, si_tol)


def _parse_robustness(r: Reader | None) -> RobustnessSpec | None:
    d = RobustnessSpec()
    if r is None:
        return d
    tol = r.number("vibration_tolerance", unit="-, fraction of the unshaped vibration",
                   default=d.vibration_tolerance, gt=0, lt=1)
    samples = r.integer("payload_samples", unit="payload masses", default=d.payload_samples, ge=2, le=1000)
    cands, _ = _type_list(r, "candidate_types", list(d.candidate_types), allow_single=False)
    if tol is None or samples is None or cands is None:
        return None
    return RobustnessSpec(tol, samples, cands)


def _parse_schedule(r: Reader | None) -> ScheduleSpec | None | bool:
    """The ``[shaper.schedule]`` table: a ScheduleSpec, None when absent, False when a field is bad."""
    if r is None:
        return None
    name = r.string("parameter", pattern=r"^[A-Za-z_][A-Za-z0-9_]{0,63}$",
                    what="the name of a plant parameter (an identifier)")
    values = r.number_list("values", unit="the parameter's unit", min_len=2, max_len=MAX_SCHEDULE_POINTS,
                           increasing=True)
    if name is None or values is None:
        return False
    return ScheduleSpec(name, tuple(values))


def check_schedule(spec: ShaperSpec, *, plant, plant_model, slider_loop: bool, report) -> None:
    """The schedule against the plant and the rest of ``[shaper]``; failures go to ``report(path, value, expected)``.

    ``plant`` is the pendulum's PlantSpec (or None), ``plant_model`` the plant of any kind (or None);
    ``slider_loop`` whether the loop is the pendulum's own, closed on its slider (its modes move with the
    payload, ``plant.payload``)."""
    sch = spec.schedule
    if sch is None:
        return
    if spec.mode_source != "computed":
        report("shaper.mode_source", spec.mode_source,
               "'computed' with a [shaper.schedule] (a scheduled shaper is designed at the closed-loop modes "
               "computed at each value)")
        return
    if spec.layout != "compact":
        report("shaper.layout", spec.layout, COMPACT_ONLY)
        return
    if plant is not None and slider_loop:
        if sch.parameter != "mp":
            report("shaper.schedule.parameter", sch.parameter,
                   "'mp': the pendulum closed on its slider follows its payload mass (kg)")
            return
        if plant.payload is None:
            report("shaper.schedule.parameter", sch.parameter,
                   "a [plant.payload] table with mass_range_kg: the range the payload mass is scheduled over")
            return
        lo, hi, unit = plant.payload.mass_range_kg[0], plant.payload.mass_range_kg[1], "kg"
        where = "plant.payload.mass_range_kg"
    elif plant_model is not None:
        names = [p.name for p in plant_model.uncertain_parameters()]
        if sch.parameter not in names:
            report("shaper.schedule.parameter", sch.parameter,
                   "an uncertain plant parameter (one with min < max), one of "
                   + (", ".join(repr(n) for n in names) if names else "none: this plant has no uncertain parameter"))
            return
        par = plant_model.parameter(sch.parameter)
        lo, hi, unit = par.min, par.max, par.unit or "-"
        where = f"plant.parameters.{sch.parameter}'s [min, max]"
    else:
        return
    bad = [v for v in sch.values if not lo <= v <= hi]
    if bad:
        report("shaper.schedule.values", list(sch.values),
               f"values within {where} = [{lo:g}, {hi:g}] {unit} (outside: {', '.join(f'{v:g}' for v in bad)})")


def _parse_modes(r: Reader, source: str = "explicit") -> tuple[ShaperMode, ...] | None:
    tables = r.table_list("explicit_modes", default=None, min_len=1)
    if tables is None:
        return None
    modes = []
    for t in tables:
        wn = t.number("wn_rad_s", unit="rad/s", gt=0)
        zeta = t.number("zeta", unit="-, damping ratio of an underdamped mode", ge=0, lt=1)
        modes.append(None if wn is None or zeta is None else ShaperMode(wn, zeta, source))
    if len(tables) > MAX_EXPLICIT_MODES:
        r.problem("explicit_modes", f"{len(tables)} modes", f"a list of 1 to {MAX_EXPLICIT_MODES} modes")
        return None
    valid = [m for m in modes if m is not None]
    return tuple(valid) if len(valid) == len(modes) else None


def parse_shaper(r: Reader, *, sampling) -> ShaperSpec | None:
    """Validate the ``[shaper]`` table.

    Parameters
    ----------
    r : Reader
        Reader of the ``shaper`` table (problems go to its shared list).
    sampling : SamplingSpec
        The design's sampling; ``sampling.control_period_s`` (s) is the control period.

    Returns
    -------
    ShaperSpec or None
        None when a field is bad (the problems are recorded in ``r``).
    """
    source = r.string("mode_source", default="computed", choices=MODE_SOURCES)
    has_modes = r.has("explicit_modes")
    listed = source in ("explicit", "identified")
    modes = _parse_modes(r, "identified" if source == "identified" else "explicit") if has_modes else ()
    if listed and not has_modes:
        r.problem("explicit_modes", Problem.MISSING,
                  f"a list of at least 1 table {{wn_rad_s, zeta}} when mode_source = '{source}'")
        modes = None
    trace = r.string("identified_trace_sha256", default="", pattern=r"^([0-9a-f]{64})?$",
                     what="the SHA-256 of the trace the modes were identified from (64 lowercase hex digits)")
    if trace and source != "identified":
        r.problem("identified_trace_sha256", trace, "no value unless mode_source = 'identified' (it names the "
                                                    "trace the identified modes came from)")
        trace = None
    types, types_is_list = _type_list(r, "type", "zvd", allow_single=True)
    if types is not None and listed and modes and types_is_list and len(types) != len(modes):
        r.problem("type", list(types), f"one type, or a list of {len(modes)} types (one per explicit mode)")
        types = None

    control = sampling.control_period_s
    period = r.number("period_s", unit="s", default=control, gt=0)
    decimation = None
    if period is not None:
        ratio = period / control
        k = round(ratio)
        if k < 1 or abs(ratio - k) > PERIOD_RELATIVE_TOLERANCE * k:
            r.problem("period_s", period, f"a whole multiple of sampling.control_period_s = {control:g} s "
                                          f"(period_s / control_period_s = {ratio:.9g})")
            period = None
        else:
            decimation = int(k)
    method = r.string("grid_method", default="exact", choices=GRID_METHODS)
    structure = r.string("structure", default="cascade", choices=STRUCTURES)
    layout = r.string("layout", default="compact", choices=LAYOUTS)
    max_buffer = r.integer("max_buffer_samples", unit="samples", default=4096, ge=1, le=1 << 24)
    options = _parse_options(r.section("options", required=False))
    robustness = _parse_robustness(r.section("robustness", required=False))
    schedule = _parse_schedule(r.section("schedule", required=False))
    if (schedule is False or source is None or modes is None or trace is None or types is None or period is None
            or decimation is None
            or method is None
            or structure is None or layout is None or max_buffer is None or options is None or robustness is None):
        return None
    return ShaperSpec(period_s=period, decimation=decimation, mode_source=source, explicit_modes=modes,
                      types=types, types_is_list=bool(types_is_list), options=options, grid_method=method,
                      structure=structure, layout=layout, max_buffer_samples=max_buffer,
                      robustness=robustness, identified_trace_sha256=trace,
                      schedule=schedule if isinstance(schedule, ScheduleSpec) else None)
