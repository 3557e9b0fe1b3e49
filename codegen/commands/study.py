"""``codegen study``: Monte Carlo and design sweeps over the design's uncertain quantities."""

from __future__ import annotations

import argparse
import sys

from codegen.errors import DesignError, Problem

HELP = ("run many sampled plants in closed loop for each shaper case, locally or on a Dask cluster, and write one "
        "row per run (CSV or Parquet) with a summary")

OPTION_FIELDS = {"params": "--param", "shapers": "--shaper", "duration_s": "--duration", "out": "--out",
                 "chunk_runs": "--chunk-runs", "resume": "--resume"}

METRIC_LABELS = (("settling_time_s", "3 % settling (s)"), ("overshoot_pct", "overshoot (%)"),
                 ("max_abs_u", "peak |input|"), ("rms_vibration_accel", "RMS vibration accel"))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--samples", type=int, required=True, metavar="N",
                   help="random draws (at every grid point when an axis is a grid)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=DIST",
                   help="distribution of one uncertain quantity: uniform (default, over its declared range), "
                        "uniform(a,b), normal(mean,std) (truncated to the range), grid(k) or a number; repeatable")
    p.add_argument("--shaper", action="append", default=None, metavar="T",
                   help="shaper case: none, design (the design's shaper) or a shaper type (zv, zvd, ei, ...); "
                        "repeatable (default: none and design)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    p.add_argument("--scheduler", default="processes", metavar="WHERE",
                   help="processes (local, the default), local (a Dask LocalCluster) or tcp://HOST:PORT "
                        "(a running Dask scheduler)")
    p.add_argument("--workers", type=int, default=2, help="local processes or LocalCluster workers (default 2)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="length of each run in s (default: the design's); each run is a step of the design's "
                        "amplitude")
    p.add_argument("--chunk-runs", type=int, default=None, metavar="K",
                   help="runs per task (default: measured here for about 1 s per task)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write one row per run to FILE (.csv or .parquet); finished chunks are kept in "
                        "FILE.parts/ until the table is whole")
    p.add_argument("--resume", action="store_true",
                   help="keep the finished chunks of an interrupted run of the same study at --out")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def _params(items: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    problems = []
    for item in items:
        name, eq, dist = item.partition("=")
        name = name.strip()
        if not eq or not name or not dist.strip():
            problems.append(Problem("params", item, "NAME=DISTRIBUTION (for example mp=uniform)", argument=True))
        elif name in out:
            problems.append(Problem("params", item, f"one distribution per quantity ({name} is given twice)",
                                    argument=True))
        else:
            out[name] = dist.strip()
    if problems:
        raise DesignError(problems)
    return out


def _fmt(stats: dict) -> str:
    if not stats.get("count"):
        return "not settled"
    text = f"{stats['median']:.4g} [{stats['p05']:.4g}, {stats['p95']:.4g}]"
    return text + (f" ({stats['not_settled']} not settled)" if stats.get("not_settled") else "")


def run(args, out) -> int:
    from codegen import api
    from codegen.commands.signals import sigterm_as_interrupt

    design = api.load_design(args.design)
    # SIGTERM stops a study as Ctrl-C does: the finished chunks kept, one line, exit 1
    with sigterm_as_interrupt():
        result = api.study(design, args.samples, params=_params(args.param),
                           shapers=args.shaper or ("none", "design"), seed=args.seed, scheduler=args.scheduler,
                           workers=args.workers, duration_s=args.duration, out=args.out, resume=args.resume,
                           chunk_runs=args.chunk_runs, progress=sys.stderr)
    summary = result.summary()
    summary["executor"] = result.executor
    summary["chunk_runs"] = result.chunk_runs
    summary["resumed_chunks"] = result.resumed_chunks
    summary["columns"] = result.columns
    if args.out is not None:
        summary["out"] = args.out
    if args.json:
        out(summary)
        return 0
    print(f"{design.name}: {summary['runs']:,} runs per shaper case on {result.executor} "
          f"({result.chunk_runs} runs per task, {result.wall_s:.1f} s"
          + (f"; {result.resumed_chunks} tasks kept from the interrupted run" if result.resumed_chunks else "") + ")")
    for name, d in summary["axes"].items():
        unit = d["unit"] if d["unit"] not in ("-", "1") else ""
        print(f"  {name}: {d['distribution']} {unit}".rstrip())
    print("median [5 %, 95 %] per shaper case:")
    for case, per in summary["cases"].items():
        cells = "; ".join(f"{label} {_fmt(per[key])}" for key, label in METRIC_LABELS)
        print(f"  {case}: {cells}")
    if args.out is not None:
        print(f"wrote {args.out}")
    return 0
