"""``codegen verify``: compile the generated C and prove it equal to the reference in closed loop.

On the host (default) the C is built with cffi and run in the closed loop beside the
Python reference. With ``--on qemu`` the controller inputs of the same closed-loop runs
are recorded, replayed on the emulated Cortex-M part of the target (bare-metal image,
arm-none-eabi-gcc) and on its host twin, and every output record is compared with the
reference's.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from codegen.errors import DesignError, Problem, ToolchainError
from codegen.numeric_targets import TARGETS

HELP = "build the generated C and compare it bit for bit with the Python reference in closed loop (host or qemu)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", choices=TARGETS, required=True, help="numeric target")
    p.add_argument("--duration", type=float, default=60.0, metavar="S", help="length of each run in s (default 60)")
    p.add_argument("--on", choices=("host", "qemu"), default="host",
                   help="host: cffi build in the closed loop; qemu: the emulated Cortex-M part of the target")
    p.add_argument("--opt", choices=("-O2", "-Os"), action="append", default=None,
                   help="qemu: optimization level(s) of the image (default: both)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _check(args, design) -> None:
    problems = []
    if not (math.isfinite(args.duration) and 0 < args.duration <= 3600):
        problems.append(Problem("--duration", args.duration, "a number > 0 and <= 3600 (s)"))
    if design.plant is None or design.controller is None:
        problems.append(Problem("plant", Problem.MISSING, "a [plant] and a [controller] table (verify needs a plant)"))
    if problems:
        raise DesignError(problems)


def _host(args, design, out) -> int:
    from codegen.controllers import c_controller_factory, make_controller
    from codegen.verify.equivalence import run_equivalence

    make_c = c_controller_factory(design, args.target)

    def progress(cmp):
        if not args.json:
            verdict = "identical" if cmp.identical else f"{cmp.code_mismatches} code / {cmp.force_mismatches} force " \
                                                        f"mismatches from step {cmp.first_mismatch}"
            print(f"  {cmp.name:36s} {cmp.steps:7d} steps  {verdict}")

    if not args.json:
        print(f"{design.name} {args.target}: generated C against the Python reference, closed loop, "
              f"{args.duration:g} s per run")
    results = run_equivalence(design, lambda: make_controller(design, target=args.target), make_c, args.target,
                              args.duration, progress)
    steps = sum(r.steps for r in results)
    mismatches = sum(r.code_mismatches + r.force_mismatches + r.state_mismatches for r in results)
    if args.json:
        out({"target": args.target, "on": "host", "steps_compared": steps, "mismatches": mismatches,
             "identical": mismatches == 0, "runs": [r.to_dict() for r in results]})
    else:
        print(f"steps compared: {steps}, mismatches: {mismatches}")
    return 0 if mismatches == 0 else 1


def _qemu(args, design, out) -> int:
    from codegen import targets
    from codegen.targets.controller import TARGET_MACHINES, record_trace, replay_reference, run_on_target

    ok, why = targets.toolchain_available()
    if not ok:
        raise ToolchainError(why)
    opts = args.opt or ["-O2", "-Os"]
    trace = record_trace(design, args.target, args.duration)
    expected = replay_reference(design, trace)
    if not args.json:
        print(f"{design.name} {args.target}: {len(trace.runs)} closed-loop runs of {args.duration:g} s recorded, "
              f"{trace.steps} steps; replayed on the emulated target and on its host twin")
    runs = []
    with tempfile.TemporaryDirectory(prefix="codegen-qemu-") as tmp:
        for machine in TARGET_MACHINES[args.target]:
            for opt in opts:
                r = run_on_target(design, args.target, machine, opt, trace, expected, Path(tmp) / f"{machine}{opt}")
                runs.append(r)
                if not args.json:
                    print(f"  {machine:4s} {opt}: {r.steps} steps, {r.mismatches_vs_reference} mismatches against the "
                          f"reference, {r.mismatches_vs_host} against the host build")
    mismatches = sum(r.mismatches_vs_reference + r.mismatches_vs_host for r in runs)
    if args.json:
        out({"target": args.target, "on": "qemu", "steps_compared": sum(r.steps for r in runs),
             "mismatches": mismatches, "identical": mismatches == 0, "runs": [r.to_dict() for r in runs]})
    else:
        print(f"steps compared: {sum(r.steps for r in runs)}, mismatches: {mismatches}")
    return 0 if mismatches == 0 else 1


def run(args, out) -> int:
    from codegen.design import load_design

    design = load_design(args.design)
    _check(args, design)
    return _qemu(args, design, out) if args.on == "qemu" else _host(args, design, out)
