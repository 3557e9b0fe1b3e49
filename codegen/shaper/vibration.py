"""Residual vibration of an impulse sequence, sensitivity curves, insensitivity band.

For a mode with natural frequency ``wn`` (rad/s) and damping ratio ``zeta``
(-), write ``sigma = zeta wn`` and ``wd = wn sqrt(1 - zeta^2)``. The residual
vibration of the impulses ``A_i`` at ``t_i`` (Singer and Seering, 1990) is the
amplitude of the vibration left after the last impulse ``t_N``, relative to the
vibration of one impulse of the same total area:

    V = exp(-sigma t_N) |sum_i A_i exp(sigma t_i) exp(j wd t_i)| / sum_i A_i.

The complex sum is the sequence's *phasor* at the mode,
``H(lambda) = sum_i A_i exp(lambda t_i)`` with ``lambda = sigma + j wd``. A
shaper has zero vibration at the mode when H = 0; its vibration is also
insensitive to first order in wn and zeta when the derivative
``H'(lambda) = sum_i A_i t_i exp(lambda t_i)`` vanishes too (ZVD), to second
order when ``H''`` does (ZVDD), and so on. :func:`phasor` returns these sums
(scaled by ``exp(-sigma t_N)``, and times in units of ``time_unit_s``, so that
they are of order one).

Sensitivity curves and bands are values with a ``plot(path)`` method; the
computing never plots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

__all__ = ["residual_vibration", "phasor", "SensitivityCurve", "frequency_sensitivity", "damping_sensitivity",
           "InsensitivityBand", "insensitivity_band"]


def _mode_arrays(wn, zeta):
    wn, zeta = np.broadcast_arrays(np.asarray(wn, dtype=float), np.asarray(zeta, dtype=float))
    if np.any(~(wn > 0)) or np.any(~((zeta >= 0) & (zeta < 1))):
        raise ValueError("modes need wn > 0 (rad/s) and 0 <= zeta < 1 (-)")
    return wn, zeta, zeta * wn, wn * np.sqrt(1.0 - zeta * zeta)


def phasor(amplitudes, times, wn, zeta, *, order: int = 0, time_unit_s: float = 1.0):
    """The scaled phasor ``exp(-sigma t_N) sum_i A_i (t_i/u)^k exp((sigma + j wd) t_i)``.

    Parameters
    ----------
    amplitudes : array_like
        Impulse amplitudes (-).
    times : array_like
        Impulse times (s).
    wn : float or array_like
        Natural frequency (rad/s).
    zeta : float or array_like
        Damping ratio (-), in [0, 1). Broadcasts with ``wn``.
    order : int
        Derivative order k (0: the phasor itself; k: its k-th derivative in lambda).
    time_unit_s : float
        Time unit u (s) in which ``t_i^k`` is measured (for conditioning).

    Returns
    -------
    complex or ndarray of complex
        Shaped like ``wn`` and ``zeta`` broadcast together.
    """
    A = np.asarray(amplitudes, dtype=float)
    t = np.asarray(times, dtype=float)
    _, _, sigma, wd = _mode_arrays(wn, zeta)
    t_last = t.max()
    weights = A * (t / time_unit_s) ** order if order else A
    decay = np.exp(sigma[..., None] * (t - t_last))
    rot = np.exp(1j * wd[..., None] * t)
    out = np.sum(weights * decay * rot, axis=-1)
    return out[()] if out.ndim == 0 else out


def residual_vibration(amplitudes, times, wn, zeta):
    """Residual vibration V (-) of impulses at a mode (Singer and Seering).

    Parameters
    ----------
    amplitudes : array_like
        Impulse amplitudes (-); V is relative to one impulse of their total area.
    times : array_like
        Impulse times (s).
    wn : float or array_like
        Natural frequency of the vibrating mode (rad/s), > 0.
    zeta : float or array_like
        Damping ratio of the mode (-), in [0, 1). Broadcasts with ``wn``.

    Returns
    -------
    float or ndarray
        V >= 0; 1 means as much vibration as the unshaped command.
    """
    A = np.asarray(amplitudes, dtype=float)
    total = float(np.sum(A))
    if total == 0:
        raise ValueError("residual vibration needs amplitudes with a non-zero sum")
    v = np.abs(phasor(A, times, wn, zeta)) / abs(total)
    return float(v) if np.ndim(v) == 0 else v


# ------------------------------------------------------------ sensitivity
@dataclass(frozen=True)
class SensitivityCurve:
    """V over frequency (one curve per damping ratio) or over damping (one per frequency).

    Attributes
    ----------
    variable : str
        ``"frequency"`` (x in rad/s) or ``"damping"`` (x is zeta, -).
    x : ndarray
        The swept values (rad/s or -).
    parameters : ndarray
        The fixed value of each curve: zeta (-) for a frequency sweep, wn (rad/s) for a damping sweep.
    vibration : ndarray, shape (len(parameters), len(x))
        V (-).
    marks : tuple of (float, float)
        Design modes (wn rad/s, zeta) to mark on the plot.
    tolerance : float or None
        Vibration tolerance (-) drawn as a line.
    title : str
    """

    variable: str
    x: np.ndarray
    parameters: np.ndarray
    vibration: np.ndarray
    marks: tuple = ()
    tolerance: float | None = None
    title: str = ""

    def plot(self, path) -> None:
        """Write the curves to a PNG file at ``path``."""
        from codegen.shaper.plots import plot_sensitivity

        plot_sensitivity(self, path)

    def to_dict(self) -> dict:
        return {"variable": self.variable, "x": self.x.tolist(), "parameters": self.parameters.tolist(),
                "vibration": self.vibration.tolist()}


def frequency_sensitivity(sequence, frequencies_rad_s, zetas, *, marks=(), tolerance=None,
                          title="") -> SensitivityCurve:
    """V of ``sequence`` over ``frequencies_rad_s`` (rad/s), one curve per damping in ``zetas`` (-)."""
    w = np.asarray(frequencies_rad_s, dtype=float).reshape(-1)
    z = np.atleast_1d(np.asarray(zetas, dtype=float))
    v = np.vstack([residual_vibration(sequence.amplitudes, sequence.times, w, zi) for zi in z])
    return SensitivityCurve("frequency", w, z, v, tuple(marks), tolerance, title)


def damping_sensitivity(sequence, zetas, frequencies_rad_s, *, marks=(), tolerance=None, title="") -> SensitivityCurve:
    """V of ``sequence`` over damping ``zetas`` (-), one curve per natural frequency (rad/s)."""
    z = np.asarray(zetas, dtype=float).reshape(-1)
    w = np.atleast_1d(np.asarray(frequencies_rad_s, dtype=float))
    v = np.vstack([residual_vibration(sequence.amplitudes, sequence.times, wi, z) for wi in w])
    return SensitivityCurve("damping", z, w, v, tuple(marks), tolerance, title)


# ------------------------------------------------------- insensitivity band
@dataclass(frozen=True)
class InsensitivityBand:
    """The contiguous frequency band around a mode where V stays at or below a tolerance.

    Attributes
    ----------
    low_rad_s, high_rad_s : float
        Band edges (rad/s).
    wn : float
        The design frequency (rad/s) the band is normalized by.
    zeta : float
        Damping ratio (-) at which V was evaluated.
    tolerance : float
        Vibration tolerance (-).
    """

    low_rad_s: float
    high_rad_s: float
    wn: float
    zeta: float
    tolerance: float

    @property
    def width(self) -> float:
        """Normalized insensitivity ``(high - low) / wn`` (-), the figure Singhose tabulates."""
        return (self.high_rad_s - self.low_rad_s) / self.wn

    def to_dict(self) -> dict:
        return {"low_rad_s": self.low_rad_s, "high_rad_s": self.high_rad_s, "width": self.width,
                "tolerance": self.tolerance}


def insensitivity_band(sequence, wn: float, zeta: float, tolerance: float = 0.05, *,
                       span: tuple[float, float] = (0.02, 4.0), points: int = 40001) -> InsensitivityBand | None:
    """The band of frequencies around ``wn`` where V <= ``tolerance``, at damping ``zeta``.

    Parameters
    ----------
    sequence : ImpulseSequence
    wn : float
        Design natural frequency (rad/s).
    zeta : float
        Damping ratio (-) used for every frequency of the sweep.
    tolerance : float
        Vibration tolerance (-), e.g. 0.05 for Singhose's "5 % insensitivity".
    span : (float, float)
        Sweep range as multiples of ``wn`` (-).
    points : int
        Grid points of the sweep; edges are then refined by root finding.

    Returns
    -------
    InsensitivityBand or None
        None when V exceeds the tolerance at every frequency near ``wn``. A hump
        that touches the tolerance (EI shapers) counts as inside the band (a
        relative slack of 1e-9 absorbs rounding).
    """
    A, t = sequence.amplitudes, sequence.times
    w = wn * np.linspace(span[0], span[1], points)
    slack = tolerance * (1.0 + 1e-9)
    inside = residual_vibration(A, t, w, zeta) <= slack
    i0 = int(np.argmin(np.abs(w - wn)))
    if not inside[i0]:
        # the nearest in-band point within 2 % of wn (a design point sitting on the tolerance)
        near = np.flatnonzero(inside & (np.abs(w - wn) <= 0.02 * wn))
        if near.size == 0:
            return None
        i0 = int(near[np.argmin(np.abs(w[near] - wn))])
    lo = i0
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    hi = i0
    while hi < len(w) - 1 and inside[hi + 1]:
        hi += 1

    def f(x):
        return residual_vibration(A, t, x, zeta) - tolerance

    def edge(outside: float, inside_w: float) -> float:
        if f(inside_w) > 0:  # within the rounding slack: the grid point is the edge
            return float(inside_w)
        return float(brentq(f, outside, inside_w, xtol=1e-13 * wn))

    low = edge(w[lo - 1], w[lo]) if lo > 0 else float(w[0])
    high = edge(w[hi + 1], w[hi]) if hi < len(w) - 1 else float(w[-1])
    return InsensitivityBand(float(low), float(high), float(wn), float(zeta), float(tolerance))
