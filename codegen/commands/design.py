"""``codegen design``: the design report (plant, QFT, modes, shaper)."""

from __future__ import annotations

import argparse
import os

from codegen.errors import DesignError, Problem

HELP = "report on a design: linearized plant, QFT checks, closed-loop modes, shaper"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object (keys documented in README.md)")
    p.add_argument("--loop-shape", choices=("file", "auto"), default="file",
                   help="QFT: check G and F from the design file (default), or synthesize them (auto)")
    p.add_argument("--plot", metavar="DIR", default=None,
                   help="QFT: write the Nichols charts, closed-loop checks and time responses (PNG) into DIR")


def _check_qft_options(args, design) -> None:
    """Option errors before anything is computed or written (exit 2, nothing written)."""
    problems = []
    if args.loop_shape == "auto" and design.qft is None:
        problems.append(Problem("--loop-shape", "auto", "a design file with a [qft] table"))
    if args.plot is not None:
        if design.qft is None:
            problems.append(Problem("--plot", args.plot, "a design file with a [qft] table"))
        elif os.path.exists(args.plot) and not os.path.isdir(args.plot):
            problems.append(Problem("--plot", args.plot, "a directory (created if missing)"))
    if problems:
        raise DesignError(problems)


def run(args, out) -> int:
    from codegen.design import load_design
    from codegen.review import design_report, format_text

    design = load_design(args.design)
    _check_qft_options(args, design)
    report = design_report(design, loop_shape=args.loop_shape, plot_dir=args.plot)
    if args.json:
        out(report)
    else:
        print(format_text(report))
    return 0
