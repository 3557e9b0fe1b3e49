"""``codegen daq run``: the generated real-time loop of the Linux DAQ target, timed and proved.

Builds the design's DAQ folder (what ``codegen build --daq linux`` writes) in the build cache,
runs the scenario in real time on the backend and prints the loop's timing, the replay of its
record through the Python reference (``mismatches``) and, on the sim backend, the comparison of
the closed loop with ``codegen simulate``'s. SIGINT or SIGTERM stops the loop: it writes the
actuator's zero code, the timing so far is printed, and the command exits 1 saying so.
"""

from __future__ import annotations

import argparse

from codegen.numeric import FLOAT_TARGET_NAMES

HELP = ("run the design's real-time loop (the Linux DAQ target) for a scenario: timing per period, the record "
        "replayed through the Python reference, the closed loop against codegen simulate")

OPTION_FIELDS = {"backend": "--backend", "target": "--target", "scenario": "--scenario", "duration_s": "--duration",
                 "amplitude": "--amplitude", "priority": "--priority", "cpu": "--cpu", "load_ns": "--load-ns",
                 "device": "--device"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", choices=("run",), help="run: the loop for a scenario")
    p.add_argument("--backend", choices=("sim", "comedi"), default="sim",
                   help="sim: the nonlinear plant in another process through shared memory (default); comedi: a "
                        "DAQ card ([daq.comedi] in the design)")
    p.add_argument("--target", choices=FLOAT_TARGET_NAMES, default="float64", help="numeric target (default "
                                                                                       "float64)")
    p.add_argument("--scenario", choices=("step", "square", "operator"), default="square",
                   help="the reference (default square)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="seconds of real time (default: the design's [simulation] duration_s)")
    p.add_argument("--amplitude", type=float, default=None, metavar="A",
                   help="reference amplitude in the measured unit (default: the design's)")
    p.add_argument("--shaper", choices=("on", "off"), default=None,
                   help="shape the reference (default: on when the design has a shaper)")
    p.add_argument("--priority", type=int, default=None, metavar="P",
                   help="SCHED_FIFO priority 1..99, 0 for the default scheduler (default: [daq] priority)")
    p.add_argument("--cpu", type=int, default=None, metavar="N", help="pin the loop to CPU N (default: [daq] cpu)")
    p.add_argument("--load-ns", type=int, default=0, metavar="NS",
                   help="busy time added to every period (a period the machine cannot hold; default 0)")
    p.add_argument("--device", default=None, metavar="PATH", help="comedi: the device file (default: the design's)")
    p.add_argument("--json", action="store_true", help="print the verdict as one JSON object")


def _stats(d: dict) -> str:
    return f"min {d['min']:.1f}, p50 {d['p50']:.1f}, p99 {d['p99']:.1f}, max {d['max']:.1f}"


def _dict_line(d: dict | None, fmt: str) -> str:
    return ", ".join(f"{k} {'-' if v is None else format(v, fmt)}" for k, v in (d or {}).items())


def run(args, out) -> int:
    from codegen import api
    from codegen.commands.signals import sigterm_as_interrupt
    from codegen.errors import VerdictError

    design = api.load_design(args.design)
    shaper = None if args.shaper is None else args.shaper == "on"
    try:
        with sigterm_as_interrupt():         # SIGTERM stops the run as Ctrl-C does
            r = api.daq_run(design, backend=args.backend, target=args.target, scenario=args.scenario,
                            duration_s=args.duration, amplitude=args.amplitude, shaper=shaper,
                            priority=args.priority, cpu=args.cpu, load_ns=args.load_ns, device=args.device)
    except KeyboardInterrupt:       # before the loop ran (building it, checking it); once it runs, it reports
        raise VerdictError("daq run: interrupted before the loop started") from None
    if args.json:
        out(r)
    else:
        print(f"{design.name} {args.target} on {r['backend']}: {r['periods']} periods of {r['period_ns'] / 1e3:g} us "
              f"({r['scenario']}, shaper {'on' if r['shaper'] else 'off'}), {r['scheduler']}"
              + (f" {r['priority']}" if r['priority'] else "") + (", memory locked" if r['memory_locked'] else "")
              + f", stopped by {r['stopped_by']}")
        print(f"  deadline misses   {r['deadline_misses']}")
        print(f"  latency (us)      {_stats(r['latency_us'])}")
        print(f"  compute (us)      {_stats(r['compute_us'])}")
        print(f"  I/O (us)          {_stats(r['io_us'])}")
        print(f"  encoder jumps     {r['encoder_jumps']}")
        print(f"  replay mismatches {r['mismatches']} of {r['replayed']} periods")
        cl = r.get("closed_loop")
        if cl is not None:
            print(f"  closed loop       {'identical to' if cl['identical_to_simulate'] else 'DIFFERENT from'} "
                  f"codegen simulate --scenario {r['scenario']} --shaper {'on' if r['shaper'] else 'off'} "
                  f"({cl['steps']} steps)")
        je = r.get("jitter_effect")
        if je is not None:
            print(f"  measured delays on the model: {_dict_line(je['difference'], '+.4g')} (with minus without)")
        for note in r.get("notes", []):
            print(f"  note: {note}")
    if r.get("interrupted") or r["stopped_by"] == "signal":
        zero = " and wrote the actuator's zero code" if r["stopped_by"] == "signal" else ""
        raise VerdictError(f"daq run: stopped by a signal after {r['periods']} periods; the loop printed its "
                           f"timing{zero}")
    bad = r["mismatches"] != 0 or (r.get("closed_loop") is not None and not r["closed_loop"]["identical_to_simulate"])
    return 1 if bad else 0
