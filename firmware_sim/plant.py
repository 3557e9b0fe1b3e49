"""The nonlinear plant of the simulator, compiled from its symbolic model.

The equations of motion of a model variant (``codegen.models.pendulum``) are
``M q'' = B F - h(q, q')`` with a constant mass matrix M (both variants keep the
paper's linear horizontal kinematics) and h holding friction, gravity (through
the exact sines) and any velocity terms. ``h`` and ``B`` are turned into C by
sympy (``cse`` + ``ccode``), prepended to the hand-written RK4 of ``rk4.c``
and compiled once with cffi; the binary is cached by content hash. A C kernel
is what makes 100x real time possible with a Python controller in the loop
and 1,000 plants in a batch.

State: ``[x, theta1, theta2, x', theta1', theta2']`` (m, rad, m/s, rad/s).

Any other plant (the ``ode`` and ``lti`` kinds, which give their equations as a
:class:`~codegen.models.kinds.base.SymbolicSystem`) gets a kernel generated the
same way from its own equations (:mod:`firmware_sim.symbolic_kernel`).
:class:`PlantSimulator` steps one such plant period by period and records its
named outputs (:class:`PendulumSimulator` is the pendulum behind the same
interface, :func:`plant_simulator` picks one); :class:`PlantBatch` (pendulum)
and :class:`SymbolicPlantBatch` step many plants in one C call per period.
A linear plant is stepped exactly (ZOH) unless RK4 is asked for; an RK4 step
that is unstable for the plant's poles at the origin is refused
(:func:`check_rk4_step`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
import sympy

from codegen.cbuild import build_module
from codegen.models import pendulum
from codegen.models.pendulum import PendulumParameters
from firmware_sim.loop_kernel import KERNEL_FUNCTIONS, LOOP_CDEF, LOOP_FLAGS, loop_source, math_header

__all__ = ["PlantKernel", "plant_kernel", "PlantBatch", "coefficients", "accelerations", "PlantSimulator",
           "PendulumSimulator", "Recording", "plant_simulator", "SymbolicPlantBatch", "pendulum_output_rows",
           "rk4_stable", "check_rk4_step"]

_CDEF = """
void plant_step(double *state, const double *coef, double force, double period, int substeps, double *record);
void plant_step_batch(int n, double *state, const double *coef, const double *force, double period, int substeps);
void plant_step_batch_out(int n, double *state, const double *coef, const double *force, double period,
                          int substeps, double *payload, double *payload_acc);
int plant_state_size(void);
int plant_coef_size(void);
"""


def _h_and_b(variant: str):
    sys_ = pendulum.system(variant)
    _, q, qd, qdd, F = pendulum.symbols()
    mass = sys_.mass_matrix
    if any(sympy.diff(mass, qi) != sympy.zeros(*mass.shape) for qi in q):
        raise NotImplementedError(f"variant {variant!r}: the simulator kernel needs a constant mass matrix")
    zero_acc = {a: 0 for a in qdd}
    b = [sympy.diff(eq, F) * -1 for eq in sys_.equations]          # equations are ... - B F
    h = [sympy.expand(eq.subs(zero_acc).subs(F, 0)) for eq in sys_.equations]
    return h, b


def _ccode(expr) -> str:
    """C of a kernel expression (sin and cos: cg_math.h's, :data:`~firmware_sim.loop_kernel.KERNEL_FUNCTIONS`)."""
    return sympy.ccode(expr, user_functions=KERNEL_FUNCTIONS)


def _c_source(variant: str) -> str:
    params, q, qd, _, _ = pendulum.symbols()
    names = PendulumParameters.names()
    h, b = _h_and_b(variant)
    subs = {params[n]: sympy.Symbol(f"p[{i}]") for i, n in enumerate(names)}
    subs.update({qi: sympy.Symbol(f"q[{i}]") for i, qi in enumerate(q)})
    subs.update({vi: sympy.Symbol(f"qd[{i}]") for i, vi in enumerate(qd)})
    h = [e.xreplace(subs) for e in h]
    b = [e.xreplace(subs) for e in b]
    payload = pendulum.payload_position_expr(variant)
    row = [sympy.diff(payload, qi).xreplace(subs) for qi in q]
    temps, reduced = sympy.cse(h, symbols=sympy.numbered_symbols("t"))
    lines = [f"/* generated from the Lagrange derivation of variant '{variant}' */",
             f"#define NQ {len(q)}", f"#define NP {len(names)}", "#include <math.h>", math_header(),
             "CG_INLINE void plant_h(const double *p, const double *q, const double *qd, double *h)", "{"]
    for sym, expr in temps:
        lines.append(f"    const double {sym} = {_ccode(expr)};")
    for i, expr in enumerate(reduced):
        lines.append(f"    h[{i}] = {_ccode(expr)};")
    lines += ["}", "CG_INLINE void plant_b(const double *p, double *b)", "{", "    (void)p;"]
    for i, expr in enumerate(b):
        lines.append(f"    b[{i}] = {_ccode(sympy.Float(expr) if expr.is_number else expr)};")
    lines += ["}", "CG_INLINE void plant_row(const double *p, double *row)", "{", "    (void)p;"]
    for i, expr in enumerate(row):
        lines.append(f"    row[{i}] = {_ccode(sympy.Float(expr) if expr.is_number else expr)};")
    lines.append("}")
    rk4 = (resources.files("firmware_sim") / "rk4.c").read_text()
    return "\n".join(lines) + "\n" + rk4 + "\n" + loop_source()


@dataclass
class PlantKernel:
    """The compiled plant of one variant."""

    variant: str
    ffi: Any               # cffi.FFI (cffi has no type information)
    lib: Any               # the compiled extension: its C functions as attributes
    state_size: int
    coef_size: int


@cache
def plant_kernel(variant: str = "paper") -> PlantKernel:
    """Compile (or load from cache) the C plant of a variant."""
    mod = build_module(f"plant_{variant}", _CDEF + LOOP_CDEF, _c_source(variant), extra_compile_args=LOOP_FLAGS)
    return PlantKernel(variant, mod.ffi, mod.lib, mod.lib.plant_state_size(), mod.lib.plant_coef_size())


@cache
def _mass_fn(variant: str):
    params = pendulum.symbols()[0]
    args = [params[n] for n in PendulumParameters.names()]
    return sympy.lambdify(args, pendulum.system(variant).mass_matrix, modules="numpy")


def coefficients(params: PendulumParameters, variant: str) -> np.ndarray:
    """The kernel's per-plant coefficient vector: parameters, then the inverse mass matrix."""
    values = [getattr(params, n) for n in PendulumParameters.names()]
    minv = np.linalg.inv(np.asarray(_mass_fn(variant)(*values), dtype=float))
    return np.concatenate([np.asarray(values, dtype=float), minv.reshape(-1)])


@cache
def _h_numpy(variant: str):
    params, q, qd, _, _ = pendulum.symbols()
    h, b = _h_and_b(variant)
    args = [params[n] for n in PendulumParameters.names()] + list(q) + list(qd)
    return sympy.lambdify(args, h, modules="numpy"), sympy.lambdify(args, b, modules="numpy")


def accelerations(params: PendulumParameters, variant: str, states: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """q'' at each recorded state under the force applied from that instant (vectorized numpy).

    Parameters
    ----------
    states : ndarray (n, 6)
    forces : ndarray (n,)
        N.

    Returns
    -------
    ndarray (n, 3): x'' (m/s^2), theta1'', theta2'' (rad/s^2).
    """
    h_fn, b_fn = _h_numpy(variant)
    values = [getattr(params, n) for n in PendulumParameters.names()]
    cols = [states[:, i] for i in range(6)]
    n = states.shape[0]
    h = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in h_fn(*values, *cols)], axis=1)
    b = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in b_fn(*values, *cols)], axis=1)
    minv = coefficients(params, variant)[len(values):].reshape(3, 3)
    r = b * forces[:, None] - h
    return r @ minv.T


class PlantBatch:
    """Many plants of one variant stepped together (one C call per control period).

    Parameters
    ----------
    params : sequence of PendulumParameters
    variant : str
    period_s : float
        Control period (s): the force is held over it (zero-order hold).
    substeps : int
        RK4 steps per period.
    """

    def __init__(self, params, variant: str, period_s: float, substeps: int = 1):
        self.kernel = plant_kernel(variant)
        self.n = len(params)
        self.period_s = float(period_s)
        self.substeps = int(substeps)
        self.coef = np.ascontiguousarray(np.stack([coefficients(p, variant) for p in params]))
        self.state = np.zeros((self.n, self.kernel.state_size))
        ffi = self.kernel.ffi
        self._state_p = ffi.cast("double *", ffi.from_buffer(self.state))
        self._coef_p = ffi.cast("double *", ffi.from_buffer(self.coef))

        self.payload = np.zeros(self.n)
        self.payload_accel = np.zeros(self.n)
        self._pay_p = ffi.cast("double *", ffi.from_buffer(self.payload))
        self._acc_p = ffi.cast("double *", ffi.from_buffer(self.payload_accel))

    def step(self, force: np.ndarray) -> None:
        """Advance every plant by one period under ``force`` (N, shape (n,)).

        Before stepping, :attr:`payload` and :attr:`payload_accel` receive each
        plant's payload position (m) and acceleration (m/s^2) at the start of the
        period under that force.
        """
        force = np.ascontiguousarray(force, dtype=float)
        ffi = self.kernel.ffi
        self.kernel.lib.plant_step_batch_out(self.n, self._state_p, self._coef_p,
                                             ffi.cast("double *", ffi.from_buffer(force)), self.period_s,
                                             self.substeps, self._pay_p, self._acc_p)


# ------------------------------------------------------------------ any plant, one at a time
def pendulum_output_rows(params: PendulumParameters, variant: str) -> dict[str, np.ndarray]:
    """Each pendulum output as a row over q = [x, theta1, theta2]: output = row @ q (m or rad).

    The names are those of :data:`codegen.models.kinds.pendulum2.OUTPUTS`; the payload row is
    the variant's kinematics (:attr:`codegen.models.linear.LinearModel.payload_row`).
    """
    from codegen.models.linear import linear_model

    return {"slider": np.array([1.0, 0.0, 0.0]), "payload": linear_model(params, variant).payload_row,
            "theta1": np.array([0.0, 1.0, 0.0]), "theta2": np.array([0.0, 0.0, 1.0])}


@dataclass
class Recording:
    """What a simulator recorded: one row per control period, taken at the period's start.

    Attributes
    ----------
    states : ndarray (n, n_states)
        Plant state before that period's input acts (pendulum: m, rad, m/s, rad/s; other kinds:
        the model's states in their units, then the integral of the integrated output if any).
    inputs : ndarray (n,)
        Plant input held over the period (plant-input units).
    outputs : dict name -> ndarray (n,)
        Every named output of the plant (its unit), under that period's input.
    vibration_accel : ndarray (n,)
        Second time derivative of the vibration output (its unit / s^2) under that period's input:
        from the equations of motion (the pendulum's accelerations, or the second Lie derivative
        of the output of a :class:`SymbolicSystem`), not a finite difference.
    integral : ndarray (n,) or None
        Integral of the integrated output from t = 0 (its unit x s), where one was asked for.
    """

    states: np.ndarray
    inputs: np.ndarray
    outputs: dict
    vibration_accel: np.ndarray
    integral: np.ndarray | None

    def every(self, m: int) -> Recording:
        """The rows of every ``m``-th step (a recording at ``m`` steps per control period, read at the control
        periods); the input of each is the one held at the end of its ``m`` steps."""
        return Recording(states=self.states[::m], inputs=self.inputs.reshape(-1, m)[:, -1],
                         outputs={k: v[::m] for k, v in self.outputs.items()},
                         vibration_accel=self.vibration_accel[::m],
                         integral=None if self.integral is None else self.integral[::m])


class _Simulator(ABC):
    """What both simulators share: recording rows and the held input."""

    output_names: tuple[str, ...]
    state: np.ndarray
    period_s: float
    substeps: int
    vibration_output: str
    integrate_output: str | None

    def _init_common(self, period_s: float, substeps: int) -> None:
        if not (math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"period_s: got {period_s!r}, expected a period > 0 (s)")
        if int(substeps) < 1:
            raise ValueError(f"substeps: got {substeps!r}, expected an integer >= 1")
        self.period_s = float(period_s)
        self.substeps = int(substeps)
        self.held_input = 0.0
        self._k = 0
        self._n = 0
        self._inputs: list[float] = []

    def _check_output(self, name: str, what: str) -> int:
        if name not in self.output_names:
            raise KeyError(f"{what}: got {name!r}, expected an output of the plant ({', '.join(self.output_names)})")
        return self.output_names.index(name)

    def start_recording(self, n: int) -> None:
        """Record the next ``n`` periods (an earlier recording is dropped)."""
        self._n = int(n)
        self._k = 0
        self._inputs = []
        self._alloc(self._n)

    @abstractmethod
    def _alloc(self, n: int) -> None:
        """Allocate the recording arrays for ``n`` periods."""


class PendulumSimulator(_Simulator):
    """The paper's pendulum (kind ``pendulum2``) behind the :class:`PlantSimulator` interface.

    Steps with today's compiled kernel (:func:`plant_kernel`), so its trajectories are those of
    the closed loop before plant kinds existed, bit for bit. Its outputs are the slider, the
    payload (m) and the two link angles (rad).

    Parameters
    ----------
    params : PendulumParameters
    variant : {"paper", "relative"}
    period_s : float
        Control period (s); the input (force, N) is held over it.
    substeps : int
        RK4 steps per period.
    vibration_output : str
        Output whose acceleration is recorded (default ``"payload"``).
    """

    def __init__(self, params: PendulumParameters, variant: str, period_s: float, substeps: int = 1,
                 vibration_output: str = "payload"):
        from codegen.models.kinds.pendulum2 import OUTPUTS

        self._init_common(period_s, substeps)
        self.params = params
        self.variant = variant
        self.output_names = tuple(s.name for s in OUTPUTS)
        self.vibration_output = vibration_output
        self._check_output(vibration_output, "vibration_output")
        self.integrate_output = None
        self.kernel = plant_kernel(variant)
        ffi = self.kernel.ffi
        self.state = np.zeros(self.kernel.state_size)
        self.coef = np.ascontiguousarray(coefficients(params, variant))
        self._sp = ffi.cast("double *", ffi.from_buffer(self.state))
        self._cp = ffi.cast("double *", ffi.from_buffer(self.coef))
        self._rows = pendulum_output_rows(params, variant)
        self._traj = np.zeros((0, self.kernel.state_size))
        self._tp = ffi.NULL

    def _alloc(self, n: int) -> None:
        ffi = self.kernel.ffi
        self._traj = np.zeros((n, self.kernel.state_size))
        self._tp = ffi.cast("double *", ffi.from_buffer(self._traj)) if n else ffi.NULL

    def reader(self, name: str):
        """A function of no arguments returning output ``name`` at the current state (m or rad)."""
        i = self._check_output(name, "output")
        sp = self._sp
        if name == "slider":
            return lambda: sp[0]
        row = [float(v) for v in self._rows[self.output_names[i]]]
        return lambda: row[0] * sp[0] + row[1] * sp[1] + row[2] * sp[2]

    def output(self, name: str) -> float:
        """Output ``name`` at the current state (m or rad)."""
        return float(self.reader(name)())

    def step(self, u: float) -> None:
        """Advance one period under the force ``u`` (N), recording the start of the period if asked."""
        lib = self.kernel.lib
        if self._k < self._n:
            lib.plant_step(self._sp, self._cp, u, self.period_s, self.substeps, self._tp + self.kernel.state_size
                           * self._k)
            self._inputs.append(u)
            self._k += 1
        else:
            lib.plant_step(self._sp, self._cp, u, self.period_s, self.substeps, self.kernel.ffi.NULL)
        self.held_input = u

    def recording(self) -> Recording:
        """The recorded periods; outputs and the vibration acceleration computed from the states."""
        traj = self._traj[:self._k]
        force = np.asarray(self._inputs, dtype=float)
        outputs = {"slider": traj[:, 0].copy()}
        for name in self.output_names[1:]:
            outputs[name] = traj[:, :3] @ self._rows[name]
        acc = accelerations(self.params, self.variant, traj, force) @ self._rows[self.vibration_output]
        return Recording(states=traj, inputs=force, outputs=outputs, vibration_accel=acc, integral=None)


@cache
def _linear_fn(system):
    """(A, B, C, D) as numpy arrays from the parameter values, for a linear system."""
    from firmware_sim.symbolic_kernel import linear_matrices

    return sympy.lambdify(list(system.parameters), list(linear_matrices(system)), modules="numpy")


@cache
def _linear(system) -> bool:
    from firmware_sim.symbolic_kernel import check_system, is_linear

    check_system(system)       # before sympy.lambdify or C sees an expression
    return is_linear(system)


def rk4_stable(poles, step_s: float) -> bool:
    """True if RK4 at ``step_s`` (s) damps every pole with Re <= 0 (rad/s) as the plant does.

    RK4 multiplies a mode e^(lambda t) by R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, z = lambda h,
    per step; it is stable for the mode where |R(z)| <= 1 (|z| up to 2.78 on the real axis,
    2.83 on the imaginary one). Growing modes (Re > 0) are the plant's own and not judged.
    """
    z = np.asarray(poles, dtype=complex) * step_s
    z = z[z.real <= 0.0]
    r = 1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0
    return bool(np.all(np.abs(r) <= 1.0 + 1e-9))


@cache
def _jacobian_fn(system):
    """df/dx at x = 0, u = 0 as a numpy function of the parameter values."""
    xs = list(system.states)
    zero = {v: 0 for v in (*xs, system.input)}
    jac = sympy.Matrix(list(system.derivatives)).jacobian(xs).xreplace(zero)
    return sympy.lambdify(list(system.parameters), jac, modules="numpy")


def check_rk4_step(system, values: np.ndarray, period_s: float, substeps: int) -> None:
    """Refuse an RK4 step that is unstable for the plant's linearization at the origin.

    Parameters
    ----------
    values : ndarray
        The parameter values, in the system's order.

    Raises
    ------
    ValueError
        Naming the smallest number of substeps that is stable, when ``substeps`` is not. A
        linearization that is not finite at the origin (a model singular there) cannot be
        judged and raises too.
    """
    with np.errstate(all="ignore"):
        jac = np.atleast_2d(np.asarray(_jacobian_fn(system)(*values[:len(system.parameters)]), dtype=float))
    if not np.all(np.isfinite(jac)):
        raise ValueError("the plant's linearization at the origin is not finite: the RK4 step cannot be checked "
                         "(write the model so that x = 0, u = 0 is a regular point)")
    poles = np.linalg.eigvals(jac)
    if rk4_stable(poles, period_s / substeps):
        return
    need = next((s for s in range(substeps + 1, 100_001) if rk4_stable(poles, period_s / s)), None)
    fastest = poles[np.argmax(np.abs(poles))]
    raise ValueError(f"substeps: got {substeps}, expected {'>= ' + str(need) if need else 'far more'} (RK4 at "
                     f"{period_s / substeps:g} s is unstable for the plant's pole at {fastest:.4g} rad/s; raise "
                     "simulation.rk4_substeps)")


class _ModelKernel:
    """The compiled kernel of a model with state equations and its coefficient vectors."""

    def __init__(self, model, period_s: float, integrate: int | None, acc: int, method: str):
        from firmware_sim.symbolic_kernel import METHODS, symbolic_kernel, zoh_kernel

        system = model.symbolic()
        if system is None:
            raise ValueError(f"plant kind {model.kind!r} has its own kernel (the pendulum's), not state equations")
        if method not in METHODS:
            raise ValueError(f"method: got {method!r}, expected one of {', '.join(METHODS)}")
        linear = _linear(system)
        if method == "zoh" and not linear:
            raise ValueError("method: got 'zoh', expected 'rk4' or 'auto' (the plant's equations are not linear)")
        self.method = "zoh" if method == "zoh" or (method == "auto" and linear) else "rk4"
        self.system = system
        self.period_s = float(period_s)
        self.integrate, self.acc = integrate, acc
        self.names = tuple(p.name for p in model.parameters)
        self.kernel = zoh_kernel(system, integrate) if self.method == "zoh" else symbolic_kernel(system, integrate, acc)

    def coefficients(self, values, substeps: int) -> np.ndarray:
        """The kernel's coefficient vector for parameter values (a complete mapping or a sequence).

        With RK4, first :func:`check_rk4_step` for these values at ``substeps`` steps per period.
        """
        from firmware_sim.symbolic_kernel import coefficient_vector, zoh_coefficients

        vec = coefficient_vector(self.system, values, self.names)
        if self.method == "rk4":
            check_rk4_step(self.system, vec, self.period_s, substeps)
            return vec
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in _linear_fn(self.system)(
            *vec[:len(self.names)]))
        return zoh_coefficients(A, B, C, D, self.period_s, self.integrate, self.acc)


class PlantSimulator(_Simulator):
    """One plant given as state equations (kinds ``ode``, ``lti``), stepped period by period.

    The input is held over each period (zero-order hold) and the state advanced by
    ``substeps`` RK4 steps of the generated kernel (:mod:`firmware_sim.symbolic_kernel`).

    Parameters
    ----------
    model : PlantModel
        A model whose :meth:`~codegen.models.kinds.base.PlantModel.symbolic` is not None.
    values : mapping name -> float, or sequence of float, optional
        Parameter values (each in its unit); a mapping may give only some (the others nominal),
        a sequence gives all in the order of ``model.parameters``. Default: nominal.
    period_s : float
        Control period (s).
    substeps : int
        RK4 steps per period.
    integrate_output : str, optional
        Output whose integral from t = 0 is carried as an extra state (its unit x s): the
        position an encoder counts when the loop measures a speed.
    vibration_output : str, optional
        Output whose second time derivative is recorded (default: the first output).
    method : {"auto", "rk4", "zoh"}
        ``rk4``: the generated RK4 kernel, ``substeps`` steps per period. ``zoh``: exact stepping
        of a linear plant (``substeps`` unused). ``auto`` (default): ``zoh`` where the equations
        are linear (the ``lti`` kind), ``rk4`` otherwise; see :mod:`firmware_sim.symbolic_kernel`.
    """

    def __init__(self, model, values=None, period_s: float = 1e-3, substeps: int = 1,
                 integrate_output: str | None = None, vibration_output: str | None = None, method: str = "auto"):
        from firmware_sim.symbolic_kernel import coefficient_vector

        self._init_common(period_s, substeps)
        self.model = model
        self.output_names = model.output_names()
        self.vibration_output = vibration_output or self.output_names[0]
        acc = self._check_output(self.vibration_output, "vibration_output")
        self.integrate_output = integrate_output
        integ = None if integrate_output is None else self._check_output(integrate_output, "integrate_output")
        mk = _ModelKernel(model, self.period_s, integ, acc, method)
        system = self.system = mk.system
        if len(self.output_names) != len(system.outputs):
            raise ValueError(f"the model names {len(self.output_names)} outputs and its equations give "
                             f"{len(system.outputs)}")
        self.method = mk.method
        self.kernel = mk.kernel
        self.names = mk.names
        self.values = _parameter_values(model, values)
        self.coef = np.ascontiguousarray(mk.coefficients(self.values, self.substeps))
        self._params = coefficient_vector(system, self.values, self.names)
        ffi = self.kernel.ffi
        self.state = np.zeros(self.kernel.state_size)
        self._sp = ffi.cast("double *", ffi.from_buffer(self.state))
        self._cp = ffi.cast("double *", ffi.from_buffer(self.coef))
        self._nx = len(system.states)
        self._alloc(0)

    def _alloc(self, n: int) -> None:
        ffi = self.kernel.ffi
        ns, ny = self.kernel.state_size, self.kernel.output_count
        self._traj = np.zeros((n, ns))
        self._y = np.zeros((n, ny))
        self._acc = np.zeros(n)
        if n:
            self._tp = ffi.cast("double *", ffi.from_buffer(self._traj))
            self._yp = ffi.cast("double *", ffi.from_buffer(self._y))
            self._ap = ffi.cast("double *", ffi.from_buffer(self._acc))
        else:
            self._tp = self._yp = self._ap = ffi.NULL

    @property
    def parameter_values(self) -> dict[str, float]:
        """The plant's parameter values, name -> value (each in its unit)."""
        return {n: float(v) for n, v in zip(self.names, self._params)}

    def reader(self, name: str):
        """A function of no arguments returning output ``name`` at the current state, under the
        input held over the period that just ended (a sensor samples before the new input acts;
        this matters only for an output with direct feedthrough)."""
        i = self._check_output(name, "output")
        lib, sp, cp = self.kernel.lib, self._sp, self._cp
        return lambda: lib.plant_output(sp, cp, self.held_input, i)

    def output(self, name: str) -> float:
        """Output ``name`` at the current state under the held input (its unit)."""
        return float(self.reader(name)())

    def integral_reader(self):
        """A function of no arguments returning the integral of :attr:`integrate_output` (unit x s)."""
        if self.integrate_output is None:
            raise ValueError("this simulator integrates no output (integrate_output=None)")
        sp, i = self._sp, self._nx
        return lambda: sp[i]

    @property
    def integral(self) -> float:
        """The integral of :attr:`integrate_output` since t = 0 (its unit x s)."""
        return float(self.integral_reader()())

    def set_state(self, x) -> None:
        """Set the model's states (not the integral) to ``x`` (each in its unit)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self._nx,):
            raise ValueError(f"state: got shape {x.shape}, expected ({self._nx},)")
        self.state[:self._nx] = x

    def step(self, u: float) -> None:
        """Advance one period under the input ``u`` (plant-input units), recording its start if asked."""
        lib = self.kernel.lib
        k = self._k
        if k < self._n:
            ns, ny = self.kernel.state_size, self.kernel.output_count
            lib.plant_step(self._sp, self._cp, u, self.period_s, self.substeps, self._tp + ns * k, self._yp + ny * k,
                           self._ap + k)
            self._inputs.append(u)
            self._k = k + 1
        else:
            null = self.kernel.ffi.NULL
            lib.plant_step(self._sp, self._cp, u, self.period_s, self.substeps, null, null, null)
        self.held_input = u

    def recording(self) -> Recording:
        """The recorded periods (see :class:`Recording`)."""
        k = self._k
        outputs = {name: self._y[:k, i].copy() for i, name in enumerate(self.output_names)}
        integral = self._traj[:k, self._nx].copy() if self.integrate_output is not None else None
        return Recording(states=self._traj[:k], inputs=np.asarray(self._inputs, dtype=float), outputs=outputs,
                         vibration_accel=self._acc[:k].copy(), integral=integral)


def _parameter_values(model, values) -> dict[str, float] | list[float]:
    """``values`` completed with the model's nominal values (a mapping), or as given (a sequence)."""
    if values is None:
        return model.nominal_values()
    if isinstance(values, Mapping):
        known = {p.name for p in model.parameters}
        unknown = sorted(set(values) - known)
        if unknown:
            raise KeyError(f"unknown parameter(s) {', '.join(unknown)}; the model's are {', '.join(sorted(known))}")
        return {**model.nominal_values(), **{k: float(v) for k, v in values.items()}}
    return [float(v) for v in values]


def plant_simulator(model, values, period_s: float, substeps: int = 1, *, integrate_output: str | None = None,
                    vibration_output: str | None = None, variant: str | None = None, method: str = "auto"):
    """A :class:`PlantSimulator`, or a :class:`PendulumSimulator` for the pendulum.

    Parameters
    ----------
    model : PlantModel or None
        None or a model without state equations (``pendulum2``): the pendulum, with ``values``
        a :class:`PendulumParameters` and ``variant`` its model variant.
    values : mapping, sequence or PendulumParameters
    """
    if model is None or model.symbolic() is None:
        if not isinstance(values, PendulumParameters) or variant is None:
            raise ValueError("the pendulum's simulator needs PendulumParameters and a variant")
        if integrate_output is not None:
            raise ValueError("integrate_output: the pendulum's kernel integrates no output")
        return PendulumSimulator(values, variant, period_s, substeps, vibration_output or "payload")
    return PlantSimulator(model, values, period_s, substeps, integrate_output, vibration_output, method)


# ------------------------------------------------------------------ any plant, many at once
class SymbolicPlantBatch:
    """Many plants of one :class:`SymbolicSystem` model stepped together (one C call per period).

    Parameters
    ----------
    model : PlantModel
        With state equations (kinds ``ode``, ``lti``).
    values : sequence
        One parameter set per plant: mappings name -> value (the others nominal) or sequences in
        the order of ``model.parameters``, or an array (n, n_parameters).
    period_s : float
        Control period (s).
    substeps : int
        RK4 steps per period.
    integrate_output, vibration_output, method : str, optional
        As :class:`PlantSimulator`.
    """

    def __init__(self, model, values, period_s: float, substeps: int = 1, integrate_output: str | None = None,
                 vibration_output: str | None = None, method: str = "auto"):
        self.output_names = model.output_names()
        self.vibration_output = vibration_output or self.output_names[0]
        if self.vibration_output not in self.output_names:
            raise KeyError(f"vibration_output: got {self.vibration_output!r}, expected an output of the plant "
                           f"({', '.join(self.output_names)})")
        if integrate_output is not None and integrate_output not in self.output_names:
            raise KeyError(f"integrate_output: got {integrate_output!r}, expected an output of the plant "
                           f"({', '.join(self.output_names)})")
        self.integrate_output = integrate_output
        integ = None if integrate_output is None else self.output_names.index(integrate_output)
        mk = _ModelKernel(model, period_s, integ, self.output_names.index(self.vibration_output), method)
        system = mk.system
        self.method = mk.method
        self.kernel = mk.kernel
        names = [p.name for p in model.parameters]
        sets = [_parameter_values(model, v) for v in values]
        #: Each plant's parameter values, name -> value (each in its unit).
        self.parameter_values = [v if isinstance(v, dict) else dict(zip(names, v)) for v in sets]
        rows = [mk.coefficients(v, int(substeps)) for v in sets]
        self.n = len(rows)
        self.period_s = float(period_s)
        self.substeps = int(substeps)
        self.coef = np.ascontiguousarray(np.stack(rows)) if rows else np.zeros((0, self.kernel.coef_size))
        self.state = np.zeros((self.n, self.kernel.state_size))
        self.outputs = np.zeros((self.n, self.kernel.output_count))
        self.vibration_accel = np.zeros(self.n)
        self.held_input = np.zeros(self.n)
        ffi = self.kernel.ffi
        self._state_p = ffi.cast("double *", ffi.from_buffer(self.state))
        self._coef_p = ffi.cast("double *", ffi.from_buffer(self.coef))
        self._y_p = ffi.cast("double *", ffi.from_buffer(self.outputs))
        self._acc_p = ffi.cast("double *", ffi.from_buffer(self.vibration_accel))
        self._held_p = ffi.cast("double *", ffi.from_buffer(self.held_input))
        self._nx = len(system.states)
        self._read = np.zeros((self.n, self.kernel.output_count))
        self._read_p = ffi.cast("double *", ffi.from_buffer(self._read))

    def read(self, name: str) -> np.ndarray:
        """Output ``name`` of every plant at the current state under the held input (a copy)."""
        self.kernel.lib.plant_outputs_batch(self.n, self._state_p, self._coef_p, self._held_p, self._read_p)
        return self._read[:, self.output_names.index(name)].copy()

    @property
    def integral(self) -> np.ndarray:
        """Each plant's integral of :attr:`integrate_output` since t = 0 (a copy)."""
        if self.integrate_output is None:
            raise ValueError("this batch integrates no output (integrate_output=None)")
        return self.state[:, self._nx].copy()

    def step(self, u: np.ndarray) -> None:
        """Advance every plant one period under ``u`` (shape (n,), plant-input units).

        Before stepping, :attr:`outputs` (n, n_outputs) and :attr:`vibration_accel` (n,) receive
        each plant's outputs and vibration-output acceleration at the start of the period under ``u``.
        """
        self.held_input[:] = u
        self.kernel.lib.plant_step_batch(self.n, self._state_p, self._coef_p, self._held_p, self.period_s,
                                         self.substeps, self._y_p, self._acc_p)
