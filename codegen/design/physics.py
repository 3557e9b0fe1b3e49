"""Physical consistency of a design, checked before anything is computed or written.

The field parsers (:mod:`codegen.design.schema` and the engines' ``spec``
modules) check each field alone. This module checks what only several fields
together can say: that the prefilter and the controller are filters that can
be run, that the controller stabilizes the plant (the linearized pendulum over
its payload range, and every plant of the QFT template), that the reference can
be reached within the measured range, that the sensor resolves that range (and a
position encoder the positions the fixed-point build works to), and that a simulated run fits the time budget.

Each failure is one :class:`~codegen.errors.Problem` naming the field to change.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from codegen.fixed.realize import IMPULSE_MAX_SAMPLES, MIN_DECAY_PER_SAMPLE
from codegen.lti import TF

__all__ = ["check_physics", "check_filter", "MIN_POLE_PERIOD_PRODUCT", "MIN_DECAY_PER_SAMPLE", "MAX_ROOT_RAD_S",
           "MAX_COEFFICIENT", "MIN_SQUARE_PERIODS",
           "MAX_SIMULATION_STEPS", "MIN_TRAVEL_COUNTS"]

# |p| T of the slowest nonzero pole of G and F, at least: below it the discrete pole sits
# within 1e-5 of z = 1, where float32 coefficients (24-bit mantissa) keep under 1 % of
# the distance 1 - |z| and the fixed-point build's impulse-response bounds need more
# than 7e6 samples per filter.
MIN_POLE_PERIOD_PRODUCT = 1e-5
MAX_ROOT_RAD_S = 1e7          # rad/s: poles and zeros of G and F
MAX_COEFFICIENT = 1e12        # coefficients of G and F once den is monic
MIN_SQUARE_PERIODS = 4        # control periods per square-wave period: two samples per level at least
MAX_SIMULATION_STEPS = 100_000   # control periods per simulated run (the time budget of design and simulate)
MIN_TRAVEL_COUNTS = 100          # sensor steps (counts, codes) the measured range must span
RK4_STEP_LIMIT = 2.5             # |lambda| h of RK4 at most: its stability region reaches 2.78 on the real axis

Report = Callable[[str, object, str], None]


def _root_items(table: Mapping | None, key: str) -> list[tuple[int, object, complex]] | None:
    """(index, item as written, root) of a factored ``zeros``/``poles`` list; None for num/den."""
    if not isinstance(table, Mapping) or not isinstance(table.get(key, []), list) or "den" in table:
        return None
    out: list[tuple[int, object, complex]] = []
    for i, item in enumerate(table.get(key, [])):
        if isinstance(item, list):
            out.append((i, item, complex(float(item[0]), float(item[1]))))
        else:
            out.append((i, item, complex(float(item), 0.0)))
    return out


def _poles_with_paths(name: str, tf: TF, table: Mapping | None) -> list[tuple[str, object, complex]]:
    items = _root_items(table, "poles")
    if items is not None:
        return [(f"{name}.poles[{i}]", item, p) for i, item, p in items]
    return [(f"{name}.den", list(tf.den), complex(p)) for p in tf.poles()]


def _fmt_root(p: complex) -> str:
    return f"{p.real:.6g}" if p.imag == 0 else f"{p.real:.6g}{p.imag:+.6g}j"


def _decay_per_sample(p: complex, period_s: float, method: str | None, prewarp_rad_s: float | None) -> float:
    """-ln|z| of the discrete pole of ``p`` (rad/s) by the sampling method: how much it decays per sample.

    ZOH and matched map a pole to exp(p T): the decay is exactly -Re(p) T. Tustin maps it to
    (1 + q) / (1 - q), q = p T / 2 (scaled by w_a / w with prewarp), which decays less than -Re(p) T
    for a pole high in frequency, so the check uses the pole the build will discretize.
    """
    if method != "tustin":
        return -p.real * period_s
    scale = 1.0
    if prewarp_rad_s:
        scale = (2.0 / period_s * math.tan(prewarp_rad_s * period_s / 2.0)) / prewarp_rad_s
    q = p * scale * period_s / 2.0
    return -math.log(abs((1.0 + q) / (1.0 - q)))


def check_filter(name: str, tf: TF, table: Mapping | None, period_s: float | None, *, integrator_ok: bool,
                  report: Report, method: str | None = None, prewarp_rad_s: float | None = None) -> bool:
    """Roots, coefficients and poles of a filter (G, F, a sensor); False when a problem was reported.

    ``table`` is the design file's table (for the ``poles[i]`` paths of the factored form) or None;
    ``period_s`` the control period (None: no check of slow poles against it); ``integrator_ok``
    allows poles at 0 (a controller's integrator), else every pole must have a negative real part.
    ``method`` and ``prewarp_rad_s`` are the sampling's (None: exp(p T), the ZOH and matched map).
    """
    ok = True
    roots = np.concatenate([tf.poles(), tf.zeros()]) if tf.order or len(tf.num) > 1 else np.zeros(0)
    if np.any(~np.isfinite(roots)) or np.any(np.abs(roots) > MAX_ROOT_RAD_S):
        report(name, tf.to_dict(), f"poles and zeros within {MAX_ROOT_RAD_S:g} rad/s of the origin")
        return False
    scaled = np.concatenate([tf.num, tf.den]) / tf.den[0]
    if not np.all(np.isfinite(scaled)) or np.max(np.abs(scaled)) > MAX_COEFFICIENT:
        report(name, tf.to_dict(), f"coefficients within +-{MAX_COEFFICIENT:g} once den is monic "
                                   f"(a gain or root that large is a typing error)")
        return False
    if all(v == 0.0 for v in tf.num):
        path = f"{name}.gain" if isinstance(table, Mapping) and "gain" in table else f"{name}.num"
        report(path, table.get("gain", list(tf.num)) if isinstance(table, Mapping) else 0.0,
               "a nonzero gain (a zero transfer function passes nothing)")
        return False
    reported: set[str] = set()
    for path, item, p in _poles_with_paths(name, tf, table):
        if (integrator_ok and p == 0) or path in reported:
            continue   # the num/den form's poles share one field (den): one line for it, not one per pole
        if integrator_ok and (p.real > 0 or (p.real == 0 and p.imag != 0)):
            report(path, item, f"a stable pole: real part < 0, or an integrator at 0 (rad/s); "
                               f"{_fmt_root(p)} rad/s makes the controller itself unstable")
            ok = False
            reported.add(path)
        elif not integrator_ok and p.real >= 0:
            report(path, item, f"a pole with negative real part (rad/s): {name} runs outside the loop, "
                               f"and a pole at {_fmt_root(p)} rad/s makes its output grow without bound")
            ok = False
            reported.add(path)
        elif period_s is not None and abs(p) * period_s < MIN_POLE_PERIOD_PRODUCT:
            report(path, item, f"a pole with |p| >= {MIN_POLE_PERIOD_PRODUCT:g} / sampling.control_period_s = "
                               f"{MIN_POLE_PERIOD_PRODUCT / period_s:.6g} rad/s (slower poles are lost to the "
                               f"coefficients' resolution), or a longer sampling.control_period_s")
            ok = False
            reported.add(path)
        elif period_s is not None and (decay := _decay_per_sample(p, period_s, method, prewarp_rad_s)) \
                < MIN_DECAY_PER_SAMPLE:
            # |p| T can be large while Re(p) T is tiny: a lightly damped pair rings for 2 ln(1e15) / decay
            # samples, and the fixed-point bounds sum the impulse response over that many.
            report(path, item, f"a pole that decays by at least {MIN_DECAY_PER_SAMPLE:.4g} per sample, -ln|z| of "
                               f"the discrete pole (here {decay:.4g}; about |Re(p)| >= "
                               f"{MIN_DECAY_PER_SAMPLE / period_s:.4g} rad/s at sampling.control_period_s = "
                               f"{period_s:g} s): a slower pole rings past the {IMPULSE_MAX_SAMPLES} samples of "
                               f"impulse response the fixed-point bounds can sum; more damping, or a longer "
                               f"sampling.control_period_s")
            ok = False
            reported.add(path)
    return ok


def _check_prefilter_dc(prefilter: TF, table: Mapping, report: Report) -> bool:
    """F(0) > 0: the loop tracks F(0) r in steady state, so F(0) <= 0 sends the payload the wrong way or nowhere.

    Called once the poles are stable (den(0) != 0). A right-half-plane zero is allowed (a non-minimum-phase
    prefilter undershoots but arrives); only the sign of the steady state is checked.
    """
    dc = prefilter.dc_gain()
    if dc > 0.0:
        return True
    items = _root_items(table, "zeros")
    if items is None:                              # num/den form: the constant terms set F(0)
        effect = "the payload never reaches the reference" if dc == 0 else "the payload moves against the reference"
        report("prefilter.num", list(prefilter.num),
               f"a prefilter with a positive DC gain F(0) = num(0) / den(0) > 0 (it is {dc:.6g}: {effect})")
        return False
    for i, item, z in items:
        if z == 0:
            report(f"prefilter.zeros[{i}]", item,
                   "a zero away from the origin: a prefilter zero at s = 0 makes the DC gain F(0) = 0, so the "
                   "payload never reaches the reference")
            return False
    report("prefilter.gain", table.get("gain"),
           f"a prefilter with a positive DC gain F(0) > 0 (F(0) = gain x prod(-zeros) / prod(-poles) = {dc:.6g} "
           f"moves the payload against the reference: give the gain the other sign)")
    return False


def _payload_models(plant, report: Report) -> list | None:
    """(label, linearized model) at the nominal payload and the payload range's ends; None when reported bad.

    Built once for the loop and the integration checks. A model whose mass matrix is ill conditioned
    (or that overflows) is one problem on ``plant.parameters``.
    """
    from codegen.models import linear_model

    cases = [("nominal payload", plant.parameters)]
    if plant.payload is not None:
        for mass in plant.payload.mass_range_kg:
            cases.append((f"payload {mass:g} kg",
                          plant.parameters.with_payload(mass, scale_inertia=plant.payload.inertia_scales_with_mass)))
    models = []
    for label, params in cases:
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
                model = linear_model(params, plant.variant)
                cond = float(np.linalg.cond(model.M))
                if not math.isfinite(cond) or cond > 1e12:
                    raise np.linalg.LinAlgError(f"mass matrix condition number {cond:.3g}")
        except (np.linalg.LinAlgError, FloatingPointError, ValueError, OverflowError, ZeroDivisionError) as exc:
            report("plant.parameters", params.as_dict(),
                   f"parameters whose linearized model is well conditioned ({label}: {exc})")
            return None
        models.append((label, model))
    return models


def _check_pendulum_loop(models: list, controller: TF, report: Report) -> bool:
    """The controller stabilizes the linearized pendulum at the nominal payload and the range's ends."""
    from codegen.models import closed_loop_poles

    for label, model in models:
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
                poles = closed_loop_poles(model, controller)
        except (np.linalg.LinAlgError, FloatingPointError, ValueError, OverflowError, ZeroDivisionError) as exc:
            report("controller", controller.to_dict(),
                   f"a controller whose loop with the linearized plant can be computed ({label}: {exc})")
            return False
        worst = max(poles, key=lambda z: z.real)
        if not worst.real < 0.0:
            report("controller", controller.to_dict(),
                   f"a controller that stabilizes the linearized plant ({label}: closed-loop pole at "
                   f"{_fmt_root(complex(worst))} rad/s)")
            return False
    return True


class _Poles:
    """A linearization seen by :func:`_check_integration` (which asks only for its open-loop poles)."""

    def __init__(self, poles: np.ndarray):
        self._poles = poles

    def open_loop_poles(self) -> np.ndarray:
        return self._poles


def _check_integration(models: list, period_s: float, simulation, report: Report) -> None:
    """RK4 at period / rk4_substeps must be stable on the plant's fastest pole (else the simulated plant diverges)."""
    fastest = 0.0
    for _, model in models:
        with np.errstate(all="ignore"):
            poles = model.open_loop_poles()
        fastest = max(fastest, float(np.max(np.abs(poles))) if poles.size else 0.0)
    need = math.ceil(fastest * period_s / RK4_STEP_LIMIT)
    if need > simulation.rk4_substeps:
        report("simulation.rk4_substeps", simulation.rk4_substeps,
               f"at least {need} RK4 steps per control period: the plant's fastest pole ({fastest:.6g} rad/s) "
               f"x step must stay <= {RK4_STEP_LIMIT:g} for the integration to be stable (or a shorter "
               f"sampling.control_period_s)")


def _kind_models(plant_model, report: Report) -> list | None:
    """(label, LinearPlant) of a non-pendulum plant kind at the nominal point and the box's extreme corners
    (every parameter at its min, every one at its max); None when reported bad (one problem on
    ``plant.parameters``)."""
    free = plant_model.uncertain_parameters()
    cases: list[tuple[str, dict[str, float]]] = [("nominal parameters", {})]
    if free:
        cases.append(("every parameter at its min", {p.name: p.min for p in free}))
        cases.append(("every parameter at its max", {p.name: p.max for p in free}))
    models = []
    for label, values in cases:
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
                lin = plant_model.linearize(values)
                np.linalg.eigvals(lin.A)
        except (np.linalg.LinAlgError, FloatingPointError, ValueError, OverflowError, ZeroDivisionError) as exc:
            report("plant.parameters", {**plant_model.nominal_values(), **values},
                   f"parameters at which the plant has a finite linearization ({label}: {exc})")
            return None
        models.append((label, lin))
    return models


def _check_kind_loop(models: list, controller: TF, measured: str, report: Report) -> bool:
    """The controller stabilizes the linearized plant, closed on the measured output, at each model."""
    from codegen.models.closed_loop import linear_closed_loop_poles

    for label, lin in models:
        try:
            with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
                poles = linear_closed_loop_poles(lin, controller, measured)
        except (np.linalg.LinAlgError, FloatingPointError, ValueError, OverflowError, ZeroDivisionError) as exc:
            report("controller", controller.to_dict(),
                   f"a controller whose loop with the linearized plant can be computed ({label}: {exc})")
            return False
        worst = max(poles, key=lambda z: z.real) if poles.size else None
        if worst is not None and not worst.real < 0.0:
            report("controller", controller.to_dict(),
                   f"a controller that stabilizes the linearized plant closed on signals.measured = {measured} "
                   f"({label}: closed-loop pole at {_fmt_root(complex(worst))} rad/s)")
            return False
    return True


def _check_template_loop(qft, controller: TF, report: Report) -> None:
    """The controller stabilizes every plant of the QFT template."""
    from codegen.qft.check import robust_stability

    samples = qft.plant_grid()
    try:
        with np.errstate(all="ignore"):
            rs = robust_stability(qft, controller, samples)
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError) as exc:
        # The interval proof of the [qft.plant] coefficients is over the reals; the template's float
        # arithmetic can still fail on a plant of its grid.
        report("qft.plant", {"template_points": qft.template_points},
               f"coefficients that are finite on every plant of the template grid ({type(exc).__name__})")
        return
    if not rs.stable:
        worst = ", ".join(f"{k} = {v:g}" for k, v in rs.worst_plant.items())
        report("controller", controller.to_dict(),
               f"a controller that stabilizes every plant of the QFT template ({rs.unstable_text()}; worst "
               f"{worst or 'the plant'}: closed-loop pole real part {rs.max_real_part:.4g} rad/s)")


def check_physics(*, document: Mapping, report: Report, plant=None, plant_model=None, signals=None,
                  controller: TF | None = None,
                  prefilter: TF | None = None, sampling=None, sensor=None, limits=None, simulation=None,
                  fixed_point=None, qft=None, unit: str = "m") -> None:
    """Check the design's fields against each other; every failure goes to ``report(path, value, expected)``.

    Every argument but ``document`` and ``report`` is the parsed section, or None
    when it is absent or already reported bad (the checks that need it are skipped).
    ``plant`` is the pendulum's :class:`PlantSpec`; ``plant_model`` (with ``signals``) a plant of another
    kind, linearized at the nominal point and the box's extreme corners. ``unit`` is
    the measured output's (the unit of the sensor's readings and of ``[limits]``).
    """
    period = sampling.control_period_s if sampling is not None else None
    how = {"method": sampling.method, "prewarp_rad_s": sampling.prewarp_rad_s} if sampling is not None else {}
    filters_ok = True
    if controller is not None:
        filters_ok &= check_filter("controller", controller, document.get("controller"), period,
                                    integrator_ok=True, report=report, **how)
    if prefilter is not None and isinstance(document.get("prefilter"), Mapping):
        pre_ok = check_filter("prefilter", prefilter, document.get("prefilter"), period,
                              integrator_ok=False, report=report, **how)
        filters_ok &= pre_ok and _check_prefilter_dc(prefilter, document["prefilter"], report)
    models = _payload_models(plant, report) if plant is not None else None
    # The pendulum's own loop is closed on its slider; any other (a pendulum measured elsewhere, another
    # kind) on the kind's linearization and signals.measured.
    slider_loop = plant is not None and (signals is None or signals.measured.name == "slider")
    kind_models = None
    if plant_model is not None and signals is not None and not slider_loop and (plant is None or models is not None):
        kind_models = _kind_models(plant_model, report)
    plant_ok = (plant is None or models is not None) and (plant_model is None or slider_loop or
                                                          kind_models is not None)
    if filters_ok and controller is not None and plant_ok:
        # One problem for the controller: the template is checked once the plant's own loop holds.
        if slider_loop and models is not None:
            loop_ok = _check_pendulum_loop(models, controller, report)
        elif kind_models is not None and signals is not None:
            loop_ok = _check_kind_loop(kind_models, controller, signals.measured.name, report)
        else:
            loop_ok = True
        if loop_ok and qft is not None:
            _check_template_loop(qft, controller, report)

    if simulation is not None and period is not None and models is not None:
        _check_integration(models, period, simulation, report)
    elif simulation is not None and period is not None and kind_models is not None:
        _check_integration([(label, _Poles(lin.poles())) for label, lin in kind_models], period, simulation,
                           report)
    if simulation is not None and period is not None:
        steps = simulation.duration_s / period
        if steps > MAX_SIMULATION_STEPS:
            report("simulation.duration_s", simulation.duration_s,
                   f"at most {MAX_SIMULATION_STEPS} control periods of sampling.control_period_s = {period:g} s, "
                   f"i.e. <= {MAX_SIMULATION_STEPS * period:g} s")
        if simulation.square_period_s < MIN_SQUARE_PERIODS * period:
            report("simulation.square_period_s", simulation.square_period_s,
                   f"at least {MIN_SQUARE_PERIODS} control periods ({MIN_SQUARE_PERIODS * period:g} s)")
    if simulation is not None and limits is not None:
        reach = max(-limits.reference_range[0], limits.reference_range[1])
        if simulation.amplitude > reach:
            report("simulation.amplitude", simulation.amplitude,
                   f"an amplitude <= {reach:g} {unit}, inside limits.reference_range")
    if sensor is not None:
        _check_sensor(sensor, limits, fixed_point, period, unit, report)


def _check_sensor(sensor, limits, fixed_point, period: float | None, unit: str, report: Report) -> None:
    """The sensor resolves the measured range (and, for a position encoder, the fixed-point resolution)."""
    if sensor.kind == "encoder" and fixed_point is not None:
        res = fixed_point.measured_resolution
        if sensor.units_per_count > res:
            report("sensor.units_per_rev", sensor.units_per_rev,
                   f"a value giving at most fixed_point.measured_resolution = {res:g} {unit} per count "
                   f"(units_per_rev / (counts_per_rev x quadrature) is {sensor.units_per_count:.6g} {unit}): the "
                   f"encoder must resolve the positions the controller works to")
            return
    if limits is None:
        return
    lo, hi = limits.measured_range
    span = hi - lo
    if sensor.kind == "encoder":
        step, what = sensor.units_per_count, "encoder counts"
    elif sensor.kind == "encoder_speed":
        if period is None:
            return
        # One count per period is the speed sensor's resolution; a speed of half the counter's
        # range per period wraps it, and the unwrapped change reads as the opposite speed.
        step, what = sensor.units_per_count / period, "counts per control period"
        wrap = (1 << (sensor.counter_bits - 1)) * step
        if max(-lo, hi) >= wrap:
            report("limits.measured_range", list(limits.measured_range),
                   f"a range within +-{wrap:.6g} {unit}: a faster speed moves the {sensor.counter_bits}-bit counter "
                   f"by half its range or more in one control period, and its change wraps to the opposite sign")
            return
    else:
        step, what = abs(sensor.units_per_code), "ADC codes"
        a, b = sensor.adc_span()
        if lo < a or hi > b:
            report("limits.measured_range", list(limits.measured_range),
                   f"a range the ADC can read: codes 0 to {sensor.adc_max_code} give [{a:.6g}, {b:.6g}] {unit} "
                   f"(sensor.range_v, scale_per_v and offset)")
            return
    # The range must be resolved by the sensor: a range of a few steps is a typing error.
    if span < MIN_TRAVEL_COUNTS * step:
        report("limits.measured_range", list(limits.measured_range),
               f"a range at least {MIN_TRAVEL_COUNTS} {what} wide ({MIN_TRAVEL_COUNTS} x {step:.6g} {unit} = "
               f"{MIN_TRAVEL_COUNTS * step:.6g} {unit})")
