"""The closed-loop modes the shaper is designed from, checked against an independent computation.

Independent path: the three rows of Eq 6 as printed (codegen.models.eq6, not the Lagrange
derivation), linearized here by sympy Jacobians at rest, turned into X(s)/F(s) by
python-control, closed with G by ``control.feedback``; the underdamped poles of that loop
must be the modes the shaper is designed for.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from codegen.models.eq6 import printed_equations
from codegen.models.pendulum import symbols


def _independent_modes(params, controller):
    import control

    p, q, qd, qdd, F = symbols()
    rows = sympy.Matrix(printed_equations())
    rest = {**{v: 0 for v in q}, **{v: 0 for v in qd}, **{v: 0 for v in qdd}, F: 0}
    values = {p[k]: v for k, v in params.as_dict().items()}
    M = np.array(rows.jacobian(qdd).subs(rest).subs(values), dtype=float)
    C = np.array(rows.jacobian(qd).subs(rest).subs(values), dtype=float)
    K = np.array(rows.jacobian(q).subs(rest).subs(values), dtype=float)
    B = -np.array(rows.jacobian([F]).subs(rest).subs(values), dtype=float)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Minv @ K, -Minv @ C]])
    Bs = np.vstack([np.zeros((3, 1)), Minv @ B])
    Cs = np.array([[1.0, 0, 0, 0, 0, 0]])
    plant = control.ss(A, Bs, Cs, 0)
    G = control.tf(list(controller.num), list(controller.den))
    poles = control.poles(control.feedback(plant * G, 1))
    upper = [z for z in poles if z.imag > 1e-9]
    return sorted((abs(z), -z.real / abs(z)) for z in upper)


def test_computed_modes_agree_with_eq6_as_printed(builtin_design, builtin_shaper):
    expected = _independent_modes(builtin_design.plant.parameters, builtin_design.controller)
    got = [(m.wn, m.zeta) for m in builtin_shaper.modes]
    assert len(got) == len(expected) == 3
    for (wn, z), (wn_e, z_e) in zip(got, expected):
        assert wn == pytest.approx(wn_e, rel=1e-8)
        assert z == pytest.approx(z_e, rel=1e-7)


def test_published_modes_are_not_what_the_model_gives(builtin_shaper):
    """PAPER_NOTES item 3: the paper's 2.83, 6.82, 17.1 rad/s are not reproduced (off by more than 10 %)."""
    published = (2.83, 6.82, 17.1)
    off = [abs(m.wn / p - 1) for m, p in zip(builtin_shaper.modes, published)]
    assert max(off) > 0.10
