"""Where this project's figures differ from the paper's, and why, in numbers (``shared/PAPER_NOTES.md``).

:func:`differences` turns the computed sections into rows
``{topic, paper_reported, this_project, why}``: every number in
``this_project`` and in ``why`` is recomputed; ``paper_reported`` quotes the
paper. The page and ``metrics.json`` show the same rows.
"""

from __future__ import annotations

from codegen.report.common import fmt, ratio
from codegen.report.paper import PUBLISHED_MODES, paper_reported

__all__ = ["differences"]


def _modes_text(modes) -> str:
    return "; ".join(f"{m['wn_rad_s']:.3g} rad/s, zeta {m['zeta']:.3g}" for m in modes)


def _reach(longest, paper) -> str:
    if longest is None:
        return "None of these runs settles."
    if longest < paper:
        return (f"None of these reaches the paper's {paper:g} s (the longest, {longest:.3g} s, is "
                f"{paper / longest:.2f} times shorter): the paper's simulation is not reproducible from its "
                f"printed data (PAPER_NOTES item 3).")
    return f"The longest of these, {longest:.3g} s, reaches the paper's {paper:g} s."


def differences(plant: dict, shaper: dict, loop: dict) -> list[dict]:
    """Rows of the differences table from the sections' ``to_dict()`` outputs."""
    rows = []
    computed = plant["closed_loop_modes"]
    published = [{"wn_rad_s": wn, "zeta": z} for wn, z in PUBLISHED_MODES]
    shifts = ", ".join(f"{100 * (c['wn_rad_s'] / p['wn_rad_s'] - 1):+.0f} %" for c, p in zip(computed, published))
    others = {v: d["closed_loop_modes"] for v, d in plant["variants"].items() if v != plant["variant"]}
    other_text = "; ".join(f"variant '{v}': {_modes_text(m)}" for v, m in others.items())
    rows.append({
        "topic": "closed-loop modes",
        "paper_reported": _modes_text(published),
        "this_project": f"{_modes_text(computed)} (variant '{plant['variant']}', linearized, closed with G)",
        "why": f"wn differs by {shifts}. The published modes are not reproducible from Table 1, Eq 6 and G under "
               f"either kinematic convention ({other_text}); the shaper is designed from the computed modes "
               f"(PAPER_NOTES item 3).",
    })
    d = loop["differences"]
    ps = d["paper_shaper_on_this_model"]
    sq = loop["comparison"]["square"]
    vib = ", ".join(f"{100 * v['vibration']:.2g} %" for v in ps["vibration_at_computed_modes"])
    rows.append({
        "topic": "the paper's own shaper on this model",
        "paper_reported": f"ZVD at the published modes, {paper_reported('shaper_impulses')} impulses",
        "this_project": f"duration {ps['duration_s']:.3f} s; residual vibration at the computed modes {vib}; "
                        f"square wave shaped: settling {fmt(ps['square_shaped']['settling_time_s'], 3, 's')}, "
                        f"overshoot {ps['square_shaped']['overshoot_pct']:.2f} %, peak force "
                        f"{ps['square_shaped']['max_abs_u']:.3f} N",
        "why": f"designed for modes this model does not have, it leaves some vibration and settles "
               f"{fmt(ps['square_shaped']['settling_time_s'], 3, 's')} against "
               f"{fmt(sq['shaped']['settling_time_s'], 3, 's')} for the shaper at the computed modes.",
    })
    pr = d["printed_payload_position"]
    ov = d["other_variant"]
    candidates = [sq["unshaped"]["settling_time_s"], pr["unshaped"]["settling_time_s"],
                  ov["unshaped"]["settling_time_s"]]
    longest = max((c for c in candidates if c is not None), default=None)
    rows.append({
        "topic": "unshaped 3 % settling time (square wave)",
        "paper_reported": f"{paper_reported('settling_time_unshaped_s'):g} s",
        "this_project": f"{fmt(sq['unshaped']['settling_time_s'], 3, 's')} (payload position of the model's "
                        f"kinematics)",
        "why": f"with the payload position printed in the paper, x - l1 theta1 - (l1 + l2) theta2: "
               f"{fmt(pr['unshaped']['settling_time_s'], 3, 's')} (overshoot {pr['unshaped']['overshoot_pct']:.0f} %, "
               f"PAPER_NOTES item 2); on the '{ov['variant']}' variant: "
               f"{fmt(ov['unshaped']['settling_time_s'], 3, 's')}. "
               f"{_reach(longest, paper_reported('settling_time_unshaped_s'))}",
    })
    rows.append({
        "topic": "shaped 3 % settling time (square wave)",
        "paper_reported": f"{paper_reported('settling_time_shaped_s'):g} s",
        "this_project": f"{fmt(sq['shaped']['settling_time_s'], 3, 's')}",
        "why": f"the settling time of a shaped move is about the shaper's duration ({shaper['duration_s']:.3f} s "
               f"here) plus the loop's own response; with the paper's shaper (published modes, "
               f"{ps['duration_s']:.3f} s long) the same loop settles in "
               f"{fmt(ps['square_shaped']['settling_time_s'], 3, 's')}; with the printed payload formula "
               f"{fmt(pr['shaped']['settling_time_s'], 3, 's')}.",
    })
    rows.append({
        "topic": "shaper length",
        "paper_reported": f"{paper_reported('shaper_span_s'):g} s (450 samples at "
                          f"{paper_reported('shaper_period_s'):g} s, experiment, identified modes)",
        "this_project": f"{shaper['duration_s']:.3f} s at the design's {shaper['modes'][0]['source']} modes, "
                        f"{shaper['three_zvd_at_published_modes_duration_s']:.3f} s at the published modes",
        "why": "three ZVD span the sum of the three damped periods; the experiment's modes came from system "
               "identification, not from the published ones (PAPER_NOTES item 4).",
    })
    op = loop["operator"]
    rows.append({
        "topic": "RMS payload acceleration, unshaped over shaped",
        "paper_reported": f"{paper_reported('rms_accel_ratio_unshaped_to_shaped'):g}x (experiment, operator knob)",
        "this_project": f"{fmt(op.get('rms_accel_ratio_off_to_on'), 3)}x on the simulated operator trace (shaper "
                        f"off against on), "
                        f"{fmt(ratio(sq['unshaped']['rms_payload_accel'], sq['shaped']['rms_payload_accel']), 3)}x "
                        f"on the square wave",
        "why": "the paper's figure is measured by an accelerometer on the real pendulum with an operator's own "
               "knob trace; the ratio depends on how much of the window is spent moving, and on sensor noise "
               "that the simulation does not have.",
    })
    rows.append({
        "topic": "control effort",
        "paper_reported": paper_reported("control_effort"),
        "this_project": f"peak force {sq['unshaped']['max_abs_u']:.3f} N unshaped, {sq['shaped']['max_abs_u']:.3f} N "
                        f"shaped (square wave)",
        "why": "agrees in direction; the paper gives no number.",
    })
    return rows
