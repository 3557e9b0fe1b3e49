"""Input shaping on the nonlinear plant in closed loop (issue 4's acceptance figures)."""

from __future__ import annotations

import pytest

from codegen.proof.controllers import make_controller
from codegen.design import load_design_text
from firmware_sim.harness import simulate
from firmware_sim.scenarios import make_scenario


def _metrics(design, shaper: bool) -> dict:
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=30.0, amplitude_m=0.3)
    return simulate(design, make_controller(design), sc, shaper=shaper).metrics


@pytest.mark.parametrize("period", ["0.001", "0.01"])
def test_shaping_cuts_settling_time_and_peak_force(builtin_text, period):
    text = builtin_text.replace("\nperiod_s = 0.001  ", f"\nperiod_s = {period}{' ' * (7 - len(period))}", 1)
    design = load_design_text(text.encode(), f"shaper-{period}.toml")
    assert design.shaper.period_s == float(period)
    off = _metrics(design, False)
    on = _metrics(design, True)
    assert off["settling_time_s"] is not None and on["settling_time_s"] is not None
    assert off["settling_time_s"] / on["settling_time_s"] >= 2.5, (off["settling_time_s"], on["settling_time_s"])
    assert on["max_abs_u"] < off["max_abs_u"]
    assert on["rms_payload_accel"] < off["rms_payload_accel"]
