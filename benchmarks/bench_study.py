"""The cost of a robustness study against its number of runs, and the executors side by side (issue 17).

Run:  python benchmarks/bench_study.py [--json] [--largest N] [--no-dask]

On the paper's pendulum (the design's shaper only, so one closed loop per sample), on 2 local
processes:

* 1,000 plants x 30 s at 1 kHz: the figure of the issue (the batched float64 reference, what the
  report's Monte Carlo runs), the loop over periods in C (``firmware_sim/batch_loop.c``), against the
  same 1,000 plants through the Python loop that preceded it (one kernel call per period, numpy
  controller: ``simulate_batch(loop="python")``) on the same 2 processes in the same run, and whether
  their metrics are equal bit for bit;
* 10^2, 10^3, 10^4 and 10^5 (``--largest``) samples x 3 s: the wall time, the cost per run and that
  cost over the 10^3 case's in the same run (a study that grows linearly keeps it near 1);
* 10^4 samples x 3 s on a 2-worker Dask LocalCluster against the same on local processes, in the same
  run (the cluster's start-up included), and whether the rows are the same.

Times in s; ``ns_per_plant_step`` is the wall time over runs x control steps.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from codegen.design import load_design
from codegen.studies import run_study


def _run(design, n: int, duration_s: float, scheduler: str = "processes") -> tuple[dict, np.ndarray]:
    t0 = time.perf_counter()
    r = run_study(design, n, shapers=("design",), seed=1, workers=2, duration_s=duration_s, scheduler=scheduler)
    wall = time.perf_counter() - t0
    steps = int(round(duration_s / design.sampling.control_period_s))
    return {"samples": n, "duration_s": duration_s, "scheduler": scheduler, "wall_s": round(wall, 3),
            "chunk_runs": r.chunk_runs, "s_per_run": wall / n,
            "ns_per_plant_step": round(wall / (n * steps) * 1e9, 1)}, r.metrics


def _baseline(design, metrics_c: np.ndarray, duration_s: float) -> dict:
    """The study's 1,000 points through the Python loop (the batch before batch_loop.c), on 2 processes."""
    from codegen.studies.sampling import plan_points
    from firmware_sim.batch import simulate_batch
    from firmware_sim.scenarios import make_scenario

    model = design.plant_model
    plan = plan_points(model.study_axes(), None, metrics_c.shape[0], 1)
    params = [model.study_point(plan.point(i)) for i in range(plan.runs)]
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=duration_s,
                       amplitude_m=design.simulation.amplitude)
    t0 = time.perf_counter()
    r = simulate_batch(design, params, sc, shaper=True, workers=2, loop="python")
    wall = time.perf_counter() - t0
    m = np.column_stack([r.settling_time_s, r.overshoot_pct, r.max_abs_u, r.rms_vibration_accel])
    return {"wall_s": round(wall, 3), "same_metrics": bool(np.array_equal(m, metrics_c, equal_nan=True))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--largest", type=int, default=100_000, help="largest sample count of the growth series")
    ap.add_argument("--no-dask", action="store_true", help="leave out the LocalCluster comparison")
    args = ap.parse_args()
    d = load_design()
    throughput, m_c = _run(d, 1000, 30.0)
    base = _baseline(d, m_c[0], 30.0)       # the one case: the design's shaper
    throughput["python_loop_wall_s"] = base["wall_s"]
    throughput["python_over_c"] = round(base["wall_s"] / throughput["wall_s"], 2)
    throughput["same_metrics_as_python_loop"] = base["same_metrics"]
    rows = {"throughput": throughput, "growth": []}
    n = 100
    while n <= args.largest:
        rows["growth"].append(_run(d, n, 3.0)[0])
        n *= 10
    base = next((g for g in rows["growth"] if g["samples"] == 1000), rows["growth"][0])
    for g in rows["growth"]:
        g["cost_per_run_vs_1000"] = round(g["s_per_run"] / base["s_per_run"], 2)
    if not args.no_dask:
        local, m_local = _run(d, 10_000, 3.0)
        dask, m_dask = _run(d, 10_000, 3.0, scheduler="local")
        rows["dask"] = {"processes": local, "local_cluster": dask,
                        "cluster_over_processes": round(dask["wall_s"] / local["wall_s"], 2),
                        "same_rows": bool(np.array_equal(m_local, m_dask, equal_nan=True))}
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    t = rows["throughput"]
    print(f"1,000 plants x 30 s at 1 kHz: {t['wall_s']:.2f} s ({t['ns_per_plant_step']} ns per plant step); the "
          f"Python loop {t['python_loop_wall_s']:.2f} s ({t['python_over_c']}x), same metrics: "
          f"{t['same_metrics_as_python_loop']}")
    for g in rows["growth"]:
        print(f"{g['samples']:>7,} x 3 s: {g['wall_s']:8.2f} s, {g['s_per_run'] * 1e3:.2f} ms per run "
              f"({g['cost_per_run_vs_1000']}x the 1,000-sample cost per run)")
    if "dask" in rows:
        x = rows["dask"]
        print(f"10,000 x 3 s: processes {x['processes']['wall_s']:.2f} s, LocalCluster "
              f"{x['local_cluster']['wall_s']:.2f} s ({x['cluster_over_processes']}x), same rows: {x['same_rows']}")


if __name__ == "__main__":
    main()
