"""Page sections 1-3 and the summary and footer (sections 4-6: :mod:`codegen.report.html_results`)."""

from __future__ import annotations

from codegen.design import design_argument
from codegen.report.common import fmt
from codegen.report.html import badge, esc, figure, table
from codegen.report.html_results import firmware_html, loop_html, payload_html

__all__ = ["summary_html", "plant_html", "qft_html", "shaper_html", "loop_html", "payload_html", "firmware_html",
           "footer_html"]


def _figs(m, key) -> str:
    return "".join(figure(f) for f in m["figures"].get(key, []))


def summary_html(m: dict) -> str:
    """The key results, with the acceptance checks."""
    c = m["checks"]
    sq = c["square"]
    loop = m["closed_loop"]
    mc = m["uncertain_payload"]["monte_carlo"]
    eq = m["firmware"]["equivalence"]
    st_u, st_s = mc["stats"]["unshaped"]["settling_time_s"], mc["stats"]["shaped"]["settling_time_s"]
    rows = [
        ["3 % settling time, 0.3 m square wave", f"{fmt(sq['settling_unshaped_s'], 3, 's')} unshaped, "
         f"{fmt(sq['settling_shaped_s'], 3, 's')} shaped: ratio {fmt(sq['settling_ratio'], 3)} "
         f"(must be <= {sq['settling_ratio_limit']:g})", badge(sq["settling_ratio_holds"])],
        ["peak force, square wave", f"{sq['peak_force_unshaped_n']:.3f} N unshaped, {sq['peak_force_shaped_n']:.3f} N "
         "shaped (must be lower)", badge(sq["peak_force_lower_holds"])],
        ["same, 0.3 m step", f"settling {fmt(c['step']['settling_unshaped_s'], 3, 's')} -> "
         f"{fmt(c['step']['settling_shaped_s'], 3, 's')}, peak force {c['step']['peak_force_unshaped_n']:.3f} -> "
         f"{c['step']['peak_force_shaped_n']:.3f} N",
         badge(c["step"]["settling_ratio_holds"] and c["step"]["peak_force_lower_holds"])],
        ["RMS payload acceleration, operator trace, off / on",
         f"{fmt(loop['operator'].get('rms_accel_ratio_off_to_on'), 3)}x "
         f"(paper, experiment: {m['paper_reported']['rms_accel_ratio_unshaped_to_shaped']['value']:g}x)", ""],
        [f"Monte Carlo, {mc['samples']:,} samples: settling median [5 %, 95 %]",
         f"unshaped {fmt(st_u.get('median'), 3)} [{fmt(st_u.get('p05'), 3)}, {fmt(st_u.get('p95'), 3)}] s; shaped "
         f"{fmt(st_s.get('median'), 3)} [{fmt(st_s.get('p05'), 3)}, {fmt(st_s.get('p95'), 3)}] s", ""],
        ["generated C against the Python reference", f"{eq['steps_compared']:,} steps compared, {eq['mismatches']} "
         "mismatches (shortened run)", badge(eq["identical"], "identical", "differs")],
        ["QFT engine", "checked" if m["qft"]["available"] else "not available: " + m["qft"]["reason"],
         badge(bool(m["qft"].get("meets_all")), "meets every spec", "see section 2") if m["qft"]["available"] else ""],
    ]
    return "<h2>Summary</h2>" + table(["figure", "value", "verdict"], rows)


def plant_html(m: dict) -> str:
    p = m["plant"]
    rows = [[k, fmt(v["value"], 4), v["unit"]] for k, v in p["parameters"].items()]
    out = [f'<h2 id="plant">1. The plant</h2><p>Model <code>{esc(p["model"])}</code>, variant '
           f'<b>{esc(p["variant"])}</b>. Lumped mass M = m + m1 + m2 + mp = {p["lumped_mass_kg"]:.4g} kg; the '
           f'control-design model (Eq 8) lets M and c vary by +-{100 * p["design_model_uncertainty"]:.0f} %.'
           + (f' Payload mass range {p["payload_mass_range_kg"][0]:g} to {p["payload_mass_range_kg"][1]:g} kg.'
              if p["payload_mass_range_kg"] else "") + "</p>",
           "<h3>Parameters (Table 1)</h3>", table(["parameter", "value", "unit"], rows, numeric=(1,))]
    mode_rows = []
    for v, d in p["variants"].items():
        for kind in ("open_loop_modes", "closed_loop_modes"):
            for i, md in enumerate(d[kind]):
                mode_rows.append([v, kind.replace("_modes", "").replace("_", " "), i + 1, f"{md['wn_rad_s']:.4g}",
                                  f"{md['zeta']:.4g}"])
    for i, md in enumerate(p["paper_reported"]["closed_loop_modes"]):
        mode_rows.append(["paper reported", "closed loop", i + 1, f"{md['wn_rad_s']:.4g}", f"{md['zeta']:.4g}"])
    out += ["<h3>Linearized modes</h3><p>Underdamped pole pairs of the linearized model (sin theta ~ theta), "
            "open loop and with G in unity feedback on x. The first rows are the design's variant; the last rows "
            "are the paper's published modes, for comparison.</p>",
            table(["variant", "loop", "mode", "wn (rad/s)", "zeta (-)"], mode_rows, numeric=(2, 3, 4))]
    t = p["template"]
    bands = ", ".join(f"{a:.3g} to {b:.3g} rad/s" for a, b in t["true_model_inside_bands_rad_s"]) or "nowhere"
    out += ["<h3>The Eq 8 template (Figure 7)</h3>",
            f'<p class="note">Is the paper\'s +-{100 * p["design_model_uncertainty"]:.0f} % enough to cover the '
            f"difference between Eq 8 and the true model? Writing the linearized true model as an equivalent Eq 8 "
            f"plant at each frequency (600 log-spaced frequencies over 0.1 to 100 rad/s), it lies inside the template "
            f"box over <b>{esc(bands)}</b> and outside it at every other frequency of the sweep.</p>",
            _figs(m, "plant")]
    return "\n".join(out)


def qft_html(m: dict) -> str:
    q = m["qft"]
    paper = "paper_reported" in m
    head = '<h2 id="qft">2. QFT: bounds, checks, loop</h2>'
    if not q["available"]:
        figs = ", Figures 8 and 9" if paper else ", the bounds and closed-loop charts"
        return head + (f'<p class="missing"><b>This section is empty on purpose.</b> {esc(q["reason"])}. The report '
                       f"shows the QFT engine's checks (worst case per spec, margins, high-frequency gain{figs}) "
                       "when <code>codegen.qft</code> is installed and the design has a <code>[qft]</code> "
                       "table; <code>metrics.json</code> says the same under <code>qft</code>.</p>")
    rows = []
    for name, worst in sorted(q.get("worst_case_db", {}).items()):
        chk = q.get("checks", {}).get(name, {})
        band = chk.get("band_rad_s")
        fails = "; ".join(f"{a:.3g} to {b:.3g}" if b > a else f"{a:.3g}"
                          for a, b in chk.get("failing_ranges_rad_s", [])) or "none"
        rows.append([name, f"{band[0]:g} to {band[1]:g}" if band else "", fmt(worst, 4), fmt(chk.get("limit_db"), 4),
                     fmt(chk.get("margin_db"), 3), fmt(chk.get("frequency_rad_s"), 4),
                     ", ".join(f"{k} = {v:.4g}" for k, v in (chk.get("plant") or {}).items()), fails,
                     badge(bool(q.get("meets", {}).get(name)), "meets", "fails")])
    mg = q.get("margins", {})
    rs = q.get("robust_stability", {})
    out = [head, f"<p>Loop shape: <b>{esc(q.get('loop_shape', 'file'))}</b>. G = {esc(q.get('controller'))}, "
                 f"F = {esc(q.get('prefilter'))}. Checked on the engine's dense grid over every plant of the "
                 "template grid, not only at the design frequencies.</p>",
           table(["spec", "band (rad/s)", "worst case (dB)", "limit (dB)", "margin (dB)", "at (rad/s)", "worst plant",
                  "fails over (rad/s, whole grid)", "verdict in band"], rows, numeric=(2, 3, 4, 5)),
           f"<p>Nominal loop: gain margin {fmt(mg.get('gain_margin_db'), 3, 'dB')}, phase margin "
           f"{fmt(mg.get('phase_margin_deg'), 3, 'deg')}, crossover {fmt(mg.get('crossover_rad_s'), 3, 'rad/s')}; "
           f"high-frequency gain of G {fmt(q.get('high_frequency_gain_db'), 4, 'dB')}. Robust stability: "
           f"{badge(bool(rs.get('stable')), 'every plant stable', 'unstable plants')} "
           f"({rs.get('plants', '?')} plants, largest pole real part "
           f"{fmt(rs.get('max_pole_real_part'), 3, '1/s')}).</p>"]
    if "comparison" in q:
        c = q["comparison"]
        whose = "The paper's G" if paper else "The design file's G"
        out.append(f"<p>{whose}: {fmt(c['file']['high_frequency_gain_db'], 4, 'dB')} at high frequency; "
                   f"synthesized: {fmt(c['synthesized']['high_frequency_gain_db'], 4, 'dB')} "
                   f"({fmt(c['difference_db'], 3, 'dB')} lower).</p>")
    out.append(_figs(m, "qft"))
    return "\n".join(out)


def shaper_html(m: dict) -> str:
    """Section 3, the input shaper; the paper's numbers beside it where the section has them (the pendulum)."""
    s = m["shaper"]
    modes = "; ".join(f"{md['wn_rad_s']:.4g} rad/s, zeta {md['zeta']:.4g} ({md['source']})" for md in s["modes"])
    vib_rows = [[f"{r['wn']:.4g}", f"{r['zeta']:.4g}", f"{r['continuous']:.2e}", f"{r['discrete']:.2e}",
                 f"{r['discrete_cascade']:.2e}"] for r in s["residual_vibration"]]
    disc_rows = []
    for r in s["discretization"]:
        if "error" in r:
            # A method that cannot realize the grid: its row says why (see codegen.shaper.report).
            disc_rows.append([f"{r['period_s']:g}", r["method"], "-", "-", "-", f"not realizable: {r['error']}"])
            continue
        worst = max(v["discrete"] for v in r["residual_vibration"])
        disc_rows.append([f"{r['period_s']:g}", r["method"], r["taps_sparse"], r["taps_cascade"], r["span_samples"],
                          f"{worst:.2e}"])
    pr = s.get("paper_reported")
    reported = (f" Paper reported: {pr['impulses']} impulses over {pr['span_s']:g} s at {pr['shaper_period_s']:g} s "
                "(experiment)." if pr else "")
    grid_note = " (also at the paper's 10 ms shaper period when it is a multiple of the control period)" if pr else ""
    out = [
        '<h2 id="shaper">3. The input shaper</h2>',
        f"<p>Designed for the modes {esc(modes)}, types {esc(' * '.join(t.upper() for t in s['types']))}: "
        f"<b>{s['impulses']} impulses over {s['duration_s']:.4f} s</b> (centroid {s['centroid_s']:.3f} s); on the "
        f"{s['period_s']:g} s grid by the '{esc(s['grid_method'])}' method: {s['taps_sparse']} sparse taps or "
        f"{s['taps_cascade']} in the per-mode cascade the C runs ({esc(s['structure'])}), "
        f"{s['buffer_samples']} samples of delay line.{reported}</p>",
        "<h3>Residual vibration at the design modes</h3>",
        table(["wn (rad/s)", "zeta (-)", "V continuous", "V on the grid (sparse)", "V on the grid (cascade)"], vib_rows,
              numeric=(0, 1, 2, 3, 4)),
        "<h3>Grid methods</h3><p>Taps and worst V at the design modes for each way of putting the impulses on the "
        f"sample grid{grid_note}.</p>",
        table(["period (s)", "method", "taps sparse", "taps cascade", "span (samples)", "worst V (-)"], disc_rows,
              numeric=(0, 2, 3, 4, 5)),
    ]
    if pr:
        pub = ", ".join(f"{100 * v['vibration']:.3g} % at {v['wn_rad_s']:g} rad/s"
                        for v in s["vibration_at_published_modes"])
        out.append(f"<p>At the paper's published modes this shaper leaves {esc(pub)}: the modes it is designed for "
                   "are not the published ones (section 4 says what that costs).</p>")
    out.append(_figs(m, "shaper"))
    return "\n".join(out)


def footer_html(m: dict) -> str:
    r = m["report"]
    t = m["timing_s"]
    secs = ", ".join(f"{k.replace('_', ' ')} {v:.1f} s" for k, v in t["sections"].items())
    o = r["options"]
    src = r["design"]["source"]
    arg = design_argument(src)
    design_arg = f" --design {arg}" if arg else ""
    quoted = ("values in shaded columns or marked 'paper reported' are quoted from the paper for comparison. "
              if "paper_reported" in m else "")
    return (f'<h2 id="regenerate">Regenerate</h2><p><code>codegen report{esc(design_arg)} --target {esc(r["target"])} '
            f'--samples {o["samples"]} --seed {o["seed"]} --out DIR</code>. This run took {t["total"]:.1f} s '
            f"({esc(secs)}, figures and files {t['plots_and_files']:.1f} s). Every number on this page is recomputed "
            f"by that command; {quoted}All numbers are in <code>metrics.json</code>.</p>")

