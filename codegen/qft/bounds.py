"""QFT bounds on the nominal loop L0 = P0 G, computed exactly per plant.

At a design frequency and a phase phi of L0, every plant of the template and
every spec gives a quadratic inequality in m = |L0| (see
:mod:`codegen.qft.specs`), solved in closed form (:mod:`codegen.qft.intervals`)
for all plants, phases and frequencies at once. The bound of a spec is the union
of its plants' forbidden magnitude intervals; the combined bound is the union
over the specs. Bounds stay multi-valued: at one phase the forbidden set may be
"below x", "above y", a band in the middle, or several of those.

Magnitudes are in dB (20 log10 |L0|), phases in degrees, frequencies in rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from codegen.qft.intervals import covered, quadratic_forbidden, union_intervals
from codegen.qft.problem import QftProblem, db
from codegen.qft.specs import ConstraintTable, constraint_coefficients, search_tightening_db
from codegen.qft.templates import Templates, compute_templates, outer_response

__all__ = ["Bounds", "compute_bounds", "forbidden_pieces"]


def _to_db(x):
    with np.errstate(divide="ignore"):
        return np.where(np.isinf(x), np.inf, 20.0 * np.log10(x))


def forbidden_pieces(table: ConstraintTable, u: np.ndarray, rows=None):
    """Forbidden magnitude pieces (absolute m) of one spec at phases ``u``.

    Parameters
    ----------
    table : ConstraintTable
    u : ndarray of complex, shape (F_rows, Phi) or (Phi,)
        e^{j phi} (or any unit-modulus direction of L0) per row and phase.
    rows : array of int, optional
        Frequency rows of the table to use (default all).

    Returns
    -------
    lo, hi : ndarray, shape (F_rows, Phi, P)
        Merged open intervals of m, padded with (inf, inf).
    """
    rows = np.arange(table.A.shape[0]) if rows is None else np.asarray(rows)
    u = np.asarray(u)
    if u.ndim == 1:
        u = np.broadcast_to(u[None, :], (len(rows), u.shape[0]))
    # Blocks of frequency rows of about 2^17 elements keep the passes over the arrays in cache.
    per_row = u.shape[1] * table.A.shape[1]
    step = max(1, (1 << 17) // max(per_row, 1))
    los, his = [], []
    for start in range(0, len(rows), step):
        r = rows[start:start + step]
        ur = u[start:start + step]
        A = table.A[r][:, None, :]
        C = table.C[r][:, None, :]
        beta = table.beta[r][:, None, :]
        B = (2.0 * beta.real) * ur.real[:, :, None] - (2.0 * beta.imag) * ur.imag[:, :, None]
        lo, hi = quadratic_forbidden(A, B, C)
        lo, hi = union_intervals(lo.reshape(lo.shape[:2] + (-1,)), hi.reshape(hi.shape[:2] + (-1,)))
        los.append(lo)
        his.append(hi)
    width = max(x.shape[-1] for x in los)

    def pad(x):
        return np.concatenate([x, np.full(x.shape[:-1] + (width - x.shape[-1],), np.inf)], axis=-1)

    return np.concatenate([pad(x) for x in los], axis=0), np.concatenate([pad(x) for x in his], axis=0)


@dataclass(frozen=True)
class Bounds:
    """Bounds of every spec and their intersection on a phase grid.

    The forbidden region of a spec at frequency index f and phase index p is
    the union of the open magnitude intervals ``(lo[f, p, j], hi[f, p, j])``
    (dB); unused slots are (inf, inf). Frequencies outside a spec's band carry
    no bound of that spec.

    Attributes
    ----------
    frequencies : ndarray, shape (F,)
        rad/s.
    phases_deg : ndarray, shape (Phi,)
        Phase grid of L0 (degrees).
    spec_names : tuple of str
    per_spec : dict
        name -> (lo_db, hi_db), each shape (F, Phi, P_spec).
    combined : tuple of ndarray
        (lo_db, hi_db), shape (F, Phi, P): the intersection of every spec's allowed region.
    tables : dict
        name -> ConstraintTable, to evaluate a bound exactly at any phase.
    templates : Templates
        The templates the bounds were computed from.
    problem : QftProblem
    """

    frequencies: np.ndarray
    phases_deg: np.ndarray
    spec_names: tuple[str, ...]
    per_spec: dict
    combined: tuple
    tables: dict = field(repr=False)
    templates: Templates = field(repr=False)
    problem: QftProblem | None = field(repr=False, default=None)

    def forbidden(self, spec: str | None = None):
        """(lo_db, hi_db) of one spec, or of the intersection when ``spec`` is None."""
        return self.combined if spec is None else self.per_spec[spec]

    def is_allowed(self, mag_db, spec: str | None = None) -> np.ndarray:
        """Whether |L0| = ``mag_db`` is allowed, on the grid.

        Parameters
        ----------
        mag_db : array_like, broadcastable to (F, Phi)
            Magnitudes of L0 (dB) at each frequency and grid phase.
        """
        lo, hi = self.forbidden(spec)
        return ~covered(lo, hi, np.broadcast_to(mag_db, lo.shape[:2]))

    def exact(self, L0, spec: str | None = None):
        """Forbidden pieces (dB) at the exact phase of L0 at each design frequency.

        Parameters
        ----------
        L0 : ndarray of complex, shape (F,)
            The nominal loop P0 G at the design frequencies.
        spec : str, optional
            One spec; default all (their union).

        Returns
        -------
        lo_db, hi_db : ndarray, shape (F, P)
        """
        L0 = np.asarray(L0, dtype=complex)
        if L0.shape != self.frequencies.shape:
            raise ValueError(f"L0 must hold one value per design frequency, shape {self.frequencies.shape}")
        u = (L0 / np.abs(L0))[:, None]
        names = self.spec_names if spec is None else (spec,)
        los, his = [], []
        for name in names:
            lo, hi = forbidden_pieces(self.tables[name], u)
            los.append(lo[:, 0, :])
            his.append(hi[:, 0, :])
        lo, hi = union_intervals(np.concatenate(los, axis=-1), np.concatenate(his, axis=-1))
        return _to_db(lo), _to_db(hi)

    def loop_margin_db(self, L0, spec: str | None = None) -> np.ndarray:
        """Signed distance (dB) of |L0| to the nearest bound, at each design frequency.

        Positive: L0 is in the allowed region, by that many dB in magnitude at its
        exact phase; negative: inside a forbidden piece, by that much.
        """
        lo, hi = self.exact(L0, spec)
        m = db(L0)[:, None]
        inside = (m > lo) & (m < hi)
        with np.errstate(invalid="ignore"):
            dist_in = np.where(inside, np.minimum(m - lo, hi - m), np.inf)
            dist_out = np.where(~inside & (lo < np.inf), np.minimum(np.abs(m - lo), np.abs(m - hi)), np.inf)
        neg = np.min(dist_in, axis=-1)
        pos = np.min(dist_out, axis=-1)
        return np.where(np.isfinite(neg), -neg, pos)

    def plot(self, ax=None, spec: str | None = None, frequencies=None, loop=None, **kwargs):
        """Nichols chart of the bounds (see :func:`codegen.qft.plots.plot_bounds`)."""
        from codegen.qft.plots import plot_bounds

        return plot_bounds(self, ax=ax, spec=spec, frequencies=frequencies, loop=loop, **kwargs)


def compute_bounds(problem: QftProblem, *, frequencies=None, phases_deg=None, points: int | None = None,
                   specs=None, tighten_db: float = 0.0) -> Bounds:
    """Compute the bounds of every spec and their intersection.

    Parameters
    ----------
    problem : QftProblem
    frequencies : array_like, optional
        rad/s; default the design frequencies.
    phases_deg : array_like, optional
        Phase grid of L0 (degrees); default the problem's (0 to -360 in 1-degree steps).
    points : int, optional
        Template grid density (points per uncertain parameter); default the problem's.
    specs : iterable of str, optional
        Spec names to include; default all.
    tighten_db : float
        Tighten every limit by this much (dB), a tracking spec's by at most a fraction of its spread
        (:func:`codegen.qft.specs.search_tightening_db`, as the synthesis search does).

    Returns
    -------
    Bounds
    """
    tpl = compute_templates(problem, frequencies, points)
    w = tpl.frequencies
    phases = problem.phases_deg() if phases_deg is None else np.asarray(phases_deg, dtype=float)
    u = np.exp(1j * np.radians(phases))
    H = problem.sensor.freqresp(w)
    chosen = [s for s in problem.specs if specs is None or s.kind in set(specs)]
    per_spec, tables = {}, {}
    # a template of more than MAX_OUTER_POINTS plants bounds L0 through its outer boundary only
    outer = outer_response(tpl.response, tpl.nominal)[0]
    for spec in chosen:
        table = constraint_coefficients(spec, w, outer, tpl.nominal, H,
                                        tighten_db=search_tightening_db(spec, w, tighten_db))
        tables[spec.kind] = table
        rows = np.nonzero(table.active)[0]
        lo = np.full((len(w), len(phases), 1), np.inf)
        hi = np.full((len(w), len(phases), 1), np.inf)
        if rows.size:
            plo, phi = forbidden_pieces(table, u, rows)
            lo = np.full((len(w), len(phases), plo.shape[-1]), np.inf)
            hi = lo.copy()
            lo[rows], hi[rows] = plo, phi
        per_spec[spec.kind] = (lo, hi)
    if per_spec:
        clo, chi = union_intervals(np.concatenate([v[0] for v in per_spec.values()], axis=-1),
                                   np.concatenate([v[1] for v in per_spec.values()], axis=-1))
    else:
        clo = chi = np.full((len(w), len(phases), 1), np.inf)
    per_spec_db = {k: (_to_db(lo), _to_db(hi)) for k, (lo, hi) in per_spec.items()}
    return Bounds(frequencies=w, phases_deg=phases, spec_names=tuple(per_spec), per_spec=per_spec_db,
                  combined=(_to_db(clo), _to_db(chi)), tables=tables, templates=tpl, problem=problem)
