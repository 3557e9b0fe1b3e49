"""Start-up time of the command line: ``codegen --help``, ``--version`` and every ``codegen COMMAND --help``.

Run:  python benchmarks/bench_cli.py [--repeat 10] [--json]

Each command runs as a subprocess, as a user types it (the ``codegen`` console script
beside this interpreter, else ``python -m codegen``), ``--repeat`` times in turn with
``python -c pass`` (the interpreter's own start-up, the baseline of the ratio), so
every figure is the best wall time of this run and its ratio to that baseline: the
machine is shared and noisy. The target is under 0.5 s; what keeps it there is that
building the parser imports no numerics (``tests/test_cli_imports.py``).
Prints a table, or JSON with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time

from codegen.commands import REGISTRY


def _codegen() -> list[str]:
    """The console script of this environment, or ``python -m codegen`` when it is not installed."""
    script = shutil.which("codegen", path=os.path.dirname(sys.executable))
    return [script] if script else [sys.executable, "-m", "codegen"]


def _wall(argv: list[str]) -> float:
    """Wall time of one run of ``argv``, s."""
    t0 = time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def measure(repeat: int) -> dict:
    """{label: best wall time in s} over ``repeat`` interleaved rounds, the baseline included."""
    cg = _codegen()
    cases = {"python -c pass": [sys.executable, "-c", "pass"],
             "codegen --version": [*cg, "--version"],
             "codegen --help": [*cg, "--help"]}
    cases.update({f"codegen {name} --help": [*cg, name, "--help"] for name in REGISTRY})
    for argv in cases.values():     # warm the file cache
        _wall(argv)
    times: dict[str, list[float]] = {label: [] for label in cases}
    for _ in range(repeat):         # interleaved, so a burst of load on the shared machine hits every case
        for label, argv in cases.items():
            times[label].append(_wall(argv))
    return {label: min(t) for label, t in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    best = measure(args.repeat)
    base = best["python -c pass"]
    rows = {label: {"best_wall_s": round(t, 4), "ratio_to_python": round(t / base, 2)} for label, t in best.items()}
    if args.json:
        print(json.dumps({"repeat": args.repeat, "runs": rows}, indent=2))
        return
    print(f"best of {args.repeat} runs, wall time; ratio to `python -c pass` in this run")
    for label, row in rows.items():
        print(f"  {label:26s} {row['best_wall_s'] * 1e3:7.1f} ms  {row['ratio_to_python']:5.2f}x")


if __name__ == "__main__":
    main()
