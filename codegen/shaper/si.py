"""Specified-insensitivity (SI) shapers, designed numerically by linear programming.

Problem (Singhose, Seering and Singer, "Shaper design using specified
insensitivity", 1997): the shortest sequence of positive impulses, summing to
1, whose residual vibration stays at or below a tolerance ``Vtol`` over a band
of frequencies ``[wn (1 - I/2), wn (1 + I/2)]`` at the mode's damping.

Method. For a trial duration ``D`` the impulses sit on a uniform grid of
``impulses`` times in ``[0, D]`` and only the amplitudes are unknown. The
phasor at every band frequency is then linear in the amplitudes, and
``|phasor| <= Vtol`` is replaced by the regular polygon of ``angles`` half-planes
``Re(exp(-j theta_k) phasor) <= Vtol cos(pi / angles)``, inscribed in the
circle: a linear program (``scipy.optimize.linprog``, HiGHS). The shortest
feasible ``D`` is found by bisection. The result is checked on a dense grid of
the band; frequencies where it exceeds ``Vtol`` are added to the program and the
design is repeated (cutting planes), so that the returned sequence meets the
tolerance everywhere on the band, not only at the sampled frequencies.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linprog, minimize_scalar

from codegen import detnum
from codegen.shaper.vibration import residual_vibration

__all__ = ["specified_insensitivity"]


def _rows(times, duration, w, zeta, angles):
    sigma = zeta * w
    wd = w * math.sqrt(1.0 - zeta * zeta)
    decay = detnum.exp(np.outer(sigma, times - duration))         # (m, n); math.exp: the same bits on every CPU
    phase = np.outer(wd, times)                                   # (m, n)
    theta = 2.0 * np.pi * (np.arange(angles) + 0.5) / angles      # (k,) vertices at 0 and pi
    rows = decay[:, None, :] * detnum.cos(phase[:, None, :] - theta[None, :, None])
    return rows.reshape(-1, len(times))


def _solve(duration, w, zeta, bound, impulses, angles):
    times = np.linspace(0.0, duration, impulses)
    a_ub = _rows(times, duration, w, zeta, angles)
    res = linprog(c=times / max(duration, 1e-300), A_ub=a_ub, b_ub=np.full(a_ub.shape[0], bound),
                  A_eq=np.ones((1, impulses)), b_eq=[1.0], bounds=(0, None), method="highs")
    return (times, res.x) if res.status == 0 else None


def specified_insensitivity(wn: float, zeta: float, *, band_width: float, tolerance: float,
                            impulses: int = 41, angles: int = 24, frequencies: int = 9,
                            resolution: float = 1e-3) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Design an SI shaper.

    Parameters
    ----------
    wn : float
        Design natural frequency (rad/s), the centre of the band.
    zeta : float
        Damping ratio (-) assumed over the band.
    band_width : float
        Relative width I of the band (-), in (0, 2): ``wn (1 -+ I/2)``.
    tolerance : float
        Largest residual vibration allowed over the band (-), in (0, 1).
    impulses : int
        Size of the uniform time grid the impulses are chosen from.
    angles : int
        Sides of the polygon that replaces the circle ``|phasor| <= tolerance``.
    frequencies : int
        Band frequencies in the first linear program (more are added as needed).
    resolution : float
        Bisection stops when the duration is known within ``resolution Td`` (-).

    Returns
    -------
    (amplitudes, times) : tuple of tuple of float
        Positive amplitudes (-) summing to 1 at times (s) starting at 0.

    Raises
    ------
    ValueError
        Bad arguments, or no feasible sequence up to 8 damped periods.
    """
    if not (0 < band_width < 2):
        raise ValueError(f"SI band width must be in (0, 2) (-); got {band_width!r}")
    if not (0 < tolerance < 1):
        raise ValueError(f"SI vibration tolerance must be in (0, 1) (-); got {tolerance!r}")
    td = 2.0 * math.pi / (wn * math.sqrt(1.0 - zeta * zeta))
    lo_w, hi_w = wn * (1.0 - band_width / 2.0), wn * (1.0 + band_width / 2.0)
    w = np.linspace(lo_w, hi_w, frequencies)
    check = np.linspace(lo_w, hi_w, 801)
    bound = tolerance * math.cos(math.pi / angles) * (1.0 - 1e-9)

    lo, hi = 0.0, td  # lo stays infeasible when cuts are added; hi is searched again
    for _ in range(12):  # cutting-plane rounds
        step = resolution * td
        while _solve(hi, w, zeta, bound, impulses, angles) is None:
            lo, hi, step = hi, hi + step, 2.0 * step
            if hi > 8.0 * td:
                raise ValueError(f"no SI shaper within 8 damped periods for band width {band_width:g} "
                                 f"and tolerance {tolerance:g}")
        while hi - lo > resolution * td:
            mid = 0.5 * (lo + hi)
            if _solve(mid, w, zeta, bound, impulses, angles) is None:
                lo = mid
            else:
                hi = mid
        times, amps = _solve(hi, w, zeta, bound, impulses, angles)
        keep = amps > 1e-12 * amps.max()
        times, amps = times[keep], amps[keep]
        amps = amps / math.fsum(amps)
        times = times - times[0]
        peaks = _band_peaks(amps, times, check, zeta)
        worst = [f for f, v in peaks if v > tolerance]
        if not worst:
            return tuple(amps.tolist()), tuple(times.tolist())
        w = np.union1d(w, worst)
    raise ValueError(f"SI design did not meet the tolerance {tolerance:g} over the band after refinement")


def _band_peaks(amps, times, grid, zeta):
    """Local maxima of V over the band: (frequency rad/s, V), refined between grid points."""
    v = residual_vibration(amps, times, grid, zeta)
    idx = [0, len(grid) - 1] + [i for i in range(1, len(grid) - 1) if v[i] >= v[i - 1] and v[i] >= v[i + 1]]
    peaks = []
    for i in idx:
        if 0 < i < len(grid) - 1:
            res = minimize_scalar(lambda x: -residual_vibration(amps, times, x, zeta),
                                  bounds=(grid[i - 1], grid[i + 1]), method="bounded",
                                  options={"xatol": 1e-10 * grid[i]})
            peaks.append((float(res.x), float(-res.fun)))
        else:
            peaks.append((float(grid[i]), float(v[i])))
    return peaks
