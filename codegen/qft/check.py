"""The dense check of a design: every spec over every plant and a dense frequency grid.

Designs tuned only at the design frequencies may violate a spec between them,
so the check is the truth: each spec is evaluated on a log-spaced grid
(``problem.check.points_per_decade``, plus the design frequencies and band
edges) over every plant of the check grid; the worst grid point of each spec is
then refined by a bounded scalar search between its neighbours. The closed-loop
poles of every plant decide robust stability; the nominal loop's gain and phase
margins are computed from polynomials.

Values are closed-loop magnitudes in dB; the margin of a spec is
``limit - value`` (dB, >= 0 when met), the minimum over its band and plants.
For tracking, with F, ``min(|beta| - |T F|, |T F| - |alpha|)`` in dB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from codegen.lti import TF, as_tf
from codegen.qft.margins import LoopMargins, implied_margins, loop_margins
from codegen.qft.problem import QftProblem, Spec, db
from codegen.qft.specs import closed_loop_response

__all__ = ["SpecCheck", "RobustStability", "CheckReport", "check_design", "dense_frequencies"]


def dense_frequencies(problem: QftProblem, points_per_decade: int | None = None) -> np.ndarray:
    """The check grid (rad/s): log-spaced over the design frequencies' range, plus them and the band edges."""
    ppd = problem.check.points_per_decade if points_per_decade is None else points_per_decade
    w = problem.frequencies
    lo, hi = float(w[0]), float(w[-1])
    n = max(2, int(math.ceil(ppd * math.log10(hi / lo))) + 1) if hi > lo else 1
    grid = np.geomspace(lo, hi, n) if n > 1 else np.array([lo])
    edges = [v for s in problem.specs for v in s.band_rad_s]
    return np.unique(np.concatenate([grid, w, edges]))


def _fmt(x):
    return float(x) if x is not None and math.isfinite(x) else None


@dataclass(frozen=True)
class SpecCheck:
    """Result of one spec on the dense check.

    Attributes
    ----------
    name : str
    band_rad_s : tuple of float
    worst_db : float
        Closed-loop magnitude (dB) at the worst point (smallest margin) in the band.
    limit_db : float
        The limit (dB) at that point (tracking: the bound of ``side``).
    margin_db : float
        limit - value (dB) there; >= 0 means met.
    frequency_rad_s : float
        Where the worst point is (rad/s).
    plant_index : int
        Index of the worst plant in the check grid.
    plant : dict
        Its parameter values.
    meets : bool
        margin_db >= 0 over the whole band and every plant.
    side : str or None
        Tracking only: ``"upper"`` (beta) or ``"lower"`` (alpha).
    failing_ranges_rad_s : list of [float, float]
        Over the whole check grid (inside and outside the band), the frequency
        ranges where some plant violates the spec (rad/s); empty when none.
    extra : dict
        Spec-specific figures: implied margins (stability, output disturbance);
        the spread check of the template without F (tracking).
    """

    name: str
    band_rad_s: tuple[float, float]
    worst_db: float
    limit_db: float
    margin_db: float
    frequency_rad_s: float
    plant_index: int
    plant: dict
    meets: bool
    side: str | None = None
    failing_ranges_rad_s: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = {"band_rad_s": list(self.band_rad_s), "worst_db": _fmt(self.worst_db), "limit_db": _fmt(self.limit_db),
               "margin_db": _fmt(self.margin_db), "frequency_rad_s": _fmt(self.frequency_rad_s),
               "plant": self.plant, "meets": bool(self.meets),
               "failing_ranges_rad_s": [[float(a), float(b)] for a, b in self.failing_ranges_rad_s]}
        if self.side is not None:
            out["side"] = self.side
        out.update(self.extra)
        return out


@dataclass(frozen=True)
class RobustStability:
    """Closed-loop poles of every plant of the check grid.

    Attributes
    ----------
    stable : bool
        Every closed-loop pole of every plant in the open left half-plane.
    max_real_part : float
        Largest real part of any closed-loop pole (1/s).
    worst_plant : dict
        Parameters of the plant with that pole.
    n_plants, n_unstable : int
    """

    stable: bool
    max_real_part: float
    worst_plant: dict
    n_plants: int
    n_unstable: int

    def to_dict(self) -> dict:
        return {"stable": self.stable, "max_pole_real_part": float(self.max_real_part),
                "worst_plant": self.worst_plant, "plants": self.n_plants, "unstable_plants": self.n_unstable}


@dataclass(frozen=True)
class CheckReport:
    """The dense check of a design (G, F) over the plant family.

    Attributes
    ----------
    problem : QftProblem
    G, F : TF
    frequencies : ndarray
        Dense grid (rad/s).
    samples : ndarray, shape (n, n_parameters)
        The plants checked.
    specs : dict
        name -> :class:`SpecCheck`.
    responses_db : dict
        name -> closed-loop magnitude (dB), shape (n, len(frequencies)) (for plots).
    stability : RobustStability
    margins : LoopMargins
        Of the nominal loop P0 G H.
    """

    problem: QftProblem = field(repr=False)
    G: TF
    F: TF
    frequencies: np.ndarray = field(repr=False)
    samples: np.ndarray = field(repr=False)
    specs: dict
    responses_db: dict = field(repr=False)
    stability: RobustStability
    margins: LoopMargins

    @property
    def meets_all(self) -> bool:
        """Every spec met and every plant's closed loop stable."""
        return self.stability.stable and all(c.meets for c in self.specs.values())

    def worst_case_db(self) -> dict:
        return {k: c.worst_db for k, c in self.specs.items()}

    def meets(self) -> dict:
        return {k: bool(c.meets) for k, c in self.specs.items()}

    def plot(self, fig=None):
        """Closed-loop magnitude against each spec over the plant family (the paper's Fig 9a-c)."""
        from codegen.qft.plots import plot_check

        return plot_check(self, fig=fig)


def _worst(margin: np.ndarray, mask: np.ndarray):
    """(plant, freq) index of the smallest margin where mask (over frequencies) holds."""
    m = np.where(mask[None, :], margin, np.inf)
    flat = int(np.argmin(m))
    return np.unravel_index(flat, m.shape)


def _ranges(fail: np.ndarray, w: np.ndarray) -> list:
    out, start = [], None
    for i, f in enumerate(fail):
        if f and start is None:
            start = i
        if not f and start is not None:
            out.append((w[start], w[i - 1]))
            start = None
    if start is not None:
        out.append((w[start], w[-1]))
    return out


def _margin_fn(problem: QftProblem, spec: Spec, G: TF, F: TF, side: str | None):
    """margin(w, plant_samples) in dB, for refinement at one plant."""
    H = problem.sensor

    def fn(w, sample):
        w = np.atleast_1d(np.asarray(w, dtype=float))
        P = problem.plant.freqresp(sample[None, :], w)
        v = db(closed_loop_response(spec.kind, P, G.freqresp(w), H.freqresp(w), F.freqresp(w)))[0]
        if spec.kind == "tracking":
            lower, upper = spec.tracking_bounds()
            return (db(upper.freqresp(w)) - v) if side == "upper" else (v - db(lower.freqresp(w)))
        return spec.required_limit().db_at(w) - v

    return fn


def _refine(fn, sample, w, j, band):
    """Minimize the margin between the grid neighbours of w[j], within the band."""
    lo = max(w[max(j - 1, 0)], band[0])
    hi = min(w[min(j + 1, len(w) - 1)], band[1])
    best_w, best = w[j], float(fn(w[j], sample)[0])
    if hi > lo:
        res = minimize_scalar(lambda x: float(fn(10.0 ** x, sample)[0]), bounds=(math.log10(lo), math.log10(hi)),
                              method="bounded", options={"xatol": 1e-7})
        if res.fun < best:
            best_w, best = 10.0 ** res.x, float(res.fun)
    return best_w, best


def closed_loop_poles(problem: QftProblem, G: TF, samples: np.ndarray) -> list[np.ndarray]:
    """Roots of dp dg dh + np ng nh for every plant sample."""
    G = as_tf(G, "G")
    cn, cd = problem.plant.coefficients(samples)
    H = problem.sensor
    out = []
    for n_, d_ in zip(cn, cd):
        D = np.polyadd(np.polymul(np.polymul(d_, G.den), H.den), np.polymul(np.polymul(n_, G.num), H.num))
        D = np.trim_zeros(D, "f")
        out.append(np.roots(D) if len(D) > 1 else np.zeros(0, complex))
    return out


def robust_stability(problem: QftProblem, G: TF, samples: np.ndarray) -> RobustStability:
    poles = closed_loop_poles(problem, G, samples)
    maxre = np.array([np.max(p.real) if p.size else -np.inf for p in poles])
    scale = np.array([max(1.0, np.max(np.abs(p))) if p.size else 1.0 for p in poles])
    unstable = maxre >= -1e-12 * scale
    i = int(np.argmax(maxre))
    names = problem.plant.names
    return RobustStability(stable=not bool(unstable.any()), max_real_part=float(maxre[i]),
                           worst_plant={n: float(v) for n, v in zip(names, samples[i])},
                           n_plants=len(samples), n_unstable=int(unstable.sum()))


def check_design(problem: QftProblem, G: TF, F: TF | None = None, *, frequencies=None,
                 samples: np.ndarray | None = None) -> CheckReport:
    """Evaluate every spec of the problem for the design (G, F) on the dense grid.

    Parameters
    ----------
    problem : QftProblem
    G : TF or control.TransferFunction
        Controller G(s) (anything :func:`codegen.lti.as_tf` takes).
    F : TF or control.TransferFunction, optional
        Prefilter F(s); default 1.
    frequencies : array_like, optional
        Check grid (rad/s); default :func:`dense_frequencies`.
    samples : ndarray, optional
        Plants to check (parameter rows); default the problem's check grid.

    Returns
    -------
    CheckReport
    """
    G = as_tf(G, "G")
    G = as_tf(G, "G")
    F = TF.gain(1.0) if F is None else as_tf(F, "F")
    w = dense_frequencies(problem) if frequencies is None else np.asarray(frequencies, dtype=float)
    samples = problem.check_grid() if samples is None else np.atleast_2d(samples)
    names = problem.plant.names
    P = problem.plant.freqresp(samples, w)
    Gw, Hw, Fw = G.freqresp(w), problem.sensor.freqresp(w), F.freqresp(w)
    specs, responses = {}, {}
    for spec in problem.specs:
        v = db(closed_loop_response(spec.kind, P, Gw, Hw, Fw))
        responses[spec.kind] = v
        band = spec.in_band(w)
        extra: dict = {}
        if spec.kind == "tracking":
            lower, upper = spec.tracking_bounds()
            up = db(upper.freqresp(w))[None, :] - v
            low = v - db(lower.freqresp(w))[None, :]
            margin = np.minimum(up, low)
            i, j = _worst(margin, band)
            side = "upper" if up[i, j] <= low[i, j] else "lower"
            fn = _margin_fn(problem, spec, G, F, side)
            wj, mj = _refine(fn, samples[i], w, j, spec.band_rad_s)
            limit = (db(upper.freqresp(wj)) if side == "upper" else db(lower.freqresp(wj)))
            value = float(limit - mj) if side == "upper" else float(limit + mj)
            t = db(closed_loop_response("tracking", P, Gw, Hw, None))
            spread = np.max(t, axis=0) - np.min(t, axis=0)
            smargin = np.where(band, spec.spread_limit_db(w) - spread, np.inf)
            k = int(np.argmin(smargin))
            extra["spread"] = {"margin_db": float(smargin[k]), "frequency_rad_s": float(w[k]),
                               "meets": bool(smargin[k] >= 0),
                               "note": "max|T|/min|T| over the plants (without F) against |beta|/|alpha|"}
        else:
            side = None
            spec_limit = spec.required_limit()
            margin = spec_limit.db_at(w)[None, :] - v
            i, j = _worst(margin, band)
            fn = _margin_fn(problem, spec, G, F, None)
            wj, mj = _refine(fn, samples[i], w, j, spec.band_rad_s)
            limit = float(spec_limit.db_at(np.array([wj]))[0])
            value = limit - mj
            worst_limit = float(np.max(spec_limit.magnitude(w[band])))
            im = implied_margins(spec.kind, worst_limit)
            if im is not None:
                extra["implied_margins"] = im
        limit = float(np.asarray(limit).reshape(-1)[0])
        fail = np.any(margin < 0, axis=0)
        specs[spec.kind] = SpecCheck(
            name=spec.kind, band_rad_s=spec.band_rad_s, worst_db=float(value), limit_db=limit, margin_db=float(mj),
            frequency_rad_s=float(wj), plant_index=int(i), plant={n: float(x) for n, x in zip(names, samples[i])},
            meets=bool(mj >= 0 and not np.any(fail & band)), side=side, failing_ranges_rad_s=_ranges(fail, w),
            extra=extra)
    L0 = problem.nominal_plant() * G * problem.sensor
    return CheckReport(problem=problem, G=G, F=F, frequencies=w, samples=samples, specs=specs, responses_db=responses,
                       stability=robust_stability(problem, G, samples), margins=loop_margins(L0))
