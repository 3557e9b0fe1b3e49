"""Placing a shaper on the sample grid: the discrete shaper and three ways to get it.

The shaper runs at a sample period ``T`` (s): the control period, or a whole
multiple of it. A continuous impulse at ``t`` rarely falls on the grid
``k T``; with ``u = t / T``:

``"nearest"``
    the impulse moves to the nearest sample ``floor(u + 1/2)``.
``"linear"``
    the impulse is split between its two neighbouring samples in proportion
    to its distance from each (``(1 - f) A`` at ``floor(u)``, ``f A`` at
    ``floor(u) + 1``, ``f = u - floor(u)``); it keeps the sum and the centroid.
``"exact"``
    the taps are the floor and ceiling samples of every impulse; their
    amplitudes are re-solved so that, at the stage's design mode, the phasor
    and its first ``d`` derivatives equal the continuous stage's (zero for the
    ZV family: zero vibration, and zero derivatives for ZVD^n), the sum is 1,
    every amplitude is >= 0, and the amplitudes are as close as possible (least
    squares) to the linear split. When the taps cannot carry every constraint
    with positive amplitudes, neighbouring samples are added.

Each stage (one per mode) is discretized on its own; the multi-mode discrete
shaper is the discrete convolution of the discrete stages
(:func:`convolve_discrete`), so that the sparse form and the cascade of stages
give the same output and the exact method keeps zero vibration at every mode
in both.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from codegen import detnum
from codegen.shaper.sequence import ImpulseSequence
from codegen.shaper.vibration import residual_vibration

__all__ = ["Tap", "DiscreteShaper", "GRID_METHODS", "discretize", "convolve_discrete", "GridError"]

GRID_METHODS = ("nearest", "linear", "exact")
_ON_GRID = 1e-9  # |u - round(u)| below this counts as on the grid (samples)


class GridError(ValueError):
    """The exact grid method found no positive amplitudes that meet its constraints."""


@dataclass(frozen=True)
class Tap:
    """One tap of a discrete shaper.

    Attributes
    ----------
    delay_samples : int
        Delay in shaper sample periods (>= 0).
    amplitude : float
        Gain of the delayed sample (-).
    """

    delay_samples: int
    amplitude: float

    def to_dict(self) -> dict:
        return {"delay_samples": self.delay_samples, "amplitude": self.amplitude}


@dataclass(frozen=True)
class DiscreteShaper:
    """A shaper on the sample grid: ``y[n] = sum_k a_k x[n - d_k]`` at the shaper period.

    Attributes
    ----------
    period_s : float
        Shaper sample period T (s).
    decimation : int
        T divided by the control period (-): the shaper updates every
        ``decimation`` control periods and its output is held in between.
    taps : tuple of Tap
        Delays (in shaper periods, strictly increasing) and amplitudes (float64, summing to 1).
    method : str
        The grid method that produced it: ``"nearest"``, ``"linear"`` or ``"exact"``.
    """

    period_s: float
    decimation: int
    taps: tuple[Tap, ...]
    method: str

    def __post_init__(self):
        if not self.taps:
            raise ValueError("a discrete shaper needs at least one tap")
        delays = [t.delay_samples for t in self.taps]
        if delays[0] < 0 or any(b <= a for a, b in zip(delays, delays[1:])):
            raise ValueError(f"tap delays must be >= 0 and strictly increasing (samples); got {delays}")
        if not all(math.isfinite(t.amplitude) for t in self.taps):
            raise ValueError("tap amplitudes must be finite")
        if not (self.period_s > 0 and isinstance(self.decimation, int) and self.decimation >= 1):
            raise ValueError(f"bad period {self.period_s!r} s or decimation {self.decimation!r}")

    @property
    def delays(self) -> tuple[int, ...]:
        """Tap delays (shaper periods)."""
        return tuple(t.delay_samples for t in self.taps)

    @property
    def amplitudes(self) -> tuple[float, ...]:
        """Tap amplitudes (-)."""
        return tuple(t.amplitude for t in self.taps)

    @property
    def span_samples(self) -> int:
        """Largest delay (shaper periods)."""
        return self.taps[-1].delay_samples

    @property
    def buffer_samples(self) -> int:
        """Length of the delay line that holds ``x[n - span] .. x[n]`` (samples)."""
        return self.span_samples + 1

    @property
    def duration_s(self) -> float:
        """Time from the first to the last tap (s)."""
        return (self.taps[-1].delay_samples - self.taps[0].delay_samples) * self.period_s

    def to_sequence(self) -> ImpulseSequence:
        """The taps as impulses at ``delay * period_s`` (s)."""
        return ImpulseSequence(self.amplitudes, tuple(d * self.period_s for d in self.delays))

    def residual_vibration(self, wn, zeta):
        """Residual vibration V (-) of the discrete shaper at modes (wn rad/s, zeta -)."""
        return residual_vibration(self.amplitudes, [d * self.period_s for d in self.delays], wn, zeta)

    def to_dict(self) -> dict:
        """``{"period_s": s, "taps": [{"delay_samples": int, "amplitude": float}, ...]}``."""
        return {"period_s": self.period_s, "taps": [t.to_dict() for t in self.taps]}


# ----------------------------------------------------------------- helpers
def _on_grid(u: float) -> int | None:
    k = round(u)
    return int(k) if abs(u - k) <= _ON_GRID * max(1.0, abs(u)) else None


def _accumulate(pairs) -> tuple[list[int], list[float]]:
    """Sum amplitudes per delay (compensated), delays sorted."""
    bins: dict[int, list[float]] = {}
    for d, a in pairs:
        bins.setdefault(int(d), []).append(float(a))
    delays = sorted(bins)
    return delays, [math.fsum(bins[d]) for d in delays]


def _unit_sum(amps: list[float]) -> list[float]:
    """Put the rounding error of the sum into the largest amplitude, so that it sums to 1 (float64)."""
    i = max(range(len(amps)), key=lambda j: abs(amps[j]))
    amps = list(amps)
    amps[i] = 1.0 - math.fsum(amps[:i] + amps[i + 1:])
    return amps


def _nearest(u, a):
    return _accumulate((math.floor(ui + 0.5), ai) for ui, ai in zip(u, a))


def _linear(u, a):
    pairs = []
    for ui, ai in zip(u, a):
        k = _on_grid(ui)
        if k is not None:
            pairs.append((k, ai))
            continue
        lo = math.floor(ui)
        f = ui - lo
        pairs += [(lo, (1.0 - f) * ai), (lo + 1, f * ai)]
    return _accumulate(pairs)


def _constraints(times_s, amps, wn, zeta, derivatives, t_ref, tau):
    """Rows ``[1; Re, Im of phasor^(k), k = 0..d]`` evaluated at impulse times (s)."""
    t = np.asarray(times_s, dtype=float)
    sigma, wd = zeta * wn, wn * math.sqrt(1.0 - zeta * zeta)
    base = detnum.exp(sigma * (t - t_ref)) * detnum.expj(wd * t)     # not numpy's CPU-dependent SIMD exp
    rows = [np.ones_like(t)]
    for k in range(derivatives + 1):
        z = base * (t / tau) ** k
        rows += [z.real, z.imag]
    C = np.vstack(rows)
    return C, detnum.matmul(C, np.asarray(amps, dtype=float))


def _min_norm(C, b, a0):
    """argmin ||a - a0|| subject to C a = b: a0 + C^T (C C^T)^-1 (b - C a0).

    In plain IEEE arithmetic (:mod:`codegen.detnum`): the amplitudes are printed into the C, and
    LAPACK's least squares rounds differently with the CPU's kernels. C has a few rows of phasors
    at distinct times (full row rank), so C C^T is well enough conditioned for the normal equations.
    """
    r = b - detnum.matmul(C, a0)
    gram = detnum.matmul(C, C.T)
    return a0 + detnum.matmul(C.T, detnum.solve(gram, r))


def _positive_solution(C, b, a0):
    """Least-squares-closest a >= 0 with C a = b, or None."""
    a = _min_norm(C, b, a0)
    scale = max(1.0, float(np.max(np.abs(b))))
    if np.all(a >= 0) and np.max(np.abs(detnum.matmul(C, a) - b)) <= 1e-12 * scale:
        return a
    from scipy.optimize import minimize

    res = minimize(lambda x: float(np.sum((x - a0) ** 2)), np.clip(a, 0, None), jac=lambda x: 2 * (x - a0),
                   constraints=[{"type": "eq", "fun": lambda x: C @ x - b, "jac": lambda x: C}],
                   bounds=[(0, None)] * len(a0), method="SLSQP", options={"ftol": 1e-15, "maxiter": 500})
    if not res.success:
        return None
    # polish on the support SLSQP found, so that the equalities hold to rounding
    free = res.x > 1e-12
    a = np.zeros_like(a0)
    a[free] = _min_norm(C[:, free], b, a0[free])
    if np.all(a >= 0) and np.max(np.abs(detnum.matmul(C, a) - b)) <= 1e-12 * scale:
        return a
    return None


def _exact(u, a, sequence, period_s, mode, derivatives):
    wn, zeta = mode
    t_ref = sequence.times[-1]
    tau = max(sequence.duration_s, period_s)
    lin_d, lin_a = _linear(u, a)
    for widen in range(4):
        cand: set[int] = set()
        for ui in u:
            k = _on_grid(ui)
            lo, hi = (k, k) if k is not None else (math.floor(ui), math.floor(ui) + 1)
            cand.update(range(max(0, lo - widen), hi + widen + 1))
        delays = sorted(cand)
        if len(delays) < 1 + 2 * (derivatives + 1):
            continue
        a0 = np.zeros(len(delays))
        for dd, aa in zip(lin_d, lin_a):
            a0[delays.index(dd)] = aa
        C, _ = _constraints(np.asarray(delays) * period_s, a0, wn, zeta, derivatives, t_ref, tau)
        _, b = _constraints(sequence.times, sequence.amplitudes, wn, zeta, derivatives, t_ref, tau)
        sol = _positive_solution(C, b, a0)
        if sol is not None:
            keep = sol > 0
            return [d for d, k in zip(delays, keep) if k], sol[keep].tolist()
    raise GridError(f"no positive tap amplitudes keep the phasor (and {derivatives} derivatives) of the stage "
                    f"at wn = {wn:g} rad/s, zeta = {zeta:g} on a {period_s:g} s grid")


# -------------------------------------------------------------------- API
def discretize(sequence: ImpulseSequence, period_s: float, method: str = "exact", *, decimation: int = 1,
               mode: tuple[float, float] | None = None, derivatives: int = 0) -> DiscreteShaper:
    """Put one impulse sequence on the grid of period ``period_s`` (s).

    Parameters
    ----------
    sequence : ImpulseSequence
        Amplitudes (-) summing to 1, times (s) >= 0.
    period_s : float
        Shaper sample period (s).
    method : str
        ``"nearest"``, ``"linear"`` or ``"exact"`` (see the module docstring).
    decimation : int
        Shaper period / control period (-), recorded in the result.
    mode : (float, float)
        Design mode (wn rad/s, zeta -) of the stage; needed by ``"exact"``.
    derivatives : int
        Phasor derivatives the exact method keeps at the mode (ZVD^n: n).

    Returns
    -------
    DiscreteShaper
        Taps with amplitudes summing to 1 (float64).
    """
    if method not in GRID_METHODS:
        raise ValueError(f"grid method must be one of {', '.join(GRID_METHODS)}; got {method!r}")
    if not period_s > 0:
        raise ValueError(f"shaper period must be > 0 (s); got {period_s!r}")
    if sequence.times[0] < 0:
        raise ValueError("impulse times must be >= 0 (s) to go on the grid")
    u = [t / period_s for t in sequence.times]
    a = list(sequence.amplitudes)
    if method == "nearest":
        delays, amps = _nearest(u, a)
    elif method == "linear":
        delays, amps = _linear(u, a)
    else:
        if mode is None:
            raise ValueError("the exact grid method needs the stage's design mode (wn rad/s, zeta)")
        delays, amps = _exact(u, a, sequence, period_s, mode, derivatives)
    taps = tuple(Tap(d, x) for d, x in zip(delays, _unit_sum(amps)) if x != 0.0)
    return DiscreteShaper(period_s, decimation, taps, method)


def convolve_discrete(stages: Sequence[DiscreteShaper]) -> DiscreteShaper:
    """The discrete convolution of discrete stages (same period): one sparse shaper.

    Amplitudes of coinciding delays are summed (compensated sum, in the order
    of ``itertools.product`` over the stages).
    """
    if not stages:
        raise ValueError("convolve_discrete needs at least one stage")
    period, dec, method = stages[0].period_s, stages[0].decimation, stages[0].method
    if any(s.period_s != period or s.decimation != dec for s in stages):
        raise ValueError("discrete stages must share one period and decimation to be convolved")
    pairs = []
    for combo in itertools.product(*(s.taps for s in stages)):
        pairs.append((sum(t.delay_samples for t in combo), math.prod(t.amplitude for t in combo)))
    delays, amps = _accumulate(pairs)
    taps = tuple(Tap(d, x) for d, x in zip(delays, amps) if x != 0.0)
    return DiscreteShaper(period, dec, taps, method if all(s.method == method for s in stages) else "mixed")
