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


def test_a_period_the_machine_cannot_hold_counts_misses_and_keeps_the_grid(tmp_path):
    """1.5 periods of busy time per step: every step passes the next deadline, which is counted,
    and the next step waits for the deadline after it (the grid t0 + k T, no drift)."""
    from codegen.daq.build import build_daq
    from codegen.daq.emit import daq_context, daq_files
    from codegen.daq.replay import replay_record
    from codegen.daq.sim import run_sim
    from codegen.emit.render import generate
    from firmware_sim.scenarios import make_scenario

    design = codegen.load_design("builtin:pendulum")
    T = design.sampling.control_period_s
    prog = build_daq(daq_files(design, "float64", generate(design, "float64")), daq_context(design, "float64"), "sim")
    sc = make_scenario("square", period_s=T, duration_s=0.3, amplitude_m=0.1, square_period_s=0.2)
    run = run_sim(design, "float64", prog, sc, load_ns=int(1.5 * T * 1e9))
    p = run.record.periods
    T_ns = run.record.period_ns
    assert p.size == sc.n_steps
    assert np.all(p["deadline_ns"] % T_ns == 0)                         # on the grid
    gaps = np.diff(p["deadline_ns"]) // T_ns
    assert np.all(gaps >= 2)                                            # each step skipped the deadline it missed
    assert run.summary["deadline_misses"] - int(np.sum(gaps - 1)) >= 1     # and the last step's own
    assert np.all(p["daq_status"] & STATUS_LATE)
    assert np.all(p["compute_ns"] >= 1.5 * T_ns)
    assert replay_record(design, "float64", run.record).mismatches == 0  # late, still the same arithmetic


def test_sigterm_stops_the_loop_writes_the_zero_code_and_prints_the_summary():
    design = codegen.load_design("builtin:gantry_crane")
    from codegen.daq.run import run_daq

    r = run_daq(design, duration_s=30.0, signal_after_s=0.5)
    assert r["stopped_by"] == "signal"
    assert r["stop_code"] == design.actuator.zero_code
    assert 0 < r["periods"] < 30000 and r["mismatches"] == 0 and r["replayed"] == r["periods"]
    assert r["closed_loop"] is None
    _sane(r["latency_us"])


def test_cli_prints_the_verdict_as_json(capsys):
    assert main(["daq", "run", "--design", "builtin:dc_motor_speed", "--duration", "0.5", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    for key in ("periods", "deadline_misses", "latency_us", "compute_us", "mismatches"):
        assert key in r
    assert set(r["latency_us"]) == {"min", "p50", "p99", "max"} == set(r["compute_us"])
    assert r["mismatches"] == 0


@pytest.mark.parametrize("argv, line", [
    (["--duration", "-1"], "codegen daq: --duration: got -1.0, expected a number > 0 and <= 86400 (s)"),
    (["--priority", "100"], "codegen daq: --priority: got 100, expected an integer 0..99 (0: the default scheduler)"),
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
