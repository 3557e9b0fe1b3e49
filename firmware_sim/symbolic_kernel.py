"""The generated RK4 kernel of a plant given as state equations (:class:`SymbolicSystem`).

The ``ode`` and ``lti`` plant kinds hand the simulator ``x' = f(x, u, p)`` and
``y = h(x, u, p)`` as sympy expressions. This module checks every node of those
expressions against the whitelist of :mod:`codegen.expr` (numbers, the model's
own symbols, ``+ - * / **`` and its functions), renames every symbol to an
index (``p[i]``, ``x[i]``, ``u``: no name from a design file reaches the C),
prints ``cse`` + ``ccode`` of f, of the outputs, of the integrand of an
augmented state and of the second time derivative of one output, and prepends
that to the hand-written RK4 of ``rk4_ode.c``. The module is compiled with
:func:`codegen.cbuild.build_module` (``-ffp-contract=off``, cached by content
hash) once per distinct source.

Augmented state: with ``integrate`` set to an output index the state gains one
element, the integral of that output from t = 0 (output units x s), integrated by
the same RK4 stages as the plant (an encoder-derived speed sensor counts the
position while the plant's output is the speed).

Linear plants (the ``lti`` kind, or an ``ode`` whose equations are linear) can
instead be stepped exactly: ``zoh`` computes ``[[Ad, Bd], [0, 1]] = expm([[A, B],
[0, 0]] T)`` per plant (``rk4_ode.c``'s entry points, in ``zoh.c``). ``auto`` picks
it for every linear system, because it has no step-size error and no stability
limit: an lti motor model's electrical pole (L/R of a fraction of a millisecond)
is beyond RK4's stability region at a 1 ms period with one substep.

Acceleration: ``acc`` is the second derivative in time of one output along the
flow with the input held (the second Lie derivative ``L_f L_f h``), exact for
the model, not a finite difference; at a period boundary the input steps, so it
is the value just after the step, as the pendulum's payload acceleration is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import numpy as np
import sympy
from sympy.printing.c import C99CodePrinter

from codegen.cbuild import build_module
from codegen.models.kinds.base import SymbolicSystem
from firmware_sim.loop_kernel import KERNEL_FUNCTIONS, LOOP_CDEF, LOOP_FLAGS, loop_source, math_header

__all__ = ["SymbolicKernel", "symbolic_kernel", "kernel_source", "check_expression", "coefficient_vector",
           "check_system", "is_linear", "linear_matrices", "zoh_kernel", "zoh_coefficients", "METHODS"]

METHODS = ("auto", "rk4", "zoh")
"""Integration methods: ``rk4`` (the generated kernel), ``zoh`` (exact for a linear plant),
``auto`` (``zoh`` where the equations are linear, else ``rk4``)."""

_CDEF = """
void plant_outputs(const double *state, const double *coef, double u, double *y);
double plant_output(const double *state, const double *coef, double u, int i);
void plant_step(double *state, const double *coef, double u, double period, int substeps, double *record,
                double *y, double *acc);
void plant_outputs_batch(int n, const double *state, const double *coef, const double *u, double *y);
void plant_step_batch(int n, double *state, const double *coef, const double *u, double period, int substeps,
                      double *y, double *acc);
int plant_state_size(void);
int plant_coef_size(void);
int plant_output_count(void);
"""

# sympy function classes allowed in a kernel: those codegen.expr builds (sqrt is a power).
_FUNCTIONS = (sympy.sin, sympy.cos, sympy.tan, sympy.sinh, sympy.cosh, sympy.tanh, sympy.atan, sympy.exp,
              sympy.log, sympy.Abs)


class _Printer(C99CodePrinter):
    """C99 printer whose constants need no macro and convert back to the same double."""

    def _print_Float(self, expr):
        value = float(expr)
        if not math.isfinite(value):
            raise ValueError(f"non-finite constant {value!r} in a plant expression")
        return repr(value)

    def _print_Integer(self, expr):
        # A C int literal overflows past 2^31 (and is an error past 2^63): large ones become doubles.
        value = int(expr)
        return str(value) if abs(value) < 2**31 else repr(float(value))

    def _print_Pi(self, expr):
        return repr(math.pi)

    def _print_Exp1(self, expr):
        return repr(math.e)


def _expr(value, what: str):
    """A sympy expression of the system as it is (a plain int or float becomes a sympy number; no text)."""
    if isinstance(value, bool):
        raise ValueError(f"{what}: got {value!r}, expected a sympy expression")
    if isinstance(value, int):
        return sympy.Integer(value)
    if isinstance(value, float):
        return sympy.Float(value)
    if not isinstance(value, sympy.Basic):
        raise ValueError(f"{what}: got {type(value).__name__}, expected a sympy expression")
    return value


def _c(expr) -> str:
    return _Printer({"user_functions": KERNEL_FUNCTIONS}).doprint(expr)


def check_expression(expr, allowed: frozenset, what: str) -> None:
    """Raise ``ValueError`` unless ``expr`` holds only whitelisted nodes and symbols of ``allowed``.

    Parameters
    ----------
    expr : sympy.Expr
    allowed : frozenset of sympy.Symbol
        The model's states, input and parameters.
    what : str
        Where the expression comes from, for the message (``"derivative of state 2"``).
    """
    for node in sympy.preorder_traversal(_expr(expr, what)):
        if isinstance(node, sympy.Symbol):
            if node not in allowed:
                raise ValueError(f"{what}: symbol {node} is not a state, the input or a parameter of the model")
        elif isinstance(node, (sympy.Integer, sympy.Rational, sympy.Float)):
            if not math.isfinite(float(node)):
                raise ValueError(f"{what}: non-finite constant {node}")
        elif node in (sympy.pi, sympy.E):
            continue
        elif isinstance(node, (sympy.Add, sympy.Mul, sympy.Pow)):
            continue
        elif isinstance(node, _FUNCTIONS):
            continue
        else:
            raise ValueError(f"{what}: {type(node).__name__} is not allowed in a plant expression "
                             "(numbers, the model's symbols, + - * / ** and sqrt exp log sin cos tan sinh cosh "
                             "tanh atan abs)")


def _lie(expr, states, f):
    """d expr / dt along x' = f with the input held: sum_i d expr / d x_i * f_i."""
    return sympy.Add(*[sympy.diff(expr, xi) * fi for xi, fi in zip(states, f)])


def check_system(system: SymbolicSystem) -> tuple[list, list]:
    """Check the sizes and every expression of ``system`` (:func:`check_expression`); returns (f, h).

    Every path to C or to :func:`sympy.lambdify` goes through this first.
    """
    states, params = tuple(system.states), tuple(system.parameters)
    nx, ny = len(states), len(system.outputs)
    if nx == 0 or len(system.derivatives) != nx:
        raise ValueError(f"a plant with {nx} states and {len(system.derivatives)} derivatives: expected one "
                         "derivative per state and at least one state")
    if ny == 0:
        raise ValueError("a plant with no outputs: expected at least one")
    symbols = (*states, system.input, *params)
    if not all(isinstance(v, sympy.Symbol) for v in symbols):
        raise ValueError("the states, the input and the parameters of a plant must be sympy Symbols")
    allowed = frozenset(symbols)
    if len(allowed) != nx + 1 + len(params):
        raise ValueError("the states, the input and the parameters of a plant must be distinct symbols")
    f = [_expr(e, f"derivative of state {i}") for i, e in enumerate(system.derivatives)]
    h = [_expr(e, f"output {i}") for i, e in enumerate(system.outputs)]
    for i, e in enumerate(f):
        check_expression(e, allowed, f"derivative of state {i}")
    for i, e in enumerate(h):
        check_expression(e, allowed, f"output {i}")
    return f, h


def kernel_source(system: SymbolicSystem, integrate: int | None = None, acc: int | None = None) -> str:
    """The C text of the kernel of ``system`` (see the module docstring).

    Parameters
    ----------
    integrate : int, optional
        Index of the output whose integral is an extra state.
    acc : int, optional
        Index of the output whose second time derivative ``plant_acc`` computes (0.0 when None).
    """
    f, h = check_system(system)
    states, params = tuple(system.states), tuple(system.parameters)
    nx, ny = len(states), len(h)
    for idx, name in ((integrate, "integrate"), (acc, "acc")):
        if idx is not None and not 0 <= idx < ny:
            raise ValueError(f"{name}: got output index {idx}, expected 0 .. {ny - 1}")
    subs = {s: sympy.Symbol(f"x[{i}]") for i, s in enumerate(states)}
    subs.update({s: sympy.Symbol(f"p[{i}]") for i, s in enumerate(params)})
    subs[system.input] = sympy.Symbol("u")
    np_ = max(len(params), 1)    # a model without parameters still gets a one-slot (unused) vector
    lines = ["/* generated from the plant's state equations (firmware_sim/symbolic_kernel.py) */",
             f"#define NX {nx}", f"#define NP {np_}", f"#define NY {ny}", f"#define NA {0 if integrate is None else 1}",
             "#include <math.h>", math_header()]

    def function(header: str, exprs: list, targets: list[str], ret: str | None = None) -> None:
        temps, reduced = sympy.cse([e.xreplace(subs) for e in exprs], symbols=sympy.numbered_symbols("t"))
        lines.extend([header, "{", "    (void)p; (void)x; (void)u;"])
        for sym, expr in temps:
            lines.append(f"    const double {sym} = {_c(expr)};")
        for target, expr in zip(targets, reduced):
            lines.append(f"    {target} = {_c(expr)};")
        if ret is not None:
            lines.append(f"    return {ret};")
        lines.append("}")

    function("CG_INLINE void plant_f(const double *p, const double *x, double u, double *dx)", f,
             [f"dx[{i}]" for i in range(nx)])
    function("CG_INLINE void plant_y(const double *p, const double *x, double u, double *y)", h,
             [f"y[{i}]" for i in range(ny)])
    if integrate is not None:
        function("CG_INLINE double plant_integrand(const double *p, const double *x, double u)", [h[integrate]],
                 ["const double r"], "r")
    a = sympy.Integer(0) if acc is None else _lie(_lie(h[acc], states, f), states, f)
    function("CG_INLINE double plant_acc(const double *p, const double *x, double u)", [a], ["const double r"], "r")
    rk4 = (resources.files("firmware_sim") / "rk4_ode.c").read_text()
    return "\n".join(lines) + "\n" + rk4 + "\n" + loop_source(state_equations=True)


@dataclass
class SymbolicKernel:
    """The compiled kernel of one system (see the module docstring)."""

    ffi: Any               # cffi.FFI (cffi has no type information)
    lib: Any               # the compiled extension: its C functions as attributes
    state_size: int        # states + augmented integral
    coef_size: int
    output_count: int
    integrate: int | None
    acc: int | None


@cache
def _compiled(source: str) -> tuple[Any, Any]:
    mod = build_module("plant_ode", _CDEF + LOOP_CDEF, source, extra_compile_args=LOOP_FLAGS)
    return mod.ffi, mod.lib


def symbolic_kernel(system: SymbolicSystem, integrate: int | None = None, acc: int | None = None) -> SymbolicKernel:
    """Compile (or load from the cache) the kernel of ``system``."""
    ffi, lib = _compiled(kernel_source(system, integrate, acc))
    return SymbolicKernel(ffi, lib, lib.plant_state_size(), lib.plant_coef_size(), lib.plant_output_count(),
                          integrate, acc)


def coefficient_vector(system: SymbolicSystem, values, names: tuple[str, ...]) -> np.ndarray:
    """The per-plant coefficient vector: the parameter values in the system's order.

    Parameters
    ----------
    values : mapping name -> float, or sequence of float in the order of ``names``
        Parameter values (each in its parameter's unit); a mapping may omit names (KeyError).
    names : tuple of str
        The model's parameter names, in the order of ``system.parameters``.
    """
    if len(names) != len(system.parameters):
        raise ValueError(f"{len(names)} parameter names for a system of {len(system.parameters)} parameters")
    if isinstance(values, Mapping):
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise KeyError(f"unknown parameter(s) {', '.join(unknown)}; the model's are {', '.join(names)}")
        vec = [float(values[n]) for n in names]
    else:
        vec = [float(v) for v in values]
        if len(vec) != len(names):
            raise ValueError(f"{len(vec)} parameter values, expected {len(names)} ({', '.join(names)})")
    if not all(math.isfinite(v) for v in vec):
        raise ValueError(f"parameter values must be finite, got {vec}")
    return np.asarray(vec if vec else [0.0], dtype=float)


def is_linear(system: SymbolicSystem) -> bool:
    """True if f and h are linear in the states and the input with no constant term (x = 0, u = 0 at rest).

    Each second derivative in the states and the input must vanish: first evaluated at a
    point (a nonlinear term shows at once, without a symbolic simplification), then, where
    that gives zero, simplified to zero.
    """
    variables = (*system.states, system.input)
    zero = {v: 0 for v in variables}
    # a generic point: the golden-ratio sequence keeps the values distinct and away from 0
    point = {v: sympy.Float(0.5 + (0.6180339887498949 * (i + 1)) % 1.0)
             for i, v in enumerate((*variables, *system.parameters))}

    def vanishes(e) -> bool:
        if e == 0:
            return True
        try:
            value = complex(e.xreplace(point).evalf())
        except (TypeError, ValueError):        # zoo or nan at the point: not a linear term
            return False
        if not (abs(value) < 1e-9):
            return False
        return sympy.simplify(e) == 0

    for i, e in enumerate((*system.derivatives, *system.outputs)):
        e = _expr(e, f"equation {i}")
        if not vanishes(e.xreplace(zero)):
            return False
        for v in variables:
            dv = sympy.diff(e, v)
            if not all(vanishes(sympy.diff(dv, w)) for w in variables):
                return False
    return True


def linear_matrices(system: SymbolicSystem) -> tuple[sympy.Matrix, sympy.Matrix, sympy.Matrix, sympy.Matrix]:
    """(A, B, C, D) of a linear system as sympy matrices of the parameters (see :func:`is_linear`).

    The Jacobians are taken at x = 0, u = 0: for a linear system they are constant, and a term
    that only simplifies to a constant (``(sin(x)**2 + cos(x)**2 - 1) * x``) leaves no state in them.
    """
    xs, u = list(system.states), [system.input]
    zero = {v: 0 for v in (*xs, *u)}
    f = sympy.Matrix([_expr(e, f"derivative of state {i}") for i, e in enumerate(system.derivatives)])
    h = sympy.Matrix([_expr(e, f"output {i}") for i, e in enumerate(system.outputs)])
    return (f.jacobian(xs).xreplace(zero), f.jacobian(u).xreplace(zero), h.jacobian(xs).xreplace(zero),
            h.jacobian(u).xreplace(zero))


def zoh_kernel(system: SymbolicSystem, integrate: int | None = None) -> SymbolicKernel:
    """Compile (or load from the cache) the exact ZOH kernel for the sizes of ``system``."""
    nx, ny = len(system.states), len(system.outputs)
    source = "\n".join(["/* exact ZOH stepping of a linear plant (firmware_sim/symbolic_kernel.py) */",
                        f"#define NX {nx}", f"#define NY {ny}", f"#define NA {0 if integrate is None else 1}",
                        math_header(), ""])
    source += (resources.files("firmware_sim") / "zoh.c").read_text() + "\n" + loop_source(state_equations=True)
    ffi, lib = _compiled(source)
    return SymbolicKernel(ffi, lib, lib.plant_state_size(), lib.plant_coef_size(), lib.plant_output_count(),
                          integrate, None)


def zoh_coefficients(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, period_s: float,
                     integrate: int | None, acc: int | None) -> np.ndarray:
    """One plant's coefficient vector of ``zoh.c`` (see its header) from numeric A, B, C, D.

    Parameters
    ----------
    A, B, C, D : ndarray (n, n), (n, 1), (p, n), (p, 1)
    period_s : float
        The period the input is held over (s).
    integrate, acc : int or None
        Index of the output integrated as an extra state, and of the output whose
        acceleration is computed (None: 0).
    """
    import scipy.linalg

    nx = A.shape[0]
    if integrate is not None:
        Aa = np.block([[A, np.zeros((nx, 1))], [C[integrate:integrate + 1], np.zeros((1, 1))]])
        Ba = np.vstack([B, D[integrate:integrate + 1]])
    else:
        Aa, Ba = A, B
    ns = Aa.shape[0]
    m = np.zeros((ns + 1, ns + 1))
    m[:ns, :ns] = Aa
    m[:ns, ns:] = Ba
    e = scipy.linalg.expm(m * period_s)
    if acc is None:
        a2, ab = np.zeros(nx), 0.0
    else:
        a2 = C[acc] @ A @ A
        ab = float(C[acc] @ A @ B[:, 0])
    vec = np.concatenate([e[:ns, :ns].reshape(-1), e[:ns, ns], C.reshape(-1), D[:, 0], a2, [ab]])
    if not np.all(np.isfinite(vec)):
        raise ValueError("the plant's ZOH matrices are not finite (a parameter value makes A unbounded)")
    return np.ascontiguousarray(vec, dtype=float)
