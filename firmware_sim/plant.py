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
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
import sympy

from codegen.cbuild import build_module
from codegen.models import pendulum
from codegen.models.pendulum import PendulumParameters

__all__ = ["PlantKernel", "plant_kernel", "PlantBatch", "coefficients", "accelerations"]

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
             f"#define NQ {len(q)}", f"#define NP {len(names)}", "#include <math.h>",
             "static void plant_h(const double *p, const double *q, const double *qd, double *h)", "{"]
    for sym, expr in temps:
        lines.append(f"    const double {sym} = {sympy.ccode(expr)};")
    for i, expr in enumerate(reduced):
        lines.append(f"    h[{i}] = {sympy.ccode(expr)};")
    lines += ["}", "static void plant_b(const double *p, double *b)", "{", "    (void)p;"]
    for i, expr in enumerate(b):
        lines.append(f"    b[{i}] = {sympy.ccode(sympy.Float(expr) if expr.is_number else expr)};")
    lines += ["}", "static void plant_row(const double *p, double *row)", "{", "    (void)p;"]
    for i, expr in enumerate(row):
        lines.append(f"    row[{i}] = {sympy.ccode(sympy.Float(expr) if expr.is_number else expr)};")
    lines.append("}")
    rk4 = (resources.files("firmware_sim") / "rk4.c").read_text()
    return "\n".join(lines) + "\n" + rk4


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
    mod = build_module(f"plant_{variant}", _CDEF, _c_source(variant))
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
