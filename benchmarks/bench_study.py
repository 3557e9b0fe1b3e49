"""The cost of a robustness study against its number of runs, and the executors side by side (issue 17).

Run:  python benchmarks/bench_study.py [--json] [--largest N] [--no-dask]

On the paper's pendulum (the design's shaper only, so one closed loop per sample), on 2 local
processes:

* 1,000 plants x 30 s at 1 kHz: the figure of the issue (the batched float64 reference, what the
  report's Monte Carlo runs);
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--largest", type=int, default=100_000, help="largest sample count of the growth series")
    ap.add_argument("--no-dask", action="store_true", help="leave out the LocalCluster comparison")
    args = ap.parse_args()
    d = load_design()
    rows = {"throughput": _run(d, 1000, 30.0)[0], "growth": []}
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
    print(f"1,000 plants x 30 s at 1 kHz: {t['wall_s']:.2f} s ({t['ns_per_plant_step']} ns per plant step)")
    for g in rows["growth"]:
        print(f"{g['samples']:>7,} x 3 s: {g['wall_s']:8.2f} s, {g['s_per_run'] * 1e3:.2f} ms per run "
              f"({g['cost_per_run_vs_1000']}x the 1,000-sample cost per run)")
    if "dask" in rows:
        x = rows["dask"]
        print(f"10,000 x 3 s: processes {x['processes']['wall_s']:.2f} s, LocalCluster "
              f"{x['local_cluster']['wall_s']:.2f} s ({x['cluster_over_processes']}x), same rows: {x['same_rows']}")


if __name__ == "__main__":
    main()
