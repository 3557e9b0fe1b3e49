"""The simulator for any plant kind: the kernel generated from state equations against
independent integration (scipy) and the exact ZOH response, the integral augmentation, the
second derivative of an output, batch against single runs bit for bit, a closed loop through
``harness.simulate`` with metrics on a named vibration output, and the pendulum's path."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.integrate
import scipy.signal
import sympy

from codegen.models.kinds.base import LinearPlant, PlantModel, Signal, SymbolicSystem
from codegen.uncertain import Parameter
from firmware_sim.batch import simulate_batch
from firmware_sim.loop_kernel import math_header
from firmware_sim.harness import LoopSignals, pendulum_signals, simulate
from firmware_sim.metrics import move_metrics
from firmware_sim.plant import (PendulumSimulator, PlantBatch, PlantSimulator, SymbolicPlantBatch,
                                plant_simulator, rk4_stable)
from firmware_sim.scenarios import make_scenario
from firmware_sim.symbolic_kernel import check_expression, kernel_source, symbolic_kernel


class HandModel(PlantModel):
    """A plant written by hand in a test: sympy equations over real symbols."""

    kind = "hand"

    def __init__(self, states: dict, input_: tuple, params: dict, f: dict, outputs: dict):
        self.sym = {n: sympy.Symbol(n, real=True) for n in (*states, input_[0], *params)}
        self.states = tuple(Signal(n, u) for n, u in states.items())
        self.input = Signal(*input_)
        self.parameters = tuple(Parameter(n, v, v, v, u) for n, (v, u) in params.items())
        self.outputs = tuple(Signal(n, u) for n, (_, u) in outputs.items())
        s = self.sym
        self._f = tuple(f[n](s) for n in states)
        self._h = tuple(e(s) for e, _ in outputs.values())

    def symbolic(self) -> SymbolicSystem:
        s = self.sym
        return SymbolicSystem(tuple(s[x.name] for x in self.states), s[self.input.name],
                              tuple(s[p.name] for p in self.parameters), self._f, self._h)

    def linearize(self, values=None) -> LinearPlant:
        vals = {**self.nominal_values(), **(values or {})}
        s = self.sym
        xs = [s[x.name] for x in self.states]
        at = {**{s[k]: v for k, v in vals.items()}, **{x: 0 for x in xs}, s[self.input.name]: 0}
        fm, hm = sympy.Matrix(self._f), sympy.Matrix(self._h)
        u = [s[self.input.name]]

        def num(m):
            return np.array(m.subs(at), dtype=float)

        return LinearPlant(num(fm.jacobian(xs)), num(fm.jacobian(u)), num(hm.jacobian(xs)), num(hm.jacobian(u)),
                           self.states, self.outputs)

    def design_plant(self, output):
        raise NotImplementedError("the simulator tests do not design controllers")


def spring_mass() -> HandModel:
    """m x'' + c x' + k x = F; outputs position, velocity and a feedthrough output x + F / k."""
    return HandModel(
        {"x": "m", "v": "m/s"}, ("force", "N"), {"mass": (2.0, "kg"), "k": (50.0, "N/m"), "c": (0.8, "N s/m")},
        {"x": lambda s: s["v"], "v": lambda s: (s["force"] - s["c"] * s["v"] - s["k"] * s["x"]) / s["mass"]},
        {"position": (lambda s: s["x"], "m"), "velocity": (lambda s: s["v"], "m/s"),
         "stretch": (lambda s: s["x"] + s["force"] / s["k"], "m")})


def crane(damping: float = 0.05) -> HandModel:
    """A cart (mc) and a point payload (mp) on a cable of length L, exact sines, pivot damping b."""
    def v_dot(s):
        th, om = s["theta"], s["omega"]
        return (s["force"] + s["mp"] * sympy.sin(th) * (s["L"] * om**2 + s["g"] * sympy.cos(th))
                + s["b"] * om * sympy.cos(th) / s["L"]) / (s["mc"] + s["mp"] * sympy.sin(th) ** 2)

    def om_dot(s):
        th, om = s["theta"], s["omega"]
        return (-v_dot(s) * sympy.cos(th) - s["g"] * sympy.sin(th) - s["b"] * om / (s["mp"] * s["L"])) / s["L"]

    return HandModel(
        {"x": "m", "v": "m/s", "theta": "rad", "omega": "rad/s"}, ("force", "N"),
        {"mc": (5.0, "kg"), "mp": (1.0, "kg"), "L": (0.5, "m"), "g": (9.81, "m/s^2"), "b": (damping, "N m s")},
        {"x": lambda s: s["v"], "v": v_dot, "theta": lambda s: s["omega"], "omega": om_dot},
        {"cart": (lambda s: s["x"], "m"), "payload": (lambda s: s["x"] + s["L"] * sympy.sin(s["theta"]), "m")})


def motor_speed(with_angle: bool = False) -> HandModel:
    """First-order speed model Tm w' = K u - w (optionally the shaft angle as a second state)."""
    states = {"w": "rad/s", **({"phi": "rad"} if with_angle else {})}
    f = {"w": lambda s: (s["K"] * s["volt"] - s["w"]) / s["Tm"], "phi": lambda s: s["w"]}
    return HandModel(states, ("volt", "V"), {"K": (3.0, "rad/s/V"), "Tm": (0.2, "s")}, f,
                     {"speed": (lambda s: s["w"], "rad/s")})


def _rhs(model: HandModel, values=None):
    """f(x, u) through sympy.lambdify of the same expressions, for scipy."""
    sys_ = model.symbolic()
    vals = {**model.nominal_values(), **(values or {})}
    subs = {p: vals[p.name] for p in sys_.parameters}
    fn = sympy.lambdify([sys_.states, sys_.input], [e.subs(subs) for e in sys_.derivatives], modules="math")
    return lambda x, u: fn(x, u)


def _integrate_periods(model, x0, inputs, T, values=None):
    rhs = _rhs(model, values)
    x = np.array(x0, dtype=float)
    out = np.zeros((len(inputs), x.size))
    for k, u in enumerate(inputs):
        sol = scipy.integrate.solve_ivp(lambda t, y, u=u: rhs(y, u), (0.0, T), x, method="DOP853", rtol=1e-13,
                                        atol=1e-15)
        x = sol.y[:, -1]
        out[k] = x
    return out


def _kernel_error(model, x0, inputs, T, substeps):
    sim = PlantSimulator(model, None, T, substeps, method="rk4")
    sim.set_state(x0)
    ref = _integrate_periods(model, x0, inputs, T)
    worst = 0.0
    for k, u in enumerate(inputs):
        sim.step(float(u))
        worst = max(worst, float(np.max(np.abs(sim.state - ref[k]))))
    return worst


@pytest.mark.parametrize("case", ["crane", "spring"])
def test_generated_kernel_matches_solve_ivp_and_is_fourth_order(case):
    rng = np.random.default_rng(7)
    T = 0.01
    inputs = np.repeat(rng.uniform(-20, 20, 10), 20)        # piecewise constant, 0.2 s pieces, 2 s
    model, x0 = (crane(), [0.0, 0.0, 0.6, -0.4]) if case == "crane" else (spring_mass(), [0.05, -0.1])
    coarse = _kernel_error(model, x0, inputs, T, 1)
    fine = _kernel_error(model, x0, inputs, T, 2)
    small = _kernel_error(model, x0, inputs, T, 8)
    assert small < 1e-9, small
    # RK4: halving the step cuts the global error by about 2^4 = 16 (a second-order method: 4).
    assert coarse / fine > 12, (coarse, fine)


@pytest.mark.parametrize("method", ["rk4", "zoh"])
def test_linear_plant_matches_the_exact_zoh_response(method):
    model = spring_mass()
    lin = model.linearize()
    T = 1e-3
    Ad, Bd, *_ = scipy.signal.cont2discrete((lin.A, lin.B, lin.C, lin.D), T, method="zoh")
    sim = PlantSimulator(model, None, T, 2, vibration_output="stretch", method=method)
    assert sim.method == method
    sim.start_recording(5000)
    x = np.zeros(2)
    ys = []
    for k in range(5000):
        u = 3.0 * math.sin(0.004 * k) + (2.0 if (k // 900) % 2 else -1.0)
        ys.append(lin.C @ x + lin.D[:, 0] * u)
        sim.step(u)
        x = Ad @ x + Bd[:, 0] * u
    scale = np.max(np.abs(x))
    assert scale > 1e-3
    tol = 1e-9 if method == "rk4" else 1e-12
    np.testing.assert_allclose(sim.state, x, atol=tol * scale)
    rec = sim.recording()
    ys = np.array(ys)
    for i, name in enumerate(model.output_names()):
        np.testing.assert_allclose(rec.outputs[name], ys[:, i], atol=tol * np.max(np.abs(ys[:, i])))
    # d^2/dt^2 (x + u / k) with u held = x'' = c_x A (A x + B u)
    acc = (lin.C[0] @ lin.A @ (lin.A @ rec.states.T + lin.B @ rec.inputs[None, :]))
    np.testing.assert_allclose(rec.vibration_accel, acc, rtol=1e-12, atol=1e-12 * np.max(np.abs(acc)))


def test_auto_method_is_exact_zoh_for_linear_equations_only():
    assert PlantSimulator(spring_mass(), None, 1e-3).method == "zoh"
    assert PlantSimulator(motor_speed(), None, 1e-3).method == "zoh"
    assert PlantSimulator(crane(), None, 1e-3).method == "rk4"
    with pytest.raises(ValueError, match="not linear"):
        PlantSimulator(crane(), None, 1e-3, method="zoh")

    def one_state(f):
        return HandModel({"x": "m"}, ("force", "N"), {"k": (2.0, "1/s")}, {"x": f}, {"y": (lambda s: s["x"], "m")})

    # linear once simplified; a constant term (rest is not at the origin) is not linear
    trig = one_state(lambda s: (sympy.sin(s["x"]) ** 2 + sympy.cos(s["x"]) ** 2 - 1) * s["x"] ** 2 - s["k"] * s["x"])
    assert PlantSimulator(trig, None, 1e-3).method == "zoh"
    assert PlantSimulator(one_state(lambda s: s["force"] - s["k"] * s["x"] - 9.81), None, 1e-3).method == "rk4"
    assert PlantSimulator(one_state(lambda s: s["force"] * s["x"]), None, 1e-3).method == "rk4"
    # a fast pole beyond RK4's stability region at one substep: zoh stays exact, rk4 is refused
    fast = {"Tm": 2e-4}
    exact = PlantSimulator(motor_speed(), fast, 1e-3, 1, method="zoh")
    with pytest.raises(ValueError, match=r"substeps: got 1, expected >= 2 \(RK4 at 0.001 s is unstable for the "
                                         r"plant's pole at -5000"):
        PlantSimulator(motor_speed(), fast, 1e-3, 1, method="rk4")
    rk4 = PlantSimulator(motor_speed(), fast, 1e-3, 2, method="rk4")
    for _ in range(200):
        exact.step(1.0)
        rk4.step(1.0)
    assert exact.output("speed") == pytest.approx(3.0, rel=1e-12)
    assert rk4.output("speed") == pytest.approx(3.0, rel=1e-9)
    # the refused step does diverge: the same kernel at one substep, without the check
    kern = symbolic_kernel(motor_speed().symbolic(), None, 0)
    state, coef = np.zeros(1), np.array([3.0, 2e-4])
    sp_, cp_ = (kern.ffi.cast("double *", kern.ffi.from_buffer(a)) for a in (state, coef))
    for _ in range(200):
        kern.lib.plant_step(sp_, cp_, 1.0, 1e-3, 1, kern.ffi.NULL, kern.ffi.NULL, kern.ffi.NULL)
    assert not abs(state[0]) < 1e6
    assert not rk4_stable([-5000.0], 1e-3) and rk4_stable([-5000.0], 5e-4) and rk4_stable([30j, -30j], 1e-3)


def test_output_acceleration_is_the_second_time_derivative_of_the_output():
    """The payload's recorded acceleration against a central difference of its recorded position."""
    model = crane()
    T = 1e-3
    sim = PlantSimulator(model, {"L": 0.8}, T, 2, vibration_output="payload")
    sim.set_state([0.0, 0.0, 0.5, 0.0])
    n = 3000
    sim.start_recording(n)
    for k in range(n):
        sim.step(10.0 if k < 1500 else -4.0)                  # one input step, at k = 1500
    rec = sim.recording()
    y, a = rec.outputs["payload"], rec.vibration_accel
    fd = (y[2:] - 2.0 * y[1:-1] + y[:-2]) / T**2
    inner = np.r_[1:1499, 1501:n - 1] - 1                   # centred differences not across the input step
    assert np.max(np.abs(a[1:-1][inner] - fd[inner])) < 1e-4 * np.max(np.abs(a))
    assert np.max(np.abs(a)) > 1.0
    # the payload's acceleration is not the cart's: the metric follows the named output
    cart = PlantSimulator(model, {"L": 0.8}, T, 2, vibration_output="cart")
    cart.set_state([0.0, 0.0, 0.5, 0.0])
    cart.start_recording(10)
    for _ in range(10):
        cart.step(10.0)
    assert abs(cart.recording().vibration_accel[0] - a[0]) > 0.1


def test_integral_of_an_output_is_the_angle_of_the_speed():
    """The augmented state integrates the speed by the same RK4 stages as an explicit angle state."""
    T = 1e-3
    speed = PlantSimulator(motor_speed(), None, T, 3, integrate_output="speed", method="rk4")
    angle = PlantSimulator(motor_speed(with_angle=True), None, T, 3, method="rk4")
    rng = np.random.default_rng(2)
    inputs = np.repeat(rng.uniform(-12, 12, 20), 100)
    speed.start_recording(inputs.size)
    angle.start_recording(inputs.size)
    read = speed.integral_reader()
    for u in inputs:
        assert read() == angle.state[1]
        speed.step(float(u))
        angle.step(float(u))
    assert speed.integral == angle.state[1]
    assert speed.state.tobytes() == angle.state.tobytes()
    # and against the closed form for a constant input from rest: K u (t - Tm (1 - exp(-t / Tm)))
    for method, tol in (("rk4", 1e-10), ("zoh", 1e-13)):
        one = PlantSimulator(motor_speed(), None, T, 1, integrate_output="speed", method=method)
        for _ in range(1000):
            one.step(2.0)
        t = 1.0
        assert one.integral == pytest.approx(3.0 * 2.0 * (t - 0.2 * (1 - math.exp(-t / 0.2))), abs=tol)
    assert speed.recording().integral.tobytes() == angle.recording().states[:, 1].tobytes()
    assert angle.recording().integral is None
    with pytest.raises(ValueError, match="integrates no output"):
        angle.integral_reader()


@pytest.mark.parametrize("case", ["crane rk4", "spring zoh"])
def test_batch_equals_single_runs_bit_for_bit(case):
    T = 1e-3
    if case == "crane rk4":
        model, vib, integ = crane(), "payload", None
        values = [{"L": 0.4, "mp": 0.5}, {"L": 1.1}, [6.0, 2.0, 0.7, 9.81, 0.1]]
    else:
        model, vib, integ = spring_mass(), "stretch", "position"
        values = [{"k": 20.0}, {"mass": 0.5, "c": 3.0}, np.array([1.0, 80.0, 0.1])]
    batch = SymbolicPlantBatch(model, values, T, 2, vibration_output=vib, integrate_output=integ)
    singles = [PlantSimulator(model, v, T, 2, vibration_output=vib, integrate_output=integ) for v in values]
    assert batch.method == singles[0].method == case.split()[1]
    for s in singles:
        s.start_recording(800)
    rng = np.random.default_rng(5)
    y_rows, acc_rows = [], []
    for _ in range(800):
        u = rng.uniform(-15, 15, len(values))
        batch.step(u)
        y_rows.append(batch.outputs.copy())
        acc_rows.append(batch.vibration_accel.copy())
        for j, s in enumerate(singles):
            s.step(float(u[j]))
    for j, s in enumerate(singles):
        rec = s.recording()
        assert batch.state[j].tobytes() == s.state.tobytes()
        assert np.array([r[j] for r in y_rows]).tobytes() == np.column_stack(
            [rec.outputs[n] for n in model.output_names()]).tobytes()
        assert np.array([a[j] for a in acc_rows]).tobytes() == rec.vibration_accel.tobytes()
        assert batch.read(vib)[j] == s.output(vib)
        if integ is not None:
            assert batch.integral[j] == s.integral
    assert batch.state[0].tobytes() != batch.state[1].tobytes()


def test_kernel_c_names_are_indices_and_expressions_are_whitelisted():
    model = crane()
    src = kernel_source(model.symbolic(), integrate=0, acc=1)
    # the generated part: before the hand-written RK4, without cg_math.h (fixed text of this project)
    generated = src[:src.index("/*\n * Fixed-step RK4")]
    assert math_header() in generated
    generated = generated.replace(math_header(), "")
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", generated))
    user = {s.name for s in (*model.states, *model.outputs, *model.parameters)} | {"force"}
    assert not words & (user - {"x"}), words & user                    # "x" is also the C state array
    assert set(re.findall(r"\bx\[(\d+)\]", generated)) == {"0", "1", "2", "3"}
    assert set(re.findall(r"\bp\[(\d+)\]", generated)) == {"0", "1", "2", "3", "4"}
    allowed = frozenset(model.symbolic().states)
    th = model.sym["theta"]
    with pytest.raises(ValueError, match="not a state, the input or a parameter"):
        check_expression(th + sympy.Symbol("other"), allowed, "test")
    with pytest.raises(ValueError, match="is not allowed"):
        check_expression(sympy.Function("evil")(th), allowed, "test")
    with pytest.raises(ValueError, match="is not allowed"):
        check_expression(sympy.Piecewise((th, th > 0), (0, True)), allowed, "test")
    check_expression(sympy.Abs(sympy.sqrt(th)) + sympy.atan(th) * sympy.pi, allowed, "test")
    # integers beyond a C int are printed as doubles (the literal would overflow)
    big = HandModel({"x": "m"}, ("force", "N"), {"k": (1.0, "N/m")},
                    {"x": lambda s: sympy.Integer(10**20) * s["force"] * s["k"] - sympy.Integer(3) * s["x"] ** 3},
                    {"y": (lambda s: s["x"], "m")})
    assert "1e+20" in kernel_source(big.symbolic())
    sim = PlantSimulator(big, None, 1e-6, 4, method="rk4")
    sim.step(1e-17)
    assert sim.state[0] == pytest.approx(1e3 * 1e-6, rel=1e-9)
    # both kernels check the model before compiling or lambdifying anything of it
    evil = HandModel({"x": "m"}, ("force", "N"), {"k": (1.0, "N/m")},
                     {"x": lambda s: sympy.Function("system")(s["x"]) * s["force"]}, {"y": (lambda s: s["x"], "m")})
    for method in ("rk4", "zoh"):
        with pytest.raises(ValueError, match="is not allowed"):
            PlantSimulator(evil, None, 1e-3, method=method)


# ------------------------------------------------------------------ closed loop through the harness
class PDController:
    """A position PD in Python over the encoder counter, answering DAC codes (the harness's protocol)."""

    def __init__(self, design, kp=60.0, kd=45.0):
        self.enc, self.act = design.sensor, design.actuator
        self.T = design.sampling.control_period_s
        self.kp, self.kd = kp, kd
        self.command, self.status, self.direction = 0.0, 0, 0

    def reset(self, reference_m, encoder_count):
        self.last_count = encoder_count
        self.x = reference_m
        self.x_prev = reference_m

    def set_shaper(self, enabled):
        pass

    def step(self, reference_m, encoder_count):
        bits = self.enc.counter_bits
        delta = (encoder_count - self.last_count + (1 << (bits - 1))) % (1 << bits) - (1 << (bits - 1))
        self.last_count = encoder_count
        self.x += delta * self.enc.units_per_count
        u = self.kp * (reference_m - self.x) - self.kd * (self.x - self.x_prev) / self.T
        self.x_prev = self.x
        lim = self.act.limit
        self.command = min(max(u, -lim), lim)
        return min(max(int(math.floor(self.command * self.act.codes_per_unit + self.act.zero_code + 0.5)), 0),
                   self.act.max_code)


def _crane_signals(model, vibration="payload"):
    return LoopSignals(model.output("cart"), model.output(vibration), model.input)


def test_closed_loop_on_a_hand_built_crane_takes_metrics_on_the_vibration_output(design):
    model = crane()
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=20.0, amplitude_m=0.3)
    r = simulate(design, PDController(design), sc, plant_model=model, signals=_crane_signals(model))
    assert r.variant == "hand" and r.params == model.nominal_values()
    assert set(r.outputs) == {"cart", "payload"} and r.states.shape == (sc.n_steps, 4)
    pay, cart = r.outputs["payload"], r.outputs["cart"]
    np.testing.assert_array_equal(cart, r.states[:, 0])
    np.testing.assert_allclose(pay, r.states[:, 0] + 0.5 * np.sin(r.states[:, 2]), rtol=0, atol=1e-15)
    mine = move_metrics(r.t, pay, sc.moves[0])
    assert mine.settling_time_s is not None
    assert r.metrics["settling_time_s"] == mine.settling_time_s
    assert r.metrics["overshoot_pct"] == mine.overshoot_pct
    assert r.metrics["max_abs_u"] == np.max(np.abs(r.force_n))
    assert r.metrics["rms_vibration_accel"] == math.sqrt(np.mean(r.vibration_accel ** 2))
    assert "rms_payload_accel" not in r.metrics                      # no pendulum wording for another plant
    s = r.summary()
    assert (s["measured_output"], s["vibration_output"], s["input_unit"]) == ("cart", "payload", "N")
    assert (r.measured_name, r.vibration_name) == ("cart", "payload") and r.vibration is r.outputs["payload"]
    # the payload swings: it settles later than the cart the loop controls
    on_cart = simulate(design, PDController(design), sc, plant_model=model, signals=_crane_signals(model, "cart"))
    assert np.array_equal(on_cart.codes, r.codes)
    assert on_cart.metrics["settling_time_s"] < r.metrics["settling_time_s"]
    assert on_cart.metrics["rms_vibration_accel"] != r.metrics["rms_vibration_accel"]


def test_closed_loop_matches_an_independent_loop(design):
    """The same PD loop rebuilt with solve_ivp, the encoder floor and the DAC code of the design."""
    model = crane()
    T = design.sampling.control_period_s
    sc = make_scenario("step", period_s=T, duration_s=4.0, amplitude_m=0.2)
    r = simulate(design, PDController(design), sc, plant_model=model, signals=_crane_signals(model), substeps=4)
    rhs = _rhs(model)
    enc, act = design.sensor, design.actuator
    ctrl = PDController(design)
    ctrl.reset(0.0, design.simulation.encoder_start_count)
    x = np.zeros(4)
    states = []
    for k in range(sc.n_steps):
        count = (design.simulation.encoder_start_count + math.floor(x[0] * enc.counts_per_unit)) & (
            (1 << enc.counter_bits) - 1)
        code = ctrl.step(sc.reference_m[k], count)
        f = (min(max(code, 0), act.max_code) - act.zero_code) * act.units_per_code
        states.append(x)
        x = scipy.integrate.solve_ivp(lambda t, y, f=f: rhs(y, f), (0.0, T), x, method="DOP853", rtol=1e-12,
                                      atol=1e-14).y[:, -1]
    np.testing.assert_allclose(r.states, np.array(states), rtol=0, atol=1e-7)
    assert np.max(np.abs(r.states[:, 0])) > 0.15


def test_simulate_batch_of_model_plants_equals_single_runs(design):
    model = crane()
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=6.0, amplitude_m=0.3)
    values = [{"L": 0.3}, {"L": 0.5, "mp": 2.0}, {"L": 0.9}]

    class BatchPD:
        """The PD of the scalar runs, one column per plant."""

        def __init__(self, n):
            self.cols = [PDController(design) for _ in range(n)]

        def reset(self, ref, counts):
            for c, n in zip(self.cols, counts):
                c.reset(ref, int(n))

        def set_shaper(self, enabled):
            pass

        def step(self, ref, counts):
            return np.array([c.step(ref, int(n)) for c, n in zip(self.cols, counts)], dtype=np.int64)

    batch = simulate_batch(design, values, sc, plant_model=model, signals=_crane_signals(model), controller=BatchPD,
                           workers=2)
    for i, v in enumerate(values):
        one = simulate(design, PDController(design), sc, params=v, plant_model=model,
                       signals=_crane_signals(model)).metrics
        assert batch.max_abs_u[i] == one["max_abs_u"]
        assert batch.overshoot_pct[i] == one["overshoot_pct"]
        got, want = batch.settling_time_s[i], one["settling_time_s"]
        assert (want is None and np.isnan(got)) or got == pytest.approx(want, abs=1e-12)
        assert batch.rms_vibration_accel[i] == pytest.approx(one["rms_vibration_accel"], rel=1e-12)
    assert len(set(batch.overshoot_pct.tolist())) == 3


def test_initial_measured_value_sets_the_state_it_names(design):
    model = crane()
    n = 500
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=0.5, amplitude_m=0.1)
    hold = type(sc)("hold", sc.period_s, np.full(n, 0.1), moves=())
    r = simulate(design, PDController(design), hold, plant_model=model, signals=_crane_signals(model),
                 initial_x_m=0.1)
    assert r.states[0, 0] == 0.1 and np.max(np.abs(r.outputs["cart"] - 0.1)) < 1e-4
    with pytest.raises(ValueError, match="not a state of the model"):
        simulate(design, PDController(design), hold, plant_model=model, initial_x_m=0.1,
                 signals=LoopSignals(model.output("payload"), model.output("payload"), model.input))
    swing = simulate(design, PDController(design), hold, plant_model=model, signals=_crane_signals(model),
                     initial_x_m=0.1, initial_state={"theta": 0.2})
    assert swing.states[0].tolist() == [0.1, 0.0, 0.2, 0.0]
    assert swing.outputs["payload"][0] == pytest.approx(0.1 + 0.5 * math.sin(0.2), abs=1e-15)
    with pytest.raises(KeyError, match="initial_state: got phi"):
        simulate(design, PDController(design), hold, plant_model=model, signals=_crane_signals(model),
                 initial_state={"phi": 1.0})


def test_unknown_output_names_are_refused():
    with pytest.raises(KeyError, match="vibration_output: got 'swing'"):
        PlantSimulator(crane(), None, 1e-3, 1, vibration_output="swing")
    with pytest.raises(KeyError, match="integrate_output: got 'angle'"):
        PlantSimulator(motor_speed(), None, 1e-3, 1, integrate_output="angle")
    with pytest.raises(KeyError, match="unknown parameter"):
        PlantSimulator(crane(), {"Lcable": 1.0}, 1e-3, 1)


# ------------------------------------------------------------------ the pendulum's path
def test_pendulum_simulator_steps_as_the_pendulum_batch(design):
    p = design.plant.parameters
    T = 1e-3
    sim = plant_simulator(None, p, T, 2, variant="paper")
    assert isinstance(sim, PendulumSimulator)
    batch = PlantBatch([p], "paper", T, substeps=2)
    sim.start_recording(400)
    rng = np.random.default_rng(1)
    pays, accs = [], []
    for f in rng.uniform(-3, 3, 400):
        batch.step(np.array([f]))
        pays.append(batch.payload[0])
        accs.append(batch.payload_accel[0])
        sim.step(float(f))
    assert batch.state[0].tobytes() == sim.state.tobytes()
    rec = sim.recording()
    np.testing.assert_allclose(rec.outputs["payload"], pays, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.vibration_accel, accs, rtol=1e-12, atol=1e-12)
    assert sim.output("slider") == sim.state[0] and sim.output("theta2") == sim.state[2]
    assert sim.output("payload") == pytest.approx(float(rec.outputs["payload"][-1]), abs=1e-3)


def test_pendulum_signals_given_explicitly_change_nothing(design):
    from codegen.proof.controllers import make_controller

    sc = make_scenario("square", period_s=1e-3, duration_s=6.0, amplitude_m=0.3, square_period_s=4.0)
    a = simulate(design, make_controller(design), sc, shaper=True)
    b = simulate(design, make_controller(design), sc, shaper=True, signals=pendulum_signals())
    assert a.states.tobytes() == b.states.tobytes() and a.metrics == b.metrics
    assert a.metrics["rms_payload_accel"] == a.metrics["rms_vibration_accel"]
    assert a.payload_m.tobytes() == a.outputs["payload"].tobytes()
    assert set(a.outputs) == {"slider", "payload", "theta1", "theta2"}
    np.testing.assert_array_equal(a.measured, a.states[:, 0])
    slider = pendulum_signals().measured
    on_slider = simulate(design, make_controller(design), sc, shaper=True,
                         signals=LoopSignals(slider, slider, pendulum_signals().input))
    assert np.array_equal(on_slider.codes, a.codes)
    assert "rms_payload_accel" not in on_slider.metrics
    with pytest.raises(AttributeError, match="not the payload"):
        _ = on_slider.payload_accel


def test_speed_loop_feeds_the_counter_from_the_integral_of_the_measured_speed(design, monkeypatch):
    """An encoder-derived speed: the harness gives the sensor the integral of the measured output.

    The design's sensor table read as an encoder_speed (firmware_sim.sensors.SpeedEncoder): the
    counter counts the shaft angle, floor(angle * counts per unit) modulo 2^bits.
    """
    import firmware_sim.harness as harness
    from firmware_sim.sensors import Actuator, SpeedEncoder

    cpu = design.sensor.counts_per_unit               # counts per rad for this test's shaft
    mask = (1 << design.sensor.counter_bits) - 1
    act = Actuator(design.actuator)

    def speed_encoder(design_, start):
        enc = SpeedEncoder(design_.sensor, start)
        return enc.raw, enc.needs_integral, act.plant_input

    monkeypatch.setattr(harness, "_sensor_and_actuator", speed_encoder)

    class SpeedPI:
        def __init__(self):
            self.command, self.status, self.direction, self.raws = 0.0, 0, 0, []

        def reset(self, reference, raw):
            self.last, self.integ = raw, 0.0

        def set_shaper(self, enabled):
            pass

        def step(self, reference, raw):
            self.raws.append(raw)
            delta = (raw - self.last + (mask + 1) // 2) % (mask + 1) - (mask + 1) // 2
            self.last = raw
            speed = delta / cpu / design.sampling.control_period_s
            e = reference - speed
            self.integ += e * design.sampling.control_period_s
            lim = design.actuator.limit
            self.command = min(max(0.2 * e + 2.0 * self.integ, -lim), lim)
            a = design.actuator
            return min(max(int(math.floor(self.command * a.codes_per_unit + a.zero_code + 0.5)), 0), a.max_code)

    model = motor_speed()
    sc = make_scenario("step", period_s=design.sampling.control_period_s, duration_s=3.0, amplitude_m=10.0)
    ctrl = SpeedPI()
    r = simulate(design, ctrl, sc, plant_model=model, signals=LoopSignals(model.output("speed"),
                                                                         model.output("speed"), model.input))
    angle = r.states[:, 1]                              # the integral rides after the model's state
    assert r.states.shape == (sc.n_steps, 2)
    assert ctrl.raws == [(design.simulation.encoder_start_count + math.floor(a * cpu)) & mask for a in angle]
    assert np.ptp(ctrl.raws) > mask // 2                # the counter wrapped
    np.testing.assert_allclose(angle[1:], np.cumsum(r.outputs["speed"])[:-1] * sc.period_s, rtol=2e-2, atol=1e-3)
    assert r.metrics["settling_time_s"] is not None and r.metrics["settling_time_s"] < 2.0
    assert abs(r.outputs["speed"][-1] - 10.0) < 0.05


def test_settling_is_measured_where_each_plant_rests_at_its_own_parameters():
    """The flexible joint's link rests short of its motor against gravity, by k / (k + m g lc): a softer
    joint rests shorter. The batch and the single run measure each sample's settling and overshoot at its
    own rest, and agree; the link ends nearer its own rest than the nominal one, and measured against the
    nominal rest an off-nominal joint's settling time would come out otherwise."""
    from codegen.design import load_design
    from codegen.proof.controllers import make_controller
    from firmware_sim.metrics import move_metrics

    d = load_design("builtin:flexible_joint")
    m = d.plant_model
    meas, vib = d.signals.measured.name, d.signals.vibration.name
    p = m.nominal_values()
    values = [{"k": 1.0}, {}, {"k": 1.6, "Jl": 4.0e-3}]
    for v in values:
        kk = {**p, **v}["k"]
        assert m.held_ratio(meas, vib, v) == pytest.approx(kk / (kk + p["m"] * p["g"] * p["lc"]), rel=1e-9)
    sc = make_scenario("step", period_s=d.sampling.control_period_s, duration_s=10.0,
                       amplitude_m=d.simulation.amplitude)
    batch = simulate_batch(d, values, sc, workers=1)
    move = sc.moves[-1]
    nominal = m.held_ratio(meas, vib)
    for i, v in enumerate(values):
        one = simulate(d, make_controller(d), sc, params=v)
        got, want = batch.settling_time_s[i], one.metrics["settling_time_s"]
        assert want is not None and got == pytest.approx(want, abs=1e-12)
        assert batch.overshoot_pct[i] == pytest.approx(one.metrics["overshoot_pct"], rel=1e-9, abs=1e-12)
        own = m.held_ratio(meas, vib, v)
        if v:
            end = one.vibration[-1]
            assert abs(end - move.after_m * own) < abs(end - move.after_m * nominal)
            at_nominal = move_metrics(one.t, one.vibration, move, held_ratio=nominal).settling_time_s
            assert at_nominal is not None and abs(at_nominal - want) > 0.1
