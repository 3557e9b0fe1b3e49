"""Closed-loop functions of each spec, and their bound inequalities on L0.

Two views of one specification:

* **frequency responses** (:func:`closed_loop_response`): |T_spec(j w)| of
  every plant for a given G, H, F: what the dense check evaluates;
* **ratio form on the nominal loop** (:func:`constraint_coefficients`):
  with L0 = P0 G and rho = P / P0 (per plant), every spec at one frequency
  is ``|a + b L0| <= W |c + d L0|`` with complex a, b, c, d. With
  L0 = m e^{j phi} this is the quadratic ``A m^2 + B m + C <= 0`` in the
  magnitude m (see :mod:`codegen.qft.bounds`).

The ratio forms (P is one plant of the template, L = P G H):

===================  ===========================  =====================================
spec                 closed loop                  a, b, c, d
===================  ===========================  =====================================
stability            P G H / (1 + L)              0, rho H, 1, rho H
input_disturbance    P / (1 + L)                  P, 0, 1, rho H
output_disturbance   1 / (1 + L)                  1, 0, 1, rho H
control_effort       G / (1 + L)                  0, 1/P0, 1, rho H
tracking (pair i,k)  |T_i| <= R |T_k|             rho_i, rho_i rho_k H, rho_k, rho_k rho_i H
===================  ===========================  =====================================

For tracking, T = P G / (1 + L) and R = |beta| / |alpha|: the spread of the
template's closed loop must fit between beta and alpha, for every ordered pair
of plants (the 1/|L0| factor cancels).

Divided by |rho_i rho_k H|, the pair (i, k) reads |L0 - z_k| <= R |L0 - z_i| with
z = -1 / (rho H): distances from L0 to two points of the template's image. The
distance to a point inside the convex hull of the z is at most the largest to a
hull vertex (a convex function peaks at a vertex), so with R >= 1 a pair whose k
lies inside the hull forbids no L0 that a pair (i, vertex) does not: only the
hull's vertices are needed as k (:func:`tracking_pair_mask`; a template's image
has a handful, 6 to 12 of 96 outer plants, so the pairs drop by an order of
magnitude).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from codegen.lti import TF, as_tf
from codegen.qft.problem import Spec

__all__ = ["closed_loop_response", "closed_loop_responses", "closed_loop_tf", "ConstraintTable",
           "constraint_coefficients", "spec_limit_abs", "search_tightening_db", "tracking_pair_mask",
           "TRACKING_MARGIN_FRACTION"]

TRACKING_MARGIN_FRACTION = 1.0 / 3.0
"""The synthesis margin of a tracking spec is at most this fraction of its allowed spread (dB): a
fixed margin larger than the spread makes every controller infeasible (the QFT toolbox's Example 2
allows 0.0106 dB at 0.1 rad/s); at a third, the built-in pendulum's 0.05 dB stays whole (its least
spread is 0.177 dB), so its synthesis does not move."""


def search_tightening_db(spec: Spec, w, margin_db: float) -> float | np.ndarray:
    """How much the search tightens ``spec`` at each frequency ``w`` (rad/s), in dB: ``margin_db``,
    or for tracking at most :data:`TRACKING_MARGIN_FRACTION` of the spread the spec allows there.

    The scalar ``margin_db`` itself wherever the cap does not bind (numpy's power of an array may
    differ from the scalar's in the last bit: the designs the cap leaves alone do not move at all)."""
    if spec.kind != "tracking":
        return float(margin_db)
    w = np.asarray(w, dtype=float)
    cap = TRACKING_MARGIN_FRACTION * np.maximum(spec.spread_limit_db(w), 0.0)
    # out of the band the rows are inert: only the band decides whether the cap binds
    return float(margin_db) if np.all(cap[spec.in_band(w)] >= margin_db) else np.minimum(float(margin_db), cap)


def closed_loop_response(kind: str, P, G, H, F=None) -> np.ndarray:
    """The spec's closed-loop frequency response (complex).

    Parameters
    ----------
    kind : str
        A spec kind (``tracking`` gives F P G / (1 + P G H)).
    P : ndarray, shape (n_plants, n_w)
        Plant responses P(j w).
    G, H : ndarray, shape (n_w,)
        Controller and sensor responses.
    F : ndarray, shape (n_w,), optional
        Prefilter response (tracking only; 1 when omitted).

    Returns
    -------
    ndarray, shape (n_plants, n_w)
    """
    return closed_loop_responses([(kind, F)], P, G, H)[0]


def closed_loop_responses(requests, P, G, H) -> list[np.ndarray]:
    """:func:`closed_loop_response` of each (kind, F) of ``requests``, in order, the loop P G H and the
    sensitivity 1 / (1 + P G H) computed once for all of them (each the same value as alone)."""
    L = P * G * H
    S = 1.0 / (1.0 + L)
    out = []
    for kind, F in requests:
        if kind == "stability":
            out.append(L * S)
        elif kind == "input_disturbance":
            out.append(P * S)
        elif kind == "output_disturbance":
            out.append(S * np.ones_like(P))
        elif kind == "control_effort":
            out.append(G * S)
        elif kind == "tracking":
            f = 1.0 if F is None else F
            out.append(f * P * G * S)
        else:
            raise ValueError(f"unknown spec kind {kind!r}")
    return out


def closed_loop_tf(kind: str, plant: TF, G: TF, H: TF, F: TF | None = None) -> TF:
    """The spec's closed loop as a transfer function of one plant.

    With P = np/dp, G = ng/dg, H = nh/dh and D = dp dg dh + np ng nh:
    stability ng np nh / D (P G H / (1 + L)), input disturbance np dg dh / D,
    output disturbance dp dg dh / D, control effort ng dp dh / D, tracking
    nf np ng dh / (df D).
    """
    plant = as_tf(plant, "plant")
    G = as_tf(G, "G")
    H = as_tf(H, "H")
    F = None if F is None else as_tf(F, "F")
    pm = np.polymul
    npl, dpl = np.asarray(plant.num), np.asarray(plant.den)
    ng, dg, nh, dh = map(np.asarray, (G.num, G.den, H.num, H.den))
    D = np.polyadd(pm(pm(dpl, dg), dh), pm(pm(npl, ng), nh))
    if kind == "stability":
        return TF(tuple(pm(pm(ng, npl), nh)), tuple(D))
    if kind == "input_disturbance":
        return TF(tuple(pm(pm(npl, dg), dh)), tuple(D))
    if kind == "output_disturbance":
        return TF(tuple(pm(pm(dpl, dg), dh)), tuple(D))
    if kind == "control_effort":
        return TF(tuple(pm(pm(ng, dpl), dh)), tuple(D))
    if kind == "tracking":
        Fv = F if F is not None else TF.gain(1.0)
        return TF(tuple(pm(pm(pm(Fv.num, npl), ng), dh)), tuple(pm(Fv.den, D)))
    raise ValueError(f"unknown spec kind {kind!r}")


def spec_limit_abs(spec: Spec, w) -> np.ndarray:
    """The absolute limit W(w) of a non-tracking spec, or the spread ratio R = |beta|/|alpha| for tracking."""
    w = np.asarray(w, dtype=float)
    if spec.kind == "tracking":
        lower, upper = spec.tracking_bounds()
        return np.abs(upper.freqresp(w)) / np.abs(lower.freqresp(w))
    return spec.required_limit().magnitude(w)


@dataclass(frozen=True)
class ConstraintTable:
    """Quadratic coefficients of one spec's constraints at a set of frequencies.

    For constraint k at frequency f, with L0 = m u (u = e^{j phi}):
    ``A[f, k] m^2 + 2 Re(beta[f, k] u) m + C[f, k] <= 0``. Rows of frequencies
    outside the spec's band hold inert constraints (A = B = 0, C = -1).

    Attributes
    ----------
    kind : str
    frequencies : ndarray, shape (F,)
        rad/s.
    active : ndarray of bool, shape (F,)
        Frequencies inside the band.
    A, C : ndarray of float, shape (F, K)
    beta : ndarray of complex, shape (F, K)
    needed : ndarray of bool, shape (F, K), or None
        Tracking with ``hull_pairs``: the pairs that can constrain (:func:`tracking_pair_mask`); the
        others forbid nothing the needed ones do not. None: every constraint is needed.
    """

    kind: str
    frequencies: np.ndarray
    active: np.ndarray
    A: np.ndarray
    beta: np.ndarray
    C: np.ndarray
    needed: np.ndarray | None = None


def tracking_pair_mask(rho: np.ndarray, H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Which ordered pairs (i, k != i) of a tracking spec can constrain, per frequency.

    Parameters
    ----------
    rho : ndarray of complex, shape (F, n)
        P / P0 per frequency and plant.
    H : ndarray of complex, shape (F,)
        Sensor response.
    R : ndarray, shape (F,)
        Allowed spread |beta| / |alpha| (absolute) after tightening.

    Returns
    -------
    ndarray of bool, shape (F, n (n - 1))
        In the order of the pairs of :func:`constraint_coefficients`: True where k is a vertex of the
        convex hull of z = -1 / (rho H) (or a point qhull finds on its boundary); every pair at a
        frequency whose R < 1, whose z are not all finite or whose hull is degenerate (collinear points).
    """
    F, n = rho.shape
    keep = np.ones((F, n), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = -1.0 / (rho * H[:, None])
    for f in range(F):
        if n < 4 or not R[f] >= 1.0 or not np.all(np.isfinite(z[f])):
            continue
        try:
            # "Qc": qhull lists the points it finds on the boundary (within its precision) as coplanar
            hull = ConvexHull(np.column_stack([z[f].real, z[f].imag]), qhull_options="Qc")
        except QhullError:
            continue
        on = np.zeros(n, dtype=bool)
        on[hull.vertices] = True
        on[hull.coplanar[:, 0]] = True       # within qhull's precision of the boundary: kept, to be safe
        keep[f] = on
    _, k = np.nonzero(~np.eye(n, dtype=bool))
    return keep[:, k]


def constraint_coefficients(spec: Spec, w, P, P0, H, *, tighten_db: float | np.ndarray = 0.0,
                            hull_pairs: bool = False) -> ConstraintTable:
    """Build the quadratic constraints of a spec over the template.

    Parameters
    ----------
    spec : Spec
    w : ndarray, shape (F,)
        Frequencies (rad/s).
    P : ndarray, shape (n_plants, F)
        Template responses P(j w).
    P0 : ndarray, shape (F,)
        Nominal plant response.
    H : ndarray, shape (F,)
        Sensor response.
    tighten_db : float or ndarray of shape (F,)
        Tighten the limit by this much (dB), per frequency or for all: W -> W 10^(-tighten/20)
        (for tracking, the allowed spread shrinks by that much).
    hull_pairs : bool
        Tracking: mark the pairs that can constrain (``needed``, :func:`tracking_pair_mask`).

    Returns
    -------
    ConstraintTable
    """
    w = np.asarray(w, dtype=float)
    active = spec.in_band(w)
    Wabs = spec_limit_abs(spec, w) * 10.0 ** (-tighten_db / 20.0)
    rho = (P / P0[None, :]).T                      # (F, n)
    Hc = H[:, None]
    n = rho.shape[1]
    if spec.kind == "tracking":
        i, k = np.nonzero(~np.eye(n, dtype=bool))   # ordered pairs i != k
        a, c = rho[:, i], rho[:, k]
        b = rho[:, i] * rho[:, k] * Hc
        d = b
    else:
        one = np.ones_like(rho)
        d = rho * Hc
        c = one
        if spec.kind == "stability":
            a, b = 0.0 * one, rho * Hc
        elif spec.kind == "input_disturbance":
            a, b = P.T, 0.0 * one
        elif spec.kind == "output_disturbance":
            a, b = one, 0.0 * one
        elif spec.kind == "control_effort":
            a, b = 0.0 * one, one / P0[:, None]
        else:  # pragma: no cover - guarded by Spec
            raise ValueError(spec.kind)
    W2 = (Wabs ** 2)[:, None]
    A = np.abs(b) ** 2 - W2 * np.abs(d) ** 2
    beta = np.conj(a) * b - W2 * np.conj(c) * d
    C = np.abs(a) ** 2 - W2 * np.abs(c) ** 2
    A = np.where(active[:, None], A, 0.0)
    beta = np.where(active[:, None], beta, 0.0)
    C = np.where(active[:, None], C, -1.0)
    needed = tracking_pair_mask(rho, H, Wabs) if hull_pairs and spec.kind == "tracking" else None
    return ConstraintTable(spec.kind, w, active, A, beta, C, needed)
