"""Automatic loop shaping: the controller of a given structure with the lowest high-frequency gain.

The search (:func:`synthesize`):

1. **Search.** For a candidate shape (the free roots), the smallest allowed
   and stabilizing loop gain is solved exactly (:mod:`codegen.qft.loopgain`):
   every bound at every constrained frequency holds at the exact phase of the
   loop. A global search (differential evolution, seeded, vectorized over the
   population) then a Nelder-Mead polish minimize that gain, i.e. the
   high-frequency gain ``k = lim s^r G(s)`` (r the relative degree), the
   classical QFT cost of feedback (noise amplification, actuator effort).
   A shape with no allowed and stabilizing gain is ranked by the least
   loosening of every spec that gives it one (:data:`RELAXATION_LADDER_DB`);
   when the best shape found still needs some, it is the result (with
   ``relaxation_db``), verified like any other: a failed verdict with its
   design, not an exception. Only a structure that no loosening stabilizes
   raises :class:`SynthesisError`.
2. **Verify.** The design is checked on the dense grid over every plant of the
   check grid (every spec but tracking, the template spread for tracking, and
   the closed-loop poles). Failing frequencies (the worst point and the
   violating local minima of each failing spec) and plants are added to the
   constraints and the search repeats (``max_rounds``).
3. **Prefilter.** F is designed on the dense grid so that tracking holds
   (:func:`codegen.qft.prefilter.design_prefilter`), and the final design is
   checked with it.

Frequencies in rad/s, gains in dB (20 log10).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution, minimize

from codegen.errors import VerdictError
from codegen.lti import TF, as_tf
from codegen.qft.check import CheckReport, check_design, dense_frequencies
from codegen.qft.loopgain import LoopGainProblem
from codegen.qft.prefilter import PrefilterResult, design_prefilter
from codegen.qft.problem import QftProblem, Structure, db
from codegen.qft.shapes import ShapeModel

__all__ = ["SynthesisResult", "synthesize", "grown_structures", "GROWTH", "high_frequency_gain_db", "SynthesisError",
           "ENGINE_VERSION",
           "RELAXATION_LADDER_DB", "worst_failure", "noise_band", "noise_gain", "NOISE_BAND_DECADES"]

# Raised whenever synthesize() or design_prefilter() may return another G or F for the same problem
# and seed: cached and committed synthesis records (codegen.design.synthesized) are keyed by it.
ENGINE_VERSION = 7   # 2: a tracking spec's search margin is at most a third of its allowed spread
                     # 3: shapes ranked by the loosening they need while none is admissible (a search
                     #    whose first population had none could end elsewhere); templates of more
                     #    than codegen.qft.templates.MAX_OUTER_POINTS plants reduced to their outer
                     #    boundary. The shipped designs'
                     #    searches are unchanged (their first populations hold admissible shapes, their
                     #    templates are used whole): their records are re-keyed, their G and F the same.
                     # 4: every round verified by the refined check (codegen.qft.refine: worst cases over
                     #    the continuous parameter box), a failing refined plant (not tracking's) added
                     #    to the next round's plants. The shipped designs' G and F are the same (re-keyed).
                     # 5: robust stability holds at every frequency whatever its band (its dense check
                     #    covers codegen.qft.check.loop_band, a failing frequency there is added to the
                     #    next round). The shipped designs' G and F are the same (re-keyed).
                     # 6: a leading-coefficient round ending with a zero parked at the root range's
                     #    ceiling is searched again on the noise band (PARKED_FRACTION). No shipped
                     #    design parks one: their G and F are the same (re-keyed).
                     # 7: ... or at the noise band's top when a configured root range reaches beyond it
                     #    (parks_a_zero). Every shipped design's root range ends at the band's top: the
                     #    same G and F (re-keyed).
                     # Not raised for the structure search (synthesize(grow=True)): the synthesized
                     # source, which the records hold, runs with its structure pinned (grow=False).

# Objective values: log10 of the gain (well below 100) for an admissible shape. While the search has
# met no admissible shape: 100 + the ladder position of the loosening a shape needs, 200 when no rung
# gives it a stabilizing gain. Once it has met one: engine 2's flat penalties, 100 for a shape whose
# gain meets the specs but no plant set stably, 200 for one with no allowed gain.
_RELAXED_BASE = 100.0
_NO_STABLE_GAIN = 200.0
_UNSTABLE_PENALTY = 100.0
_INFEASIBLE_PENALTY = 200.0

PARKED_FRACTION = 0.99
"""A searched zero at or above this fraction of the root range's ceiling, or of the noise band's top when that
is lower (a root range configured beyond the band), is parked: it divides the leading-coefficient ratio by its
magnitude while |G| where the loop acts does not move (issue 18, item 4). A leading-coefficient round that ends
with one is searched again on the noise band (``cost = "noise_band"``); :func:`parks_a_zero`."""

SEARCH_TOLERANCE = 1e-3
"""The differential evolution's convergence test (scipy's ``tol``): it stops when the spread of the
population's objective (log10 of the gain for the default cost) is below this fraction of its mean, so two
searches of one problem along different paths may end that far apart (20 x 1e-3 x log10 k dB of gain)."""

RELAXATION_LADDER_DB = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
"""How much every spec is loosened (dB; the search margin dropped first) to rank shapes that admit no
allowed and stabilizing gain: a shape that needs less is better, so the search has a slope to follow
where a flat penalty left a population with no admissible member nothing to compare (it "converged"
at once). A tracking spec is loosened as its allowed spread: beta / alpha times 10^(r/20)."""


class SynthesisError(VerdictError):
    """The search found no admissible controller of the structure (one line naming ``qft.synthesis``);
    ``why`` holds the diagnosis alone (:func:`_diagnosis`)."""

    def __init__(self, message: str, why: str = ""):
        super().__init__(message)
        self.why = why or message


def worst_failure(chk: CheckReport) -> dict | None:
    """The worst failure of a dense check (see :meth:`SynthesisResult.worst`), None when it meets all."""
    if not chk.stability.stable:
        return {"spec": "stability", "unstable_plants": int(chk.stability.n_unstable),
                "plants": int(chk.stability.n_plants), "text": chk.stability.unstable_text()}
    fails = []
    for name, c in chk.specs.items():
        if name == "tracking":
            spread = c.extra["spread"]
            if not spread["meets"]:
                fails.append({"spec": name, "margin_db": float(spread["margin_db"]),
                              "frequency_rad_s": float(spread["frequency_rad_s"]), "of": "spread"})
                continue
        if not c.meets:
            fails.append({"spec": name, "margin_db": float(c.margin_db), "frequency_rad_s": float(c.frequency_rad_s),
                          "of": "with_prefilter" if name == "tracking" else "response"})
    return min(fails, key=lambda f: f["margin_db"]) if fails else None


def _point_key(point) -> tuple[float, ...]:
    """A parameter point rounded to 12 decimals, hashable: the same plant found twice is added once."""
    return tuple(float(v) for v in np.round(np.asarray(point, dtype=float), 12).ravel())


def high_frequency_gain_db(tf: TF) -> float:
    """20 log10 |lim s^r tf(s)| as s -> inf, r the relative degree (dB): the leading-coefficient ratio."""
    tf = as_tf(tf, "tf")
    return float(db(tf.num[0] / tf.den[0]))


NOISE_BAND_DECADES = 1.0
"""The noise band of :func:`noise_gain` ends this many decades above the highest design frequency."""


def noise_band_top(problem: QftProblem) -> float:
    """The top of the noise band (rad/s): :data:`NOISE_BAND_DECADES` above the highest design frequency."""
    return float(problem.frequencies[-1]) * 10.0 ** NOISE_BAND_DECADES


def parks_a_zero(problem: QftProblem, model: ShapeModel, x: np.ndarray) -> bool:
    """Whether shape ``x`` has a searched zero parked (:data:`PARKED_FRACTION`): at or above that fraction
    of the root range's ceiling or of the noise band's top, the lower of the two (rad/s)."""
    ceiling = min(float(model.root_range_rad_s[1]), noise_band_top(problem))
    return bool(np.any(model.free_zero_magnitudes(x) >= PARKED_FRACTION * ceiling))


def noise_band(problem: QftProblem, crossover_rad_s: float) -> tuple[float, float]:
    """From the nominal loop's gain crossover (rad/s; the lowest design frequency when there is none)
    to :data:`NOISE_BAND_DECADES` above the highest design frequency: where G's gain feeds sensor
    noise to the actuator."""
    top = noise_band_top(problem)
    lo = float(crossover_rad_s) if math.isfinite(crossover_rad_s) and crossover_rad_s > 0 else \
        float(problem.frequencies[0])
    return min(lo, top), top


def noise_gain(G: TF, band_rad_s: tuple[float, float], points_per_decade: int = 200) -> dict:
    """max |G(j w)| over the band (dB) and where (rad/s), on a log grid with both ends.

    The second measure of a controller's cost: the leading-coefficient ratio (:func:`high_frequency_gain_db`)
    can be lowered by a zero parked far above every frequency that matters (it divides the ratio by
    its magnitude while |G| in the band does not move); the gain over the noise band cannot."""
    G = as_tf(G, "G")
    lo, hi = band_rad_s
    n = max(2, int(math.ceil(points_per_decade * math.log10(hi / lo))) + 1) if hi > lo else 1
    w = np.geomspace(lo, hi, n) if n > 1 else np.array([lo])
    mag = db(G.freqresp(w))
    i = int(np.argmax(mag))
    return {"band_rad_s": [float(lo), float(hi)], "max_db": float(mag[i]), "at_rad_s": float(w[i])}


@dataclass(frozen=True)
class SynthesisResult:
    """A synthesized design.

    Attributes
    ----------
    G, F : TF
        Controller and prefilter (proper, stable, minimum-phase by construction).
    check : CheckReport
        Dense check of (G, F).
    high_frequency_gain_db : float
        Of G, 20 log10 |lim s^r G(s)| (dB), r = relative degree of G.
    loop_high_frequency_gain_db : float
        Of the nominal loop P0 G H (dB).
    structure : Structure
    frequencies_rad_s : tuple of float
        The constraint frequencies of the final search (design frequencies and added ones).
    added_frequencies_rad_s : tuple of float
    rounds : list of dict
        Per round: the high-frequency gain (dB), the worst verified margin (dB), what was added.
    prefilter : PrefilterResult
    relaxation_db : float or None
        None when the search found a shape whose gain meets every spec tightened by the search
        margin; else no such shape was found and G is the best one: the least loosening of every
        spec (dB, to 0.01; :data:`RELAXATION_LADDER_DB`) with which its gain is allowed and
        stabilizing, and the gain that is. The dense check (:attr:`check`) then says what fails.
    elapsed_s : float
        Wall time of the synthesis (s).
    structure_search : tuple of dict
        Empty when the given structure met every spec (or was pinned); else every structure the search
        tried (:func:`synthesize`), in order: ``structure``, ``pole_degree``, ``meets`` (G alone: stability,
        every spec but tracking, tracking's closed-loop spread), ``noise_gain_db``, ``high_frequency_gain_db``
        and ``error`` (a structure that admits no stabilizing gain), and ``chosen``.
    """

    G: TF
    F: TF
    check: CheckReport = field(repr=False)
    high_frequency_gain_db: float
    loop_high_frequency_gain_db: float
    structure: Structure
    frequencies_rad_s: tuple
    added_frequencies_rad_s: tuple
    rounds: list
    prefilter: PrefilterResult = field(repr=False)
    relaxation_db: float | None = None
    elapsed_s: float = 0.0
    structure_search: tuple = ()

    @property
    def meets_all(self) -> bool:
        return self.check.meets_all

    def to_dict(self) -> dict:
        """JSON-able summary (no timing, so that reports are reproducible)."""
        return {"structure": self.structure.to_dict(), "high_frequency_gain_db": self.high_frequency_gain_db,
                "noise_gain": noise_gain(self.G, noise_band(self.check.problem, self.check.margins.crossover_rad_s)),
                "loop_high_frequency_gain_db": self.loop_high_frequency_gain_db,
                "constraint_frequencies_rad_s": [float(w) for w in self.frequencies_rad_s],
                "added_frequencies_rad_s": [float(w) for w in self.added_frequencies_rad_s],
                "rounds": self.rounds, "prefilter": self.prefilter.to_dict(), "meets_all": self.meets_all,
                "relaxation_db": self.relaxation_db, "worst": self.worst(), "verdict": self.verdict(),
                **({"structure_search": list(self.structure_search)} if self.structure_search else {})}

    def verdict(self) -> str | None:
        """None when (G, F) meets every spec on the dense check, else one line naming ``qft.synthesis``,
        the spec that misses most, by how much and where (what ``codegen design --loop-shape auto``
        prints before it exits 1)."""
        worst = self.worst()
        if worst is None:
            return None
        if worst["spec"] == "stability" and "unstable_plants" in worst:
            what = worst["text"]
        else:
            what = (f"{worst['spec']} misses by {-worst['margin_db']:.3g} dB at {worst['frequency_rad_s']:.4g} rad/s"
                    + {"spread": " (of the closed-loop spread)", "with_prefilter": " (with the prefilter)"}.get(
                        worst["of"], ""))
        if self.relaxation_db == 0.0:
            how = ("no shape of it admits an allowed and stabilizing gain with every spec tightened by the search "
                   "margin; the best one is admissible without the margin at the constraint frequencies")
        elif self.relaxation_db is not None:
            how = (f"no shape of it admits an allowed and stabilizing gain; the best one needs every spec loosened "
                   f"by {self.relaxation_db:.3g} dB at the constraint frequencies")
        else:
            how = "the search's design does not hold on the dense check"
        return (f"qft.synthesis: got the structure {self.structure.to_dict()}, expected one that meets every spec "
                f"on the dense check ({what}; {how}; the best design found is in the report): enrich "
                f"[qft.synthesis], widen its root_range_rad_s, or relax [qft.specs]")

    def worst(self) -> dict | None:
        """The check's worst failure: ``{"spec", "margin_db", "frequency_rad_s", "of"}`` (margin < 0 dB: by
        how much it misses; ``of``: ``"spread"``, the closed-loop spread of tracking without F,
        ``"with_prefilter"``, tracking with F, or ``"response"``), ``{"spec": "stability",
        "unstable_plants", "plants", "text"}`` when some plant's loop is unstable (``unstable_plants`` of the
        grid; 0 when only a plant between them, refined over the box, is: ``text`` says which), None when
        every spec is met."""
        return worst_failure(self.check)

    def plot(self, bounds=None):
        """Nichols chart of the synthesized loop on the bounds (see :func:`codegen.qft.plots.plot_bounds`)."""
        from codegen.qft.bounds import compute_bounds

        b = compute_bounds(self.check.problem) if bounds is None else bounds
        return b.plot(loop=self.G)


def _failures(chk: CheckReport, w: np.ndarray, limit_per_spec: int = 3):
    """Frequencies (rad/s) and plant indices where the G-only verification fails."""
    freqs, plants = [], []
    for name, c in chk.specs.items():
        spec = chk.problem.spec(name)
        assert spec is not None             # chk.specs holds the problem's own specs
        band = spec.in_band(w)
        if name == "tracking":
            t = chk.responses_db["tracking"]
            margin = spec.spread_limit_db(w) - (t.max(axis=0) - t.min(axis=0))
            if np.all(margin[band] >= 0):
                continue
            worst_plants = [int(np.argmax(t[:, int(np.argmin(np.where(band, margin, np.inf)))])),
                            int(np.argmin(t[:, int(np.argmin(np.where(band, margin, np.inf)))]))]
        else:
            if c.meets:
                continue
            v = chk.responses_db[name]
            margin_all = spec.required_limit().db_at(w)[None, :] - v
            margin = margin_all.min(axis=0)
            freqs.append(c.frequency_rad_s)
            worst_plants = [c.plant_index]
        m = np.where(band, margin, np.inf)
        idx = [i for i in range(len(w)) if m[i] < 0 and (i == 0 or m[i] <= m[i - 1])
               and (i == len(w) - 1 or m[i] <= m[i + 1])]
        idx = sorted(idx, key=lambda i: m[i])[:limit_per_spec]
        freqs += [float(w[i]) for i in idx]
        plants += worst_plants
    return freqs, plants


def _diagnosis(problem: QftProblem, model: ShapeModel, freqs, samples, margin_db: float, fixed_gain: float | None,
               seed: int, n: int = 256, keep=None) -> str:
    """Why no shape of the structure admits a gain: the first spec and frequency that admit none on
    their own over ``n`` sampled shapes (Sobol), else whether any sampled shape stabilizes every
    plant at all. Read by the one line of :class:`SynthesisError`."""
    from scipy.stats import qmc

    d = model.dimension
    if d:
        lo, hi = np.array(model.bounds()).T
        X = qmc.scale(qmc.Sobol(d, seed=seed).random(n), lo, hi)
    else:
        X = np.zeros((1, 0))
    for spec in problem.specs:
        for w in freqs:
            if not spec.in_band(np.array([w]))[0]:
                continue
            one = LoopGainProblem(problem, model, [w], samples, tighten_db=margin_db, specs=[spec.kind], keep=keep)
            lo_k, hi_k = one.forbidden(X)     # merged forbidden intervals, padded with (inf, inf)
            if fixed_gain is not None:
                ok = ~((fixed_gain > lo_k) & (fixed_gain < hi_k)).any(axis=1)
            else:                             # some k > 0 is allowed unless one piece covers (0, inf)
                ok = ~((lo_k[:, 0] <= 0.0) & np.isinf(hi_k[:, 0]))
            if not ok.any():
                return (f"{spec.kind} alone admits no gain at {w:.4g} rad/s for any of {len(X)} sampled shapes "
                        f"(searched with a margin of {margin_db:g} dB)")
    free = LoopGainProblem(problem, model, [], samples, specs=[])
    gains = (np.full((len(X), 1), fixed_gain) if fixed_gain is not None
             else np.logspace(-6, 9, 61)[None, :].repeat(len(X), axis=0))
    if not free.stable(X, gains).any():
        what = f"the gain {fixed_gain:g}" if fixed_gain is not None else "any gain from 1e-6 to 1e9"
        return f"no sampled shape with {what} makes every plant's closed loop stable"
    what = f"the gain {fixed_gain:g}" if fixed_gain is not None else "a gain"
    return (f"each spec alone admits {what} for some sampled shape, but the search found no shape whose gain meets "
            f"them all with every plant's loop stable")


class _Ladder:
    """The constraints of one round loosened by each rung of :data:`RELAXATION_LADDER_DB` (built when
    first needed, then kept: the search asks for them many times)."""

    def __init__(self, problem: QftProblem, model: ShapeModel, freqs, samples, keep=None, outer=None):
        self._args = (problem, model, list(freqs), samples)
        self._keep = keep
        self._outer = outer          # the round's outer template (LoopGainProblem.outer), shared by the rungs
        self._rungs: dict[float, LoopGainProblem] = {}

    def loosened(self, relax_db: float) -> LoopGainProblem:
        """The round's constraints with every spec loosened by ``relax_db`` (dB), built anew."""
        problem, model, freqs, samples = self._args
        lp = LoopGainProblem(problem, model, freqs, samples, tighten_db=-float(relax_db), keep=self._keep,
                             outer=self._outer)
        self._outer = lp.outer
        return lp

    def at(self, relax_db: float) -> LoopGainProblem:
        """:meth:`loosened` for a rung of the ladder, kept."""
        if relax_db not in self._rungs:
            self._rungs[relax_db] = self.loosened(relax_db)
        return self._rungs[relax_db]

    def rung(self, X: np.ndarray) -> np.ndarray:
        """Per shape, the index of the first rung whose loosened specs admit a stabilizing gain
        (``len(RELAXATION_LADDER_DB)`` when none does)."""
        out = np.full(len(X), len(RELAXATION_LADDER_DB))
        todo = np.arange(len(X))
        for i, r in enumerate(RELAXATION_LADDER_DB):
            if not len(todo):
                break
            stable = self.at(r).min_gain(X[todo])[1]
            out[todo[stable]] = i
            todo = todo[~stable]
        return out

    def least_relaxation(self, x: np.ndarray, resolution_db: float = 0.01) -> tuple[float, float] | None:
        """The least loosening (dB, to ``resolution_db``) with which shape ``x`` admits a stabilizing gain,
        and that gain; None when no rung gives one."""
        X = x[None, :]
        i = int(self.rung(X)[0])
        if i == len(RELAXATION_LADDER_DB):
            return None
        hi = RELAXATION_LADDER_DB[i]
        k = float(self.at(hi).min_gain(X)[0][0])
        lo = RELAXATION_LADDER_DB[i - 1] if i > 0 else hi
        while hi - lo > resolution_db:            # one shape, a few solves: not kept
            mid = 0.5 * (lo + hi)
            kk, stable, _ = self.loosened(mid).min_gain(X)
            if stable[0]:
                hi, k = mid, float(kk[0])
            else:
                lo = mid
        return hi, k


class _NoiseBandCost:
    """log10 of max |G(jw)| over the noise band (:func:`noise_band`: from the candidate's own nominal gain
    crossover to :data:`NOISE_BAND_DECADES` above the highest design frequency), per candidate shape and gain,
    on a log grid of 100 points per decade: the ``cost = "noise_band"`` objective."""

    def __init__(self, problem: QftProblem, model: ShapeModel):
        # From two decades below the design frequencies: a crossover there starts the band (as noise_band's).
        lo, top = float(problem.frequencies[0]) / 100.0, float(problem.frequencies[-1]) * 10.0 ** NOISE_BAND_DECADES
        self.w = np.geomspace(lo, top, int(math.ceil(100 * math.log10(top / lo))) + 1)
        self.model = model
        self._PH = np.abs(problem.plant.nominal_response(self.w) * problem.sensor.freqresp(self.w))

    def __call__(self, X: np.ndarray, k: np.ndarray) -> np.ndarray:
        G1 = np.abs(self.model.unit_response(X, self.w))                      # (S, K)
        with np.errstate(over="ignore", invalid="ignore"):
            above = (k[:, None] * G1 * self._PH[None, :]) >= 1.0
        K = self.w.size
        # the highest gain crossover: the band starts at the last frequency where |L0| >= 1
        last = np.where(above.any(axis=1), K - 1 - np.argmax(above[:, ::-1], axis=1), 0)
        band = np.arange(K)[None, :] >= last[:, None]
        with np.errstate(divide="ignore"):
            return np.log10(k) + np.log10(np.where(band, G1, 0.0).max(axis=1))


def _search(lp: LoopGainProblem, ladder: _Ladder, model: ShapeModel, x0, seed: int, fixed_gain: float | None,
            maxiter: int, popsize: int, cost=None):
    """Global search then polish; returns (x, objective). ``cost(X, k)``: the objective of an admissible shape
    (default log10 k, the leading-coefficient ratio)."""

    met_one = [False]      # has the search evaluated a shape with an allowed, stabilizing gain?

    def objective(X):
        X = np.atleast_2d(X)
        if fixed_gain is not None:
            d = lp.gain_margin_log(X, fixed_gain)
            ok = lp.stable(X, np.full((len(X), 1), fixed_gain))[:, 0]
            return np.where(ok, -d, _UNSTABLE_PENALTY - d)
        k, stable, feasible = lp.min_gain(X)
        with np.errstate(divide="ignore"):
            val = np.log10(k) if cost is None else cost(X, np.where(stable, k, 1.0))
        if met_one[0] or stable.any():
            # Admissible shapes exist: the flat penalties of engine 2 (its searches, and the shipped
            # designs' synthesized G and F, do not move). The ranking's slope is needed only below.
            met_one[0] = True
            return np.where(stable, val, np.where(feasible, _UNSTABLE_PENALTY, _INFEASIBLE_PENALTY))
        rung = ladder.rung(X)
        return np.where(rung < len(RELAXATION_LADDER_DB), _RELAXED_BASE + rung, _NO_STABLE_GAIN)

    bounds = model.bounds()
    de_kwargs = dict(bounds=bounds, seed=seed, maxiter=maxiter, popsize=popsize, tol=SEARCH_TOLERANCE, atol=0.0,
                     polish=False, init="sobol", updating="deferred", vectorized=True, mutation=(0.5, 1.0),
                     recombination=0.9)
    if x0 is not None:
        de_kwargs["x0"] = np.clip(x0, [b[0] for b in bounds], [b[1] for b in bounds])
    res = differential_evolution(lambda Xt: objective(Xt.T), **de_kwargs)
    x, f = res.x, float(res.fun)
    pol = minimize(lambda v: float(objective(v[None, :])[0]), x, method="Nelder-Mead", bounds=bounds,
                   options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 1500})
    if pol.fun < f:
        x, f = pol.x, float(pol.fun)
    return np.asarray(x), f


def _synthesize_one(problem: QftProblem, structure: Structure | None = None, *, maxiter: int = 100,
                    popsize: int = 15, seed: int | None = None, design_prefilter_too: bool = True) -> SynthesisResult:
    """Synthesize G (and F) of one structure that meet every spec with the lowest high-frequency gain
    (the parameters, the result and the error as :func:`synthesize`'s, the structure never grown)."""
    t0 = time.perf_counter()
    opts = problem.synthesis
    structure = opts.structure if structure is None else structure
    seed = opts.seed if seed is None else seed
    model = ShapeModel(structure, problem.root_range(opts.root_range_rad_s))
    freqs = list(problem.frequencies)
    samples = problem.plant_grid()
    n_grid = len(samples)
    # With a reduced template (lp.reduced), a grid plant the verification finds failing may be one the
    # reduction left out: it constrains at every frequency from then on.
    grid_index = {_point_key(s): j for j, s in enumerate(samples)}
    kept_grid: set[int] = set()
    w_dense = dense_frequencies(problem)
    check_samples = problem.check_grid()
    rounds: list[dict] = []
    added: list[float] = []
    x = None
    G = None
    for rnd in range(opts.max_rounds):
        reranked = False
        # plants the verification added: never reduced away
        keep = np.array(sorted(kept_grid) + list(range(n_grid, len(samples))), dtype=int)
        lp = LoopGainProblem(problem, model, freqs, samples, tighten_db=opts.margin_db, keep=keep)
        ladder = _Ladder(problem, model, freqs, samples, keep, outer=lp.outer)
        if model.dimension == 0:
            xb = np.zeros((1, 0))
            fval = float(np.log10(lp.min_gain(xb)[0][0])) if structure.gain is None else 0.0
            x = np.zeros(0)
        else:
            cost = _NoiseBandCost(problem, model) if opts.cost == "noise_band" else None
            x, fval = _search(lp, ladder, model, x, seed + rnd, structure.gain, maxiter, popsize, cost=cost)
            if cost is None and structure.gain is None and parks_a_zero(problem, model, x):
                # a zero parked at the ceiling lowers the ratio and nothing else: the ratio has been gamed, so
                # this round's shape is the noise band's instead (from a fresh start: the parked one biases it).
                # Not with a fixed gain: that search maximizes the gain's margin, not the ratio.
                x, fval = _search(lp, ladder, model, None, seed + rnd, structure.gain, maxiter, popsize,
                                  cost=_NoiseBandCost(problem, model))
                reranked = True
        relaxed_db = None
        k = None
        if structure.gain is None:
            kk, stable, _ = lp.min_gain(x[None, :])
            k = float(kk[0])
            least = None if stable[0] else ladder.least_relaxation(x)
            if least is not None:
                # No admissible shape found: the best one is the shape that needs the least loosening, with
                # its gain there; it is verified like any other (it fails, or meets thanks to the margin).
                relaxed_db, k = least
            unstable = not stable[0] and least is None
        else:
            unstable = fval >= _UNSTABLE_PENALTY - 50      # the fixed gain leaves some plant unstable
        if unstable:
            why = _diagnosis(problem, model, freqs, samples, opts.margin_db, structure.gain, seed + rnd, keep=keep)
            raise SynthesisError(f"qft.synthesis: got the structure {structure.to_dict()}, expected one that admits "
                                 f"an allowed and stabilizing gain (round {rnd + 1}: {why}); widen "
                                 f"qft.synthesis.root_range_rad_s, free the gain or enrich the structure", why)
        G = model.to_tf(x, k)
        chk = check_design(problem, G, TF.gain(1.0), frequencies=w_dense, samples=check_samples)
        new_f, new_p = _failures(chk, chk.frequencies)
        new_f = [f for f in new_f if min(abs(math.log10(f / g)) for g in freqs) > 1e-6]
        margins = [c.margin_db for n, c in chk.specs.items() if n != "tracking"]
        if "tracking" in chk.specs:
            margins.append(chk.specs["tracking"].extra["spread"]["margin_db"])
        worst = min(margins) if margins else 0.0
        rounds.append({"round": rnd + 1, "high_frequency_gain_db": high_frequency_gain_db(G),
                       "worst_verified_margin_db": float(worst), "stable": chk.stability.stable,
                       "relaxation_db": relaxed_db, "parked_zero_researched": reranked,
                       "added_frequencies_rad_s": [] if relaxed_db is not None else sorted(float(f) for f in new_f)})
        if relaxed_db is not None:
            break                           # more constraints cannot make a shape that needs loosening admissible
        grid_plants = {_point_key(s) for s in samples}
        extra_plants = [check_samples[i] for i in set(new_p) if _point_key(check_samples[i]) not in grid_plants]
        # The refined worst points lie between the check grid's plants: a failing one constrains from then on.
        # (Not tracking's: the rounds verify G with F = 1, and judge tracking by the template's spread.)
        names = problem.plant.names
        refined = [np.array([c.plant[n] for n in names]) for k, c in chk.specs.items()
                   if k != "tracking" and not c.meets]
        if not chk.stability.stable:
            refined.append(np.array([chk.stability.worst_plant[n] for n in names]))
        for r in refined:
            key = _point_key(r)
            if key not in grid_plants and all(_point_key(e) != key for e in extra_plants):
                extra_plants.append(r)
        newly_kept = set()
        if lp.reduced:
            for i in set(new_p):
                j = grid_index.get(_point_key(check_samples[i]))
                if j is not None and j not in kept_grid:
                    newly_kept.add(j)
        kept_grid |= newly_kept
        if not new_f and not extra_plants and not newly_kept and chk.stability.stable:
            break
        if not new_f and not extra_plants and not newly_kept:
            # Unstable for a checked plant without a spec failure: add that plant.
            extra_plants = [np.array(list(chk.stability.worst_plant.values()))]
        freqs = sorted(set(freqs) | set(new_f))
        added += new_f
        if extra_plants:
            samples = np.vstack([samples, np.array(extra_plants)])
    relaxation = rounds[-1]["relaxation_db"] if rounds else None
    if G is None:                           # the loop ran no round
        raise ValueError(f"max_rounds: got {opts.max_rounds}, expected at least 1")
    # F = 1 until the prefilter is designed: the last round's check (G with F = 1) is this result's.
    pre = PrefilterResult(F=TF.gain(1.0), slack_db=float("nan"), structure=Structure(None, (), ()),
                          frequencies=np.zeros(0))
    L0 = problem.nominal_plant() * G * problem.sensor
    result = SynthesisResult(G=G, F=pre.F, check=chk, high_frequency_gain_db=high_frequency_gain_db(G),
                             loop_high_frequency_gain_db=high_frequency_gain_db(L0), structure=structure,
                             frequencies_rad_s=tuple(freqs), added_frequencies_rad_s=tuple(sorted(added)),
                             rounds=rounds, prefilter=pre, relaxation_db=relaxation, elapsed_s=0.0)
    if design_prefilter_too:
        result = _with_prefilter(problem, result)
    return replace(result, elapsed_s=time.perf_counter() - t0)


def _with_prefilter(problem: QftProblem, result: SynthesisResult) -> SynthesisResult:
    """``result`` (its G) with the prefilter designed for its tracking spec and the whole checked again on
    the dense grid; ``result`` itself without a tracking spec."""
    if problem.spec("tracking") is None:
        return result
    w, samples = dense_frequencies(problem), problem.check_grid()
    pre = design_prefilter(problem, result.G, samples=samples, frequencies=w)
    final = check_design(problem, result.G, pre.F, frequencies=w, samples=samples)
    return replace(result, F=pre.F, prefilter=pre, check=final)


# ------------------------------------------------------------------ structure search
MAX_SEARCH_STRUCTURES = 40
"""At most this many structures are tried after the file's (the counts per pole degree grow fast: 1, 3, 10,
... from a first-order structure; 149 up to degree 8)."""
MAX_SEARCH_LEVELS = 4
"""At most this many pole degrees (from the file's structure's own up) are searched, whatever ``max_order``."""

GROWTH = ((((), ("real",)), "a real pole"),
          ((("real",), ()), "a real zero"),
          ((("real",), ("real",)), "a real zero and pole (lead or lag)"),
          (((), ("complex",)), "a complex pole pair"),
          ((("complex",), ("complex",)), "a complex zero and pole pair (a notch, or a complex lead)"))
"""What the structure search adds to a structure, one step at a time: (zeros, poles) items and their name."""


def _structure_key(st: Structure) -> tuple:
    return (st.gain, tuple(sorted(map(str, st.zeros))), tuple(sorted(map(str, st.poles))), st.integrator)


def grown_structures(base: Structure, max_order: int) -> list[list[Structure]]:
    """Every structure reachable from ``base`` by the :data:`GROWTH` steps, proper, of pole degree (integrator
    included) at most ``max_order``; grouped by pole degree, lowest first, each group ordered by its number of
    searched parameters (``base`` itself excluded)."""
    seen = {_structure_key(base)}
    frontier, found = [base], []
    while frontier:
        nxt = []
        for st in frontier:
            for (zeros, poles), _ in GROWTH:
                new = Structure(st.gain, tuple(st.zeros) + zeros, tuple(st.poles) + poles, st.integrator)
                if new.pole_degree > max_order or new.zero_degree > new.pole_degree:
                    continue
                key = _structure_key(new)
                if key not in seen:
                    seen.add(key)
                    nxt.append(new)
                    found.append(new)
        frontier = nxt
    levels: dict[int, list[Structure]] = {}
    for st in found:
        levels.setdefault(st.pole_degree, []).append(st)
    return [sorted(levels[d], key=lambda st: (st.free_parameters, str(_structure_key(st)))) for d in sorted(levels)]


def _g_meets(chk: CheckReport) -> bool:
    """G alone holds: stable, every spec but tracking met, tracking's closed-loop spread within its allowed
    spread (the prefilter, designed after, places it)."""
    if not chk.stability.stable:
        return False
    for name, c in chk.specs.items():
        if not (c.extra["spread"]["meets"] if name == "tracking" else c.meets):
            return False
    return True


def _noise_db(problem: QftProblem, result: SynthesisResult) -> float:
    return float(noise_gain(result.G, noise_band(problem, result.check.margins.crossover_rad_s))["max_db"])


def synthesize(problem: QftProblem, structure: Structure | None = None, *, maxiter: int = 100,
               popsize: int = 15, seed: int | None = None, design_prefilter_too: bool = True,
               grow: bool | None = None) -> SynthesisResult:
    """Synthesize G (and F) that meet every spec with the lowest high-frequency gain.

    The structure given (``structure``, default ``problem.synthesis.structure``) is tried first. When it cannot
    meet every spec and ``grow`` (default ``problem.synthesis.grow``) is set, richer structures are tried
    (:func:`grown_structures` up to ``problem.synthesis.max_order``, default the structure's pole degree plus
    two), one pole degree at a time: at the first degree where some structure's G meets every spec, the one
    with the least gain over the noise band (:func:`noise_gain`, a measure that means the same across
    structures, where the leading-coefficient ratio does not) is kept, its prefilter designed and the whole
    checked. When none does, the given structure's result (its verdict) is returned. Every structure tried is
    in :attr:`SynthesisResult.structure_search`.

    Parameters
    ----------
    problem : QftProblem
    structure : Structure, optional
        Default: ``problem.synthesis.structure``.
    maxiter, popsize : int
        Differential-evolution generations and population multiplier per round.
    seed : int, optional
        Default ``problem.synthesis.seed``.
    design_prefilter_too : bool
        Also design F (default); else F = 1.
    grow : bool, optional
        Search richer structures when this one fails (default ``problem.synthesis.grow``).

    Returns
    -------
    SynthesisResult

    Raises
    ------
    SynthesisError
        No allowed and stabilizing gain exists for any shape tried (of any structure tried).
    """
    t0 = time.perf_counter()
    opts = problem.synthesis
    base = opts.structure if structure is None else structure
    grow = opts.grow if grow is None else grow
    kw: dict[str, Any] = {"maxiter": maxiter, "popsize": popsize, "seed": seed}
    try:
        first: SynthesisResult | None = _synthesize_one(problem, base, design_prefilter_too=design_prefilter_too, **kw)
        error: SynthesisError | None = None
    except SynthesisError as exc:
        if not grow:
            raise
        first, error = None, exc
    if not grow or (first is not None and first.meets_all):
        return first                                       # type: ignore[return-value]
    max_order = opts.max_order if opts.max_order is not None else base.pole_degree + 2
    tried: list[dict] = [_tried(problem, base, first, error)]
    chosen: SynthesisResult | None = None
    closest: tuple[tuple, int, SynthesisResult] | None = None   # the best grown design when none meets
    for level in grown_structures(base, max_order)[:MAX_SEARCH_LEVELS]:
        good = []
        for st in level:
            if len(tried) > MAX_SEARCH_STRUCTURES:
                break
            try:
                r = _synthesize_one(problem, st, design_prefilter_too=False, **kw)
            except SynthesisError as exc:
                tried.append(_tried(problem, st, None, exc))
                continue
            tried.append(_tried(problem, st, r, None))
            if _g_meets(r.check):
                good.append((_noise_db(problem, r), r.high_frequency_gain_db, len(tried) - 1, r))
            else:
                worst = r.worst() or {}
                rank = (r.check.stability.stable, worst.get("margin_db", -math.inf))
                if closest is None or rank > closest[0]:
                    closest = (rank, len(tried) - 1, r)
        if good:
            _, _, index, chosen = min(good, key=lambda g: g[:3])
            tried[index]["chosen"] = True
            break
    if chosen is None:
        if first is None and closest is None:
            raise error                                    # type: ignore[misc]
        if first is None:
            # The file's structure admits no stabilizing gain; a grown one does, though it misses a spec:
            # that is the verdict, with its design (its prefilter designed as for any result).
            _, index, chosen = closest                     # type: ignore[misc]
            tried[index]["chosen"] = True
        else:
            return replace(first, structure_search=tuple(tried), elapsed_s=time.perf_counter() - t0)
    if design_prefilter_too:
        chosen = _with_prefilter(problem, chosen)
    return replace(chosen, structure_search=tuple(tried), elapsed_s=time.perf_counter() - t0)


def _tried(problem: QftProblem, st: Structure, r: SynthesisResult | None, error: Exception | None) -> dict:
    """One row of :attr:`SynthesisResult.structure_search`."""
    row: dict = {"structure": st.to_dict(), "pole_degree": st.pole_degree, "chosen": False}
    if r is None:
        row.update(meets=False, noise_gain_db=None, high_frequency_gain_db=None,
                   error=str(getattr(error, "args", [""])[0]) if error is not None else None)
    else:
        row.update(meets=_g_meets(r.check), noise_gain_db=_noise_db(problem, r),
                   high_frequency_gain_db=float(r.high_frequency_gain_db), error=None)
    return row
