"""The dense check of a design: every spec over every plant and a dense frequency grid.

Designs tuned only at the design frequencies may violate a spec between them,
so the check is the truth: each spec is evaluated on a log-spaced grid
(``problem.check.points_per_decade``, plus the design frequencies and band
edges) over every plant of the check grid; from the grid's worst points of each
spec, the worst case is then refined over the continuous parameter box and the
frequency together (:mod:`codegen.qft.refine`), and the verdict is taken at the
refined point. The closed-loop poles of every plant decide robust stability, and
the largest real part is refined over the box the same way; the nominal loop's
gain and phase margins are computed from polynomials.

Values are closed-loop magnitudes in dB; the margin of a spec is
``limit - value`` (dB, >= 0 when met), the minimum over its band and plants.
For tracking, with F, ``min(|beta| - |T F|, |T F| - |alpha|)`` in dB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from codegen.lti import TF, as_tf
from codegen.qft.delay import rhp_counts, rightmost_roots
from codegen.qft.margins import LoopMargins, implied_margins, loop_margins
from codegen.qft.problem import QftProblem, Spec, db
from codegen.qft.refine import START_POINTS, refine_margin, refine_stability
from codegen.qft.specs import closed_loop_response, closed_loop_responses

__all__ = ["SpecCheck", "RobustStability", "CheckReport", "check_design", "dense_frequencies", "loop_band",
           "LOOP_BAND_DECADES"]


def dense_frequencies(problem: QftProblem, points_per_decade: int | None = None,
                      band: tuple[float, float] | None = None) -> np.ndarray:
    """The check grid (rad/s): log-spaced over the design frequencies' range (or ``band``, rad/s, when it
    is wider: an all-frequency spec's), plus the design frequencies and the band edges."""
    ppd = problem.check.points_per_decade if points_per_decade is None else points_per_decade
    w = problem.frequencies
    lo, hi = float(w[0]), float(w[-1])
    if band is not None:
        lo, hi = min(lo, band[0]), max(hi, band[1])
    edges = [v for s in problem.specs for v in s.band_rad_s]
    return np.unique(np.concatenate([_log_grid(lo, hi, ppd), w, edges]))


def _log_grid(lo: float, hi: float, points_per_decade: float) -> np.ndarray:
    """Log-spaced frequencies from lo to hi (rad/s), both included, at least ``points_per_decade``."""
    if not hi > lo:
        return np.array([lo])
    return np.geomspace(lo, hi, max(2, int(math.ceil(points_per_decade * math.log10(hi / lo))) + 1))


LOOP_BAND_DECADES = 2.0
"""How far (decades) the check of an all-frequency spec reaches beyond the loop's slowest and fastest
pole, zero and crossover (and the design frequencies)."""


def loop_band(problem: QftProblem, G: TF, F: TF | None = None, *,
              crossover_rad_s: float | None = None) -> tuple[float, float]:
    """The band (rad/s) an all-frequency spec is checked over: from :data:`LOOP_BAND_DECADES` below the
    smallest to as far above the largest of the design frequencies, the gain crossover of the nominal loop
    (``crossover_rad_s`` when the caller has it) and the magnitudes of every nonzero pole and zero of the
    nominal plant, G, the sensor and F."""
    G = as_tf(G, "G")
    parts = [problem.nominal_plant(), G, problem.sensor] + ([] if F is None else [as_tf(F, "F")])
    mags = [float(v) for t in parts for r in (t.poles(), t.zeros()) for v in np.abs(r) if v > 0 and math.isfinite(v)]
    wc = (loop_margins(problem.nominal_plant() * G * problem.sensor).crossover_rad_s if crossover_rad_s is None
          else crossover_rad_s)
    if math.isfinite(wc) and wc > 0:
        mags.append(float(wc))
    w = problem.frequencies
    lo = min([float(w[0]), *mags]) / 10.0 ** LOOP_BAND_DECADES
    hi = max([float(w[-1]), *mags]) * 10.0 ** LOOP_BAND_DECADES
    return lo, hi


def _check_band(spec: Spec, band: tuple[float, float]) -> tuple[float, float]:
    """The band a spec is checked over: its own, widened to ``band`` (the loop's) when it holds at all frequencies."""
    if not spec.all_frequencies:
        return spec.band_rad_s
    return min(spec.band_rad_s[0], band[0]), max(spec.band_rad_s[1], band[1])


def _fmt(x):
    return float(x) if x is not None and math.isfinite(x) else None


@dataclass(frozen=True)
class SpecCheck:
    """Result of one spec on the dense check.

    Attributes
    ----------
    name : str
    band_rad_s : tuple of float
        The band checked (rad/s): the spec's, or for an all-frequency spec that widened to the loop's
        (:func:`loop_band`).
    worst_db : float
        Closed-loop magnitude (dB) at the worst point (smallest margin) in the band.
    limit_db : float
        The limit (dB) at that point (tracking: the bound of ``side``).
    margin_db : float
        limit - value (dB) there; >= 0 means met.
    frequency_rad_s : float
        Where the worst point is (rad/s).
    plant_index : int
        Index of the check grid's worst plant (where the grid alone puts the worst case).
    plant : dict
        The worst point's parameter values (refined over the box: between the grid's plants).
    meets : bool
        margin_db >= 0 at the refined worst point, and no grid point of the band violates the spec.
    side : str or None
        Tracking only: ``"upper"`` (beta) or ``"lower"`` (alpha).
    failing_ranges_rad_s : list of [float, float]
        Over the whole check grid (inside and outside the band), the frequency
        ranges where some plant violates the spec (rad/s), and ``[w, w]`` at the refined worst
        frequency when only the refinement finds it violated (between the grid's points or
        plants); empty when none.
    extra : dict
        Spec-specific figures: implied margins (stability, output disturbance);
        the spread check of the template without F (tracking).
    grid_margin_db : float or None
        The smallest margin on the check grid alone (dB), before the refinement.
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
    grid_margin_db: float | None = None

    def to_dict(self) -> dict:
        out = {"band_rad_s": list(self.band_rad_s), "worst_db": _fmt(self.worst_db), "limit_db": _fmt(self.limit_db),
               "margin_db": _fmt(self.margin_db), "frequency_rad_s": _fmt(self.frequency_rad_s),
               "plant": self.plant, "meets": bool(self.meets), "grid_margin_db": _fmt(self.grid_margin_db),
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
        Every closed-loop pole of every plant of the grid, and of the refined worst plant, in the open left
        half-plane.
    max_real_part : float
        Largest real part of any closed-loop pole (1/s), refined over the parameter box.
    worst_plant : dict
        Parameters of the plant with that pole.
    n_plants, n_unstable : int
        Plants of the grid, and how many of them are unstable.
    grid_max_real_part : float or None
        The largest real part on the grid alone (1/s), before the refinement.
    """

    stable: bool
    max_real_part: float
    worst_plant: dict
    n_plants: int
    n_unstable: int
    grid_max_real_part: float | None = None

    def unstable_text(self) -> str:
        """How many plants are unstable, in words: the grid's count, or the refined plant between them."""
        if self.n_unstable:
            return f"{self.n_unstable} of {self.n_plants} checked plants unstable"
        where = ", ".join(f"{k} = {v:.6g}" for k, v in self.worst_plant.items())
        return (f"a plant between the {self.n_plants} checked ones unstable ({where}: closed-loop pole real part "
                f"{self.max_real_part:+.3g} 1/s)")

    def to_dict(self) -> dict:
        return {"stable": self.stable, "max_pole_real_part": float(self.max_real_part),
                "worst_plant": self.worst_plant, "plants": self.n_plants, "unstable_plants": self.n_unstable,
                "grid_max_pole_real_part": _fmt(self.grid_max_real_part)}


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


CHUNK_VALUES = 1 << 16
"""Plant-frequency values per block of the dense check: the complex responses of a block stay in cache
(the whole check grid's at once, 15,625 plants by 1,176 frequencies, are 294 MB per array)."""


def _blocks(n: int, k: int):
    """Slices of the ``n`` plant rows, blocks of about :data:`CHUNK_VALUES` values of ``k`` frequencies each."""
    step = max(1, CHUNK_VALUES // max(1, k))
    return (slice(start, start + step) for start in range(0, n, step))


@dataclass(frozen=True)
class _GridMargin:
    """A margin over the check grid (plants x frequencies, dB), reduced as the verdict needs it.

    ``row_min[i]`` is plant i's smallest margin in the band (NaN when one is NaN, inf when the band is
    empty), ``row_at[i]`` the first frequency index where it is and ``row_value[i]`` the margin there,
    unmasked (when the band holds no finite margin, index 0: maybe outside the band, as ``argmin`` over the
    masked matrix gives it); ``fails[j]``: some plant's margin at frequency j, in the band or not, is below
    0. The grid's worst point is the first smallest in row-major order, as ``argmin`` over the whole masked
    matrix gives it."""

    row_min: np.ndarray
    row_at: np.ndarray
    row_value: np.ndarray
    fails: np.ndarray

    def worst(self) -> tuple[int, int, float]:
        """(plant index, frequency index, margin dB unmasked) of the grid's worst point."""
        i = int(np.argmin(self.row_min))
        return i, int(self.row_at[i]), float(self.row_value[i])

    def grid_min(self) -> float:
        """The smallest margin in the band (dB; inf when it holds none)."""
        return float(np.min(self.row_min))


def _grid_margins(v: np.ndarray, band: np.ndarray, upper: np.ndarray,
                  lower: np.ndarray | None = None) -> list[_GridMargin]:
    """:class:`_GridMargin` of the margin of the responses ``v`` (plants x frequencies, dB) below
    ``upper`` (dB per frequency), upper - v; with ``lower``, of upper - v, of v - lower and of the smaller
    of the two. Block by block of plants: the margin matrices are never held whole."""
    n, k = v.shape
    count = 1 if lower is None else 3
    row_min = [np.empty(n) for _ in range(count)]
    row_at = [np.empty(n, dtype=np.intp) for _ in range(count)]
    row_value = [np.empty(n) for _ in range(count)]
    fails = [np.zeros(k, dtype=bool) for _ in range(count)]
    for part in _blocks(n, k):
        up = upper[None, :] - v[part]
        if lower is None:
            margins: tuple[np.ndarray, ...] = (up,)
        else:
            low = v[part] - lower[None, :]
            margins = (up, low, np.minimum(up, low))
        for c, m in enumerate(margins):
            inside = np.where(band[None, :], m, np.inf)
            at = np.argmin(inside, axis=1)
            rows = np.arange(len(at))
            row_at[c][part] = at
            row_min[c][part] = inside[rows, at]
            row_value[c][part] = m[rows, at]
            fails[c] |= np.any(m < 0, axis=0)
    return [_GridMargin(row_min[c], row_at[c], row_value[c], fails[c]) for c in range(count)]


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
    """margin(w, samples) in dB at the points (w[i], samples[i]) (the refinement evaluates a point and its
    finite-difference neighbours in one call)."""
    H = problem.sensor

    def fn(w, samples):
        w = np.atleast_1d(np.asarray(w, dtype=float))
        samples = np.atleast_2d(samples)
        P = np.diagonal(problem.plant.freqresp(samples, w))[None, :]     # P of plant i at w[i]
        v = db(closed_loop_response(spec.kind, P, G.freqresp(w), H.freqresp(w), F.freqresp(w)))[0]
        if spec.kind == "tracking":
            lower, upper = spec.tracking_bounds()
            return (db(upper.freqresp(w)) - v) if side == "upper" else (v - db(lower.freqresp(w)))
        return spec.required_limit().db_at(w) - v

    return fn


_DELAY_CHUNK = 32     # plants per root count of a delayed loop (bounded memory: 32 x 60,000 complex values)


def _characteristic(problem: QftProblem, G: TF, samples: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """d_p d_g d_h and n_p n_g n_h per plant sample (the characteristic function is D + N e^(-s tau))."""
    G = as_tf(G, "G")
    cn, cd = problem.plant.coefficients(samples)
    H = problem.sensor
    D = [np.trim_zeros(np.asarray(np.polymul(np.polymul(d_, G.den), H.den)), "f") for d_ in cd]
    N = [np.asarray(np.polymul(np.polymul(n_, G.num), H.num)) for n_ in cn]
    return D, N


def _times(rows: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``np.polymul(row, p)`` for every row (S, n) with a nonzero leading coefficient and p trimmed, in
    one pass per coefficient, bit for bit: numpy convolves with the longer factor outermost, adding its
    terms in order, and so does this."""
    S, n = rows.shape
    m = len(p)
    out = np.zeros((S, n + m - 1))
    if n >= m:
        for i in range(n):
            out[:, i:i + m] += rows[:, i:i + 1] * p[None, :]
    else:
        for i in range(m):
            out[:, i:i + n] += p[i] * rows
    return out


def _batched_poles(problem: QftProblem, G: TF, samples: np.ndarray) -> list[np.ndarray | None]:
    """:func:`closed_loop_poles` without a delay for many plants at once: the same products and the same
    companion matrices as ``np.roots``, their eigenvalues in one stacked call. None for a row that does not
    fit the common shape (a vanishing leading or last coefficient, a value that is not finite): that row is
    computed alone. The check's largest cost on many plants was this loop, per plant (15,625 plants:
    500,000 ``np.polymul`` calls per round)."""
    cn, cd = problem.plant.coefficients(samples)
    H = problem.sensor
    factors: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for rows, g, h in ((cd, G.den, H.den), (cn, G.num, H.num)):
        nz = np.nonzero(np.any(rows != 0, axis=0))[0]
        rows = rows[:, nz[0]:] if len(nz) else rows[:, -1:]
        factors.append((rows, np.trim_zeros(np.asarray(g, dtype=float), "f"),
                        np.trim_zeros(np.asarray(h, dtype=float), "f")))
    (dr, da, db_), (nr, na, nb) = factors
    out: list[np.ndarray | None] = [None] * len(samples)
    if not (len(da) and len(db_) and len(na) and len(nb)):
        return out
    D1, N1 = _times(dr, da), _times(nr, na)
    D, N = _times(D1, db_), _times(N1, nb)
    width = max(D.shape[1], N.shape[1])
    C = np.zeros((len(samples), width))
    C[:, width - D.shape[1]:] += D
    C[:, width - N.shape[1]:] += N
    # np.polymul trims every factor's leading zeros: a row whose leading coefficient vanishes (or underflows
    # in a product) would be shifted there, so it goes alone
    ok = (dr[:, 0] != 0) & (nr[:, 0] != 0) & (D1[:, 0] != 0) & (N1[:, 0] != 0) & (D[:, 0] != 0) & (N[:, 0] != 0)
    ok &= (C[:, 0] != 0) & (C[:, -1] != 0) & np.all(np.isfinite(C), axis=1)
    rows = np.nonzero(ok)[0]
    n = width - 1
    if n < 1 or not len(rows):
        return out
    comp = np.zeros((len(rows), n, n))
    if n > 1:
        comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    comp[:, 0, :] = -C[rows, 1:] / C[rows, :1]
    if not np.all(np.isfinite(comp)):
        return out
    ev = np.linalg.eigvals(comp)
    for r, e in zip(rows, ev):
        out[r] = e
    return out


def closed_loop_poles(problem: QftProblem, G: TF, samples: np.ndarray) -> list[np.ndarray]:
    """Roots of dp dg dh + np ng nh e^(-s tau) for every plant sample: all of them without a delay, those
    near the imaginary axis with one (:func:`codegen.qft.delay.rightmost_roots`)."""
    G = as_tf(G, "G")
    if not problem.plant.delay and len(samples) > 1:
        batched = _batched_poles(problem, G, samples)
        if all(p is not None for p in batched):
            return [p for p in batched if p is not None]
        rest = [i for i, p in enumerate(batched) if p is None]
        for i, p in zip(rest, _poles_alone(problem, G, samples[rest])):
            batched[i] = p
        return [p for p in batched if p is not None]
    return _poles_alone(problem, G, samples)


def _poles_alone(problem: QftProblem, G: TF, samples: np.ndarray) -> list[np.ndarray]:
    """:func:`closed_loop_poles` plant by plant."""
    D, N = _characteristic(problem, G, samples)
    tau = problem.plant.delays(samples)
    return [rightmost_roots(d_, n_, float(t)) for d_, n_, t in zip(D, N, tau)]


def _unstable(poles: np.ndarray) -> bool:
    """A pole on or right of the imaginary axis (relative to the poles' scale)."""
    if not poles.size:
        return False
    if not np.all(np.isfinite(poles)):
        return True                         # poles that cannot be computed prove nothing stable
    return bool(np.max(poles.real) >= -1e-12 * max(1.0, float(np.max(np.abs(poles)))))


def _unstable_rows(problem: QftProblem, G: TF, samples: np.ndarray, poles: list[np.ndarray]) -> np.ndarray:
    """Per sample: a closed-loop pole on or right of the axis; with a delay, also any right half-plane root
    that the argument principle counts (:class:`codegen.qft.delay.QuasiPolynomials`), which decides."""
    out = np.array([_unstable(p) for p in poles], dtype=bool)
    if problem.plant.delay and len(samples):
        D, N = _characteristic(problem, G, samples)
        width = max(len(r) for r in D + N)
        Dp = np.array([np.concatenate([np.zeros(width - len(r)), r]) for r in D])
        Np = np.array([np.concatenate([np.zeros(width - len(r)), r]) for r in N])
        tau = problem.plant.delays(samples)
        # In chunks: a long delay's grid holds up to MAX_POINTS frequencies per row.
        for start in range(0, len(samples), _DELAY_CHUNK):
            part = slice(start, start + _DELAY_CHUNK)
            out[part] |= rhp_counts(Dp[part], Np[part], tau[part]) != 0
    return out


def robust_stability(problem: QftProblem, G: TF, samples: np.ndarray, *, refine: bool = True) -> RobustStability:
    """The closed-loop poles of every plant of ``samples``; with ``refine``, the largest real part is then
    maximized over the parameter box from the :data:`~codegen.qft.refine.START_POINTS` worst plants.
    With a delay the verdict is the argument principle's root count (the poles reported are the roots near
    the axis)."""
    poles = closed_loop_poles(problem, G, samples)
    maxre = np.array([np.max(p.real) if p.size else -np.inf for p in poles])
    unstable = _unstable_rows(problem, G, samples, poles)
    i = int(np.argmax(maxre))
    names = problem.plant.names
    worst, worst_re, stable = samples[i], float(maxre[i]), not bool(unstable.any())
    if refine and len(samples) and problem.plant.parameters:
        def max_real(sample):
            p = closed_loop_poles(problem, G, sample[None, :])[0]
            return float(np.max(p.real)) if p.size else -math.inf

        order = np.argsort(-maxre, kind="stable")[:START_POINTS]
        worst, worst_re = refine_stability(max_real, problem.plant.parameters, [samples[k] for k in order])
        stable = stable and not _unstable_rows(problem, G, worst[None, :],
                                               closed_loop_poles(problem, G, worst[None, :]))[0]
    return RobustStability(stable=stable, max_real_part=float(worst_re),
                           worst_plant={n: float(v) for n, v in zip(names, worst)},
                           n_plants=len(samples), n_unstable=int(unstable.sum()), grid_max_real_part=float(maxre[i]))


def _refined_worst(problem: QftProblem, spec: Spec, G: TF, F: TF, side: str | None, margin: _GridMargin,
                   samples: np.ndarray, w: np.ndarray, checked: tuple[float, float],
                   refine: bool) -> tuple[np.ndarray, float, float]:
    """(parameter row, w rad/s, margin dB) of the worst point of ``margin`` (over plants x ``w``, in its
    band): the grid's, then, with ``refine``, refined over the parameter box and ``checked`` from the grid's
    worst points (never better than the grid's)."""
    i, j, value = margin.worst()
    best = (samples[i], float(w[j]), value)
    starts = _starts(margin, samples, w) if refine else []
    if starts:
        found = refine_margin(_margin_fn(problem, spec, G, F, side), problem.plant.parameters, starts, checked)
        if found[2] < best[2]:
            best = found
    return best


def _starts(margin: _GridMargin, samples: np.ndarray, w: np.ndarray) -> list:
    """The worst grid point of each of the START_POINTS plants whose worst margin in the band is smallest."""
    order = np.argsort(margin.row_min, kind="stable")[:START_POINTS]
    return [(samples[k], float(w[int(margin.row_at[k])])) for k in order if math.isfinite(margin.row_min[k])]


def _responses_db(problem: QftProblem, samples: np.ndarray, w: np.ndarray, Gw: np.ndarray, Hw: np.ndarray,
                  Fw: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Per spec kind, the closed loop's |response| in dB (plants x ``w``); and the tracking spread
    max |T| - min |T| over the plants (dB, without F) at each frequency (-inf without a tracking spec).

    Block by block of plants: each value is the one the whole grid at once gives (elementwise
    arithmetic, the maxima and minima exact)."""
    kinds = [spec.kind for spec in problem.specs]
    requests: list[tuple[str, np.ndarray | None]] = [(kind, Fw) for kind in kinds]
    tracking = "tracking" in kinds
    if tracking:
        requests.append(("tracking", None))
    n, k = len(samples), len(w)
    out = {kind: np.empty((n, k)) for kind in kinds}
    top = np.full(k, -np.inf)
    bottom = np.full(k, np.inf)
    for part in _blocks(n, k):
        P = problem.plant.freqresp(samples[part], w)
        values = [db(r) for r in closed_loop_responses(requests, P, Gw, Hw)]
        for kind, v in zip(kinds, values):
            out[kind][part] = v
        if tracking:
            top = np.maximum(top, np.max(values[-1], axis=0))
            bottom = np.minimum(bottom, np.min(values[-1], axis=0))
    return out, top - bottom


def check_design(problem: QftProblem, G: TF, F: TF | None = None, *, frequencies=None,
                 samples: np.ndarray | None = None, refine: bool = True) -> CheckReport:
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
    refine : bool
        Refine each spec's worst case and the stability over the continuous parameter box
        (:mod:`codegen.qft.refine`); False: the grid's verdict alone.

    When a spec holds at all frequencies, the report's ``frequencies`` (and ``responses_db``) extend the
    given or default grid over :func:`loop_band`: they may be longer than ``frequencies``.

    Returns
    -------
    CheckReport
    """
    G = as_tf(G, "G")
    F = TF.gain(1.0) if F is None else as_tf(F, "F")
    margins = loop_margins(problem.nominal_plant() * G * problem.sensor, problem.plant.nominal_delay_s)
    wide = loop_band(problem, G, F, crossover_rad_s=margins.crossover_rad_s)
    everywhere = any(spec.all_frequencies for spec in problem.specs)
    if frequencies is None:
        w = dense_frequencies(problem, band=wide if everywhere else None)
    else:
        w = np.asarray(frequencies, dtype=float)
        if everywhere:                      # the caller's grid, and the loop's band beyond it
            w = np.unique(np.concatenate([w, _log_grid(*wide, problem.check.points_per_decade)]))
    samples = problem.check_grid() if samples is None else np.atleast_2d(samples)
    names = problem.plant.names
    Gw, Hw, Fw = G.freqresp(w), problem.sensor.freqresp(w), F.freqresp(w)
    responses, spread = _responses_db(problem, samples, w, Gw, Hw, Fw)
    specs = {}
    for spec in problem.specs:
        v = responses[spec.kind]
        checked = _check_band(spec, wide)
        band = (w >= checked[0] * (1 - 1e-9)) & (w <= checked[1] * (1 + 1e-9))
        extra: dict = {}
        if spec.kind == "tracking":
            lower, upper = spec.tracking_bounds()
            up_m, low_m, margin = _grid_margins(v, band, db(upper.freqresp(w)), db(lower.freqresp(w)))
            i, _, _ = margin.worst()
            # each side's worst, refined from its own grid points; the lower of the two (upper on a tie)
            side, (point, wj, mj) = min(
                ((sd, _refined_worst(problem, spec, G, F, sd, sm, samples, w, checked, refine))
                 for sd, sm in (("upper", up_m), ("lower", low_m))), key=lambda item: item[1][2])
            limit = (db(upper.freqresp(wj)) if side == "upper" else db(lower.freqresp(wj)))
            value = float(limit - mj) if side == "upper" else float(limit + mj)
            smargin = np.where(band, spec.spread_limit_db(w) - spread, np.inf)
            k = int(np.argmin(smargin))
            extra["spread"] = {"margin_db": float(smargin[k]), "frequency_rad_s": float(w[k]),
                               "meets": bool(smargin[k] >= 0),
                               "note": "max|T|/min|T| over the plants (without F) against |beta|/|alpha|"}
        else:
            side = None
            spec_limit = spec.required_limit()
            margin, = _grid_margins(v, band, spec_limit.db_at(w))
            i, _, _ = margin.worst()
            point, wj, mj = _refined_worst(problem, spec, G, F, None, margin, samples, w, checked, refine)
            limit = float(spec_limit.db_at(np.array([wj]))[0])
            value = limit - mj
            worst_limit = float(np.max(spec_limit.magnitude(w[band])))
            im = implied_margins(spec.kind, worst_limit)
            if im is not None:
                extra["implied_margins"] = im
        limit = float(np.asarray(limit).reshape(-1)[0])
        fail = margin.fails
        ranges = _ranges(fail, w)
        if mj < 0 and not any(a * (1 - 1e-9) <= wj <= b * (1 + 1e-9) for a, b in ranges):
            ranges = sorted([*ranges, (float(wj), float(wj))])      # failing off the grid only
        specs[spec.kind] = SpecCheck(
            name=spec.kind, band_rad_s=checked, worst_db=float(value), limit_db=limit, margin_db=float(mj),
            frequency_rad_s=float(wj), plant_index=int(i), plant={n: float(x) for n, x in zip(names, point)},
            meets=bool(mj >= 0 and not np.any(fail & band)), side=side, failing_ranges_rad_s=ranges,
            extra=extra, grid_margin_db=margin.grid_min())
    return CheckReport(problem=problem, G=G, F=F, frequencies=w, samples=samples, specs=specs, responses_db=responses,
                       stability=robust_stability(problem, G, samples, refine=refine), margins=margins)
