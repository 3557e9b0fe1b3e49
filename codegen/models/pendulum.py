"""The two-stage pendulum crane of the paper: parameters, kinematics, equations.

Coordinates ``q = [x, theta1, theta2]``: slider position (m), angle of link 1
from the vertical (rad), angle of link 2 *relative to link 1* (rad). The input
is the force F (N) on the slider.

Two model variants, both under the paper's assumption that centres of mass move
only horizontally for the kinetic energy (their horizontal positions are linear
in the angles), with gravity acting through the exact heights:

``"paper"``
    Eq 6 exactly as printed. Its translational terms place link 2 and the
    payload at ``x - l1*theta1 - l2*theta2`` (as if theta2 were absolute) while
    its inertia and gravity terms use ``theta1 + theta2`` (theta2 relative);
    see ``shared/PAPER_NOTES.md`` item 1. The payload is at
    ``x - l1*theta1 - l2*theta2``.
``"relative"``
    The kinematically consistent model: theta2 relative everywhere, link 2's
    centre at ``x - l1*theta1 - (l2/2)*(theta1 + theta2)``, the payload at
    ``x - l1*theta1 - l2*(theta1 + theta2)``.

Neither gives the payload position printed in the paper's text,
``x - l1*theta1 - (l1 + l2)*theta2`` (PAPER_NOTES item 2): each variant uses the
position its own kinematics define.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from functools import cache

import sympy

from codegen.models.lagrange import Body, MechanicalSystem, derive

__all__ = ["PendulumParameters", "VARIANTS", "symbols", "system", "PARAMETER_UNITS"]

VARIANTS = ("paper", "relative")

PARAMETER_UNITS = {
    "m": "kg", "m1": "kg", "m2": "kg", "mp": "kg",
    "J1": "kg m^2", "J2": "kg m^2", "Jp": "kg m^2",
    "l1": "m", "l2": "m",
    "c": "N s/m", "c1": "N m s/rad", "c2": "N m s/rad",
    "g": "m/s^2",
}


@dataclass(frozen=True)
class PendulumParameters:
    """Physical parameters (Table 1 of the paper), SI units.

    Attributes
    ----------
    m, m1, m2, mp : float
        Slider, link 1, link 2 and payload mass (kg).
    J1, J2, Jp : float
        Moments of inertia of link 1, link 2 and payload about their centres of mass (kg m^2).
    l1, l2 : float
        Link lengths (m).
    c : float
        Slider viscous friction (N s/m).
    c1, c2 : float
        Joint viscous friction (N m s/rad).
    g : float
        Gravitational acceleration (m/s^2).
    """

    m: float = 0.1
    m1: float = 0.1
    m2: float = 0.2
    mp: float = 0.2
    J1: float = 7.5e-4
    J2: float = 0.0082
    Jp: float = 0.001
    l1: float = 0.3
    l2: float = 0.7
    c: float = 1.0
    c1: float = 0.01
    c2: float = 0.01
    g: float = 9.81

    @property
    def total_mass(self) -> float:
        """M = m + m1 + m2 + mp (kg), the lumped mass of Eq 7."""
        return self.m + self.m1 + self.m2 + self.mp

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def with_payload(self, mass: float, *, scale_inertia: bool) -> PendulumParameters:
        """The same pendulum with another payload mass (kg); Jp scales with it if asked."""
        jp = self.Jp * mass / self.mp if scale_inertia else self.Jp
        return replace(self, mp=mass, Jp=jp)

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


@cache
def symbols():
    """Shared sympy symbols: (params dict, q, qd, qdd, F)."""
    params = {n: sympy.Symbol(n, positive=True) for n in PendulumParameters.names()}
    q = sympy.symbols("x theta1 theta2", real=True)
    qd = sympy.symbols("xd theta1d theta2d", real=True)
    qdd = sympy.symbols("xdd theta1dd theta2dd", real=True)
    F = sympy.Symbol("F", real=True)
    return params, q, qd, qdd, F


def _bodies(variant: str) -> list[Body]:
    p, (x, t1, t2), (xd, t1d, t2d), _, _ = symbols()
    if variant == "paper":
        link2_x = x - p["l1"] * t1 - p["l2"] / 2 * t2
        payload_x = x - p["l1"] * t1 - p["l2"] * t2
    elif variant == "relative":
        link2_x = x - p["l1"] * t1 - p["l2"] / 2 * (t1 + t2)
        payload_x = x - p["l1"] * t1 - p["l2"] * (t1 + t2)
    else:
        raise ValueError(f"unknown pendulum variant {variant!r}; expected one of {VARIANTS}")
    # Heights are exact in both variants: gravity acts through sin(theta1) and sin(theta1 + theta2).
    link1_h = -p["l1"] / 2 * sympy.cos(t1)
    link2_h = -p["l1"] * sympy.cos(t1) - p["l2"] / 2 * sympy.cos(t1 + t2)
    payload_h = -p["l1"] * sympy.cos(t1) - p["l2"] * sympy.cos(t1 + t2)
    return [
        Body("slider", p["m"], x, sympy.Integer(0)),
        Body("link1", p["m1"], x - p["l1"] / 2 * t1, link1_h, p["J1"], t1d),
        Body("link2", p["m2"], link2_x, link2_h, p["J2"], t1d + t2d),
        Body("payload", p["mp"], payload_x, payload_h, p["Jp"], t1d + t2d),
    ]


@cache
def system(variant: str = "paper") -> MechanicalSystem:
    """The symbolic equations of motion of a variant, by Lagrange's method."""
    p, q, qd, qdd, F = symbols()
    dissipation = sympy.Rational(1, 2) * (p["c"] * qd[0] ** 2 + p["c1"] * qd[1] ** 2 + p["c2"] * qd[2] ** 2)
    return derive(_bodies(variant), q, qd, qdd, gravity=p["g"], dissipation=dissipation,
                  inputs=(F,), input_matrix=[[1], [0], [0]])


def payload_position_expr(variant: str = "paper"):
    """Horizontal payload position (m) as a sympy expression of q, for the variant's kinematics."""
    return system(variant).body("payload").horizontal
