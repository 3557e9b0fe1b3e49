"""What a robustness study samples: its axes, their distributions, and the drawn points.

The axes are the design's uncertain quantities (:meth:`PlantModel.study_axes`: every
uncertain parameter; for the paper's pendulum the payload mass and Eq 8's factors on M
and c), each with its declared range and unit. A distribution is given per axis as text,
read by a small grammar (never evaluated):

* ``uniform`` (the default): uniform over the declared range; ``uniform(a, b)`` over a
  sub-range;
* ``normal(mean, std)``: normal, truncated to the declared range (drawn by the inverse of its
  distribution function, so one uniform draw per sample whatever the truncation);
* ``grid(k)``: k evenly spaced values over the range, ends included; the grid axes form a full
  factorial and the study runs its ``samples`` random draws at every grid point;
* a number: the axis held at that value.

Every value must lie inside the declared range. Draws come from one
``numpy.random.default_rng(seed)`` in axis order, ``samples x grid points`` per random
axis: without grid axes, and with the default distributions, the points are exactly the
report's Monte Carlo points for the same seed.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import numpy as np

from codegen.errors import DesignError, Problem

__all__ = ["Distribution", "parse_distribution", "StudyPlan", "plan_points", "MAX_RUNS", "MAX_GRID_POINTS"]

MAX_RUNS = 10_000_000
"""Largest number of sampled points a study accepts (a bound on memory: the points are drawn up front)."""
MAX_GRID_POINTS = 1000
"""Largest ``k`` of a ``grid(k)`` axis."""

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_FORMS = {
    "uniform": re.compile(r"^uniform$"),
    "uniform_range": re.compile(rf"^uniform\(\s*({_NUMBER})\s*,\s*({_NUMBER})\s*\)$"),
    "normal": re.compile(rf"^normal\(\s*({_NUMBER})\s*,\s*({_NUMBER})\s*\)$"),
    "grid": re.compile(r"^grid\(\s*(\d{1,12})\s*\)$"),
    "value": re.compile(rf"^({_NUMBER})$"),
}
EXPECTED = "uniform, uniform(a, b), normal(mean, std), grid(k) or a number"


@dataclass(frozen=True)
class Distribution:
    """One axis's distribution: ``kind`` in uniform, normal, grid, value, with its numbers.

    ``a, b``: the uniform range, or the normal's mean and standard deviation, or the value (``a``);
    ``k``: the grid's number of points; ``lo, hi``: where a normal is truncated (the axis's range).
    Units are the axis's.
    """

    kind: str
    a: float = math.nan
    b: float = math.nan
    k: int = 0
    lo: float = -math.inf
    hi: float = math.inf

    @property
    def text(self) -> str:
        """The canonical text (what a study's manifest records)."""
        if self.kind == "uniform":
            return f"uniform({self.a!r}, {self.b!r})"
        if self.kind == "normal":
            return f"normal({self.a!r}, {self.b!r})"
        if self.kind == "grid":
            return f"grid({self.k})"
        return repr(self.a)


def parse_distribution(text: str, axis, path: str = "params") -> Distribution:
    """The distribution ``text`` names for ``axis`` (a Parameter: name, nominal, min, max, unit).

    Raises DesignError with one problem at ``path`` (its value ``NAME=TEXT``) for text outside the grammar
    or values outside the axis's declared range.
    """
    t = str(text).strip()
    lo, hi = float(axis.min), float(axis.max)
    rng_text = f"[{lo:g}, {hi:g}] {axis.unit if axis.unit not in ('-', '1') else ''}".rstrip()
    inside = f"inside {axis.name}'s declared range {rng_text}"

    def bad(expected: str):
        return DesignError([Problem(path, f"{axis.name}={text}", expected, argument=True)])

    if len(t) > 200:
        raise bad(EXPECTED)
    if _FORMS["uniform"].match(t):
        if lo == hi:
            raise bad(f"a number equal to {lo:g} ({axis.name} is fixed in the design: give it a range to sample it)")
        return Distribution("uniform", lo, hi)
    m = _FORMS["uniform_range"].match(t)
    if m:
        a, b = float(m[1]), float(m[2])
        if not (lo <= a < b <= hi):
            raise bad(f"uniform(a, b) with a < b, {inside}")
        return Distribution("uniform", a, b)
    m = _FORMS["normal"].match(t)
    if m:
        mean, std = float(m[1]), float(m[2])
        if not (lo < hi and lo <= mean <= hi):
            raise bad(f"normal(mean, std) with the mean {inside}")
        if not (math.isfinite(std) and 0 < std <= 100 * (hi - lo)):
            raise bad(f"normal(mean, std) with 0 < std <= {100 * (hi - lo):g} (100 x the range; wider is "
                      f"uniform over it)")
        return Distribution("normal", mean, std, lo=lo, hi=hi)
    m = _FORMS["grid"].match(t)
    if m:
        k = int(m[1])
        if not 2 <= k <= MAX_GRID_POINTS or lo == hi:
            raise bad(f"grid(k) with 2 <= k <= {MAX_GRID_POINTS} over a range ({axis.name}: {rng_text})")
        return Distribution("grid", lo, hi, k)
    m = _FORMS["value"].match(t)
    if m:
        v = float(m[1])
        if not (math.isfinite(v) and lo <= v <= hi):
            raise bad(f"a value {inside}")
        return Distribution("value", v)
    raise bad(EXPECTED)


@dataclass(frozen=True)
class StudyPlan:
    """The points a study runs.

    Attributes
    ----------
    axes : tuple of Parameter
        The sampled quantities (name, nominal, min, max, unit), in drawing order.
    distributions : tuple of Distribution
        One per axis.
    samples : int
        Random draws per grid point.
    seed : int
    values : ndarray (runs, axes)
        Every run's axis values, run by run (grid points outermost, in axis order).
    """

    axes: tuple
    distributions: tuple
    samples: int
    seed: int
    values: np.ndarray

    @property
    def runs(self) -> int:
        return int(self.values.shape[0])

    def point(self, i: int) -> dict[str, float]:
        return {a.name: float(self.values[i, j]) for j, a in enumerate(self.axes)}

    def describe(self) -> dict:
        """Axis name -> {"unit", "distribution", "range"} (for the manifest and the summary)."""
        return {a.name: {"unit": a.unit, "distribution": d.text, "range": [float(a.min), float(a.max)]}
                for a, d in zip(self.axes, self.distributions)}


def _draw(rng, d: Distribution, n: int) -> np.ndarray:
    if d.kind == "uniform":
        return rng.uniform(d.a, d.b, n)
    if d.kind == "normal":
        from scipy.special import ndtr, ndtri

        # Inverse of the truncated distribution function: one uniform draw per sample, inside [lo, hi].
        x = d.a + d.b * ndtri(rng.uniform(float(ndtr((d.lo - d.a) / d.b)), float(ndtr((d.hi - d.a) / d.b)), n))
        return np.clip(x, d.lo, d.hi)    # ndtri's last-bit rounding must not step outside the range
    raise AssertionError(d.kind)


def plan_points(axes, given: dict[str, str] | None, samples: int, seed: int, path: str = "params") -> StudyPlan:
    """The :class:`StudyPlan` of ``samples`` draws over ``axes`` with the distributions ``given`` (axis name ->
    text; the others uniform over their ranges, a fixed axis at its value).

    Problems are named ``path`` (an unknown axis, a bad distribution), ``samples`` and ``seed``.
    """
    problems: list[Problem] = []
    given = dict(given or {})
    names = [a.name for a in axes]
    for name in given:
        if name not in names:
            problems.append(Problem(path, name, f"one of {', '.join(names) or '(none)'} (the design's uncertain "
                                                f"quantities)", argument=True))
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_RUNS:
        problems.append(Problem("samples", samples, f"a whole number from 1 to {MAX_RUNS:,}", argument=True))
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        problems.append(Problem("seed", seed, "a whole number >= 0 and < 2**63", argument=True))
    dists = []
    for a in axes:
        if a.name in given:
            try:
                d = parse_distribution(given[a.name], a, path)
            except DesignError as err:
                problems.extend(err.problems)
                continue
        else:
            d = Distribution("uniform", float(a.min), float(a.max)) if a.min < a.max else \
                Distribution("value", float(a.min))
        dists.append(d)
    if problems:
        raise DesignError(problems)
    grids = [j for j, d in enumerate(dists) if d.kind == "grid"]
    combos = math.prod(dists[j].k for j in grids)
    runs = samples * combos
    if runs > MAX_RUNS:
        raise DesignError([Problem("samples", samples, f"at most {MAX_RUNS:,} runs in all ({samples:,} samples x "
                                                       f"{combos:,} grid points is {runs:,})", argument=True)])
    rng = np.random.default_rng(seed)
    values = np.empty((runs, len(axes)))
    for j, d in enumerate(dists):
        if d.kind in ("uniform", "normal"):
            values[:, j] = _draw(rng, d, runs)
        elif d.kind == "value":
            values[:, j] = d.a
    if grids:
        axes_values = [np.linspace(dists[j].a, dists[j].b, dists[j].k) for j in grids]
        for c, combo in enumerate(itertools.product(*axes_values)):
            values[c * samples:(c + 1) * samples, grids] = combo
    return StudyPlan(tuple(axes), tuple(dists), samples, seed, values)
