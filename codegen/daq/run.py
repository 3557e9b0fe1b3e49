"""``codegen daq run``: the generated real-time loop for a scenario, timed and proved.

sim backend: the loop drives the nonlinear plant in this process (:mod:`codegen.daq.sim`); the
verdict has the loop's timing, the replay of its record through the Python reference
(``mismatches``) and the comparison of the closed loop with ``codegen simulate``'s run of the
same scenario with the Python reference (codes, commands and plant states step by step, and the
metrics). comedi backend: the loop on a DAQ card, the scenario's reference from a file; the
record is replayed the same way (there is no model run to compare with: the plant is real).
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from codegen.daq.build import build_daq
from codegen.daq.emit import daq_folder
from codegen.daq.record import check_layout, read_record
from codegen.daq.replay import replay_record
from codegen.design import Design
from codegen.errors import VerdictError

__all__ = ["run_daq", "BACKENDS"]

BACKENDS = ("sim", "comedi")


def _delay(record, period_s: float) -> dict:
    """Each period's command was written ``end_ns - deadline_ns`` after its deadline (the wake-up latency, the
    driver's read, the step and its write): a pure delay of the loop, a phase of d * w at w rad/s."""
    d_us = (record.periods["end_ns"] - record.periods["deadline_ns"]) * 1e-3
    if d_us.size == 0:
        return {"p50_us": None, "p99_us": None, "worst_us": None, "worst_fraction_of_period": None,
                "phase_lag_deg_per_rad_s": None}
    worst = float(d_us.max())
    return {"p50_us": float(np.percentile(d_us, 50)), "p99_us": float(np.percentile(d_us, 99)), "worst_us": worst,
            "worst_fraction_of_period": worst * 1e-6 / period_s, "phase_lag_deg_per_rad_s": math.degrees(worst * 1e-6)}


SCALAR_METRICS = ("settling_time_s", "overshoot_pct", "max_abs_u", "rms_vibration_accel")


def jitter_effect(design: Design, target: str, sc, shaper: bool, record, *, by_deadline: bool = False) -> dict | None:
    """The model's closed loop with every command acting when the run wrote it (its recorded delay after the
    deadline, at a tenth of a period's resolution) against the same loop with no delay: what the measured
    timing does to the metrics (both taken on every plant step of the fine integration).

    ``by_deadline``: the periods are the run's deadlines (a real plant, which time moves on whatever the loop
    does; the run went its whole ``--periods``): a missed deadline, where the loop ran no step, is a command a
    whole period late. Otherwise (the sim backend, whose plant advances one period per step) the periods are
    the steps, and None when the record does not cover the scenario (a stopped run).
    """
    from codegen.reference import reference_for
    from firmware_sim.harness import simulate

    p = record.periods
    T_ns = record.period_ns
    n = sc.n_steps
    late_ns = (p["end_ns"] - p["deadline_ns"]).astype(float)
    if by_deadline:
        index = p["deadline_ns"] // T_ns
        if p.size == 0 or index[-1] >= n:
            return None
        delays_ns = np.full(n, float(T_ns))          # a missed deadline: its command a period late
        delays_ns[index] = late_ns
        missed = int(n - p.size)
    else:
        if p.size != n:
            return None
        delays_ns, missed = late_ns, 0
    delays = delays_ns * 1e-9
    late = simulate(design, reference_for(design, target), sc, shaper=shaper, input_delays_s=delays)
    prompt = simulate(design, reference_for(design, target), sc, shaper=shaper, input_delays_s=np.zeros(n))

    def pick(m: dict) -> dict:
        return {k: (None if m.get(k) is None else float(m[k])) for k in SCALAR_METRICS}

    a, b = pick(late.metrics), pick(prompt.metrics)
    diff = {k: (None if a[k] is None or b[k] is None else a[k] - b[k]) for k in SCALAR_METRICS}
    return {"with_measured_delays": a, "without_delay": b, "difference": diff, "missed_periods": missed,
            "resolution_s": sc.period_s / 10, "model": "the design's nonlinear plant and the Python reference"}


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
               notes=run.notes, delay=_delay(run.record, design.sampling.control_period_s),
               interrupted=run.interrupted)
    if run.result is None:
        out["closed_loop"] = None
        out["jitter_effect"] = None
        out["stop_code"] = run.stopped_code
        return out
    ref = simulate(design, reference_for(design, target), sc, shaper=shaper)
    cmp = compare_runs(sc.name, run.result, ref, target)
    out["closed_loop"] = {"identical_to_simulate": cmp.identical, "steps": cmp.steps,
                          "code_mismatches": cmp.code_mismatches, "state_mismatches": cmp.state_mismatches,
                          "metrics": dict(run.result.metrics), "simulate_metrics": dict(ref.metrics),
                          "metrics_equal": run.result.metrics == ref.metrics}
    out["jitter_effect"] = jitter_effect(design, target, sc, shaper, run.record)
    return out


def _comedi(design: Design, target: str, files, ctx, sc, shaper: bool, *, priority=None, cpu=None, load_ns=0,
            device: str | None = None) -> dict:
    from codegen.daq.sim import loop_options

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
        args += loop_options(priority, cpu, load_ns)
        out_text, notes, interrupted = _run_loop(args, sc.n_steps * sc.period_s + 30.0)
        out = json.loads(out_text.strip().splitlines()[-1])
        record = read_record(rec_path)
    rep = replay_record(design, target, record)
    out.update(mismatches=rep.mismatches, replayed=rep.periods, first_mismatch=rep.first_mismatch, notes=notes,
               delay=_delay(record, design.sampling.control_period_s), closed_loop=None, interrupted=interrupted,
               jitter_effect=(jitter_effect(design, target, sc, shaper, record, by_deadline=True)
                              if out.get("stopped_by") == "periods" else None))
    return out


def _run_loop(args: list[str], wall_s: float) -> tuple[str, list[str], bool]:
    """Run the loop program; on Ctrl-C (or SIGTERM as KeyboardInterrupt) or past ``wall_s`` seconds, stop it as
    its own signal handler expects (SIGTERM: it writes the actuator's zero code and prints its summary), and only
    if it does not end within 10 s more, kill it. (stdout, stderr lines, interrupted)."""
    from codegen.daq.sim import loop_failed

    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    interrupted = timed_out = False
    try:
        try:
            out, err = proc.communicate(timeout=wall_s)
        except subprocess.TimeoutExpired:
            timed_out = True
            proc.send_signal(signal.SIGTERM)
            out, err = proc.communicate(timeout=10.0)
        except KeyboardInterrupt:
            interrupted = True
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
            out, err = proc.communicate(timeout=10.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise VerdictError("the loop did not stop within 10 s of SIGTERM and was killed: the actuator's zero "
                           "code may not have been written") from None
    if timed_out:
        stopped = json.loads(out.strip().splitlines()[-1]).get("stopped_by") if out.strip() else None
        zero = "it wrote the actuator's zero code" if stopped == "signal" else "it printed no summary"
        raise VerdictError(f"the loop ran past its {wall_s:g} s and was stopped with SIGTERM ({zero})")
    notes = [line for line in err.splitlines() if line.strip()]
    loop_failed(proc.returncode, out, notes)
    return out, notes, interrupted


def run_daq(design: Design, *, backend: str = "sim", target: str = "float64", scenario: str = "square",
            duration_s: float | None = None, amplitude: float | None = None, shaper: bool | None = None,
            priority: int | None = None, cpu: int | None = None, load_ns: int = 0,
            signal_after_s: float | None = None, device: str | None = None) -> dict:
    """Build the design's DAQ loop for ``target`` and run ``scenario`` on ``backend``; the verdict as a dict.

    Arguments are checked by :func:`codegen.api.daq_run`, which wraps this.
    """
    files, ctx = daq_folder(design, target)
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
