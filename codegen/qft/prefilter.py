"""Automatic prefilter design: F(s) such that the 2-DOF tracking spec holds.

With G fixed, at each frequency of the tracking band the closed loops
T = P G / (1 + P G H) of the plant family span [min |T|, max |T|] (dB), and
tracking alpha <= |F T| <= beta holds for every plant exactly when

    |alpha| - min|T| <= |F| <= |beta| - max|T|     (dB).

F is outside the loop, so only its magnitude matters. For a unit-gain shape
F1 the best gain is in closed form (centre of the tightest window), so the
search (differential evolution over the free roots, then Nelder-Mead) maximizes
the worst slack ``min over w of min(|F| - lower, upper - |F|)`` (dB) on the
dense grid of the band. A positive slack means tracking holds on that grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution, minimize

from codegen.lti import TF, as_tf
from codegen.qft.problem import QftProblem, Structure, db
from codegen.qft.shapes import ShapeModel
from codegen.qft.specs import closed_loop_response

__all__ = ["PrefilterResult", "design_prefilter", "prefilter_window"]


@dataclass(frozen=True)
class PrefilterResult:
    """A designed prefilter.

    Attributes
    ----------
    F : TF
    slack_db : float
        Worst slack of |F| inside the admissible window over the band (dB); >= 0: tracking holds.
    structure : Structure
    frequencies : ndarray
        The frequencies of the fit (rad/s).
    """

    F: TF
    slack_db: float
    structure: Structure
    frequencies: np.ndarray = field(repr=False)

    def to_dict(self) -> dict:
        s = float(self.slack_db)
        return {"structure": self.structure.to_dict(), "slack_db": s if np.isfinite(s) else None,
                "F": self.F.to_dict()}


def prefilter_window(problem: QftProblem, G: TF, frequencies, samples):
    """The admissible window of |F| (dB) at each frequency: (lower, upper), each shape (len(frequencies),)."""
    spec = problem.spec("tracking")
    w = np.asarray(frequencies, dtype=float)
    P = problem.plant.freqresp(samples, w)
    T = db(closed_loop_response("tracking", P, G.freqresp(w), problem.sensor.freqresp(w)))
    if spec is None:
        raise ValueError("a prefilter window needs a tracking spec")
    alpha, beta = spec.tracking_bounds()
    lower = db(alpha.freqresp(w)) - T.min(axis=0)
    upper = db(beta.freqresp(w)) - T.max(axis=0)
    return lower, upper


def design_prefilter(problem: QftProblem, G: TF, *, structure: Structure | None = None, frequencies=None,
                     samples=None, maxiter: int = 200, popsize: int = 20, seed: int | None = None) -> PrefilterResult:
    """Design F for the tracking spec of the problem with controller G.

    Parameters
    ----------
    problem : QftProblem
        Must have a tracking spec.
    G : TF
    structure : Structure, optional
        Default ``problem.prefilter.structure``.
    frequencies : array_like, optional
        Fit grid (rad/s); default the dense check grid. Only the tracking band is used.
    samples : ndarray, optional
        Plants (parameter rows); default the check grid.

    Returns
    -------
    PrefilterResult
    """
    G = as_tf(G, "G")
    from codegen.qft.check import dense_frequencies

    spec = problem.spec("tracking")
    if spec is None:
        raise ValueError("the problem has no tracking spec")
    opts = problem.prefilter
    structure = opts.structure if structure is None else structure
    seed = opts.seed if seed is None else seed
    w = dense_frequencies(problem) if frequencies is None else np.asarray(frequencies, dtype=float)
    w = w[spec.in_band(w)]
    samples = problem.check_grid() if samples is None else samples
    lower, upper = prefilter_window(problem, G, w, samples)
    model = ShapeModel(structure, problem.root_range(opts.root_range_rad_s), with_gain=False)

    def slack_and_gain(X):
        X = np.atleast_2d(X)
        f1 = db(model.unit_response(X, w))                        # (S, W)
        a = (lower[None, :] - f1).max(axis=1)                     # |F| - f1 must be >= a
        b = (upper[None, :] - f1).min(axis=1)                     # and <= b
        if structure.gain is None:
            K = 0.5 * (a + b)
        else:
            K = np.full(len(X), float(db(structure.gain)))
        return np.minimum(K - a, b - K), K

    if model.dimension:
        res = differential_evolution(lambda Xt: -slack_and_gain(Xt.T)[0], model.bounds(), seed=seed, maxiter=maxiter,
                                     popsize=popsize, tol=1e-10, polish=False, init="sobol", updating="deferred",
                                     vectorized=True)
        x = res.x
        pol = minimize(lambda v: -float(slack_and_gain(v[None, :])[0][0]), x, method="Nelder-Mead",
                       bounds=model.bounds(), options={"xatol": 1e-8, "fatol": 1e-12, "maxiter": 4000})
        if pol.fun < res.fun:
            x = pol.x
    else:
        x = np.zeros(0)
    slack, K = slack_and_gain(x[None, :])
    k = float(10.0 ** (K[0] / 20.0))
    F = model.to_tf(x, k)
    return PrefilterResult(F=F, slack_db=float(slack[0]), structure=structure, frequencies=w)
