"""Exact solution of the per-phase bound inequality, and unions of intervals.

At one frequency and one phase of the nominal loop, every QFT constraint is
``q(m) = A m^2 + B m + C <= 0`` in the loop magnitude m > 0 (absolute, not dB).
:func:`quadratic_forbidden` returns, elementwise and fully vectorized, the
set ``{m > 0 : q(m) > 0}`` as at most two open intervals; :func:`union_intervals`
merges many such intervals along the last axis (the union over the plants of a
template and over specs is the intersection of the allowed sets).

Empty intervals are stored as ``(inf, inf)``; lower bounds of 0 mean "from
m = 0" and upper bounds of ``inf`` mean "to infinity".
"""

from __future__ import annotations

import numpy as np

__all__ = ["quadratic_forbidden", "union_intervals", "covered"]

_INF = np.inf


def quadratic_forbidden(A, B, C):
    """Forbidden magnitudes of ``A m^2 + B m + C <= 0`` over m > 0.

    Parameters
    ----------
    A, B, C : array_like (broadcast together)
        Real coefficients.

    Returns
    -------
    lo, hi : ndarray, shape (..., 2)
        Two open intervals (lo[..., j], hi[..., j]) per element whose union is
        ``{m > 0 : A m^2 + B m + C > 0}``; an unused interval is (inf, inf).

    Notes
    -----
    Each quadratic is first scaled by max(|A|, |C|). Roots use the
    cancellation-free form q = -(B + sign(B) sqrt(B^2 - 4AC)) / 2,
    r = q / A and C / q. A zero discriminant with A > 0 forbids every m (the
    single allowed point is dropped), with A < 0 it forbids none.
    """
    A, B, C = (np.asarray(x, dtype=float) for x in (A, B, C))
    shape = np.broadcast_shapes(A.shape, B.shape, C.shape)
    # Scale each quadratic by max(|A|, |C|) (the solution set is unchanged) so that the
    # discriminant neither underflows nor overflows; A and C may be smaller arrays than B
    # (they do not depend on the phase), so this costs one pass over B.
    scale = np.maximum(np.abs(A), np.abs(C))
    scale = np.where(scale > 0, scale, 1.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        A, C = A / scale, C / scale
        B = B / scale
        disc = B * B
        disc -= 4.0 * A * C
        real = disc > 0
        sq = np.sqrt(np.maximum(disc, 0.0, out=disc), out=disc)
        q = np.copysign(sq, B, out=sq)
        q += B
        q *= -0.5                               # q = -(B + sign(B) sqrt(disc)) / 2: no cancellation
        r1 = q / A
        r2 = np.divide(C, q)
        if np.all(A < 0):
            # Fast path (tracking pairs, sensitivity-type specs): one forbidden band (rlo, rhi), the general
            # path's values (its second interval is always empty here).
            rhi = np.fmax(r1, r2)
            rlo = np.fmin(r1, r2, out=r1)
            lo = np.maximum(rlo, 0.0, out=rlo)
            ok = real & (rhi > 0) & (rhi > lo)
            lo = np.where(ok, lo, _INF)
            hi = np.where(ok, rhi, _INF)
            return np.broadcast_to(lo, shape)[..., None], np.broadcast_to(hi, shape)[..., None]
        rlo = np.fmin(r1, r2)
        rhi = np.fmax(r1, r2)
        if np.all(A > 0):
            # Fast path (robust stability, complementary-sensitivity-type specs): (0, rlo) and (rhi, inf)
            # with real roots, everything without; the general path's values.
            real, rlo, rhi = (np.broadcast_to(x, shape) for x in (real, rlo, rhi))
            first = real & (rlo > 0)
            lo1 = np.where(first | ~real, 0.0, _INF)
            hi1 = np.where(first, rlo, _INF)
            lo2 = np.where(real & (rhi < _INF), np.maximum(rhi, 0.0), _INF)   # (inf, inf) when empty
            lo = np.stack([lo1, lo2], axis=-1)
            hi = np.stack([hi1, np.full(shape, _INF)], axis=-1)
            return lo, hi
    A, B, C = np.broadcast_arrays(A, B, C)
    real, rlo, rhi = (np.broadcast_to(x, shape) for x in (real, rlo, rhi))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lin = -C / B
    pos, neg, zero = A > 0, A < 0, A == 0

    lo1 = np.full(A.shape, _INF)
    hi1 = np.full(A.shape, _INF)
    lo2 = np.full(A.shape, _INF)
    hi2 = np.full(A.shape, _INF)

    # A > 0: forbidden outside [rlo, rhi]; no real roots -> everything.
    m = pos & real
    lo1 = np.where(m & (rlo > 0), 0.0, lo1)
    hi1 = np.where(m & (rlo > 0), rlo, hi1)
    lo2 = np.where(m, np.maximum(rhi, 0.0), lo2)
    hi2 = np.where(m, _INF, hi2)
    m = pos & ~real
    lo1 = np.where(m, 0.0, lo1)
    hi1 = np.where(m, _INF, hi1)

    # A < 0: forbidden inside (rlo, rhi).
    m = neg & real & (rhi > 0)
    lo1 = np.where(m, np.maximum(rlo, 0.0), lo1)
    hi1 = np.where(m, rhi, hi1)

    # A == 0: B m + C > 0.
    m = zero & (B > 0)
    lo1 = np.where(m, np.maximum(lin, 0.0), lo1)
    hi1 = np.where(m, _INF, hi1)
    m = zero & (B < 0) & (lin > 0)
    lo1 = np.where(m, 0.0, lo1)
    hi1 = np.where(m, lin, hi1)
    m = zero & (B == 0) & (C > 0)
    lo1 = np.where(m, 0.0, lo1)
    hi1 = np.where(m, _INF, hi1)

    lo = np.stack([lo1, lo2], axis=-1)
    hi = np.stack([hi1, hi2], axis=-1)
    empty = ~(hi > lo)
    lo = np.where(empty, _INF, lo)
    hi = np.where(empty, _INF, hi)
    return lo, hi


def union_intervals(lo, hi):
    """Union of open intervals along the last axis.

    Parameters
    ----------
    lo, hi : ndarray, shape (..., K)
        Interval ends; empty intervals are (inf, inf).

    Returns
    -------
    plo, phi : ndarray, shape (..., P)
        The disjoint merged pieces in increasing order, padded with (inf, inf).

    Notes
    -----
    Starts and ends are sorted separately: after sorting, a gap follows the
    j-th interval exactly when the j-th smallest end is below the (j+1)-th
    smallest start (no interval that started before can still be open). Touching
    intervals are merged (the single allowed point between them is dropped).
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if lo.shape[-1] == 0:
        return np.full(lo.shape[:-1] + (1,), _INF), np.full(lo.shape[:-1] + (1,), _INF)
    s = np.sort(lo, axis=-1)
    e = np.sort(hi, axis=-1)
    lead, K = s.shape[:-1], s.shape[-1]
    s2 = s.reshape(-1, K)
    e2 = e.reshape(-1, K)
    R = s2.shape[0]
    # Gaps are few: work on their indices only (rows ascending, as np.nonzero returns them).
    rows, cols = np.nonzero(e2[:, :-1] < s2[:, 1:])
    npieces = 1 + np.bincount(rows, minlength=R)
    pmax = int(npieces.max()) if R else 1
    plo = np.full((R, pmax), _INF)
    phi = np.full((R, pmax), _INF)
    plo[:, 0] = s2[:, 0]
    rank = np.arange(len(rows)) - np.searchsorted(rows, rows, side="left")   # gap index within its row
    plo[rows, rank + 1] = s2[rows, cols + 1]
    phi[rows, rank] = e2[rows, cols]
    phi[np.arange(R), npieces - 1] = e2[:, -1]
    valid = phi > plo
    plo = np.where(valid, plo, _INF)
    phi = np.where(valid, phi, _INF)
    # Only a trailing piece made of empty (inf, inf) intervals can be invalid: trim unused columns.
    keep = max(int(valid.sum(axis=-1).max()) if R else 1, 1)
    return plo[:, :keep].reshape(lead + (keep,)), phi[:, :keep].reshape(lead + (keep,))


def covered(plo, phi, x):
    """Whether x lies strictly inside one of the pieces (broadcast over the leading axes)."""
    x = np.asarray(x, dtype=float)[..., None]
    return np.any((x > plo) & (x < phi), axis=-1)
