"""The exact inner problem of loop shaping: the smallest admissible loop gain of a shape.

For a unit-gain controller shape G1 the nominal loop is L0 = k P0 G1, so at
each frequency every spec constraint of every plant is a quadratic in the gain
k (the bound inequality at the exact phase of P0 G1, not a grid phase). Their
union over frequencies, plants and specs is the forbidden set of k; the
smallest allowed k whose closed loop is stable for every plant is the lowest
the shape can be pushed down on the Nichols chart: the QFT "cost of feedback".
Everything is vectorized over candidate shapes.
"""

from __future__ import annotations

import numpy as np

from codegen.qft.delay import QuasiPolynomials, frequency_grid
from codegen.qft.intervals import quadratic_forbidden, union_intervals
from codegen.qft.problem import QftProblem
from codegen.qft.shapes import ShapeModel, polymul_rows, polyval_rows
from codegen.qft.specs import constraint_coefficients, search_tightening_db
from codegen.qft.templates import outer_response

__all__ = ["LoopGainProblem"]

_TINY = 1e-12
_HOT_PLANTS = 8
"""Plants the stability test runs first for every candidate (the rest only for those these leave stable)."""


class LoopGainProblem:
    """Spec constraints at chosen frequencies and plants, as quadratics in the loop gain.

    Parameters
    ----------
    problem : QftProblem
    model : ShapeModel
        The controller shape (gain solved here, not searched).
    frequencies : array_like
        Frequencies of the constraints (rad/s).
    samples : ndarray, shape (n, n_parameters)
        Plants of the constraints and of the stability test.
    tighten_db : float
        Every spec is tightened by this much (dB); a tracking spec by at most a fraction of the
        spread it allows (:func:`codegen.qft.specs.search_tightening_db`).
    specs : iterable of str, optional
        Spec names to constrain (default all).
    keep : array of int, optional
        Rows of ``samples`` that constrain at every frequency (the synthesis's added plants); the
        others are reduced to each frequency's outer template (:func:`codegen.qft.templates.outer_indices`:
        a template of at most :data:`~codegen.qft.templates.MAX_OUTER_POINTS` plants is used whole).
        The stability test runs every plant of a template used whole; of a reduced one, the corners of
        the parameter box, the outer plants of the highest constraint frequency and ``keep``.
    outer : tuple, optional
        :attr:`outer` of a problem of the same frequencies, samples and ``keep``: its template, reused.
    """

    def __init__(self, problem: QftProblem, model: ShapeModel, frequencies, samples, *, tighten_db: float = 0.0,
                 specs=None, keep=None, outer=None):
        self.problem = problem
        self.model = model
        w = np.asarray(frequencies, dtype=float)
        self.frequencies = w
        if outer is None:
            P0 = problem.plant.nominal_response(w)
            P, idx = outer_response(problem.plant.freqresp(samples, w), P0, keep=keep)
        else:
            P0, P, idx = outer
        # the outer template of these frequencies, samples and keep: another problem of the same ones (a
        # loosened copy, codegen.qft.synthesis._Ladder) takes it as ``outer`` instead of computing it again
        self.outer = (P0, P, idx)
        # whether some frequency constrains through fewer plants than ``samples`` holds
        self.reduced = idx.shape[0] < len(samples)
        samples = _stability_plants(np.asarray(samples), idx, keep)
        H = problem.sensor.freqresp(w)
        self.P0 = P0
        A, beta, C, fidx = [], [], [], []
        for spec in problem.specs:
            if specs is not None and spec.kind not in set(specs):
                continue
            t = constraint_coefficients(spec, w, P, P0, H, tighten_db=search_tightening_db(spec, w, tighten_db),
                                        hull_pairs=True)
            use = np.broadcast_to(t.active[:, None], t.A.shape)
            if t.needed is not None:
                use = use & t.needed
            rows, _ = np.nonzero(use)                  # row-major: frequency by frequency, as before
            A.append(t.A[use])
            beta.append(t.beta[use])
            C.append(t.C[use])
            fidx.append(rows)

        def cat(xs, dt):
            return np.concatenate(xs) if xs else np.zeros(0, dt)

        self.A, self.beta, self.C = cat(A, float), cat(beta, complex), cat(C, float)
        self.fidx = cat(fidx, int).astype(int)
        self._beta2 = (2.0 * self.beta.real)[None, :], (2.0 * self.beta.imag)[None, :]
        # The rows by the sign of A (a row's quadratic has the sign of A |L0/k|^2): each group takes a fast
        # path of quadratic_forbidden when every |L0/k| is nonzero and finite (the union is the same; a
        # problem mixing signs, control effort beside the others, solves in about half the time). No row:
        # one empty group, nothing forbidden.
        self._groups = [g for g in (np.nonzero(self.A < 0)[0], np.nonzero(self.A > 0)[0],
                                    np.nonzero(~((self.A < 0) | (self.A > 0)))[0]) if len(g)] or [np.zeros(0, int)]
        # Stability: closed-loop characteristic polynomials d_p d_h d_g + k n_p n_h n_g per plant.
        cn, cd = problem.plant.coefficients(np.vstack([samples, problem.plant.nominal_point()[None, :]]))
        Hn, Hd = np.asarray(problem.sensor.num), np.asarray(problem.sensor.den)
        self._dph = np.array([np.polymul(d, Hd) for d in cd])
        self._nph = np.array([np.polymul(n, Hn) for n in cn])
        self._tau = problem.plant.delays(np.vstack([samples, problem.plant.nominal_point()[None, :]]))
        self._order = np.arange(self._dph.shape[0])      # the stability test's plants, hottest first
        if problem.plant.delay:
            self._delay_grid()

    def _delay_grid(self) -> None:
        """The argument principle's grid, once: beyond every plant root, the search's root range and every fixed
        root by three decades (the count needs D's roots below its top; a candidate's free roots stay in the
        root range; a delay changes no magnitude). The plant factors and e^(-jw tau) are evaluated on it here; a
        candidate's are per call (:meth:`stable`). Lightly damped plant roots get a dense local grid; a
        lightly damped free pair of a candidate may be miscounted, which the dense check then catches. The
        grid is log-spaced only: a candidate whose loop gain stays large where the delay turns the phase by
        more than 0.5 rad a step is counted undecided, so rejected (such a loop is far from stable anyway)."""
        roots = [np.roots(np.trim_zeros(r, "f")) for r in (*self._dph, *self._nph) if len(np.trim_zeros(r, "f")) > 1]
        fixed = [complex(v) for v in (*self.model.structure.zeros, *self.model.structure.poles)
                 if v not in ("real", "complex")]
        mags = np.abs(np.concatenate([*roots, np.array(fixed, dtype=complex), np.zeros(0, complex)]))
        mags = mags[mags > 0]
        scales = [*mags, *self.model.root_range_rad_s]
        w = frequency_grid(1e-3 * min(scales), 1e3 * max(scales), light_roots=np.concatenate(roots) if roots else (),
                           points_per_decade=100)
        s = 1j * w
        self._w_delay = w
        self._dph_w = np.array([np.polyval(r, s) for r in self._dph])
        self._nphE_w = np.array([np.polyval(r, s) for r in self._nph]) * np.exp(-s[None, :] * self._tau[:, None])

    def _quasi(self, ng: np.ndarray, dg: np.ndarray):
        """The candidates' characteristic functions d_g d_ph + k n_g n_ph e^(-s tau) on the delay grid."""

        s = 1j * self._w_delay
        S, npl = ng.shape[0], self._dph.shape[0]
        dgw = polyval_rows(dg, s)
        ngw = polyval_rows(ng, s)
        Dw = (dgw[:, None, :] * self._dph_w[None, :, :]).reshape(S * npl, -1)
        NEw = (ngw[:, None, :] * self._nphE_w[None, :, :]).reshape(S * npl, -1)
        deg_d = (dg.shape[1] - 1) + (self._dph.shape[1] - 1)
        deg_n = (ng.shape[1] - 1) + (self._nph.shape[1] - 1)
        lead = np.repeat(dg[:, 0], npl) * np.tile(self._dph[:, 0], S)
        principal = (np.repeat(ng[:, 0], npl) * np.tile(self._nph[:, 0], S) / lead if deg_n == deg_d
                     else np.zeros(S * npl))
        return QuasiPolynomials(Dw, NEw, self._w_delay, deg_d, lead, principal=principal,
                                tau=np.tile(self._tau, S))

    # ------------------------------------------------------------- gains
    def forbidden(self, x: np.ndarray):
        """Merged forbidden intervals of k per candidate: (lo, hi), each (S, P)."""
        lam = self.P0[None, :] * self.model.unit_response(x, self.frequencies)      # (S, F) = L0 / k
        S = lam.shape[0]
        # |L0/k|^2 and its parts per frequency, gathered onto the constraint rows below: the same numbers
        # as computing them per row (elementwise), in a pass over (S, F) instead of (S, rows).
        lr, li = lam.real, lam.imag
        mag2 = lr ** 2 + li ** 2
        b_re, b_im = self._beta2
        # Blocks of candidates of about 2^17 constraint evaluations keep the passes in cache.
        step = max(1, (1 << 17) // max(len(self.A), 1))
        los, his = [], []
        for start in range(0, S, step):
            block = slice(start, start + step)
            n = len(lr[block])
            parts = []
            for g in self._groups:
                f = self.fidx[g]
                A = self.A[None, g] * mag2[block][:, f]
                B = b_re[:, g] * lr[block][:, f] - b_im[:, g] * li[block][:, f]
                lo, hi = quadratic_forbidden(A, B, self.C[None, g])
                parts.append((lo.reshape(n, -1), hi.reshape(n, -1)))
            lo, hi = union_intervals(np.concatenate([p[0] for p in parts], axis=1),
                                     np.concatenate([p[1] for p in parts], axis=1))
            los.append(lo)
            his.append(hi)
        width = max(x.shape[-1] for x in los)

        def pad(v):
            return np.concatenate([v, np.full((v.shape[0], width - v.shape[1]), np.inf)], axis=1)

        return np.concatenate([pad(v) for v in los]), np.concatenate([pad(v) for v in his])

    def stable(self, x: np.ndarray, k: np.ndarray, *, first: bool = False) -> np.ndarray:
        """Whether every plant's closed loop is stable for candidate shapes x with gains k.

        Parameters
        ----------
        x : ndarray, shape (S, D)
        k : ndarray, shape (S, M)
            Gains to test per candidate.
        first : bool
            Only the first stable gain of each candidate matters (:meth:`min_gain`): with a delay, a candidate
            stable at one gain is not tested at the later ones (False there).

        Returns
        -------
        ndarray of bool, shape (S, M)
        """
        x = np.atleast_2d(x)
        S, M = k.shape
        ng, dg = self.model.polynomials(x)                      # (S, a), (S, b)
        npl = self._dph.shape[0]
        out = np.zeros((S, M), dtype=bool)
        if self.problem.plant.delay:
            # D + k N e^(-s tau): the argument principle's count, the quasi-polynomials evaluated once.
            q = self._quasi(ng, dg)
            todo = np.arange(S)
            for m in range(M):
                todo = todo[np.isfinite(k[todo, m])]
                rows = (todo[:, None] * npl + np.arange(npl)[None, :]).ravel()
                st = q.stable(np.repeat(k[todo, m], npl), rows).reshape(len(todo), npl).all(axis=1)
                out[todo, m] = st
                if first:
                    todo = todo[~st]
            return out
        # (S * npl) rows: d_g * d_ph and n_g * n_ph.
        dgr = np.repeat(dg, npl, axis=0)
        ngr = np.repeat(ng, npl, axis=0)
        dph = np.tile(self._dph, (S, 1))
        nph = np.tile(self._nph, (S, 1))
        D1 = polymul_rows(dgr, dph)
        N1 = polymul_rows(ngr, nph)
        pad = D1.shape[1] - N1.shape[1]
        if pad < 0:
            D1 = np.concatenate([np.zeros((D1.shape[0], -pad)), D1], axis=1)
            pad = 0
        N1 = np.concatenate([np.zeros((N1.shape[0], pad)), N1], axis=1)
        # Only the rows whose answer can matter are tested (the answers are the same row by row): a finite
        # gain, a candidate not yet found stable at an earlier gain when only the first matters, and the
        # plants after the first few only for candidates those left stable. The first few are the plants
        # that last made a candidate unstable (moved to the front of self._order): a search's unstable
        # candidates are mostly unstable for the same plants.
        order = self._order
        head = min(npl, _HOT_PLANTS)
        for m in range(M):
            todo = np.isfinite(k[:, m])
            if first and m:
                todo &= ~out[:, :m].any(axis=1)
            alive = np.nonzero(todo)[0]
            for part in (order[:head], order[head:]):
                if not len(alive) or not len(part):
                    continue
                rows = (alive[:, None] * npl + part[None, :]).ravel()
                D = D1[rows] + np.repeat(k[alive, m], len(part))[:, None] * N1[rows]
                h = _hurwitz(D).reshape(len(alive), len(part))
                st = h.all(axis=1)
                out[alive, m] = st
                alive = alive[st]
                failing = part[~h.all(axis=0)]
                if len(failing):
                    order = np.concatenate([failing, order[~np.isin(order, failing)]])
        self._order = order
        return out

    def min_gain(self, x: np.ndarray, n_candidates: int = 4):
        """Smallest allowed, stabilizing gain per candidate shape.

        Returns
        -------
        k : ndarray, shape (S,)
            The gain (``inf`` when none of the candidate gains is allowed and stable).
        stable : ndarray of bool, shape (S,)
        feasible : ndarray of bool, shape (S,)
            Some k > 0 satisfies every constraint.
        """
        x = np.atleast_2d(x)
        lo, hi = self.forbidden(x)
        starts_at_zero = lo[:, 0] <= 0.0
        # Allowed gains begin at the upper end of each forbidden piece (or just above 0).
        S = len(x)
        from_zero = np.concatenate([hi, np.full((S, 1), np.inf)], axis=1)
        from_tiny = np.concatenate([np.full((S, 1), _TINY), hi], axis=1)
        cands = np.where(starts_at_zero[:, None], from_zero, from_tiny)
        cands = cands[:, :n_candidates] * (1.0 + 1e-9)
        feasible = np.isfinite(cands[:, 0])
        st = self.stable(x, cands, first=True)
        first = np.argmax(st, axis=1)
        any_st = st.any(axis=1)
        k = np.where(any_st, cands[np.arange(len(x)), first], np.inf)
        return k, any_st, feasible

    def gain_margin_log(self, x: np.ndarray, k: float) -> np.ndarray:
        """Signed log10 distance of a fixed gain k to the forbidden set (positive: allowed)."""
        lo, hi = self.forbidden(x)
        with np.errstate(divide="ignore"):
            lk = np.log10(k)
            llo, lhi = np.log10(lo), np.log10(hi)
        inside = (k > lo) & (k < hi)
        din = np.where(inside, np.minimum(lk - llo, lhi - lk), np.inf).min(axis=1)
        valid = np.isfinite(llo) | np.isfinite(lhi)
        dout = np.where(~inside & valid, np.minimum(np.abs(lk - llo), np.abs(lhi - lk)), np.inf).min(axis=1)
        return np.where(np.isfinite(din), -din, np.minimum(dout, 10.0))


def _stability_plants(samples: np.ndarray, idx: np.ndarray, keep) -> np.ndarray:
    """The plants the search tests for closed-loop stability: all of a template the reduction leaves
    whole; else the corners of the parameter box, the outer template of the highest constraint
    frequency (nearest the crossover) and the plants ``keep``. The search's stability test is a
    filter: the dense check tests every plant of the check grid, and an unstable one is added back
    (``keep``), which is what makes a smaller set safe. Without it the 6-parameter grid (15,625
    plants) spent most of its search in the Hurwitz test of ~800 plants per candidate."""
    n = len(samples)
    if idx.shape[1] == 0 or len(np.unique(idx)) == n:
        return samples
    lo, hi = samples.min(axis=0), samples.max(axis=0)
    corner = np.all((samples == lo) | (samples == hi), axis=1)
    rows = np.union1d(np.nonzero(corner)[0], idx[:, -1])
    if keep is not None:
        rows = np.union1d(rows, np.asarray(keep, dtype=int))
    return samples[rows]


def _hurwitz(D: np.ndarray) -> np.ndarray:
    """Whether each row's polynomial has every root in the open left half-plane."""
    D = np.asarray(D, dtype=float)
    lead = D[:, 0]
    ok = lead != 0
    n = D.shape[1] - 1
    if n == 0:
        return ok
    Dn = D / np.where(ok, lead, 1.0)[:, None]
    comp = np.zeros((D.shape[0], n, n))
    comp[:, 0, :] = -Dn[:, 1:]
    if n > 1:
        comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    comp = np.where(np.isfinite(comp), comp, 0.0)
    ev = np.linalg.eigvals(comp)
    scale = np.maximum(1.0, np.abs(ev).max(axis=1))
    return ok & (ev.real.max(axis=1) < -1e-10 * scale)
