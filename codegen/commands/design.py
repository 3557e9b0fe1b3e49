"""``codegen design``: the design report (plant, QFT, modes, shaper)."""

from __future__ import annotations

import argparse
import sys


HELP = "report on a design: linearized plant, QFT checks, closed-loop modes, shaper"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object (keys documented in README.md)")
    p.add_argument("--loop-shape", choices=("file", "auto"), default="file",
                   help="QFT: check G and F from the design file (default), or synthesize them (auto)")
    p.add_argument("--plot", metavar="DIR", default=None,
                   help="QFT: write the Nichols charts, closed-loop checks and time responses (PNG) into DIR")


# design_report()'s arguments as the command line spells them
OPTION_FIELDS = {"plot_dir": "--plot"}


def run(args, out) -> int:
    from codegen import api
    from codegen.review import format_text

    design = api.load_design(args.design)
    report = api.design_report(design, loop_shape=args.loop_shape, plot_dir=args.plot)
    if args.json:
        out(report)
    else:
        print(format_text(report))
    # A synthesis that misses a spec is a failed verdict (exit 1), its best design in the report above.
    verdict = ((report.get("qft") or {}).get("synthesis") or {}).get("verdict")
    if verdict:
        print(f"codegen design: {verdict}", file=sys.stderr)
        return 1
    return 0
