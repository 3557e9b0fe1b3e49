"""QFT bounds and synthesis against the number of plants of the template (issue 18, item 7).

Run:  python benchmarks/bench_qft_many.py [--json] [--skip-whole]

The QFT toolbox's Example 2 specs on plants with 4 and 5 uncertain parameters at 3, 4 and 5 template
points (81 to 3,125 plants; ``tests/qft/data/four_parameters.toml``, ``five_parameters.toml``).
Per case: the wall time of the Nichols bounds (``compute_bounds``) and of the synthesis of G and F
(``synthesize``: search, dense check of every plant of the check grid, prefilter), the high-frequency
gain of G and whether every spec is met. A template of more than ``MAX_OUTER_POINTS`` plants
constrains through its outer boundary; the baseline, measured in the same run, is the same engine
with the reduction switched off on the 256-plant case (4 parameters, 4 points), so the speed-up is a
ratio of two runs on the same machine at the same moment (``--skip-whole`` leaves it out: about a
minute). Times in s.
"""

from __future__ import annotations

import argparse
import importlib
import json
import time
from pathlib import Path

from codegen.design import load_design
from codegen.qft import synthesize
from codegen.qft.bounds import compute_bounds

DATA = Path(__file__).resolve().parents[1] / "tests" / "qft" / "data"
CASES = [("four_parameters", 3), ("four_parameters", 4), ("four_parameters", 5),
         ("five_parameters", 3), ("five_parameters", 4), ("five_parameters", 5)]


def _problem(name: str, points: int):
    problem = load_design(str(DATA / f"{name}.toml"), resolve=False).qft
    return problem.with_options(template_points=points)


def _run(problem) -> dict:
    t0 = time.perf_counter()
    compute_bounds(problem)
    t1 = time.perf_counter()
    result = synthesize(problem)
    t2 = time.perf_counter()
    return {"plants": len(problem.plant_grid()), "check_plants": len(problem.check_grid()),
            "bounds_s": t1 - t0, "synthesis_s": t2 - t1, "high_frequency_gain_db": result.high_frequency_gain_db,
            "meets_all": result.meets_all}


def _whole(problem) -> dict:
    """The same run with every plant of the template constraining (the engine before the reduction)."""
    templates = importlib.import_module("codegen.qft.templates")
    saved = templates.MAX_OUTER_POINTS
    try:
        templates.MAX_OUTER_POINTS = 10 ** 9
        return _run(problem)
    finally:
        templates.MAX_OUTER_POINTS = saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--skip-whole", action="store_true", help="leave out the unreduced baseline")
    args = ap.parse_args()
    rows = []
    for name, points in CASES:
        rows.append({"design": name, "points": points, **_run(_problem(name, points))})
    baseline = None
    if not args.skip_whole:
        baseline = {"design": "four_parameters", "points": 4, **_whole(_problem("four_parameters", 4))}
        reduced = next(r for r in rows if r["design"] == "four_parameters" and r["points"] == 4)
        baseline["speedup"] = (baseline["bounds_s"] + baseline["synthesis_s"]) / (
            reduced["bounds_s"] + reduced["synthesis_s"])
    if args.json:
        print(json.dumps({"cases": rows, "whole_template_baseline": baseline}, indent=2))
        return
    print("| design | points | plants | check plants | bounds s | synthesis s | G high-frequency gain dB | meets all |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['design']} | {r['points']} | {r['plants']} | {r['check_plants']} | {r['bounds_s']:.2f} | "
              f"{r['synthesis_s']:.1f} | {r['high_frequency_gain_db']:.3f} | {r['meets_all']} |")
    if baseline is not None:
        print(f"\nwhole template (no reduction), four_parameters at 4 points ({baseline['plants']} plants): bounds "
              f"{baseline['bounds_s']:.2f} s, synthesis {baseline['synthesis_s']:.1f} s, G "
              f"{baseline['high_frequency_gain_db']:.3f} dB, meets all {baseline['meets_all']}; "
              f"{baseline['speedup']:.1f}x the reduced run's time")


if __name__ == "__main__":
    main()
