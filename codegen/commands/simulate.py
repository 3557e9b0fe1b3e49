"""``codegen simulate``: the closed loop on the nonlinear plant, with metrics."""

from __future__ import annotations

import argparse
import math
import os

from codegen.errors import DesignError, Problem

HELP = "run the closed loop on the nonlinear plant and print settling time, overshoot, force, acceleration"

TARGETS = ("float64", "float32", "q31", "q15")
CONTROLLERS = ("reference", "c")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", choices=("step", "square", "operator"), default="step",
                   help="reference trajectory (default: step)")
    p.add_argument("--amplitude", type=float, default=None, metavar="M",
                   help="step height / square amplitude / operator scale in m (default: the design's, 0.3)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="run length in s (default: the design's, 30)")
    p.add_argument("--shaper", choices=("on", "off"), default="off", help="shape the reference (default: off)")
    p.add_argument("--controller", choices=CONTROLLERS, default="reference",
                   help="controller implementation: the Python reference, or the generated C compiled with cffi")
    p.add_argument("--target", choices=TARGETS, default="float64",
                   help="numeric target of the controller (default: float64)")
    p.add_argument("--variant", choices=("paper", "relative"), default=None,
                   help="plant model variant (default: the design's)")
    p.add_argument("--json", action="store_true", help="print one JSON object of metrics")
    p.add_argument("--plot", metavar="FILE.png", default=None, help="write a PNG of payload position, reference and force")


def _check_args(args, design) -> None:
    """Option values against the design: the amplitude inside the reference range, the run within the step budget."""
    from codegen.design.physics import MAX_SIMULATION_STEPS

    problems = []
    ref = design.limits.reference_range_m
    reach = max(-ref[0], ref[1])
    if args.amplitude is not None and not (math.isfinite(args.amplitude) and 0 < args.amplitude <= reach):
        problems.append(Problem("--amplitude", args.amplitude,
                                f"a number > 0 and <= {reach:g} (m, inside limits.reference_range_m)"))
    period = design.sampling.control_period_s
    longest = MAX_SIMULATION_STEPS * period
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= longest):
        problems.append(Problem("--duration", args.duration,
                                f"a number > 0 and <= {longest:g} (s: at most {MAX_SIMULATION_STEPS} control periods "
                                f"of {period:g} s)"))
    if args.plot is not None and not args.plot.lower().endswith(".png"):
        problems.append(Problem("--plot", args.plot, "a file name ending in .png"))
    if design.plant is None or design.controller is None:
        problems.append(Problem("plant", Problem.MISSING, "a [plant] and a [controller] table (simulate needs a plant)"))
    if args.shaper == "on" and design.shaper is None:
        problems.append(Problem("shaper", Problem.MISSING, "a [shaper] table in the design (needed by --shaper on)"))
    if problems:
        raise DesignError(problems)


def _check_plot_path(path: str) -> None:
    """A ``--plot`` that cannot be written is refused before the simulation runs."""
    from codegen.fsfaults import fs_problem

    try:
        try:
            os.lstat(path)      # a name too long is refused here, not after the simulation
        except FileNotFoundError:
            pass
        if os.path.lexists(path) and not os.path.isfile(path):
            raise DesignError(fs_problem(path, "not a regular file", "a PNG file path (given by --plot)"))
        probe = os.path.dirname(os.path.abspath(path))
        while not os.path.lexists(probe):
            probe = os.path.dirname(probe)
        if not os.path.isdir(probe):
            raise DesignError(fs_problem(path, "a path under a file", f"a path under folders only ({probe} is a "
                                                                      f"file) (given by --plot)"))
        if not os.access(probe, os.W_OK | os.X_OK):
            raise DesignError(fs_problem(path, "a path in a folder that is not writable",
                                         "a path in a writable folder (given by --plot)"))
    except OSError as exc:
        raise DesignError(fs_problem(path, exc, "a PNG file path codegen can write (given by --plot)")) from None


def run(args, out) -> int:
    from codegen.controllers import make_controller
    from codegen.design import load_design
    from firmware_sim.harness import simulate
    from firmware_sim.scenarios import make_scenario

    design = load_design(args.design)
    _check_args(args, design)
    if args.plot is not None:
        _check_plot_path(args.plot)
    sim = design.simulation
    scenario = make_scenario(args.scenario, period_s=design.sampling.control_period_s,
                             duration_s=args.duration or sim.duration_s, amplitude_m=args.amplitude or sim.amplitude_m,
                             square_period_s=sim.square_period_s)
    controller = make_controller(design, kind=args.controller, target=args.target)
    result = simulate(design, controller, scenario, shaper=args.shaper == "on", variant=args.variant)
    summary = result.summary()
    summary["controller"] = args.controller
    summary["target"] = args.target
    if args.plot:
        result.plot(args.plot, title=f"{design.name}: {args.scenario}, shaper {args.shaper}, {args.controller} {args.target}")
    if args.json:
        out(summary)
    else:
        st = summary["settling_time_s"]
        print(f"{design.name}: {args.scenario} {scenario.duration_s:g} s, shaper {args.shaper}, "
              f"{args.controller} {args.target}, variant {summary['variant']}")
        print(f"  3 % settling time   {'not settled' if st is None else f'{st:.3f} s'}")
        print(f"  overshoot           {summary['overshoot_pct']:.2f} %")
        print(f"  max |u|             {summary['max_abs_u']:.4f} N")
        print(f"  RMS payload accel   {summary['rms_payload_accel']:.4f} m/s^2")
    return 0
