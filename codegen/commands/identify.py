"""``codegen identify``: the vibration modes of a recorded trace."""

from __future__ import annotations

import argparse

WRITE_MIN_ENERGY = 0.05
"""Modes carrying less of the vibration than this (-) are reported, not written into the design (nor designed
for in the calibration graph's shaped prediction)."""
HELP = ("identify the lightly damped modes (wn, zeta, their spread, their share of the vibration) from a recorded "
        "trace of the excitation and measured outputs (CSV)")


OPTION_FIELDS = {"trace": "--trace", "time": "--time", "input": "--input", "outputs": "--output",
                 "max_frequency_rad_s": "--max-frequency", "memory_s": "--memory"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--trace", required=True, metavar="TRACE.csv",
                   help="the record: a header row naming the columns (a unit may follow in brackets), then one row "
                        "per sample, uniformly sampled")
    p.add_argument("--time", default=None, metavar="COL", help="time column in s (default: the first)")
    p.add_argument("--input", default=None, metavar="COL",
                   help="the excitation: the command or reference column (default: the second)")
    p.add_argument("--output", action="append", default=None, metavar="COL",
                   help="a measured output column, repeatable (default: every other column)")
    p.add_argument("--max-frequency", type=float, default=None, metavar="RAD_S",
                   help="highest frequency of interest in rad/s (default: twice the design's highest shaper mode)")
    p.add_argument("--memory", type=float, default=None, metavar="S",
                   help="impulse response fitted, in s (default: four decay times of the design's slowest mode)")
    p.add_argument("--write", action="store_true",
                   help="put the modes carrying at least 5 %% of the vibration into the design file (--design) as "
                        "mode_source = \"identified\" with the trace's SHA-256; the rest of the file is kept")
    p.add_argument("--plot", metavar="FILE.png", default=None,
                   help="write the calibration graph: each output's measured spectrum, the fitted model's and the "
                        "predicted spectrum under a shaper designed from the identified modes")
    p.add_argument("--json", action="store_true", help='print {"modes": [...], "fit": {...}}')


def run(args, out) -> int:
    from codegen import api

    design = api.load_design(args.design)
    if args.plot is not None:
        from codegen.commands.simulate import check_plot_path

        check_plot_path(args.plot)
    trace = api.load_trace(args.trace, time=args.time, input=args.input, outputs=args.output)
    result = api.identify(design, trace, max_frequency_rad_s=args.max_frequency, memory_s=args.memory)
    if args.write:
        written = api.write_identified_modes(args.design, result, min_energy=WRITE_MIN_ENERGY)
    if args.plot is not None:
        from codegen.report.calibration import plot_calibration

        plot_calibration(design, trace, result, args.plot, min_energy=WRITE_MIN_ENERGY)
    if args.json:
        out(result.to_dict())
        return 0
    f = result.fit
    print(f"{f['record_s']:.4g} s of {f['input']} -> {', '.join(f['outputs'])}: ERA on {f['markov_parameters']} "
          f"Markov parameters ({f['memory_s']:.3g} s at {f['sample_period_s']:.4g} s), orders "
          f"{f['orders'][0]}-{f['orders'][-1]}")
    if not result.modes:
        print("no lightly damped mode is stable across the model orders")
    for m in result.modes:
        print(f"  wn {m.wn_rad_s:.4f} rad/s (+-{m.wn_std:.2g}), zeta {m.zeta:.4f} (+-{m.zeta_std:.2g}), "
              f"{100 * m.energy:.1f} % of the vibration")
    print(f"the modes carry {100 * f['modes_share_of_response']:.1f} % of the response")
    if args.write:
        n = sum(1 for m in result.modes if m.energy >= WRITE_MIN_ENERGY)
        print(f"wrote {n} mode{'s' if n != 1 else ''} into {written} (mode_source = \"identified\")")
    return 0
