"""Modes from measurements (issue 15, items 1-3): simulated experiments that look like real ones give back the
linearized model's modes; the paper's published modes come back from a plant that has them; bad traces are
one line."""

from __future__ import annotations

import numpy as np
import pytest

from codegen import api
from codegen.design import load_design
from codegen.shaper import design_shaper
from codegen.sysid import identify_modes, trace_from_arrays
from experiments import record

WN_TOLERANCE = 0.01       # the issue's: wn within 1 %
ZETA_TOLERANCE = 0.15     # zeta within 15 %
MIN_ENERGY = 0.05         # for every mode carrying at least 5 % of the response


@pytest.fixture(scope="module")
def pendulum():
    d = load_design()
    return d, [(m.wn, m.zeta) for m in design_shaper(d).modes]   # the linearized closed loop's modes


def _check(modes, true):
    """Every identified mode of at least MIN_ENERGY matches a true mode, and every true mode is found."""
    assert modes, "no mode identified"
    for wn, zeta in true:
        best = min(modes, key=lambda m: abs(m.wn_rad_s - wn))
        assert abs(best.wn_rad_s / wn - 1) <= WN_TOLERANCE, (wn, best)
        assert abs(best.zeta / zeta - 1) <= ZETA_TOLERANCE, (zeta, best)
    for m in modes:
        if m.energy >= MIN_ENERGY:
            assert any(abs(m.wn_rad_s / wn - 1) <= WN_TOLERANCE for wn, _ in true), m
        assert m.wn_std > 0 and m.zeta_std > 0


@pytest.mark.parametrize("scenario", ["step", "square", "operator", "chirp"])
@pytest.mark.parametrize("sensors", [("accelerometer",), ("encoder",), ("accelerometer", "encoder")])
def test_the_pendulum_modes_come_back_from_its_closed_loop(pendulum, scenario, sensors):
    """The nonlinear pendulum in closed loop with its own controller, recorded at the control rate through an
    accelerometer at 30 dB SNR and/or the slider's quantized encoder."""
    d, true = pendulum
    r = api.identify(d, record(d, scenario, outputs=sensors, snr_db=30.0, seed=1))
    _check(r.modes, true)
    # Shares of the vibration (every lightly damped pair of the fit): they add up to 1 or less, and the model's
    # three modes carry most of it (the rest: well-determined pairs of the prefilter, the controller, noise).
    assert sum(m.energy for m in r.modes) <= 1.0 + 1e-12 and all(m.energy > 0 for m in r.modes)
    matched = {min(r.modes, key=lambda m: abs(m.wn_rad_s - wn)) for wn, _ in true}
    assert sum(m.energy for m in matched) > 0.5


@pytest.mark.parametrize("scenario", ["step", "operator"])
def test_a_slower_daq_gives_the_same_modes(pendulum, scenario):
    d, true = pendulum
    tr = record(d, scenario, outputs=("accelerometer",), snr_db=30.0, seed=3, daq_period_s=0.005)
    assert tr.dt == pytest.approx(0.005)
    _check(api.identify(d, tr).modes, true)


def _lti_trace(modes, u, dt, snr_db, seed):
    """The response of unity-gain second-order modes in series (an accelerometer on its output) to ``u``."""
    import scipy.signal

    num, den = [1.0], [1.0]
    for wn, zeta in modes:
        num = np.polymul(num, [wn * wn])
        den = np.polymul(den, [1.0, 2 * zeta * wn, wn * wn])
    sys = scipy.signal.lti(np.polymul(num, [1.0, 0.0, 0.0]), den)      # s^2 x position: acceleration
    t = np.arange(u.size) * dt
    _, y, _ = scipy.signal.lsim(sys, u, t)
    rng = np.random.default_rng(seed)
    y = y + rng.normal(0.0, np.sqrt(np.mean(y ** 2)) / 10 ** (snr_db / 20), y.size)
    return trace_from_arrays(t, u, y, input_name="reference", output_names=["accelerometer"])


@pytest.mark.parametrize("excitation", ["step", "square"])
def test_the_published_modes_come_back_from_a_plant_that_has_them(excitation):
    """A plant whose modes are the paper's published ones (2.83, 6.82, 17.1 rad/s) returns them."""
    from codegen.report.paper import PUBLISHED_MODES

    dt = 0.001
    n = 60_000
    u = np.zeros(n)
    u[1000:] = 0.3
    if excitation == "square":
        u[21000:41000] = -0.3
    tr = _lti_trace(PUBLISHED_MODES, u, dt, 30.0, seed=5)
    slowest = min(z * w for w, z in PUBLISHED_MODES)
    r = identify_modes(tr, max_frequency_rad_s=2 * 17.1, memory_s=4 / slowest)
    _check(r.modes, PUBLISHED_MODES)


def test_a_shaper_from_identified_modes_settles_as_one_from_the_true_modes(pendulum):
    from codegen.design.relabel import with_shaper
    from codegen.shaper.modes import ShaperMode

    d, true = pendulum
    r = api.identify(d, record(d, "step", outputs=("accelerometer",), snr_db=30.0, seed=2))
    identified = tuple(ShaperMode(m.wn_rad_s, m.zeta, "explicit") for m in r.modes if m.energy >= MIN_ENERGY)
    d_id = with_shaper(d, "identified modes", mode_source="explicit", explicit_modes=identified,
                       types=d.shaper.types if len(d.shaper.types) == 1 else ("zvd",), types_is_list=False)
    settle = [api.simulate(x, "step", shaper=True, duration_s=30.0).metrics["settling_time_s"] for x in (d, d_id)]
    assert abs(settle[1] / settle[0] - 1) <= 0.05, settle


def test_json_shape(tmp_path, pendulum, capsys):
    from codegen.cli import main

    d, _ = pendulum
    tr = record(d, "step", outputs=("accelerometer", "encoder"), seed=0, daq_period_s=0.002)
    path = tmp_path / "trace.csv"
    rows = ["time [s],reference [m],accelerometer [m/s^2],encoder [m]"]
    rows += [",".join(repr(float(v)) for v in (t, u, *y)) for t, u, y in zip(tr.t, tr.u, tr.y)]
    path.write_text("\n".join(rows) + "\n")
    import json

    assert main(["identify", "--trace", str(path), "--output", "accelerometer", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"modes", "fit"} and len(out["modes"]) >= 3
    assert set(out["modes"][0]) == {"wn_rad_s", "zeta", "wn_std", "zeta_std", "energy", "orders_found"}
    import hashlib

    assert out["fit"]["trace_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert out["fit"]["outputs"] == ["accelerometer"] and out["fit"]["input"] == "reference"
    assert main(["identify", "--trace", str(path)]) == 0
    text = capsys.readouterr().out
    assert "accelerometer, encoder" in text and text.count("rad/s (+-") >= 3


def _write(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def _good_rows(n=6000, dt=0.01):
    t = np.arange(n) * dt
    u = (t > 1).astype(float)
    y = np.sin(3 * t) * np.exp(-0.3 * t) * u
    return [(repr(float(a)), repr(float(b)), repr(float(c))) for a, b, c in zip(t, u, y)]


@pytest.mark.parametrize("case,args,start", [
    ("short", [], "--trace: got '2.99 s sampled every 0.01 s', expected a record of at least 18 s"),
    ("flat", [], "trace.u: got 'constant 0.0', expected an excitation that moves"),
    ("nan", [], "trace.y: got 'nan in line 11', expected finite numbers"),
    ("backwards", [], "trace.time: got"),
    ("uneven", [], "trace.time: got 'a step of"),
    ("text", [], "trace.y: got \"'abc' in line 5\", expected a number"),
    ("good", ["--output", "y", "--output", "y"], "--output: got ['y', 'y'], expected each output column once"),
    ("good", ["--max-frequency", "1e-9"], "--trace: got '59.99 s sampled every 0.01 s', expected a record of at "
                                          "least"),
    ("good", ["--memory", "0.5"], "--memory: got 0.5, expected at least"),
    ("good", ["--output", "zz"], "--output: got 'zz', expected a column of the trace (t, u, y)"),
    ("good", ["--input", "t"], "--input: got 't', expected a column other than the time column"),
    ("bom", ["--time", "t"], None),
    ("good", ["--max-frequency", "1000"], "--max-frequency: got 1000.0, expected a frequency > 0 and below the "
                                          "trace's Nyquist frequency 314.159 rad/s"),
    ("missing", [], "PATH: got ENOENT (No such file or directory), expected a readable CSV trace file"),
])
def test_bad_traces_are_one_line_and_exit_2(case, args, start, tmp_path, capsys):
    """One line naming the field and the value, exit 2, nothing written."""
    from codegen.cli import main

    rows = _good_rows()
    if case == "short":
        rows = rows[:300]
    elif case == "flat":
        rows = [(a, "0.0", c) for a, _, c in rows]
    elif case == "nan":
        rows[9] = (rows[9][0], rows[9][1], "nan")
    elif case == "backwards":
        rows[20], rows[21] = rows[21], rows[20]
    elif case == "uneven":
        rows = rows[:50] + rows[51:]
    elif case == "text":
        rows[3] = (rows[3][0], rows[3][1], "abc")
    path = tmp_path / "t.csv"
    if case == "bom":               # a spreadsheet's byte-order mark: the first column is still "t"
        _write(path, "\ufefft,u,y", rows[50:150])
        start = "--trace: got '0.99 s sampled every 0.01 s', expected a record of at least"
    elif case != "missing":
        _write(path, "t,u,y", rows)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["identify", "--trace", str(path), "--max-frequency", "20", *args]) == 2
    out, err = capsys.readouterr()
    lines = err.splitlines()
    start = start.replace("PATH", str(path))
    assert out == "" and len(lines) == 1 and lines[0].startswith("codegen identify: " + start), lines
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("output", ["noise", "gain"])
def test_an_output_the_excitation_does_not_drive_has_no_modes(output):
    """White noise unrelated to the excitation, or a static gain of it: no mode is reported (nothing for
    --write to put into a design)."""
    rng = np.random.default_rng(7)
    n, dt = 30_000, 0.002
    t = np.arange(n) * dt
    u = np.where(t > 1.0, 1.0, 0.0) + np.where(t > 20.0, -2.0, 0.0)
    y = rng.normal(0, 1, n) if output == "noise" else 2.0 * u
    r = identify_modes(trace_from_arrays(t, u, y), max_frequency_rad_s=30.0, memory_s=5.0)
    assert r.modes == []


def test_the_calibration_graph(tmp_path, pendulum, capsys, monkeypatch):
    """``--plot``: the measured spectrum, the fitted model's (which explains the record) and the prediction under
    the shaper designed from the identified modes, which notches every mode it was designed for."""
    from codegen.cli import main
    from codegen.commands.identify import WRITE_MIN_ENERGY
    from codegen.report.calibration import calibration_shaper
    from codegen.sysid.spectrum import calibration_spectra

    d, _ = pendulum
    tr = record(d, "step", outputs=("accelerometer",), seed=3, daq_period_s=0.002)
    r = api.identify(d, tr)
    shaper, types = calibration_shaper(d, r, WRITE_MIN_ENERGY)
    assert shaper is not None and len(types) == sum(m.energy >= WRITE_MIN_ENERGY for m in r.modes)
    sp = calibration_spectra(tr, r, shaper=shaper)
    assert sp.fit_share > 0.99
    for m in r.modes:
        if m.energy >= WRITE_MIN_ENERGY:
            k = int(np.argmin(abs(sp.w_rad_s - m.wn_rad_s)))
            assert sp.shaped[k] < 0.5 * sp.model[k], (m.wn_rad_s, sp.shaped[k], sp.model[k])
            assert 0.5 < sp.model[k] / sp.measured[k] < 2.0
    path = tmp_path / "trace.csv"
    rows = ["time [s],reference [m],accelerometer [m/s^2]"]
    rows += [",".join(repr(float(v)) for v in (t, u, *y)) for t, u, y in zip(tr.t, tr.u, tr.y)]
    path.write_text("\n".join(rows) + "\n")
    pngs = [tmp_path / "a.png", tmp_path / "b.png"]
    for png in pngs:
        assert main(["identify", "--trace", str(path), "--plot", str(png)]) == 0
    assert pngs[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pngs[0].read_bytes() == pngs[1].read_bytes()          # reproducible
    capsys.readouterr()
    monkeypatch.chdir(tmp_path)
    assert main(["identify", "--trace", "trace.csv", "--plot", "graph.svg"]) == 2
    assert capsys.readouterr().err.strip() == ("codegen identify: --plot: got 'graph.svg', expected a file name "
                                               "ending in .png")
    assert not (tmp_path / "graph.svg").exists()


def test_the_time_column_unit_is_read_from_its_header(tmp_path, pendulum, capsys):
    """A trace whose time column says [ms] identifies the same modes as the same trace in s (the times
    are converted); a time column in another unit is one line, exit 2."""
    import json

    from codegen.cli import main

    d, _ = pendulum
    tr = record(d, "step", outputs=("accelerometer",), seed=0, daq_period_s=0.002)
    out = {}
    for unit, scale in (("s", 1.0), ("ms", 1e3), ("us", 1e6)):
        path = tmp_path / f"trace_{unit}.csv"
        rows = [f"time [{unit}],reference [m],accelerometer [m/s^2]"]
        rows += [",".join(repr(float(v)) for v in (t * scale, u, *y)) for t, u, y in zip(tr.t, tr.u, tr.y)]
        path.write_text("\n".join(rows) + "\n")
        assert main(["identify", "--trace", str(path), "--json"]) == 0
        out[unit] = [(m["wn_rad_s"], m["zeta"]) for m in json.loads(capsys.readouterr().out)["modes"]]
    for unit in ("ms", "us"):
        assert len(out[unit]) == len(out["s"]) >= 3
        for (w0, z0), (w1, z1) in zip(out["s"], out[unit]):
            assert abs(w1 / w0 - 1) < 1e-6 and abs(z1 - z0) < 1e-6 * max(z0, 1e-3), (unit, w0, w1, z0, z1)
    path = tmp_path / "trace_m.csv"
    path.write_text((tmp_path / "trace_s.csv").read_text().replace("time [s]", "time [m]", 1))
    assert main(["identify", "--trace", str(path)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == "codegen identify: --time: got 'time [m]', expected a time column in s, ms or us (its header's " \
                   "unit in brackets; none: s)", line
