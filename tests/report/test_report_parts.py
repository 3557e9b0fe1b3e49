"""Fast tests of the report's parts: helpers, sampling, sections on their own, the page writer."""

from __future__ import annotations

import io
import json
import math
import sys
import types

import numpy as np
import pytest

from codegen.report.common import clean_json, fmt, ratio
from codegen.progress import Progress


# ------------------------------------------------------------------ helpers
def test_clean_json_makes_strict_json():
    out = clean_json({"a": float("nan"), "b": [np.float32(1.5), np.int64(3), (np.inf, -np.inf)],
                      "c": np.array([1.0, 2.0]), 4: np.bool_(True)})
    assert out == {"a": None, "b": [1.5, 3, [None, None]], "c": [1.0, 2.0], "4": True}
    json.dumps(out, allow_nan=False)
    with pytest.raises(TypeError):
        clean_json({"x": object()})


def test_fmt_and_ratio():
    assert fmt(None) == "n/a" and fmt(float("nan"), none="-") == "-"
    assert fmt(2.4840000000000018, 3, "s") == "2.48 s" and fmt(1000) == "1,000"
    assert ratio(1.0, 4.0) == 0.25 and ratio(1.0, 0.0) is None and ratio(None, 1.0) is None


def test_progress_bar_on_a_log_prints_a_line_per_tenth():
    s = io.StringIO()
    bar = Progress(2000, "monte carlo", stream=s)
    for _ in range(40):
        bar.update(50)
    bar.close()
    lines = s.getvalue().splitlines()
    assert len(lines) == 11 and lines[0].startswith("monte carlo [....") and "2000/2000" in lines[-1]
    assert "\r" not in s.getvalue()


def test_progress_bar_on_a_terminal_redraws_one_line():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    s = Tty()
    bar = Progress(4, "x", stream=s, width=4)
    bar.update(2)
    bar.update(2)
    bar.close()
    assert s.getvalue().count("\r") == 3 and s.getvalue().endswith("\n") and s.getvalue().count("\n") == 1
    assert "[####]" in s.getvalue() and "[##..]" in s.getvalue()
    assert Progress(3, "quiet", stream=None).lines_written == 0


def test_envelope_keeps_every_extreme():
    from codegen.report.plotting import envelope

    t = np.arange(100_000) * 1e-3
    y = np.sin(t)
    y[54_321] = 7.0          # a one-sample spike
    y[123] = -5.0
    tt, yy = envelope(t, y, 2000)
    assert len(yy) <= 2100 and yy.max() == 7.0 and yy.min() == -5.0
    assert np.all(np.diff(tt) >= 0)
    short_t, short_y = envelope(t[:500], y[:500], 2000)
    assert np.array_equal(short_y, y[:500])


# ------------------------------------------------------------------ Monte Carlo
def test_monte_carlo_sampling_stays_in_its_box_and_is_reproducible(design):
    from codegen.report.montecarlo import sample_parameters

    p0 = design.plant.parameters
    u = design.plant.design_model_uncertainty
    lo, hi = design.plant.payload.mass_range_kg
    params, s = sample_parameters(design, 400, seed=3)
    again, s2 = sample_parameters(design, 400, seed=3)
    assert params == again and all(np.array_equal(s[k], s2[k]) for k in s)
    assert np.all((s["payload_mass_kg"] >= lo) & (s["payload_mass_kg"] <= hi))
    assert np.all(np.abs(s["k_M"] - 1) <= u) and np.all(np.abs(s["k_c"] - 1) <= u)
    for p, km, kc, mp in zip(params, s["k_M"], s["k_c"], s["payload_mass_kg"]):
        assert math.isclose(p.m + p.m1 + p.m2, km * (p0.m + p0.m1 + p0.m2), rel_tol=1e-12)
        assert math.isclose(p.J2, km * p0.J2, rel_tol=1e-12) and math.isclose(p.c, kc * p0.c, rel_tol=1e-12)
        assert math.isclose(p.Jp, p0.Jp * mp / p0.mp, rel_tol=1e-12) and p.l1 == p0.l1 and p.c1 == p0.c1
    assert np.allclose(s["lumped_mass_kg"], [p.total_mass for p in params])


def test_summary_stats_counts_runs_that_did_not_settle():
    from codegen.report.montecarlo import summary_stats

    st = summary_stats([1.0, 2.0, 3.0, float("nan")])
    assert st["count"] == 3 and st["not_settled"] == 1 and st["median"] == 2.0 and st["max"] == 3.0
    assert summary_stats([float("nan")]) == {"count": 0, "not_settled": 1}


def test_study_window(design):
    from codegen.report.payload import study_window_s

    assert study_window_s(design, 8.345) == 15.0          # 1.6 x 8.345 = 13.4 -> 15
    assert study_window_s(design, 1.0) == 10.0
    assert study_window_s(design, 100.0) == design.simulation.duration_s
    assert study_window_s(design, None) == design.simulation.duration_s


# ------------------------------------------------------------------ sections
def test_plant_section_modes_and_equivalent_parameters(design):
    from codegen.models import closed_loop_modes, linear_model
    from codegen.report.plant import compute_plant

    r = compute_plant(design)
    lm = linear_model(design.plant.parameters, design.plant.variant)
    assert [m.wn for m in r.variants[0].closed_loop_modes] == [m.wn for m in closed_loop_modes(lm, design.controller)]
    # At low frequency the pendulum moves as one rigid body: the equivalent Eq 8 plant is the lumped M and c.
    assert abs(r.m_eq_kg[0] / r.lumped_mass_kg - 1) < 0.02 and abs(r.c_eq_ns_per_m[0] / r.nominal_c - 1) < 0.02
    bands = r.inside_bands()
    assert bands and bands[0][0] == pytest.approx(0.1)
    inside = r.inside_template()
    assert inside[0] and not inside.all()
    d = clean_json(r.to_dict())
    assert d["paper_reported"]["closed_loop_modes"][0] == {"wn_rad_s": 2.83, "zeta": 0.0935}


def test_qft_section_says_why_without_a_qft_problem(design):
    from dataclasses import replace

    from codegen.report.qft import compute_qft

    r = compute_qft(replace(design, qft=None))
    assert r.available is False and "[qft]" in r.reason
    assert r.to_dict() == {"available": False, "reason": r.reason} and r.plot(None) == []


def test_qft_section_renders_what_the_engine_returns(design, monkeypatch, tmp_path):
    from dataclasses import replace

    from codegen.report.html_sections import qft_html
    from codegen.report.qft import compute_qft

    section = {"loop_shape": "file", "controller": {"num": [1.0], "den": [1.0, 1.0]}, "prefilter": {"num": [1.0],
               "den": [1.0]}, "worst_case_db": {"tracking": -1.5, "stability": 2.0}, "meets": {"tracking": True,
               "stability": False}, "meets_all": False, "margins": {"gain_margin_db": None, "phase_margin_deg": 45.0,
               "crossover_rad_s": 3.0}, "high_frequency_gain_db": 65.8, "checks": {"tracking": {"limit_db": 0.0,
               "margin_db": 1.5, "frequency_rad_s": 2.0}}, "bounds": {"ignored": True}}
    calls = []

    class FakeAnalysis:
        def __init__(self):
            self.section = section

        def write_plots(self, plot_dir):
            calls.append(plot_dir)
            (plot_dir / "qft_nichols.png").write_bytes(b"png")
            return ["qft_nichols.png"]

    def analyze_qft(d, loop_shape="file"):
        calls.append("analyze")
        return FakeAnalysis()

    monkeypatch.setitem(sys.modules, "codegen.qft.report", types.SimpleNamespace(analyze_qft=analyze_qft))
    assert compute_qft(replace(design, qft=None)).available is False   # no [qft] table
    r = compute_qft(replace(design, qft=object()))
    assert r.available and r.to_dict()["worst_case_db"] == section["worst_case_db"] and "bounds" not in r.to_dict()
    figs = r.plot(tmp_path)
    # One analysis: the charts are drawn from it, not from a second run of the engine.
    assert [f.name for f in figs] == ["qft_nichols.png"] and calls == ["analyze", tmp_path]
    html = qft_html({"qft": r.to_dict(), "figures": {"qft": [{"name": "qft_nichols.png", "caption": "c"}]}})
    assert "tracking" in html and "meets" in html and "fails" in html and "figures/qft_nichols.png" in html


def test_paper_shaper_variant_uses_the_published_modes(design):
    from codegen.report.paper import PUBLISHED_MODES
    from codegen.report.variants import paper_shaper_design, with_shaper
    from codegen.shaper import design_shaper

    v = paper_shaper_design(design)
    sd = design_shaper(v)
    assert [(m.wn, m.zeta) for m in sd.modes] == list(PUBLISHED_MODES) and sd.types == ("zvd",) * 3
    assert len(sd.amplitudes) == 27 and v.sha256 != design.sha256 and design.shaper.mode_source == "computed"
    w = with_shaper(design, "zv", types=("zv",))
    assert design_shaper(w).types == ("zv",) * 3 and w.sha256 not in (design.sha256, v.sha256)


def test_shaper_section_convolution_is_the_step_through_the_shaper(design):
    from codegen.report.shaper import compute_shaper, staircase

    r = compute_shaper(design)
    sd = r.design
    first = sum(t.amplitude for t in sd.discrete.taps if t.delay_samples == 0)
    assert r.conv_shaped[0] == pytest.approx(r.step_amplitude_m * first)
    assert r.conv_shaped[-1] == pytest.approx(r.step_amplitude_m)
    cont = staircase(sd.amplitudes, sd.times, r.conv_t) * r.step_amplitude_m
    assert np.max(np.abs(cont - r.conv_shaped)) < 0.2 * r.step_amplitude_m
    assert {row["period_s"] for row in r.discretization} == {sd.period_s, 0.01}
    assert all(v["vibration"] > 0 for v in r.at_published_modes)


def test_acceptance_checks_fail_when_they_should():
    from codegen.report.metrics import acceptance_checks

    def comp(su, ss, fu, fs):
        return {"unshaped": {"settling_time_s": su, "max_abs_u": fu},
                "shaped": {"settling_time_s": ss, "max_abs_u": fs}}

    ok = acceptance_checks({"square": comp(10.0, 4.0, 3.0, 0.3)})
    assert ok["all_hold"] and ok["square"]["settling_ratio"] == 0.4
    assert not acceptance_checks({"square": comp(10.0, 4.1, 3.0, 0.3)})["all_hold"]
    assert not acceptance_checks({"square": comp(10.0, 2.0, 3.0, 3.0)})["all_hold"]
    assert not acceptance_checks({"square": comp(None, 2.0, 3.0, 0.3)})["all_hold"]


def test_html_escapes_text_and_tables():
    from codegen.report.html import Raw, badge, esc, table

    assert esc("<script>&") == "&lt;script&gt;&amp;" and esc(Raw("<b>x</b>")) == "<b>x</b>"
    t = table(["a", "b"], [["<i>", badge(True)]], numeric=(1,), paper=(0,))
    assert "&lt;i&gt;" in t and '<span class="pass">holds</span>' in t and 'class="num"' in t
    assert '<th class="paper">a</th>' in t


def test_plots_are_deterministic_bytes(design, tmp_path):
    from codegen.report.plant import compute_plant
    from codegen.report.plots_plant import plot_template

    r = compute_plant(design)
    plot_template(r, tmp_path / "a.png")
    plot_template(r, tmp_path / "b.png")
    a, b = (tmp_path / "a.png").read_bytes(), (tmp_path / "b.png").read_bytes()
    assert a == b and a[:8] == b"\x89PNG\r\n\x1a\n" and b"Software" not in a


def test_payload_section_shows_zv_zvd_ei_the_recommendations_and_the_design(design):
    import numpy as np

    from codegen.report.payload import shown_shapers
    from codegen.report.variants import with_shaper
    from codegen.shaper import design_shaper
    from codegen.shaper.robustness import robustness_table

    d = with_shaper(design, "mixed", types=("ei", "zvd", "zv"), types_is_list=True)
    sd = design_shaper(d)
    table = robustness_table(d, sd, np.linspace(0.1, 0.3, 9), tolerance=0.05,
                             candidate_types=("zv", "zvd", "ei", "mzv"))
    shown = shown_shapers(table)
    assert [label for label, _ in shown[:3]] == ["ZV", "ZVD", "EI"]
    assert shown[-1] == ("ei+zvd+zv (this design)", ("ei", "zvd", "zv"))
    assert len({types for _, types in shown}) == len(shown)              # no shaper twice
    plain = shown_shapers(robustness_table(design, design_shaper(design), np.linspace(0.1, 0.3, 9), tolerance=0.05,
                                           candidate_types=("zv", "zvd", "ei")))
    assert all("this design" not in label for label, _ in plain)         # ZVD is already shown
