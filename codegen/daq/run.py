"""``codegen daq run``: the generated real-time loop for a scenario, timed and proved.

sim backend: the loop drives the nonlinear plant in this process (:mod:`codegen.daq.sim`); the
verdict has the loop's timing, the replay of its record through the Python reference
(``mismatches``) and the comparison of the closed loop with ``codegen simulate``'s run of the
same scenario with the Python reference (codes, commands and plant states step by step, and the
metrics). comedi backend: the loop on a DAQ card, the scenario's reference from a file; the
record is replayed the same way (there is no model run to compare with: the plant is real).
"""

from __future__ import annotations

import math
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from codegen.daq.build import build_daq
from codegen.daq.emit import daq_context, daq_files
from codegen.daq.record import check_layout, read_record
from codegen.daq.replay import replay_record
from codegen.design import Design
from codegen.errors import BuildError, VerdictError

__all__ = ["run_daq", "BACKENDS"]

BACKENDS = ("sim", "comedi")


def _delay(summary: dict, period_s: float) -> dict:
    """What the loop's measured timing would do to a hardware loop (the simulator cannot see it).

    The model applies each command at its sample instant; on hardware it acts after the wake-up
    latency, the driver's read and the step: a pure delay d, a phase lag of d * w at w rad/s.
    """
    worst_us = summary["latency_us"]["max"] + summary["compute_us"]["max"]
    typical_us = summary["latency_us"]["p99"] + summary["compute_us"]["p99"]
    return {"worst_us": worst_us, "p99_us": typical_us, "worst_fraction_of_period": worst_us * 1e-6 / period_s,
            "phase_lag_deg_per_rad_s": math.degrees(worst_us * 1e-6)}


def _scenario(design: Design, name: str, duration_s: float | None, amplitude: float | None):
    from firmware_sim.scenarios import make_scenario

    sim = design.simulation
    return make_scenario(name, period_s=design.sampling.control_period_s, duration_s=duration_s or sim.duration_s,
                         amplitude_m=amplitude or sim.amplitude, square_period_s=sim.square_period_s)


def _sim(design: Design, target: str, files, ctx, sc, shaper: bool, **kw) -> dict:
    from codegen.daq.sim import run_sim
    from codegen.proof.equivalence import compare_runs
    from codegen.reference import reference_for
    from firmware_sim.harness import simulate

    program = build_daq(files, ctx, "sim")
    run = run_sim(design, target, program, sc, shaper=shaper, **kw)
    out = dict(run.summary)
    rep = replay_record(design, target, run.record)
    out.update(mismatches=rep.mismatches, replayed=rep.periods, first_mismatch=rep.first_mismatch,
               notes=run.notes, delay=_delay(run.summary, design.sampling.control_period_s))
    if run.result is None:
        out["closed_loop"] = None
        out["stop_code"] = run.stopped_code
        return out
    ref = simulate(design, reference_for(design, target), sc, shaper=shaper)
    cmp = compare_runs(sc.name, run.result, ref, target)
    out["closed_loop"] = {"identical_to_simulate": cmp.identical, "steps": cmp.steps,
                          "code_mismatches": cmp.code_mismatches, "state_mismatches": cmp.state_mismatches,
                          "metrics": dict(run.result.metrics), "simulate_metrics": dict(ref.metrics),
                          "metrics_equal": run.result.metrics == ref.metrics}
    return out


def _comedi(design: Design, target: str, files, ctx, sc, shaper: bool, *, priority=None, cpu=None, load_ns=0,
            device: str | None = None) -> dict:
    import json

    program = build_daq(files, ctx, "comedi")
    check_layout(program)
    with tempfile.TemporaryDirectory(prefix="codegen-daq-") as tmp:
        ref_path, rec_path = Path(tmp) / "reference.f64", Path(tmp) / "record"
        np.asarray(sc.reference_m, dtype="<f8").tofile(ref_path)
        args = [str(program), "--periods", str(sc.n_steps), "--reference", str(ref_path), "--record", str(rec_path)]
        if not shaper:
            args.append("--no-shaper")
        if device is not None:
            args += ["--device", device]
        if priority is not None:
            args += ["--priority", str(priority)]
        if cpu is not None:
            args += ["--cpu", str(cpu)]
        if load_ns:
            args += ["--load-ns", str(load_ns)]
        timeout = sc.n_steps * sc.period_s + 60.0
        p = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
        notes = [line for line in p.stderr.splitlines() if line.strip()]
        if p.returncode == 2:
            line = notes[-1] if notes else "the loop refused to start"
            raise BuildError(line.removeprefix("daq: "))
        if p.returncode != 0 or not p.stdout.strip():
            raise VerdictError(f"daq: the real-time loop exited with status {p.returncode}"
                               + (f": {notes[-1]}" if notes else ""))
        out = json.loads(p.stdout.strip().splitlines()[-1])
        record = read_record(rec_path)
    rep = replay_record(design, target, record)
    out.update(mismatches=rep.mismatches, replayed=rep.periods, first_mismatch=rep.first_mismatch, notes=notes,
               delay=_delay(out, design.sampling.control_period_s), closed_loop=None)
    return out


def run_daq(design: Design, *, backend: str = "sim", target: str = "float64", scenario: str = "square",
            duration_s: float | None = None, amplitude: float | None = None, shaper: bool | None = None,
            priority: int | None = None, cpu: int | None = None, load_ns: int = 0,
            signal_after_s: float | None = None, device: str | None = None) -> dict:
    """Build the design's DAQ loop for ``target`` and run ``scenario`` on ``backend``; the verdict as a dict.

    Arguments are checked by :func:`codegen.api.daq_run`, which wraps this.
    """
    files = daq_files(design, target, _controller_files(design, target))
    ctx = daq_context(design, target)
    sc = _scenario(design, scenario, duration_s, amplitude)
    shaped = design.shaper is not None if shaper is None else bool(shaper)
    if backend == "sim":
        out = _sim(design, target, files, ctx, sc, shaped, priority=priority, cpu=cpu, load_ns=load_ns,
                   signal_after_s=signal_after_s)
    else:
        out = _comedi(design, target, files, ctx, sc, shaped, priority=priority, cpu=cpu, load_ns=load_ns,
                      device=device)
    out.update(scenario=sc.name, duration_s=sc.n_steps * sc.period_s, shaper=shaped)
    return out


def _controller_files(design: Design, target: str) -> dict[str, bytes]:
    from codegen.emit.render import generate

    return generate(design, target)
