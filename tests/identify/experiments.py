"""Simulated experiments that look like real ones: the design's closed loop on the nonlinear plant, recorded
through sensor models (an encoder's quantization, an accelerometer with noise at a stated SNR, a DAQ's sample
rate), for the identification tests."""

from __future__ import annotations

import math

import numpy as np

from codegen.sysid import trace_from_arrays


def chirp_reference(period_s: float, duration_s: float, amplitude: float, f0_hz: float, f1_hz: float):
    """A logarithmic chirp from f0 to f1 whose amplitude falls as 1/f (a flat velocity demand), faded in over 1 s."""
    t = np.arange(int(round(duration_s / period_s))) * period_s
    ratio = f1_hz / f0_hz
    f = f0_hz * ratio ** (t / duration_s)
    phase = 2 * math.pi * f0_hz * duration_s / math.log(ratio) * (ratio ** (t / duration_s) - 1)
    ref = amplitude * np.sin(phase) * (f0_hz / f)
    ref[t < 1.0] *= t[t < 1.0]
    return ref


def scenario(design, name: str, duration_s: float, rest_s: float = 1.0):
    """Scenario ``name`` (step, square, operator or chirp) after ``rest_s`` at rest, as an experiment records it."""
    from firmware_sim.scenarios import Scenario, make_scenario

    T = design.sampling.control_period_s
    A = design.simulation.amplitude
    rest = int(round(rest_s / T))
    moving = duration_s - rest_s
    if name == "chirp":
        ref = chirp_reference(T, moving, A / 3, 0.05, 1 / (8 * T * 4))
    else:
        ref = make_scenario(name, period_s=T, duration_s=moving, amplitude_m=A, square_period_s=moving / 3).reference_m
    return Scenario(f"{name} after rest", T, np.ascontiguousarray(np.concatenate([np.zeros(rest), ref])), (), ())


def record(design, name: str, *, duration_s: float = 60.0, snr_db: float = 30.0, daq_period_s: float | None = None,
           seed: int = 0, outputs=("accelerometer", "encoder")):
    """The closed loop of ``design`` (its float64 reference controller, shaper off) driven by scenario ``name``,
    recorded as a :class:`Trace` of the reference and the chosen sensors, every ``daq_period_s`` (default the
    control period).

    ``accelerometer``: the vibration output's second derivative plus white noise whose RMS is the signal's RMS
    over 10^(snr_db / 20). ``encoder``: the measured output quantized to the encoder's counts.
    """
    from codegen.proof.controllers import make_controller
    from firmware_sim.harness import simulate

    sc = scenario(design, name, duration_s)
    r = simulate(design, make_controller(design, kind="reference", target="float64"), sc, shaper=False)
    rng = np.random.default_rng(seed)
    cols, names = [], []
    for o in outputs:
        if o == "accelerometer":
            a = r.vibration_accel
            cols.append(a + rng.normal(0.0, float(np.sqrt(np.mean(a ** 2))) / 10 ** (snr_db / 20), a.size))
        else:
            cpu = design.sensor.counts_per_unit
            cols.append(np.floor(r.outputs[r.signals.measured.name] * cpu) / cpu)
        names.append(o)
    step = 1 if daq_period_s is None else int(round(daq_period_s / sc.period_s))
    y = np.column_stack(cols)[::step]
    return trace_from_arrays(r.t[::step], sc.reference_m[::step], y, input_name="reference", output_names=names)
