"""The batched numerics of the check and the search give what the plant-by-plant ones give, bit for bit.

The check's closed-loop poles of many plants (one stacked eigenvalue call), the plants' responses at j w
(real arithmetic) and the search's stability test (the plants that last rejected a candidate first) are
speed-ups only: each is compared here with the straightforward computation it replaced.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest

from codegen.design import load_design
from codegen.lti import TF
from codegen.qft.check import _batched_poles, _grid_margins, _poles_alone, _starts, check_design, closed_loop_poles
from codegen.qft.intervals import quadratic_forbidden, union_intervals
from codegen.qft.loopgain import LoopGainProblem, _hurwitz
from codegen.qft.problem import db
from codegen.qft.refine import START_POINTS
from codegen.qft.shapes import ShapeModel, polymul_rows
from codegen.qft.specs import closed_loop_response
from codegen.uncertain import _polyval_rows_jw

check_module = importlib.import_module("codegen.qft.check")   # the module (codegen.qft exports names)
ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "qft" / "data"
DESIGNS = ["builtin:pendulum_qft", "builtin:dc_motor_speed", "builtin:qft_example",
           str(ROOT / "examples" / "qft_textbook" / "toolbox_example1.toml"),
           str(ROOT / "examples" / "qft_textbook" / "dc_motor_garcia_sanz.toml"),
           str(DATA / "unstable_fixed_gain.toml"), str(DATA / "five_parameters.toml"),
           str(DATA / "six_parameters.toml")]
CONTROLLERS = [TF([2.0, 3.0], [1.0, 30.0, 0.0]), TF([5.0], [1.0, 4.0]),
               TF([1e3, 4e4, 1e5, 2e3], [1.0, 1e2, 5e3, 1e4, 0.0]), TF([0.5, 1.0], [1.0, 2.0])]


def _ids(name):
    return Path(name).stem.replace("builtin:", "")


def _bits(p):
    return np.asarray(p, dtype=complex).view(float)


@pytest.mark.parametrize("name", DESIGNS, ids=_ids)
def test_stacked_poles_are_np_roots_per_plant(name):
    problem = load_design(name, resolve=False).qft
    samples = problem.check_grid()[:2000]
    # a row whose leading coefficient vanishes (a parameter at 0) goes through the per-plant path
    odd = samples[:1].copy()
    odd[0, :] = 0.0
    samples = np.vstack([samples, odd])
    for G in CONTROLLERS:
        with np.errstate(all="ignore"):
            batched = _batched_poles(problem, G, samples)
            fast = closed_loop_poles(problem, G, samples)
            slow = _poles_alone(problem, G, samples)
        # the stacked path answers every row but the odd one (which goes alone): it is what is compared
        assert batched[-1] is None and sum(p is not None for p in batched) == len(samples) - 1
        assert len(fast) == len(slow)
        for a, b in zip(fast, slow):
            assert np.array_equal(_bits(a), _bits(b), equal_nan=True), (a, b)


def test_response_at_jw_in_real_arithmetic_is_the_complex_horner():
    rng = np.random.default_rng(5)
    w = np.geomspace(1e-4, 1e6, 301)
    s = 1j * w
    for _ in range(200):
        c = rng.standard_normal((20, int(rng.integers(1, 10)))) * 10.0 ** rng.uniform(-8, 8, (20, 1))
        c[rng.random(c.shape) < 0.25] = 0.0
        ref = np.zeros((c.shape[0], w.size), dtype=complex)
        for j in range(c.shape[1]):
            ref = ref * s[None, :] + c[:, j:j + 1]
        assert np.array_equal(_bits(_polyval_rows_jw(c, w)), _bits(ref))


@pytest.mark.parametrize("name", [DESIGNS[0], DESIGNS[4], DESIGNS[6]], ids=_ids)
def test_stability_test_matches_every_plant(name):
    problem = load_design(name, resolve=False).qft
    model = ShapeModel(problem.synthesis.structure, problem.root_range(problem.synthesis.root_range_rad_s))
    lp = LoopGainProblem(problem, model, list(problem.frequencies), problem.plant_grid())
    lo, hi = np.array(model.bounds()).T
    rng = np.random.default_rng(3)
    for _ in range(4):                       # several calls: the hot-plant order changes between them
        X = lo + (hi - lo) * rng.random((40, model.dimension))
        k = 10.0 ** rng.uniform(-2, 6, (40, 3))
        k[rng.random(k.shape) < 0.1] = np.inf
        for first in (False, True):
            got = lp.stable(X, k, first=first)
            ng, dg = model.polynomials(X)
            npl = lp._dph.shape[0]
            want = np.zeros(k.shape, dtype=bool)
            for m in range(k.shape[1]):
                D1 = polymul_rows(np.repeat(dg, npl, axis=0), np.tile(lp._dph, (len(X), 1)))
                N1 = polymul_rows(np.repeat(ng, npl, axis=0), np.tile(lp._nph, (len(X), 1)))
                width = max(D1.shape[1], N1.shape[1])
                D1 = np.pad(D1, ((0, 0), (width - D1.shape[1], 0)))
                N1 = np.pad(N1, ((0, 0), (width - N1.shape[1], 0)))
                km = np.repeat(k[:, m], npl)
                ok = np.isfinite(km)
                st = (_hurwitz(D1 + np.where(ok, km, 0.0)[:, None] * N1) & ok).reshape(len(X), npl).all(axis=1)
                want[:, m] = st
            if first:
                # only the first stable gain of each candidate is promised
                for r in range(len(X)):
                    j = np.argmax(want[r]) if want[r].any() else None
                    assert got[r].any() == want[r].any()
                    if j is not None:
                        assert np.argmax(got[r]) == j and got[r, j]
            else:
                np.testing.assert_array_equal(got, want)


# ------------------------------------------------------------------ the dense check, block by block
def _whole_grid_verdict(margin: np.ndarray, band: np.ndarray):
    """The check's grid figures from the whole margin matrix at once (the computation the blocks replaced)."""
    m = np.where(band[None, :], margin, np.inf)
    worst = np.unravel_index(int(np.argmin(m)), m.shape)
    per_plant = np.min(m, axis=1)
    starts = [(int(k), int(np.argmin(m[k]))) for k in np.argsort(per_plant, kind="stable")[:START_POINTS]
              if np.isfinite(per_plant[k])]
    return (int(worst[0]), int(worst[1])), float(np.min(m)), np.any(margin < 0, axis=0), starts


@pytest.mark.parametrize("seed", range(6))
def test_grid_margins_in_blocks_are_the_whole_matrix(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 60)), int(rng.integers(1, 40))
    # coarse values: ties between plants and frequencies; some NaN; bands empty, partial and whole
    v = np.round(rng.normal(size=(n, k)) * 3.0)
    v[rng.random(v.shape) < (0.05 if seed % 2 else 0.0)] = np.nan
    upper, lower = np.round(rng.normal(size=k) * 3.0) + 2.0, np.round(rng.normal(size=k) * 3.0) - 2.0
    for band in (np.zeros(k, bool), np.ones(k, bool), rng.random(k) < 0.5):
        for chunk in (1, 7, 10 ** 9):                      # a row per block, some rows, one block
            monkeypatch.setattr(check_module, "CHUNK_VALUES", chunk)
            with np.errstate(invalid="ignore"):
                got = _grid_margins(v, band, upper, lower) + _grid_margins(v, band, upper)
                up, low = upper[None, :] - v, v - lower[None, :]
                wants = [up, low, np.minimum(up, low), up]
                for g, want in zip(got, wants):
                    worst, grid_min, fails, starts = _whole_grid_verdict(want, band)
                    i, j, value = g.worst()
                    assert (i, j) == worst
                    # the margin there, unmasked: with no finite margin in the band, (0, 0) may lie outside it
                    assert float(value).hex() == float(want[worst]).hex()
                    assert float(g.grid_min()).hex() == float(grid_min).hex()
                    np.testing.assert_array_equal(g.fails, fails)
                    # plant k is the sample (k,), frequency j is j rad/s
                    got_starts = _starts(g, np.arange(n, dtype=float)[:, None], np.arange(k, dtype=float))
                    assert [(int(s[0]), int(wj)) for s, wj in got_starts] == starts


@pytest.mark.parametrize("name", [DESIGNS[0], DESIGNS[1], DESIGNS[3], DESIGNS[7]], ids=_ids)
def test_check_in_blocks_is_the_whole_grid_at_once(name, monkeypatch):
    """The report of the dense check (every figure, every response) does not depend on the block size."""
    problem = load_design(name, resolve=False).qft
    samples = problem.check_grid()[:400]
    reports = []
    for chunk in (1, 5000, 10 ** 12):
        monkeypatch.setattr(check_module, "CHUNK_VALUES", chunk)
        reports.append(check_design(problem, CONTROLLERS[0], CONTROLLERS[3], samples=samples, refine=False))
    first = reports[0]
    for other in reports[1:]:
        assert first.specs == other.specs
        assert first.responses_db.keys() == other.responses_db.keys()
        for kind, v in first.responses_db.items():
            assert np.array_equal(v, other.responses_db[kind], equal_nan=True)
    # and the responses are the closed loop's of the whole grid at once, spec by spec
    w = first.frequencies
    P = problem.plant.freqresp(samples, w)
    G, F = CONTROLLERS[0], CONTROLLERS[3]
    for spec in problem.specs:
        whole = db(closed_loop_response(spec.kind, P, G.freqresp(w), problem.sensor.freqresp(w), F.freqresp(w)))
        assert np.array_equal(first.responses_db[spec.kind], whole, equal_nan=True)


# ------------------------------------------------------------------ the search's quadratics, by sign
def test_upward_fast_path_is_the_general_path():
    rng = np.random.default_rng(8)
    n = 4000
    A = rng.random(n) + 1e-3
    B = rng.normal(size=n) * 3.0
    C = rng.normal(size=n)
    B[:50], C[:50] = np.nan, 1.0                         # non-finite coefficients go the same way
    lo, hi = quadratic_forbidden(A, B, C)                 # every A > 0: the fast path
    glo, ghi = quadratic_forbidden(np.append(A, -1.0), np.append(B, 1.0), np.append(C, 1.0))   # the general one
    assert lo.shape == (n, 2)
    assert np.array_equal(lo, glo[:n], equal_nan=True) and np.array_equal(hi, ghi[:n], equal_nan=True)
    # every branch occurs: two pieces, one from 0 only, everything forbidden
    assert np.any(np.isfinite(hi[:, 0]) & np.isfinite(lo[:, 1])) and np.any(~np.isfinite(hi[:, 0]) & (lo[:, 0] == 0))
    assert np.any(np.isinf(lo[:, 0]) & np.isfinite(lo[:, 1]))


def test_downward_fast_path_is_the_general_paths_first_interval():
    rng = np.random.default_rng(9)
    n = 4000
    A, B, C = -rng.random(n) - 1e-3, rng.normal(size=n) * 3.0, rng.normal(size=n)
    A[:20], B[:20], C[:20] = -1.0, 2.0, -1.0               # a double root (zero discriminant): nothing forbidden
    lo, hi = quadratic_forbidden(A, B, C)
    glo, ghi = quadratic_forbidden(np.append(A, 1.0), np.append(B, 1.0), np.append(C, 1.0))
    assert np.array_equal(lo[:, 0], glo[:n, 0]) and np.array_equal(hi[:, 0], ghi[:n, 0])
    assert np.all(np.isinf(lo[:20, 0])) and np.any(np.isfinite(lo[20:, 0]))
    assert np.all(np.isinf(glo[:n, 1]))                  # the general path's second interval: always empty


@pytest.mark.parametrize("name", [DESIGNS[1], DESIGNS[0]], ids=_ids)
def test_forbidden_gains_by_sign_group_are_one_union(name):
    """The search solves the rows of each sign of A apart (each a fast path); the union is the one of all."""
    problem = load_design(name, resolve=False).qft
    model = ShapeModel(problem.synthesis.structure, problem.root_range(problem.synthesis.root_range_rad_s))
    lp = LoopGainProblem(problem, model, list(problem.frequencies), problem.plant_grid(), tighten_db=0.05)
    lo_b, hi_b = np.array(model.bounds()).T
    X = lo_b + (hi_b - lo_b) * np.random.default_rng(2).random((60, model.dimension))
    got = lp.forbidden(X)
    lam = lp.P0[None, :] * model.unit_response(X, lp.frequencies)
    A = lp.A[None, :] * (lam.real ** 2 + lam.imag ** 2)[:, lp.fidx]
    B = lp._beta2[0] * lam.real[:, lp.fidx] - lp._beta2[1] * lam.imag[:, lp.fidx]
    lo, hi = quadratic_forbidden(A, B, lp.C[None, :])
    want = union_intervals(lo.reshape(len(X), -1), hi.reshape(len(X), -1))
    width = max(got[0].shape[1], want[0].shape[1])
    pad = [np.pad(a, ((0, 0), (0, width - a.shape[1])), constant_values=np.inf) for a in (*got, *want)]
    assert np.array_equal(pad[0], pad[2]) and np.array_equal(pad[1], pad[3])
    if name == DESIGNS[1]:
        assert len(lp._groups) == 2                        # both signs occur (control effort: A > 0)


def test_a_band_the_grid_misses_is_not_reported_met():
    """Found by review of the block-by-block check: a spec whose band holds none of the caller's frequencies
    reports the grid's first point's margin (as the whole-matrix argmin gave it), not +inf and met."""
    problem = load_design("builtin:pendulum_qft", resolve=False).qft
    lo, hi = problem.spec("tracking").band_rad_s
    w = np.array([2.0, 5.0, 10.0]) * hi                      # all above the tracking band
    r = check_design(problem, CONTROLLERS[0], CONTROLLERS[3], frequencies=w, samples=problem.check_grid()[:50])
    t = r.specs["tracking"]
    assert np.isfinite(t.margin_db) and not t.meets
    assert t.frequency_rad_s == r.frequencies[0] and t.plant_index == 0
