"""The report of a plant other than the paper's pendulum (issue 13 point 4), and the pendulum's unchanged.

The three shipped designs of other fields (gantry crane, flexible joint, DC motor speed loop)
each get a report whose sections are their own: quantities named from the design's signals
with their units, parameters and Monte Carlo over the kind's uncertain parameters, and none
of the pendulum's words (slider, payload where there is none, Table 1, newtons where nothing
is in N, the paper). The whole reports are slow (a closed loop per shaper and sweep point);
the parts are tested fast.
"""

from __future__ import annotations

import contextlib
import hashlib
import html as _html
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from codegen.cli import main

KINDS = ("gantry_crane", "flexible_joint", "dc_motor_speed")
GOLDEN = Path(__file__).parent / "data" / "pendulum_report_100.json"
QUICK = ["--samples", "100", "--verify-duration", "0.5"]


def _strict(text: str):
    def reject(name):
        raise ValueError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=reject)


ARGMAX_RELATIVE = 1e-7
"""How closely the location of a worst case (rad/s) is compared: see :func:`_same`."""


def _same(got, want, path: str) -> None:
    """Equal structure, keys, strings and integers; floats equal to 1e-9 relative.

    The report's closed-loop and Monte Carlo numbers pass through numpy's BLAS (matrix products of the
    accelerations, eigenvalues of the QFT checks), whose kernels round differently on another CPU: the
    stored copy was made on one machine, and this test must hold on any (a refactoring that changed
    the pendulum's report would move numbers far beyond 1e-9).

    The one exception is where a worst case lies (``*.frequency_rad_s`` of a check): the location of
    a smooth maximum moves by about sqrt(relative error of the values) when the values move by
    rounding, so 1e-9 of the values is about 3e-5 of the location; it is compared to 1e-7 (a
    refactoring moves it far more), while the worst value itself is held to 1e-9 like the rest."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) == set(want), (path, sorted(set(got) ^ set(want)))
        for k in want:
            _same(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), path
        for i, (g, w) in enumerate(zip(got, want)):
            _same(g, w, f"{path}[{i}]")
    elif isinstance(want, float) and not isinstance(want, bool):
        rel = ARGMAX_RELATIVE if path.endswith(".frequency_rad_s") else 1e-9
        assert isinstance(got, (int, float)) and abs(got - want) <= rel * max(1.0, abs(want)), (path, got, want)
    else:
        assert got == want, (path, got, want)


def _run_report(folder: Path, *argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["report", *argv, "--out", str(folder)])
    return status, out.getvalue(), err.getvalue()


def _page_text(folder: Path) -> str:
    """index.html as text: no stylesheet (its class names), no tags, entities decoded."""
    page = (folder / "index.html").read_text(encoding="utf-8")
    page = re.sub(r"<style>.*?</style>", "", page, flags=re.S)
    page = re.sub(r'class="[^"]*"', "", page)
    return _html.unescape(page)


def _units(design) -> set[str]:
    model = design.plant_model
    return {p.unit for p in model.parameters} | {s.unit for s in (*model.states, *model.outputs, model.input)}


def _forbidden(design) -> list[str]:
    """Pendulum words that must not appear in ``design``'s report."""
    words = [r"\bslider\b", r"\bTable 1\b", r"\bEq 6\b", r"\bEq 8\b", r"\bpaper", r"\bpendulum2?\b",
             r"\bnewtons?\b", r"\bknob\b", r"\bforce", r"\bturntable\b"]
    outputs = {s.name for s in design.plant_model.outputs}
    if "payload" not in outputs:
        words.append(r"\bpayload")
    if "N" not in " ".join(_units(design)).split():
        words.append(r"\bN\b")
    if design.signals.input.name == "force":
        words.remove(r"\bforce")
    return words


# ----------------------------------------------------------------------- fast: parts
@pytest.fixture(scope="module")
def kind_designs():
    from codegen.design import load_design

    return {name: load_design(f"builtin:{name}") for name in KINDS}


def test_quantities_give_the_pendulum_its_old_keys(design, kind_designs):
    from codegen.report.quantities import quantities

    q = quantities(design)
    assert q.paper and q.amplitude_key == "amplitude_m" and q.size_key == "size_m"
    assert q.peak_key("unshaped") == "peak_force_unshaped_n" and q.peak_lower_key == "peak_force_lower_holds"
    assert q.metric_keys == ("settling_time_s", "overshoot_pct", "max_abs_u", "rms_payload_accel")
    dc = quantities(kind_designs["dc_motor_speed"])
    assert not dc.paper and dc.amplitude_key == "amplitude_rad_s" and dc.peak_key("shaped") == "peak_voltage_shaped_v"
    assert dc.rms_key == "rms_vibration_accel" and dc.accel_unit == "(rad/s)/s^2"
    fj = quantities(kind_designs["flexible_joint"])
    assert fj.peak_key("unshaped") == "peak_torque_unshaped_nm" and fj.vibration.name == "link"
    assert "N" not in dc.metric_labels()["max_abs_u"] and "(V)" in dc.metric_labels()["max_abs_u"]


def test_acceptance_checks_name_the_input_and_keep_the_pendulum_keys(design, kind_designs):
    from codegen.report.metrics import KIND_SETTLING_RATIO_LIMIT, SETTLING_RATIO_LIMIT, acceptance_checks
    from codegen.report.quantities import quantities

    comp = {"square": {"unshaped": {"settling_time_s": 10.0, "max_abs_u": 3.0},
                       "shaped": {"settling_time_s": 6.0, "max_abs_u": 1.0}}}
    assert acceptance_checks(comp, quantities(design)) == acceptance_checks(comp)     # the pendulum's, as before
    assert acceptance_checks(comp)["square"]["settling_ratio_limit"] == SETTLING_RATIO_LIMIT
    assert not acceptance_checks(comp)["all_hold"]                                    # 0.6 > 0.40
    c = acceptance_checks(comp, quantities(kind_designs["dc_motor_speed"]))
    assert c["all_hold"] and c["square"]["settling_ratio_limit"] == KIND_SETTLING_RATIO_LIMIT
    assert c["square"]["peak_voltage_unshaped_v"] == 3.0 and c["square"]["peak_voltage_lower_holds"] is True
    assert not any("force" in k for k in c["square"])
    comp["square"]["shaped"]["settling_time_s"] = 10.0                                # not faster: fails
    assert not acceptance_checks(comp, quantities(kind_designs["dc_motor_speed"]))["all_hold"]


def test_kind_plant_section_has_the_design_parameters_and_stable_corners(kind_designs, tmp_path):
    from codegen.report.plant_kind import compute_kind_plant
    from codegen.report.common import clean_json

    d = kind_designs["flexible_joint"]
    r = compute_kind_plant(d)
    out = clean_json(r.to_dict())
    assert out["model"] == "ode" and out["uncertain_parameters"] == ["Jl", "k"]
    assert out["parameters"]["k"] == {"value": 1.3, "min": 1.0, "max": 1.6, "unit": "N m/rad", "uncertain": True}
    assert out["signals"]["vibration"] == {"name": "link", "unit": "rad"}
    assert len(out["over_parameters"]) == 1 + 4                      # the nominal point and the 2 x 2 corners
    assert all(pt["closed_loop_stable"] for pt in out["over_parameters"])
    from codegen.shaper import design_shaper

    wn = sorted(m.wn for m in design_shaper(d).modes)
    assert [m["wn_rad_s"] for m in out["closed_loop_modes"]] == pytest.approx(wn, rel=1e-9)
    figs = r.plot(tmp_path)
    assert [f.name for f in figs] == ["plant_response.png"] and (tmp_path / "plant_response.png").stat().st_size
    assert "torque (N m)" in figs[0].caption and "link" in figs[0].caption


def test_sweep_points_cover_the_box(kind_designs):
    from codegen.report.uncertain import SWEEP_POINTS, sweep_points

    names, pts = sweep_points(kind_designs["gantry_crane"].plant_model)
    assert names == ("mp", "L") and pts.shape == (9, 2)
    assert set(pts[:, 0]) == {0.25, 0.625, 1.0} and set(pts[:, 1]) == {0.4, 0.6000000000000001, 0.8}
    names, pts = sweep_points(kind_designs["dc_motor_speed"].plant_model)
    assert names == ("K", "Tm", "Te") and pts.shape == (8, 3)          # the corners of the 3-parameter box
    assert SWEEP_POINTS == 11


def test_monte_carlo_samples_the_kind_parameters_and_runs_each_loop_faithfully(kind_designs):
    from codegen.report.montecarlo import SCALAR, batchable, run_monte_carlo, sample_parameters

    d = kind_designs["dc_motor_speed"]
    params, samples = sample_parameters(d, 6, seed=1)
    assert set(samples) == {"K", "Tm", "Te"} and len(params) == 6
    for p in d.plant_model.uncertain_parameters():
        assert np.all((samples[p.name] >= p.min) & (samples[p.name] <= p.max))
    # The batched simulator runs a position encoder and an output code without a direction bit: the crane and
    # the joint; the speed encoder and sign-bit PWM run one scalar loop per sample.
    assert batchable(kind_designs["gantry_crane"]) and batchable(kind_designs["flexible_joint"])
    assert not batchable(d)
    mc = run_monte_carlo(d, 4, seed=1, duration_s=4.0, workers=1)
    assert mc.runner == SCALAR and mc.to_dict()["amplitude_rad_s"] == d.simulation.amplitude
    assert set(mc.metrics["shaped"]) == {"settling_time_s", "overshoot_pct", "max_abs_u", "rms_vibration_accel"}
    assert np.isfinite(mc.metrics["unshaped"]["settling_time_s"]).all()


@pytest.mark.parametrize("name", ["flexible_joint", "dc_motor_speed"])
def test_monte_carlo_equals_the_single_runs(kind_designs, name):
    """Each sample of the Monte Carlo (batched: the joint, whose link rests short of its motor; one loop per
    sample: the speed loop) is the scalar closed loop at that sample's parameters, settling included."""
    from codegen.proof.controllers import make_controller
    from codegen.report.montecarlo import run_monte_carlo, sample_parameters
    from firmware_sim.harness import simulate
    from firmware_sim.scenarios import make_scenario

    d = kind_designs[name]
    mc = run_monte_carlo(d, 2, seed=5, duration_s=3.0, workers=2)
    params, _ = sample_parameters(d, 2, seed=5)
    sc = make_scenario("step", period_s=d.sampling.control_period_s, duration_s=3.0, amplitude_m=d.simulation.amplitude)
    for case, shaped in (("unshaped", False), ("shaped", True)):
        for i, p in enumerate(params):
            m = simulate(d, make_controller(d, target="float64"), sc, shaper=shaped, params=p).metrics
            assert m["settling_time_s"] is not None
            assert mc.metrics[case]["settling_time_s"][i] == pytest.approx(m["settling_time_s"], abs=1e-9)
            assert mc.metrics[case]["max_abs_u"][i] == m["max_abs_u"]
            assert mc.metrics[case]["overshoot_pct"][i] == pytest.approx(m["overshoot_pct"], rel=1e-12)
            assert mc.metrics[case]["rms_vibration_accel"][i] == pytest.approx(m["rms_vibration_accel"], rel=1e-12)


def test_validate_accepts_every_plant_kind_and_refuses_a_design_without_a_controller(kind_designs):
    from dataclasses import replace

    from codegen.errors import DesignError
    from codegen.report import ReportOptions, validate

    for d in kind_designs.values():
        validate(d, ReportOptions())
    with pytest.raises(DesignError, match="plant: missing"):
        validate(replace(kind_designs["gantry_crane"], controller=None), ReportOptions())


def test_design_report_of_another_kind_has_its_plant_modes_and_discrete_sections(kind_designs):
    """``codegen design`` (codegen.review): the plant, closed-loop modes, discretization and fixed point of an
    ``ode`` or ``lti`` plant, in its own signals (the pendulum's sections are its own, unchanged)."""
    from codegen.review import design_report, format_text
    from codegen.shaper import design_shaper

    d = kind_designs["flexible_joint"]
    r = design_report(d)
    assert {"plant", "closed_loop_modes", "discrete", "fixed_point"} <= set(r)
    p = r["plant"]
    assert p["model"] == "ode" and p["input"] == {"name": "torque", "unit": "N m"} and "variant" not in p
    assert p["signals"]["vibration"] == {"name": "link", "unit": "rad"} and len(p["linear"]["C"]) == 2
    assert [m["wn"] for m in r["closed_loop_modes"]] == pytest.approx(sorted(m.wn for m in design_shaper(d).modes))
    text = format_text(r)
    assert "plant ode: states q1 (rad)" in text and "input torque (N m)" in text and "payload" not in text
    assert "slider" not in text and "theta1" not in text


def test_help_names_the_uncertain_parameters(capsys):
    with pytest.raises(SystemExit):
        main(["report", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "Monte Carlo samples over the plant's uncertain parameters" in text
    assert "the paper's figures recomputed for the paper's pendulum" in text


# ----------------------------------------------------------------------- slow: whole reports
@pytest.fixture(scope="module")
def kind_reports(tmp_path_factory):
    """``codegen report`` of each shipped non-pendulum design, 100 samples, 0.5 s equivalence runs."""
    out = {}
    for name in KINDS:
        folder = tmp_path_factory.mktemp(name) / "out"
        status, stdout, err = _run_report(folder, "--design", f"builtin:{name}", *QUICK)
        out[name] = (folder, status, stdout, err)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", KINDS)
def test_kind_report_builds_in_the_design_own_quantities(name, kind_reports, kind_designs):
    folder, status, stdout, err = kind_reports[name]
    assert status == 0, err
    d = kind_designs[name]
    s = d.signals
    metrics = _strict((folder / "metrics.json").read_text())
    assert set(metrics) == {"report", "signals", "checks", "plant", "qft", "shaper", "closed_loop",
                            "uncertain_parameters", "firmware", "figures", "timing_s"}
    assert metrics["signals"] == {k: {"name": getattr(s, k).name, "unit": getattr(s, k).unit}
                                  for k in ("measured", "vibration", "reference", "input")}
    assert metrics["report"]["design"]["plant_kind"] == d.plant_model.kind
    # parameters from the plant model, the Monte Carlo and the sweep over its uncertain ones
    free = [p.name for p in d.plant_model.uncertain_parameters()]
    assert sorted(metrics["plant"]["parameters"]) == sorted(p.name for p in d.plant_model.parameters)
    up = metrics["uncertain_parameters"]
    assert sorted(up["parameters"]) == sorted(free) and up["sweep"]["parameters"] == free
    mc = up["monte_carlo"]
    assert mc["samples"] == 100 and set(mc["sampled_ranges"]) == set(free)
    for n in free:
        p = d.plant_model.parameter(n)
        assert p.min <= mc["sampled_ranges"][n][0] < mc["sampled_ranges"][n][1] <= p.max
    for case in ("unshaped", "shaped"):
        st = mc["stats"][case]["settling_time_s"]
        assert st["count"] + st["not_settled"] == 100 and st["count"] > 90      # the runs settle
    assert up["robustness"]["parameters"] == free
    # shaping helps on the plant model (issue 13 point 5) and the C equals its reference
    assert metrics["checks"]["square"]["settling_ratio_holds"] and metrics["checks"]["step"]["settling_ratio_holds"]
    assert metrics["firmware"]["equivalence"]["mismatches"] == 0
    from codegen.report.quantities import quantities

    u = s.input
    assert quantities(d).peak_key("unshaped") in metrics["checks"]["square"]
    assert f"peak {u.name}" in stdout and u.unit in stdout
    # figures: every one listed is on the page and is a PNG
    page = (folder / "index.html").read_text(encoding="utf-8")
    listed = [f["name"] for figs in metrics["figures"].values() for f in figs]
    assert sorted(listed) == sorted(re.findall(r'<img src="figures/([^"]+)"', page)) and len(listed) >= 9
    assert all((folder / "figures" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in listed)
    # the signals' names and units are on the page and in metrics.json
    text = _page_text(folder)
    raw = json.dumps(metrics)
    for sig in (s.measured, s.vibration, s.reference, s.input):
        assert sig.name in text and sig.unit in text and sig.name in raw and sig.unit in raw
    for p in d.plant_model.uncertain_parameters():
        assert p.unit in text


@pytest.mark.slow
def test_the_scheduled_shaper_is_in_the_crane_report(kind_reports, kind_designs):
    """The crane ships a shaper scheduled on its cable length: the report plots the residual vibration against
    L for it beside the fixed ZVD and EI, and metrics.json has the curves; the scheduled one is the lowest."""
    from codegen.shaper.schedule import schedule_vibration

    folder, status, _, err = kind_reports["gantry_crane"]
    assert status == 0, err
    metrics = _strict((folder / "metrics.json").read_text())
    names = [f["name"] for figs in metrics["figures"].values() for f in figs]
    assert "shaper_schedule.png" in names
    sv = metrics["shaper"]["schedule_vibration"]
    assert sv["parameter"] == "L" and sv["points"] == [0.4, 0.5, 0.6, 0.7, 0.8]
    want = schedule_vibration(kind_designs["gantry_crane"]).to_dict()
    _same(sv, want, "schedule_vibration")
    worst = {k: c["worst_vibration"] for k, c in sv["curves"].items()}
    assert set(worst) == {"scheduled", "fixed zvd", "ei"}
    assert worst["scheduled"] < min(worst["fixed zvd"], worst["ei"])
    for name in KINDS[1:]:
        assert "schedule_vibration" not in _strict((kind_reports[name][0] / "metrics.json").read_text())["shaper"]


@pytest.mark.slow
@pytest.mark.parametrize("name", KINDS)
def test_kind_report_has_no_pendulum_words(name, kind_reports, kind_designs):
    folder, status, _, err = kind_reports[name]
    assert status == 0, err
    d = kind_designs[name]
    text = _page_text(folder)
    metrics_text = (folder / "metrics.json").read_text()
    captions = " ".join(f["caption"] for figs in json.loads(metrics_text)["figures"].values() for f in figs)
    for word in _forbidden(d):
        for where, body in (("index.html", text), ("metrics.json", metrics_text), ("captions", captions)):
            hit = re.search(word, body)
            assert hit is None, f"{where}: {word!r} in ...{body[max(0, hit.start() - 80):hit.end() + 40]}..."


@pytest.mark.slow
def test_pendulum_report_is_unchanged(tmp_path):
    """The pendulum's metrics.json (what is not measured) and its figures, against the report made before plant
    kinds reached the report (``tests/report/data/pendulum_report_100.json``)."""
    import matplotlib

    golden = json.loads(GOLDEN.read_text())
    o = golden["options"]
    folder = tmp_path / "out"
    status, stdout, err = _run_report(folder, "--design", "builtin:pendulum", "--samples", str(o["samples"]),
                                      "--seed", str(o["seed"]), "--verify-duration", str(o["verify_duration_s"]),
                                      "--target", o["target"])
    assert status == 0, err
    assert "peak force" in stdout and " N -> " in stdout
    m = _strict((folder / "metrics.json").read_text())
    want = golden["metrics"]
    for key in want:
        if key == "firmware":
            got = {k: m["firmware"][k] for k in want["firmware"]}
        else:
            got = m[key]
        _same(got, want[key], key)
    assert set(m) == {"report", "checks", "plant", "qft", "shaper", "closed_loop", "uncertain_payload", "firmware",
                      "differences_from_paper", "paper_reported", "figures", "timing_s"}
    if matplotlib.__version__ == golden["matplotlib"]:
        pngs = sorted((folder / "figures").glob("*.png"))
        got_figs = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in pngs}
        assert got_figs == golden["figure_sha256"]
