"""The real-time loop on the sim backend (issue 16, items 1-3 and 5): every shipped design with a
plant runs its generated loop in real time against the nonlinear plant in another process; the
record replays through the Python reference with no mismatch and the closed loop is the one
``codegen simulate`` runs, step by step."""

from __future__ import annotations

import json

import numpy as np
import pytest

import codegen
from codegen.cli import main
from codegen.daq.record import STATUS_LATE
from helpers import need, shipped_with_plant

DESIGNS = shipped_with_plant()


@pytest.fixture(autouse=True)
def _tools():
    need("make", "cc")


def _sane(stats: dict) -> None:
    assert 0 <= stats["min"] <= stats["p50"] <= stats["p99"] <= stats["max"]


@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("target", ["float32", "float64"])
def test_every_shipped_design_runs_in_real_time_and_is_proved(name, target):
    design = codegen.load_design(f"builtin:{name}")
    r = codegen.daq_run(design, target=target, duration_s=0.8)
    n = int(round(0.8 / design.sampling.control_period_s))
    assert r["periods"] == n and r["replayed"] == n and r["recorded"] == n
    assert r["mismatches"] == 0, r["first_mismatch"]
    cl = r["closed_loop"]
    assert cl["identical_to_simulate"] and cl["steps"] == n
    assert cl["code_mismatches"] == 0 and cl["state_mismatches"] == 0
    assert cl["metrics_equal"] and cl["metrics"] == cl["simulate_metrics"]
    assert r["stopped_by"] == "simulator"
    assert r["period_ns"] == int(round(design.sampling.control_period_s * 1e9))
    for key in ("latency_us", "compute_us", "io_us"):
        _sane(r[key])
    assert r["encoder_jumps"] == 0                      # a simulated plant moves within its limits
    assert r["shaper"] == (design.shaper is not None)


def _sim_program(design, target="float64"):
    from codegen.daq.build import build_daq
    from codegen.daq.emit import daq_context, daq_files
    from codegen.emit.render import generate

    return build_daq(daq_files(design, target, generate(design, target)), daq_context(design, target), "sim")


def test_a_period_the_machine_cannot_hold_counts_misses_and_keeps_the_grid():
    """1.5 periods of busy time per step: every step passes the next deadline, which is counted, and the next
    step waits for the first grid point after its end (t0 + k T with t0 fixed: no drift, no burst of steps)."""
    from codegen.daq.replay import replay_record
    from codegen.daq.sim import run_sim
    from firmware_sim.scenarios import make_scenario

    design = codegen.load_design("builtin:pendulum")
    T = design.sampling.control_period_s
    sc = make_scenario("square", period_s=T, duration_s=0.3, amplitude_m=0.1, square_period_s=0.2)
    run = run_sim(design, "float64", _sim_program(design), sc, load_ns=int(1.5 * T * 1e9))
    p = run.record.periods
    T_ns = run.record.period_ns
    assert p.size == sc.n_steps
    dl, wake, end = p["deadline_ns"], p["wake_ns"], p["end_ns"]
    assert dl[0] == 0 and np.all(dl % T_ns == 0)
    assert np.all(wake >= dl) and np.all(wake - dl == p["latency_ns"])     # woke at its absolute deadline
    assert np.all(end - wake >= 1.5 * T_ns)                               # the load ran
    # the next deadline is the first grid point strictly after the step's end, counted from the same t0
    nxt = (end[:-1] // T_ns + 1) * T_ns
    assert np.array_equal(dl[1:], nxt)
    passed = (end - dl) // T_ns                                           # deadlines each step's end passed
    assert run.summary["deadline_misses"] == int(passed.sum())
    assert np.all(passed >= 1) and np.all(p["daq_status"] & STATUS_LATE)
    assert replay_record(design, "float64", run.record).mismatches == 0   # late, still the same arithmetic


def test_an_encoder_glitch_is_reported_and_the_default_limit_is_live():
    """The default jump limit is twice the nominal plant's fastest speed under the full command (a live check,
    below the unwrap's 2^15 counts); a reading 10 limits off for one step is two jumps (there and back)."""
    from codegen.daq.emit import max_counts_per_period
    from codegen.daq.record import STATUS_ENCODER_JUMP
    from codegen.daq.sim import run_sim
    from firmware_sim.scenarios import make_scenario

    design = codegen.load_design("builtin:pendulum")
    limit = max_counts_per_period(design)
    assert 1 < limit < (1 << 15) - 1
    sc = make_scenario("square", period_s=design.sampling.control_period_s, duration_s=0.5, amplitude_m=0.3,
                       square_period_s=1.0)
    run = run_sim(design, "float64", _sim_program(design), sc, raw_fault=(200, 10 * limit))
    flagged = np.flatnonzero(run.record.periods["daq_status"] & STATUS_ENCODER_JUMP)
    assert flagged.tolist() == [200, 201] and run.summary["encoder_jumps"] == 2
    clean = run_sim(design, "float64", _sim_program(design), sc)
    assert clean.summary["encoder_jumps"] == 0


def test_a_loop_that_refuses_to_start_is_one_line_not_a_silent_success():
    from codegen.daq.sim import run_sim
    from codegen.errors import BuildError
    from firmware_sim.scenarios import make_scenario

    design = codegen.load_design("builtin:gantry_crane")
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=0.1, amplitude_m=0.1)
    with pytest.raises(BuildError) as e:
        run_sim(design, "float64", _sim_program(design), sc, cpu=5000)
    assert str(e.value) == "--cpu: got 5000, expected -1 or an integer 0..1023"


def test_sigterm_stops_the_loop_writes_the_zero_code_and_prints_the_summary():
    design = codegen.load_design("builtin:gantry_crane")
    from codegen.daq.run import run_daq

    r = run_daq(design, duration_s=30.0, signal_after_s=0.5)
    assert r["stopped_by"] == "signal"
    assert r["stop_code"] == design.actuator.zero_code
    assert 0 < r["periods"] < 30000 and r["mismatches"] == 0 and r["replayed"] == r["periods"]
    assert r["closed_loop"] is None
    _sane(r["latency_us"])


def test_sigterm_to_the_command_prints_the_timing_and_exits_1(tmp_path):
    """Item 5 through the command: SIGTERM (or Ctrl-C) to ``codegen daq run`` stops the loop, which writes its
    zero code; the verdict printed has the timing so far, and one line says it stopped."""
    import os
    import signal
    import subprocess
    import sys
    import time

    env = dict(os.environ)
    # busy time in every step: the signal often lands mid-step, when the loop answers before its stop byte
    proc = subprocess.Popen([sys.executable, "-m", "codegen", "daq", "run", "--design", "builtin:gantry_crane",
                             "--duration", "60", "--json", "--load-ns", "700000"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    time.sleep(8.0)                          # the build is cached by the tests above; the loop is running
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    r = json.loads(out)
    assert r["stopped_by"] == "signal" and r["interrupted"] and 0 < r["periods"] < 60000
    assert r["mismatches"] == 0 and r["replayed"] == r["periods"]
    assert r["stop_code"] == codegen.load_design("builtin:gantry_crane").actuator.zero_code
    assert err.strip().splitlines() == [f"codegen daq: daq run: stopped by a signal after {r['periods']} periods; "
                                        "the loop printed its timing and wrote the actuator's zero code"]


def test_cli_prints_the_verdict_as_json(capsys):
    import signal

    before = signal.getsignal(signal.SIGTERM)
    assert main(["daq", "run", "--design", "builtin:dc_motor_speed", "--duration", "0.5", "--json"]) == 0
    # the command's SIGTERM handler is its own: a process that ran it keeps its handler (forks inherit it)
    assert signal.getsignal(signal.SIGTERM) is before
    r = json.loads(capsys.readouterr().out)
    for key in ("periods", "deadline_misses", "latency_us", "compute_us", "mismatches"):
        assert key in r
    assert set(r["latency_us"]) == {"min", "p50", "p99", "max"} == set(r["compute_us"])
    assert r["mismatches"] == 0


@pytest.mark.parametrize("argv, line", [
    (["--duration", "-1"], "codegen daq: --duration: got -1.0, expected a number > 0 and <= 9999.999 (s: the loop "
                           "records at most 9999999 periods)"),
    (["--priority", "100"], "codegen daq: --priority: got 100, expected an integer 0..99 (0: the default scheduler)"),
    (["--cpu", "1500"], "codegen daq: --cpu: got 1500, expected an integer -1..1023 (-1: not pinned)"),
    (["--duration", "20000"], "codegen daq: --duration: got 20000.0, expected a number > 0 and <= 9999.999 (s: the "
                              "loop records at most 9999999 periods)"),
    (["--device", "/dev/x"], "codegen daq: --device: got '/dev/x', expected no device for the sim backend"),
])
def test_bad_options_are_one_line_and_exit_2(argv, line, capsys):
    assert main(["daq", "run", *argv]) == 2
    err = capsys.readouterr().err
    assert err.strip() == line


@pytest.mark.slow
def test_thirty_seconds_of_square_wave_in_real_time_match_simulate():
    """Item 3: the paper's 30 s square-wave run in real time, its metrics those of codegen simulate."""
    design = codegen.load_design()
    r = codegen.daq_run(design, duration_s=30.0)
    assert r["periods"] == 30000 and r["mismatches"] == 0
    assert r["closed_loop"]["identical_to_simulate"]
    assert r["closed_loop"]["metrics"] == codegen.simulate(design, "square", shaper=True,
                                                           duration_s=30.0).metrics
    # what the measured timing would do on hardware: the model with every command applied when it was written
    je = r["jitter_effect"]
    assert je["without_delay"]["settling_time_s"] == pytest.approx(r["closed_loop"]["metrics"]["settling_time_s"],
                                                                    abs=2 * design.sampling.control_period_s)
    assert set(je["difference"]) == {"settling_time_s", "overshoot_pct", "max_abs_u", "rms_vibration_accel"}
