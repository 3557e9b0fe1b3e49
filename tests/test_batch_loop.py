"""The batched closed loop in C (firmware_sim/batch_loop.c) against the Python loop it replaces.

Both run the same plant kernel, sensor, float64 reference and metric definitions; the C moves the
loop over the periods and the plants of a chunk into one call, with the plants laid out for the
vectorizer. Every metric must be equal bit for bit, on every shipped design the batch models, with
a plant count that is not a multiple of the lane width, with the shaper on and off and switched
during the run, over several moves, and through every anti-windup mode while saturating.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from antiwindup_designs import pid_design

from codegen.cbuild import build_module
from codegen.design import builtin_design_names, load_design
from codegen.studies.runs import batchable
from firmware_sim import batch
from firmware_sim.batch import simulate_batch
from firmware_sim.batch_loop import LANES
from firmware_sim.loop_kernel import math_header
from firmware_sim.scenarios import make_scenario

FIELDS = ("settling_time_s", "move_settling_s", "overshoot_pct", "max_abs_u", "rms_vibration_accel")


def _points(design, n: int, seed: int):
    """n plants drawn uniformly over the design's uncertain quantities (the study's own mapping)."""
    model = design.plant_model
    rng = random.Random(seed)
    return [model.study_point({a.name: rng.uniform(a.min, a.max) for a in model.study_axes()}) for _ in range(n)]


def _run(design, params, scenario, shaper: bool, loop: str, monkeypatch):
    """simulate_batch on one process, with what its chunk leaves behind: the controller's and the plants'
    final state, every move's overshoot and last period outside its band, and which loop ran."""
    final: dict = {}
    run_chunk = batch._run_chunk
    with monkeypatch.context() as m:
        m.setattr(batch, "_run_chunk", lambda job: run_chunk(job, final))
        result = simulate_batch(design, params, scenario, shaper=shaper, workers=1, loop=loop)
    return result, final


def _both(design, params, scenario, shaper: bool, monkeypatch):
    py = _run(design, params, scenario, shaper, "python", monkeypatch)
    c = _run(design, params, scenario, shaper, "c", monkeypatch)
    assert c[1].get("c_loop") and not py[1].get("c_loop")        # the C loop ran, and only where asked
    return py, c


def _assert_same(py, c):
    (a_res, a_fin), (b_res, b_fin) = py, c
    for f in FIELDS:
        a, b = getattr(a_res, f), getattr(b_res, f)
        assert a.shape == b.shape, f
        assert np.array_equal(a, b, equal_nan=True), (f, a, b)
    # every move's own figures, and where the run leaves the plants and the controller: bit for bit
    for key in ("over", "last_out", "plant_state"):
        assert np.array_equal(a_fin[key], b_fin[key], equal_nan=True), key
    ca, cb = a_fin["controller"], b_fin["controller"]
    for attr in ("z", "w", "last_count", "position_counts"):
        assert np.array_equal(getattr(ca, attr), getattr(cb, attr)), attr


def _batched_designs():
    out = []
    for name in builtin_design_names():
        d = load_design(f"builtin:{name}")
        if d.plant_model is not None and batchable(d):
            out.append(name)
    return out


BATCHED = _batched_designs()


def test_the_batched_designs_are_the_shipped_ones_with_a_plant():
    # The C loop covers every shipped design the batch runs (the dc motor's sign-and-magnitude PWM is not).
    assert {"pendulum", "pendulum_qft", "gantry_crane", "flexible_joint"} <= set(BATCHED)


@pytest.mark.parametrize("name", BATCHED)
@pytest.mark.parametrize("shaper", [False, True])
def test_c_loop_equals_python_loop_on_every_batched_design(name, shaper, monkeypatch):
    d = load_design(f"builtin:{name}")
    n = 2 * LANES + 3
    sc = make_scenario("step", period_s=d.sampling.control_period_s, duration_s=2.0, amplitude_m=d.simulation.amplitude)
    py, c = _both(d, _points(d, n, seed=5), sc, shaper, monkeypatch)
    _assert_same(py, c)
    assert np.isfinite(c[0].rms_vibration_accel).all() and (c[0].max_abs_u > 0).all()


@pytest.mark.parametrize("name,kw", [("square", dict(square_period_s=3.0)), ("operator", dict(toggle_shaper=True))])
def test_c_loop_equals_python_loop_over_several_moves(name, kw, monkeypatch):
    d = load_design("builtin:pendulum_qft")
    sc = make_scenario(name, period_s=d.sampling.control_period_s, duration_s=30.0 if name == "operator" else 9.0,
                       amplitude_m=0.3, **kw)
    assert len(sc.moves) >= 2 and bool(sc.shaper_schedule) == (name == "operator")
    py, c = _both(d, _points(d, 5, seed=2), sc, True, monkeypatch)
    _assert_same(py, c)


@pytest.mark.parametrize("mode,gain", [("clamp", None), ("back_calculation", 0.3), ("none", None)])
def test_c_loop_equals_python_loop_when_saturating(mode, gain, monkeypatch):
    extra = f"back_calculation_gain = {gain!r}\n" if gain is not None else ""
    d = pid_design(limit_n=2.0, anti_windup=mode, extra=extra, name=f"pid_{mode}")
    sc = make_scenario("step", period_s=d.sampling.control_period_s, duration_s=4.0, amplitude_m=0.5)
    params = [d.plant.parameters.with_payload(m, scale_inertia=True) for m in (0.1, 0.2, 0.3)]
    py, c = _both(d, params, sc, False, monkeypatch)
    assert (c[0].max_abs_u > 0.99 * 2.0).all()    # the command saturated (at the DAC code nearest the limit)
    _assert_same(py, c)


def test_c_loop_equals_python_loop_on_a_plant_stepped_exactly(monkeypatch):
    """The ZOH kernel's lanes (zoh.c): the dc motor, a linear plant, with its output code made unsigned
    (centred PWM) and its speed read by a plain encoder so that the batch runs it (an equality test of
    the loop, not a sensible sensor)."""
    from importlib import resources

    from codegen.design import load_design_text
    from firmware_sim.plant import SymbolicPlantBatch

    text = (resources.files("codegen.design") / "builtin" / "dc_motor_speed.toml").read_text()
    assert 'kind = "encoder_speed"' in text and 'direction = "sign_bit"' in text
    text = text.replace('kind = "encoder_speed"', 'kind = "encoder"').replace('direction = "sign_bit"',
                                                                            'direction = "centred"')
    d = load_design_text(text.encode(), "<test:dc_motor_zoh>")
    assert batchable(d)
    assert SymbolicPlantBatch(d.plant_model, [{}], d.sampling.control_period_s).method == "zoh"
    sc = make_scenario("step", period_s=d.sampling.control_period_s, duration_s=2.0, amplitude_m=d.simulation.amplitude)
    py, c = _both(d, _points(d, LANES + 1, seed=4), sc, False, monkeypatch)
    _assert_same(py, c)


def test_an_unknown_loop_is_refused():
    d = load_design("builtin:pendulum")
    sc = make_scenario("step", period_s=d.sampling.control_period_s, duration_s=0.1, amplitude_m=0.1)
    with pytest.raises(ValueError, match="loop: got 'fortran', expected one of c, python"):
        simulate_batch(d, [d.plant.parameters], sc, workers=1, loop="fortran")


# ------------------------------------------------------------------ cg_math.h
@pytest.fixture(scope="module")
def cg_math():
    src = (math_header() + "\ndouble sin_of(double x) { return cg_sin(x); }\n"
           "double cos_of(double x) { return cg_cos(x); }\n")
    return build_module("cg_math_probe", "double sin_of(double x); double cos_of(double x);", src).lib


def _ulps(a: float, b) -> int:
    """Distance in units in the last place between a double and the correctly rounded value of b."""
    import struct

    def order(x: float) -> int:
        i = struct.unpack("<q", struct.pack("<d", x))[0]
        return i if i >= 0 else -(1 << 63) - i

    return abs(order(a) - order(float(b)))


@pytest.mark.parametrize("limit,bound", [(4.0, 1), (100.0, 1), (1e6, 2)])
def test_cg_sin_and_cos_are_within_their_stated_ulps(cg_math, limit, bound):
    import mpmath

    mpmath.mp.prec = 120
    rng = random.Random(int(limit))
    xs = [rng.uniform(-limit, limit) for _ in range(3000)]
    xs += [k * math.pi / 4 + d for k in range(-8, 9) for d in (0.0, 1e-9, -1e-9)]  # the quadrant edges
    worst_s = max(_ulps(cg_math.sin_of(x), mpmath.sin(mpmath.mpf(x))) for x in xs)
    worst_c = max(_ulps(cg_math.cos_of(x), mpmath.cos(mpmath.mpf(x))) for x in xs)
    assert worst_s <= bound and worst_c <= bound, (worst_s, worst_c)


def test_cg_sin_keeps_the_identities_a_plant_relies_on(cg_math):
    assert cg_math.sin_of(0.0) == 0.0 and cg_math.cos_of(0.0) == 1.0
    for x in (0.1, 1.0, 2.5, 10.0, -3.0):
        assert cg_math.sin_of(-x) == -cg_math.sin_of(x)
        assert cg_math.cos_of(-x) == cg_math.cos_of(x)
        assert abs(cg_math.sin_of(x) ** 2 + cg_math.cos_of(x) ** 2 - 1.0) < 4e-16
