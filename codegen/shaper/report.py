"""The ``shaper`` section of ``codegen design --json``.

Keys (SI units; every number a finite float):

``modes``
    ``[{wn, zeta, source}]``: the modes the shaper is designed for (rad/s, -),
    ``source`` ``"computed"`` (closed-loop modes of the linearized plant with G)
    or ``"explicit"`` (the design file).
``types``
    The shaper type of each mode.
``options``
    The type options (tolerances -, ZVD^n order, SI band width -).
``stages``
    ``[{type, amplitudes, times, duration_s}]``: the continuous stage of each mode.
``amplitudes``, ``times``, ``impulse_count``, ``duration_s``, ``centroid_s``
    The convolved continuous sequence (-, s), coincident impulses merged.
``period_s``, ``decimation``, ``grid_method``, ``structure``
    Shaper period (s), its ratio to the control period, the grid method, and the
    form the code generator emits (``"sparse"`` or ``"cascade"``).
``discrete``
    ``{period_s, taps: [{delay_samples, amplitude}]}``: the sparse discrete shaper.
``discrete_stages``
    The same, one per mode: the cascade (the sparse form is their discrete convolution).
``buffer_samples``
    ``{sparse, cascade, max}``: delay-line memory of each structure and the allowed maximum (samples).
``residual_vibration``
    ``[{wn, zeta, source, continuous, discrete, discrete_cascade}]``: V (-) at each design mode.
``discretization``
    ``[{period_s, method, taps_sparse, taps_cascade, span_samples, residual_vibration}]``
    for every grid method at the design's period (rounding's figures beside the exact method's);
    a method that cannot realize the grid (``exact`` on a grid too coarse for positive taps) is
    ``{period_s, method, error}`` with the reason instead.
``insensitivity``
    ``[{low_rad_s, high_rad_s, width, tolerance}]`` per mode: the band around it where the
    convolved shaper keeps V at or under the robustness tolerance (at the mode's damping), or null.
``payload_robustness``
    :meth:`codegen.shaper.robustness.RobustnessTable.to_dict`, or null without a payload range
    (without an uncertain parameter, for a plant kind other than the pendulum closed on its slider).
``schedule``
    null without ``[shaper.schedule]``; else :meth:`codegen.shaper.schedule.ScheduledShaper.to_dict`
    (``parameter``, ``unit``, ``values``, ``nominal``, ``initial_point``, ``points``: each value's modes,
    duration and taps) with ``l1_gain`` (the bound's G of :attr:`codegen.tables.ShaperSchedule.l1_gain`)
    and ``vibration``: :meth:`codegen.shaper.schedule.ScheduleVibration.to_dict`, the worst V over the
    modes against the parameter for the scheduled shaper and the fixed ones (``curves``).
"""

from __future__ import annotations

import math

from codegen.shaper.design import design_shaper
from codegen.shaper.robustness import payload_robustness
from codegen.shaper.vibration import insensitivity_band

__all__ = ["shaper_section", "format_shaper_text"]


def _finite(obj, path="shaper"):
    """Check that every float is finite (strict JSON); returns ``obj``."""
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(f"{path}: non-finite number {obj!r} in the shaper report")
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _finite(v, f"{path}.{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _finite(v, f"{path}[{i}]")
    return obj


def shaper_section(design, shaper_design=None) -> dict:
    """The report's ``shaper`` section (see the module docstring for the keys).

    Parameters
    ----------
    design : codegen.design.Design
        A design with a ``[shaper]`` table.
    shaper_design : ShaperDesign, optional
        The designed shaper, if already computed.
    """
    sd = shaper_design or design_shaper(design)
    spec = design.shaper
    bands = []
    for m in sd.modes:
        band = insensitivity_band(sd.sequence, m.wn, m.zeta, spec.robustness.vibration_tolerance)
        bands.append(band.to_dict() if band else None)
    table = payload_robustness(design, sd)
    section = {
        "modes": [m.to_dict() for m in sd.modes],
        "types": list(sd.types),
        "options": sd.options.to_dict(),
        "stages": [{"type": t, **s.to_dict()} for t, s in zip(sd.types, sd.stages)],
        "amplitudes": list(sd.amplitudes),
        "times": list(sd.times),
        "impulse_count": len(sd.amplitudes),
        "duration_s": sd.duration_s,
        "centroid_s": sd.centroid_s,
        "period_s": sd.period_s,
        "decimation": sd.decimation,
        "grid_method": sd.grid_method,
        "structure": sd.structure,
        "discrete": sd.discrete.to_dict(),
        "discrete_stages": [s.to_dict() for s in sd.discrete_stages],
        "buffer_samples": {"sparse": sd.buffer_samples("sparse"), "cascade": sd.buffer_samples("cascade"),
                           "max": spec.max_buffer_samples},
        "residual_vibration": sd.residual_vibration(),
        "discretization": sd.discretization_table(),
        "insensitivity": bands,
        "payload_robustness": table.to_dict() if table else None,
        "schedule": _schedule_section(design),
    }
    return _finite(section)


def _schedule_section(design) -> dict | None:
    if design.shaper.schedule is None:
        return None
    from codegen.shaper.schedule import schedule_vibration, scheduled_shaper

    sched = scheduled_shaper(design)
    assert sched is not None            # the design has a [shaper.schedule]
    return {**sched.to_dict(), "vibration": schedule_vibration(design, sched).to_dict()}


def format_shaper_text(section: dict) -> list[str]:
    """Human-readable lines summarizing a ``shaper`` section."""
    lines = [f"shaper: {' + '.join(section['types'])}, {section['impulse_count']} impulses, "
             f"{section['duration_s']:.4f} s; grid {section['grid_method']} at {section['period_s']:g} s, "
             f"{section['structure']} ({len(section['discrete']['taps'])} sparse taps)"]
    for row in section["residual_vibration"]:
        lines.append(f"  mode wn = {row['wn']:8.4f} rad/s zeta = {row['zeta']:.4f} ({row['source']}): "
                     f"V continuous {row['continuous']:.2e}, discrete {row['discrete']:.2e}")
    for row in section["discretization"]:
        if "error" in row:
            lines.append(f"  grid {row['method']:<7} not realizable: {row['error']}")
            continue
        v = ", ".join(f"{r['discrete']:.1e}" for r in row["residual_vibration"])
        lines.append(f"  grid {row['method']:<7} taps sparse {row['taps_sparse']:4d} cascade "
                     f"{row['taps_cascade']:3d}: V = {v}")
    rob = section.get("payload_robustness")
    if rob:
        if "payload_mass_kg" in rob:
            lo, hi = rob["payload_mass_kg"][0], rob["payload_mass_kg"][-1]
            lines.append(f"  payload {lo:g}..{hi:g} kg, tolerance {rob['vibration_tolerance']:g}:")
        else:      # a sweep over the plant kind's uncertain parameters (RobustnessTable.points)
            ranges = ", ".join(f"{n} {min(p[i] for p in rob['points']):g}..{max(p[i] for p in rob['points']):g}"
                               for i, n in enumerate(rob["parameters"]))
            lines.append(f"  {ranges}, tolerance {rob['vibration_tolerance']:g}:")
        for c in rob["candidates"]:
            lines.append(f"    {c['type']:<9} {c['duration_s']:7.4f} s  worst V {c['worst_vibration']:.4f}"
                         f"{'  ok' if c['meets_tolerance'] else ''}")
        rec = rob["recommendation"]
        if rec:
            lines.append(f"    recommended {rec['type']}: {rec['duration_s']:.4f} s "
                         f"({rec['extra_duration_vs_zvd_s']:+.4f} s vs nominal ZVD)")
        else:
            lines.append("    no candidate meets the tolerance")
    sch = section.get("schedule")
    if sch:
        vals = ", ".join(f"{v:g}" for v in sch["values"])
        swept = sch["vibration"]["values"]
        lines.append(f"  scheduled on {sch['parameter']} = {vals} {sch['unit']} (init: point {sch['initial_point']}),"
                     f" worst V over {swept[0]:g}..{swept[-1]:g} {sch['unit']}:")
        for name, c in sch["vibration"]["curves"].items():
            lines.append(f"    {name:<12} {c['duration_s']:7.4f} s  worst V {c['worst_vibration']:.4f}")
    return lines
