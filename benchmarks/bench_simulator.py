"""Simulator speed: real-time factor of one closed-loop run, and a 1,000-plant batch.

Run:  python benchmarks/bench_simulator.py [--plants 1000] [--workers 2]

Prints one JSON object. Figures are ratios measured in this run (the machine
is shared and noisy): simulated seconds per wall second for one plant with
the float64 Python reference controller in the loop, and the wall time of a
batch of plants with scattered payload mass, split over ``--workers`` processes,
beside the same batch on one process (the baseline of the ratio).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from codegen.proof.controllers import make_controller
from codegen.design import load_design
from firmware_sim.batch import simulate_batch
from firmware_sim.harness import simulate
from firmware_sim.scenarios import make_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--plants", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    design = load_design()
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=30.0, amplitude_m=0.3)
    simulate(design, make_controller(design), make_scenario("step", period_s=1e-3, duration_s=0.1, amplitude_m=0.3))
    single = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        simulate(design, make_controller(design), sc)
        single.append(time.perf_counter() - t0)
    best = min(single)
    rng = np.random.default_rng(0)
    lo, hi = design.plant.payload.mass_range_kg
    params = [design.plant.parameters.with_payload(m, scale_inertia=True) for m in rng.uniform(lo, hi, args.plants)]
    t0 = time.perf_counter()
    simulate_batch(design, params, sc, workers=args.workers)
    batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_batch(design, params, sc, workers=1)
    one_proc = time.perf_counter() - t0
    print(json.dumps({
        "single_run_30s_wall_s": round(best, 4),
        "single_run_realtime_factor": round(30.0 / best, 1),
        "batch_plants": args.plants,
        "batch_workers": args.workers,
        "batch_30s_wall_s": round(batch, 3),
        "batch_one_process_wall_s": round(one_proc, 3),
        "batch_speedup_vs_one_process": round(one_proc / batch, 2),
        "batch_ns_per_plant_step": round(batch / (args.plants * sc.n_steps) * 1e9, 1),
    }, indent=2))


if __name__ == "__main__":
    main()
