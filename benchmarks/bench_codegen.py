"""Cost of a control step of the generated C on the host, every target, against the paper's
dense shift-register shaper.

Run:  python benchmarks/bench_codegen.py [--steps 1000000] [--json]

Timed inside C by :func:`codegen.proof.bench.host_step_cost` on the inputs of a
recorded closed-loop run (operator trace, shaped), best of five, all in one process:
the figures are ratios measured in the same run. Rows: float32, float64, q31 and q15,
for the design's shaper at the control period and at the paper's 10 ms, in the
cascade and the sparse structure. RAM is the state struct (from the manifest,
static-asserted in the C); ``const`` and ``text`` are measured on the target's host
objects (``size -A``, alignment padding included) for the design as it is.
Prints a table, or JSON with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from dataclasses import replace
from pathlib import Path

from codegen.design import load_design
from codegen.emit.render import TARGETS, generate, render_context
from codegen.proof.bench import host_step_cost

CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math")


def object_sizes(design, target: str) -> dict:
    """text / rodata / data bytes of the target's generated and runtime objects on the host."""
    ctx = render_context(design, target)
    out = {"text": 0, "rodata": 0, "data": 0}
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in generate(design, target).items():
            (Path(tmp) / name).write_bytes(data)
        for c in ctx["c_files"]:
            obj = Path(tmp) / (c + ".o")
            subprocess.run(["gcc", *CFLAGS, "-c", c, "-o", str(obj)], cwd=tmp, check=True)
            listing = subprocess.run(["size", "-A", str(obj)], capture_output=True, text=True, check=True).stdout
            for line in listing.splitlines():
                parts = line.split()
                if len(parts) >= 2 and parts[1].isdigit():
                    for key in out:
                        if parts[0] == f".{key}" or parts[0].startswith(f".{key}."):
                            out[key] += int(parts[1])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    base = load_design()
    rows = []
    for period in (base.sampling.control_period_s, 0.01):
        for structure in ("cascade", "sparse"):
            shaper = replace(base.shaper, period_s=period, structure=structure,
                             decimation=int(round(period / base.sampling.control_period_s)))
            design = replace(base, shaper=shaper)
            for target in TARGETS:
                row = host_step_cost(design, target, args.steps)
                if period == base.shaper.period_s and structure == base.shaper.structure:
                    row["host_object_bytes"] = object_sizes(design, target)
                rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print("| target | structure | shaper period | taps | generated ns/step | dense ns/step | dense / generated "
          "| RAM B (state) | const B (manifest) | dense RAM B |")
    print("|" + "|".join("---" for _ in range(10)) + "|")
    for r in rows:
        print(f"| {r['target']} | {r['shaper_structure']} | {r['shaper_period_s'] * 1e3:g} ms | {r['shaper_taps']} | "
              f"{r['generated_ns_per_step']:.1f} | {r['dense_ns_per_step']:.1f} | {r['dense_over_generated']:.1f} | "
              f"{r['generated_state_bytes']} | {r['generated_const_table_bytes']} | {r['dense_ram_bytes']} |")
    print()
    for r in rows:
        if "host_object_bytes" in r:
            o = r["host_object_bytes"]
            print(f"{r['target']}: host objects text {o['text']} B, rodata {o['rodata']} B, data {o['data']} B")


if __name__ == "__main__":
    main()
