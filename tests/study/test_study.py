"""Studies: the same rows whichever executor runs them and however they are chunked, the report's Monte
Carlo figures for the same seed, a table written once and resumed after an interruption."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import sympy

from codegen.design import load_design
from codegen.errors import DesignError, VerdictError
from codegen.report.montecarlo import run_monte_carlo
from codegen.studies import run_study
from codegen.studies import study as study_module
from codegen.studies.runs import METRICS
from codegen.studies.store import PROVENANCE_PREFIX
from test_sampling import PLANT_DESIGNS

DURATION_S = 2.0


@pytest.fixture(scope="module")
def designs():
    return {n: load_design(f"builtin:{n}") for n in PLANT_DESIGNS}


@pytest.mark.parametrize("name", PLANT_DESIGNS)
def test_every_row_is_the_single_closed_loop_at_its_point(designs, name):
    """Each row is one scalar closed loop of the float64 reference (itself the generated C bit for bit) at the
    row's point, the batched rows and the one-loop-per-point rows alike: settling, overshoot and peak input
    to the bit. The RMS to 1e-14: the batch sums the squares step by step as it runs, the scalar run takes
    numpy's pairwise mean of the recorded trajectory (the same squares, added in another order)."""
    from codegen.proof.controllers import make_controller
    from firmware_sim.harness import simulate
    from firmware_sim.scenarios import make_scenario

    d = designs[name]
    r = run_study(d, 5, seed=5, workers=2, duration_s=DURATION_S)
    sc = make_scenario("step", period_s=d.sampling.control_period_s, duration_s=DURATION_S,
                       amplitude_m=d.simulation.amplitude)
    for c, shaped in enumerate((False, True)):
        for i in (0, 4):
            params = d.plant_model.study_point(r.plan.point(i))
            m = simulate(d, make_controller(d, kind="reference", target="float64"), sc, shaper=shaped,
                         params=params).metrics
            want = [np.nan if m[k] is None else m[k] for k in METRICS]
            assert np.array_equal(r.metrics[c, i, :3], want[:3], equal_nan=True), (name, shaped, i)
            assert r.metrics[c, i, 3] == pytest.approx(want[3], rel=1e-14, abs=0), (name, shaped, i)


def test_the_report_monte_carlo_is_a_study(designs):
    """The report's Monte Carlo runs on the study's machinery: its figures are the study's rows."""
    d = designs["gantry_crane"]
    mc = run_monte_carlo(d, 6, seed=5, duration_s=DURATION_S, workers=1, stream=None)
    r = run_study(d, 6, seed=5, workers=2, duration_s=DURATION_S, chunk_runs=4)
    for c, case in enumerate(("unshaped", "shaped")):
        for j, key in enumerate(mc.metrics[case]):
            assert np.array_equal(r.metrics[c, :, j], mc.metrics[case][key], equal_nan=True), (case, key)


@pytest.mark.parametrize("name", ["gantry_crane", "dc_motor_speed"])   # batched, and one C loop per point
def test_rows_do_not_depend_on_chunking_or_processes(designs, name):
    d = designs[name]
    one = run_study(d, 7, seed=2, workers=1, duration_s=DURATION_S, chunk_runs=7)
    many = run_study(d, 7, seed=2, workers=2, duration_s=DURATION_S, chunk_runs=2)
    assert one.chunk_runs == 7 and many.chunk_runs == 2
    assert np.array_equal(one.metrics, many.metrics, equal_nan=True)
    assert np.isfinite(one.metrics[:, :, 1:]).all()


@pytest.mark.parametrize("name", ["gantry_crane", "flexible_joint", "dc_motor_speed"])
def test_a_plant_model_pickles_to_the_same_expressions(designs, name):
    """A Dask worker receives the model pickled: its equations must come back as written, not re-evaluated
    (the simulator compiled from them would round differently)."""
    m = designs[name].plant_model
    a, b = m.symbolic(), pickle.loads(pickle.dumps(m)).symbolic()
    assert [sympy.srepr(e) for e in a.derivatives + a.outputs] == [sympy.srepr(e) for e in b.derivatives + b.outputs]


def test_shaper_types_are_cases(designs):
    d = designs["gantry_crane"]
    r = run_study(d, 3, shapers=("zv", "ei", "none"), workers=1, duration_s=5.0)
    assert r.cases == ("zv", "ei", "none")
    s = r.summary()["cases"]
    # Any shaper lowers the residual vibration of this lightly damped crane below the unshaped step's.
    for t in ("zv", "ei"):
        assert s[t]["rms_vibration_accel"]["max"] < s["none"]["rms_vibration_accel"]["min"]


def test_bad_cases_and_options_are_reported_together(designs):
    with pytest.raises(DesignError) as e:
        run_study(designs["gantry_crane"], 3, params={"zz": "uniform"}, shapers=("zz",), workers=0,
                  scheduler="udp://x")
    assert sorted(p.path for p in e.value.problems) == ["params", "scheduler", "shapers", "workers"]
    with pytest.raises(DesignError, match="a \\[plant\\] and a \\[controller\\]"):
        run_study(load_design("builtin:qft_example"), 3)


def _table(path):
    return path.read_bytes()


def test_table_is_written_whole_and_reproducible(designs, tmp_path):
    d = designs["gantry_crane"]
    out = tmp_path / "s.csv"
    r = run_study(d, 5, seed=1, workers=1, duration_s=DURATION_S, chunk_runs=2, out=out)
    text = out.read_text().splitlines()
    assert text[0].startswith(PROVENANCE_PREFIX) and d.sha256 in text[0]
    assert text[1] == "run,shaper,mp_kg,L_m,settling_time_s,overshoot_pct,peak_force_n,rms_payload_accel"
    assert len(text) == 2 + 2 * 5
    assert not (tmp_path / "s.csv.parts").exists()
    first = _table(out)
    run_study(d, 5, seed=1, workers=2, duration_s=DURATION_S, chunk_runs=3, out=out)   # our own table: rewritten
    assert _table(out) == first
    # Values read back to the same bits.
    row = text[2].split(",")
    assert float(row[2]) == r.plan.values[0, 0] and float(row[-1]) == r.metrics[0, 0, 3]


def test_parquet_holds_the_same_rows(designs, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    d = designs["gantry_crane"]
    run_study(d, 4, seed=1, workers=1, duration_s=DURATION_S, out=tmp_path / "s.csv", chunk_runs=4)
    run_study(d, 4, seed=1, workers=1, duration_s=DURATION_S, out=tmp_path / "s.parquet", chunk_runs=4)
    t = pq.read_table(tmp_path / "s.parquet")
    rows = (tmp_path / "s.csv").read_text().splitlines()[2:]
    assert t.num_rows == len(rows)
    assert t.column("rms_payload_accel").to_pylist() == [float(r.split(",")[-1]) for r in rows]
    assert b"codegen_study" in t.schema.metadata


def test_foreign_files_are_never_overwritten(designs, tmp_path):
    d = designs["gantry_crane"]
    out = tmp_path / "mine.csv"
    out.write_text("a,b\n1,2\n")
    with pytest.raises(DesignError, match="did not write"):
        run_study(d, 2, workers=1, duration_s=DURATION_S, out=out, chunk_runs=2)
    assert out.read_text() == "a,b\n1,2\n"
    (tmp_path / "t.csv.parts").mkdir()
    (tmp_path / "t.csv.parts" / "notes.txt").write_text("keep")
    with pytest.raises(DesignError, match="did not write"):
        run_study(d, 2, workers=1, duration_s=DURATION_S, out=tmp_path / "t.csv", chunk_runs=2)
    assert (tmp_path / "t.csv.parts" / "notes.txt").read_text() == "keep"
    with pytest.raises(DesignError, match="ending in .csv or .parquet"):
        run_study(d, 2, workers=1, duration_s=DURATION_S, out=tmp_path / "t.txt", chunk_runs=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.csv", "t.csv.parts"]


def test_an_interrupted_study_resumes_from_its_finished_chunks(designs, tmp_path, monkeypatch):
    d = designs["gantry_crane"]
    whole = tmp_path / "whole.csv"
    run_study(d, 9, seed=4, workers=1, duration_s=DURATION_S, chunk_runs=2, out=whole)
    out = tmp_path / "cut.csv"
    calls = []
    real = study_module.run_chunk

    def dies_on_the_fourth(context, case, values):
        calls.append(len(values))
        if len(calls) == 4:
            raise MemoryError("worker lost")
        return real(context, case, values)

    monkeypatch.setattr(study_module, "run_chunk", dies_on_the_fourth)
    with pytest.raises(VerdictError, match="study stopped after 3 of 10 tasks .*MemoryError.* kept in"):
        run_study(d, 9, seed=4, workers=1, duration_s=DURATION_S, chunk_runs=2, out=out)
    assert not out.exists()
    assert len(list((tmp_path / "cut.csv.parts").glob("*.npy"))) == 3
    with pytest.raises(DesignError, match="differs in seed"):
        run_study(d, 9, seed=5, workers=1, duration_s=DURATION_S, chunk_runs=2, out=out, resume=True)
    calls.clear()
    monkeypatch.setattr(study_module, "run_chunk", lambda c, k, v: calls.append(len(v)) or real(c, k, v))
    r = run_study(d, 9, seed=4, workers=1, duration_s=DURATION_S, out=out, resume=True)
    assert r.resumed_chunks == 3 and r.chunk_runs == 2 and len(calls) == 10 - 3
    assert out.read_bytes() == whole.read_bytes()
    assert not (tmp_path / "cut.csv.parts").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["gantry_crane", "dc_motor_speed"])
def test_a_dask_local_cluster_gives_the_same_rows(designs, name, tmp_path):
    pytest.importorskip("dask.distributed")
    d = designs[name]
    local = run_study(d, 6, seed=9, workers=2, duration_s=DURATION_S, chunk_runs=2, out=tmp_path / "a.csv")
    dask = run_study(d, 6, seed=9, workers=2, duration_s=DURATION_S, chunk_runs=2, scheduler="local",
                     out=tmp_path / "b.csv")
    assert dask.executor.startswith("Dask LocalCluster of 2")
    assert np.array_equal(local.metrics, dask.metrics, equal_nan=True)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def _dies_on_the_last_chunk(context, case, values):
    """A task function whose worker process dies (no exception, no cleanup) on the study's last chunk."""
    import os

    from codegen.studies.runs import run_chunk

    if case == 1 and len(values) == 1:
        os._exit(3)
    return run_chunk(context, case, values)


def test_a_worker_that_dies_loses_no_finished_rows(designs, tmp_path, monkeypatch):
    d = designs["gantry_crane"]
    out = tmp_path / "s.csv"
    monkeypatch.setattr(study_module, "run_chunk", _dies_on_the_last_chunk)
    # 7 runs in chunks of 3: 3 + 3 + 1 per case; the last chunk of the shaped case kills its process.
    with pytest.raises(VerdictError, match="BrokenProcessPool.*kept in"):
        run_study(d, 7, seed=4, workers=2, duration_s=DURATION_S, chunk_runs=3, out=out)
    kept = sorted(p.name for p in (tmp_path / "s.csv.parts").glob("*.npy"))
    assert "00-000000000.npy" in kept and "01-000000006.npy" not in kept
    monkeypatch.undo()
    r = run_study(d, 7, seed=4, workers=2, duration_s=DURATION_S, out=out, resume=True)
    assert r.resumed_chunks == len(kept) and out.exists()
    fresh = run_study(d, 7, seed=4, workers=1, duration_s=DURATION_S, chunk_runs=7)
    assert np.array_equal(r.metrics, fresh.metrics, equal_nan=True)


def test_nothing_is_touched_that_the_tool_did_not_write(designs, tmp_path):
    d = designs["gantry_crane"]
    decoy = tmp_path / ".s.csv.tmp"          # a user's file where a fixed temporary name would have gone
    decoy.write_text("mine")
    run_study(d, 2, workers=1, duration_s=DURATION_S, chunk_runs=2, out=tmp_path / "s.csv")
    assert decoy.read_text() == "mine"
    parts = tmp_path / "u.csv.parts"         # a folder with a manifest-like file that is not a study's
    parts.mkdir()
    (parts / "manifest.json").write_text("{}")
    (parts / "important.txt").write_text("keep")
    with pytest.raises(DesignError, match="did not write"):
        run_study(d, 2, workers=1, duration_s=DURATION_S, chunk_runs=2, out=tmp_path / "u.csv", resume=True)
    assert sorted(p.name for p in parts.iterdir()) == ["important.txt", "manifest.json"]
    for bad in ("", ".", "/", "x/.csv"):
        with pytest.raises(DesignError, match="ending in .csv or .parquet"):
            run_study(d, 2, workers=1, duration_s=DURATION_S, out=bad)


def test_an_unfinished_study_is_resumed_or_refused_never_dropped(designs, tmp_path, monkeypatch):
    d = designs["gantry_crane"]
    out = tmp_path / "s.csv"
    real = study_module.run_chunk
    calls = []

    def dies_on_the_second(context, case, values):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(context, case, values)

    monkeypatch.setattr(study_module, "run_chunk", dies_on_the_second)
    with pytest.raises(VerdictError, match=r"study stopped after 1 of 4 tasks \(interrupted\).*kept in"):
        run_study(d, 4, seed=2, workers=1, duration_s=DURATION_S, chunk_runs=2, out=out)
    monkeypatch.undo()
    kept = sorted(p.name for p in (tmp_path / "s.csv.parts").iterdir())
    with pytest.raises(DesignError, match="holds no unfinished study .it does: add resume"):
        run_study(d, 4, seed=2, workers=1, duration_s=DURATION_S, chunk_runs=2, out=out)
    with pytest.raises(DesignError, match="2 .the chunk size of the study being resumed"):
        run_study(d, 4, seed=2, workers=1, duration_s=DURATION_S, chunk_runs=3, out=out, resume=True)
    assert sorted(p.name for p in (tmp_path / "s.csv.parts").iterdir()) == kept
    r = run_study(d, 4, seed=2, workers=1, duration_s=DURATION_S, out=out, resume=True)
    assert r.resumed_chunks == 1 and out.exists()


def test_a_study_killed_before_its_chunk_size_was_known_leaves_nothing(designs, tmp_path, monkeypatch):
    """Interrupted while measuring its chunk size, a study has written nothing: --resume starts it afresh."""
    d = designs["gantry_crane"]
    out = tmp_path / "s.csv"

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(study_module, "_calibrate", interrupted)
    with pytest.raises(VerdictError, match=r"study stopped before its first task \(interrupted\); nothing was kept"):
        run_study(d, 3, seed=2, workers=1, duration_s=DURATION_S, out=out)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    r = run_study(d, 3, seed=2, workers=1, duration_s=DURATION_S, out=out, resume=True)
    assert r.resumed_chunks == 0 and out.read_text().startswith("# codegen study 0.")


@pytest.mark.slow
def test_two_studies_on_one_scheduler_keep_their_own_rows(tmp_path):
    """Two users send studies to one Dask scheduler at once: each gets its own rows (task keys unique per run)."""
    import subprocess
    import sys

    distributed = pytest.importorskip("dask.distributed")
    base = ["study", "--design", "builtin:dc_motor_speed", "--samples", "6", "--duration", str(DURATION_S),
            "--chunk-runs", "1", "--workers", "1"]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        procs = [subprocess.Popen([sys.executable, "-m", "codegen", *base, "--seed", str(s), "--scheduler",
                                   cl.scheduler_address, "--out", str(tmp_path / f"remote{s}.csv")],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for s in (1, 2)]
        errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    for s in (1, 2):
        local = subprocess.run([sys.executable, "-m", "codegen", *base, "--seed", str(s), "--out",
                                str(tmp_path / f"local{s}.csv")], capture_output=True, timeout=300)
        assert local.returncode == 0
        assert (tmp_path / f"remote{s}.csv").read_bytes() == (tmp_path / f"local{s}.csv").read_bytes()
