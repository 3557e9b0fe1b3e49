"""Symbolic Lagrange derivation for lumped multibody systems (sympy).

A system is a list of :class:`Body` objects, each with a horizontal position
(which carries its kinetic energy of translation), a height (which carries its
potential energy) and a rotational inertia with an angular velocity, plus a
Rayleigh dissipation function and the generalized input forces. From those,
:func:`derive` forms T, V and D and returns the equations of motion

    M(q) q'' + h(q, q') = Q u,

one row per generalized coordinate, as sympy expressions. Nothing in this
module knows about pendulums: the pendulum models build their bodies and call
it.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy

__all__ = ["Body", "MechanicalSystem", "derive"]


@dataclass(frozen=True)
class Body:
    """A rigid body of the lumped model.

    Attributes
    ----------
    name : str
    mass : sympy.Expr
        kg.
    horizontal : sympy.Expr
        Horizontal position of the centre of mass as a function of the
        coordinates (m). Only its velocity enters the kinetic energy.
    height : sympy.Expr
        Height of the centre of mass (m), for the potential energy m g h.
    inertia : sympy.Expr
        Moment of inertia about the centre of mass (kg m^2); 0 for a point mass.
    angular_velocity : sympy.Expr
        Absolute angular velocity of the body (rad/s) as a function of the
        coordinate rates.
    """

    name: str
    mass: sympy.Expr
    horizontal: sympy.Expr
    height: sympy.Expr
    inertia: sympy.Expr = sympy.Integer(0)
    angular_velocity: sympy.Expr = sympy.Integer(0)


@dataclass(frozen=True)
class MechanicalSystem:
    """Equations of motion M(q) q'' + h(q, q') = Q u and the energies behind them.

    Attributes
    ----------
    q, qd, qdd : tuple of sympy.Symbol
        Coordinates, rates and accelerations.
    inputs : tuple of sympy.Symbol
        Input forces u.
    T, V, D : sympy.Expr
        Kinetic energy (J), potential energy (J), Rayleigh dissipation (W/2).
    equations : tuple of sympy.Expr
        Row i is ``d/dt dT/dqd_i - dT/dq_i + dV/dq_i + dD/dqd_i - Q_i`` (= 0).
    mass_matrix : sympy.Matrix
        d^2 T / dqd^2 (configuration dependent in general).
    bodies : tuple of Body
    """

    q: tuple
    qd: tuple
    qdd: tuple
    inputs: tuple
    T: sympy.Expr
    V: sympy.Expr
    D: sympy.Expr
    equations: tuple
    mass_matrix: sympy.Matrix
    input_matrix: sympy.Matrix
    bodies: tuple

    def gravity_forces(self) -> sympy.Matrix:
        """dV/dq, the generalized potential forces (N or N m)."""
        return sympy.Matrix([sympy.diff(self.V, qi) for qi in self.q])

    def damping_forces(self) -> sympy.Matrix:
        """dD/dqd, the generalized dissipative forces."""
        return sympy.Matrix([sympy.diff(self.D, v) for v in self.qd])

    def velocity_forces(self) -> sympy.Matrix:
        """Coriolis and centrifugal terms: the part of each equation quadratic in qd."""
        zero_acc = {a: 0 for a in self.qdd}
        rows = []
        for eq, gi, di, qi in zip(self.equations, self.gravity_forces(), self.damping_forces(),
                                  self.input_matrix.tolist()):
            forced = sum((-bij * u for bij, u in zip(qi, self.inputs)), sympy.Integer(0))
            rows.append(sympy.expand(eq.subs(zero_acc) - gi - di - forced))
        return sympy.Matrix(rows)

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)


def _time_derivative(expr, q, qd, qdd):
    """d/dt of an expression of (q, qd) along the trajectory."""
    out = sympy.Integer(0)
    for qi, vi, ai in zip(q, qd, qdd):
        out += sympy.diff(expr, qi) * vi + sympy.diff(expr, vi) * ai
    return out


def derive(bodies, q, qd, qdd, *, gravity, dissipation, inputs, input_matrix) -> MechanicalSystem:
    """Form the Lagrangian equations of motion of ``bodies``.

    Parameters
    ----------
    bodies : sequence of Body
    q, qd, qdd : sequence of sympy.Symbol
        Generalized coordinates, their rates and accelerations.
    gravity : sympy.Expr
        Gravitational acceleration (m/s^2).
    dissipation : sympy.Expr
        Rayleigh function D(qd); the dissipative force on coordinate i is dD/dqd_i.
    inputs : sequence of sympy.Symbol
        Input forces.
    input_matrix : list of list
        Q, with the generalized force on coordinate i equal to sum_j Q[i][j] u_j.
    """
    q, qd, qdd, inputs = tuple(q), tuple(qd), tuple(qdd), tuple(inputs)
    T = sympy.Integer(0)
    V = sympy.Integer(0)
    for b in bodies:
        v = _time_derivative(b.horizontal, q, qd, qdd)
        T += sympy.Rational(1, 2) * b.mass * v**2 + sympy.Rational(1, 2) * b.inertia * b.angular_velocity**2
        V += b.mass * gravity * b.height
    Q = sympy.Matrix(input_matrix)
    eqs = []
    for i, (qi, vi) in enumerate(zip(q, qd)):
        dT_dv = sympy.diff(T, vi)
        row = (_time_derivative(dT_dv, q, qd, qdd) - sympy.diff(T, qi) + sympy.diff(V, qi)
               + sympy.diff(dissipation, vi))
        row -= sum((Q[i, j] * u for j, u in enumerate(inputs)), sympy.Integer(0))
        eqs.append(sympy.expand(row))
    mass = sympy.Matrix([[sympy.diff(T, vi, vj) for vj in qd] for vi in qd])
    return MechanicalSystem(q=q, qd=qd, qdd=qdd, inputs=inputs, T=sympy.expand(T), V=V, D=dissipation,
                            equations=tuple(eqs), mass_matrix=sympy.simplify(mass), input_matrix=Q,
                            bodies=tuple(bodies))
