"""The worst case of a spec over the continuous parameter box, not only the check grid.

The dense check (:mod:`codegen.qft.check`) evaluates every spec on a grid of plants and
frequencies; a spec can still be violated between the grid's plants. From the grid's worst
points, :func:`refine_margin` runs a bounded local minimization of the spec's margin (dB) over
the uncertain parameters and the frequency together (L-BFGS-B on the box scaled to [0, 1] and
log10 of the frequency over the band), and :func:`refine_stability` maximizes the largest real
part of the closed-loop poles over the box. The refined point is what the check reports and what
its verdict is taken at; it is never better than the grid's worst (the grid point is kept when the
search finds nothing lower).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import minimize, minimize_scalar

__all__ = ["refine_margin", "refine_stability", "START_POINTS"]

START_POINTS = 3
"""Grid points (of distinct plants) each refinement starts from: the worst ones."""

_OPTIONS = {"maxiter": 60, "ftol": 1e-12, "gtol": 1e-10}
_STEP = 1e-7        # finite-difference step on the box scaled to [0, 1] (and log w over the band)


class _Box:
    """The uncertain parameters scaled to [0, 1]; the fixed ones stay at their values."""

    def __init__(self, parameters):
        self.lo = np.array([p.min for p in parameters], dtype=float)
        self.hi = np.array([p.max for p in parameters], dtype=float)
        self.free = self.hi > self.lo

    def to_unit(self, sample: np.ndarray) -> np.ndarray:
        return (sample[self.free] - self.lo[self.free]) / (self.hi[self.free] - self.lo[self.free])

    def sample(self, unit: np.ndarray, template: np.ndarray) -> np.ndarray:
        out = np.array(template, dtype=float)
        x = np.clip(unit, 0.0, 1.0)
        out[self.free] = self.lo[self.free] + x * (self.hi[self.free] - self.lo[self.free])
        return out


def refine_margin(fn: Callable, parameters, starts: Sequence[tuple[np.ndarray, float]],
                  band: tuple[float, float]) -> tuple[np.ndarray, float, float]:
    """The smallest margin (dB) found from ``starts`` over the parameter box and ``band``.

    Parameters
    ----------
    fn : callable
        ``fn(w, samples) -> margin`` (dB) at the points (``w[i]`` rad/s, parameter row ``samples[i]``).
    parameters : sequence of Parameter
        The plant's parameters (ranges in their units).
    starts : sequence of (sample, w)
        Grid points to start from: a parameter row and a frequency (rad/s) inside ``band``.
    band : (low, high)
        The spec's band (rad/s).

    Returns
    -------
    (sample, w, margin): the worst point found and its margin (dB).
    """
    box = _Box(parameters)
    lo, hi = math.log10(band[0]), math.log10(band[1])
    span = hi - lo
    best = None

    def point(x, sample):
        """(w, parameter row) of a scaled point x = (free parameters in [0, 1], log w in [0, 1])."""
        return (10.0 ** (lo + float(np.clip(x[-1], 0.0, 1.0)) * span) if span > 0 else band[0],
                box.sample(x[:-1], sample))

    for sample, w in starts:
        sample = np.asarray(sample, dtype=float)
        m0 = float(fn(np.array([w]), sample[None, :])[0])
        if best is None or m0 < best[2]:
            best = (sample, float(w), m0)
        if span <= 0 and not box.free.any():
            continue

        def value_and_gradient(x, sample=sample):
            # x and its forward (backward at an upper bound) neighbours in one evaluation
            h = np.where(x + _STEP <= 1.0, _STEP, -_STEP)
            xs = np.vstack([x, x + np.diag(h)])
            pts = [point(xi, sample) for xi in xs]
            v = fn(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
            # +inf: nothing to violate there; -inf or NaN (a pole of the response on the axis): a violation
            v = np.where(np.isfinite(v), v, np.where(v > 0, 1e6, -1e6))
            return float(v[0]), (v[1:] - v[0]) / h

        x0 = np.concatenate([box.to_unit(sample), [((math.log10(w) - lo) / span) if span > 0 else 0.0]])
        bounds = [(0.0, 1.0)] * len(x0)
        if span <= 0:
            bounds[-1] = (0.0, 0.0)
        res = minimize(value_and_gradient, x0, jac=True, method="L-BFGS-B", bounds=bounds, options=_OPTIONS)
        if res.fun < best[2]:
            wv, sv = point(np.clip(res.x, 0.0, 1.0), sample)
            best = (sv, float(wv), float(fn(np.array([wv]), sv[None, :])[0]))
    assert best is not None, "no start point"
    return _polish_frequency(fn, best, lo, hi)


def _polish_frequency(fn: Callable, best: tuple, lo: float, hi: float) -> tuple[np.ndarray, float, float]:
    """The worst frequency at the worst plant to 1e-10 of a decade (a bounded scalar search within a hundredth
    of a decade): the box search's finite differences place it only to about 1e-7."""
    sample, w, m = best
    if hi <= lo:
        return best
    x = math.log10(w)
    a, b = max(lo, x - 0.01), min(hi, x + 0.01)
    if b <= a:
        return best
    res = minimize_scalar(lambda t: float(fn(np.array([10.0 ** t]), sample[None, :])[0]), bounds=(a, b),
                          method="bounded", options={"xatol": 1e-10})
    if res.success and math.isfinite(res.fun) and res.fun <= m:
        return sample, float(10.0 ** res.x), float(res.fun)
    return best


def refine_stability(max_real: Callable, parameters, starts: Sequence[np.ndarray]) -> tuple[np.ndarray, float]:
    """The largest closed-loop pole real part (1/s) found from ``starts`` over the parameter box.

    ``max_real(sample) -> float`` for one parameter row. Returns (sample, max real part).
    """
    box = _Box(parameters)
    best = None
    for sample in starts:
        sample = np.asarray(sample, dtype=float)
        v0 = float(max_real(sample))
        if best is None or v0 > best[1]:
            best = (sample, v0)
        if not box.free.any():
            continue

        def objective(u, sample=sample):
            v = float(max_real(box.sample(u, sample)))
            # -inf (no closed-loop pole): the least unstable; NaN (poles not computable): the most
            return -v if math.isfinite(v) else (1e6 if v < 0 else -1e6)

        res = minimize(objective, box.to_unit(sample), method="L-BFGS-B", bounds=[(0.0, 1.0)] * int(box.free.sum()),
                       options=_OPTIONS)
        if -res.fun > best[1]:
            sv = box.sample(np.clip(res.x, 0.0, 1.0), sample)
            best = (sv, float(max_real(sv)))
    assert best is not None, "no start point"
    return best
