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
from codegen.studies.store import PROVENANCE_PREFIX
from test_sampling import PLANT_DESIGNS

DURATION_S = 2.0


@pytest.fixture(scope="module")
def designs():
    return {n: load_design(f"builtin:{n}") for n in PLANT_DESIGNS}


@pytest.mark.parametrize("name", PLANT_DESIGNS)
def test_the_report_monte_carlo_figures_for_the_same_seed(designs, name):
    d = designs[name]
    r = run_study(d, 6, seed=5, workers=2, duration_s=DURATION_S)
    mc = run_monte_carlo(d, 6, seed=5, duration_s=DURATION_S, workers=1, stream=None)
    assert r.cases == ("none", "design")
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
