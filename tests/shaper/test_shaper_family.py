"""Every row of the shaper table: shape, physics, and the literature's insensitivity figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from codegen.shaper.family import DEFAULT_OPTIONS, SHAPERS, TYPE_NAMES, ShaperOptions, shaper
from codegen.shaper.vibration import insensitivity_band, phasor, residual_vibration

ZETAS = (0.0, 0.05, 0.1235, 0.28, 0.6)
WN = 7.3  # rad/s, arbitrary
CLOSED_FORM = [t for t in TYPE_NAMES if t != "si"]


def damped_period(wn, zeta):
    return 2 * math.pi / (wn * math.sqrt(1 - zeta * zeta))


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("name", CLOSED_FORM)
def test_row_shape(name, zeta):
    s = shaper(name, WN, zeta)
    assert math.isclose(math.fsum(s.amplitudes), 1.0, abs_tol=1e-15)
    assert s.times[0] == 0.0
    assert all(b > a for a, b in zip(s.times, s.times[1:]))
    assert all(a > 0 for a in s.amplitudes)


# (type, impulses, duration in damped periods): Singer and Seering 1990 (ZV, ZVD, ZVDD),
# Singhose et al. 1994/1997 (EI, multi-hump EI), Klipper shaper_defs.py (MZV).
LAYOUT = [("zv", 2, 0.5), ("zvd", 3, 1.0), ("zvdd", 4, 1.5), ("mzv", 3, 0.75), ("ei", 3, 1.0),
          ("2hump_ei", 4, 1.5), ("3hump_ei", 5, 2.0)]


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("name,count,periods", LAYOUT)
def test_row_layout(name, count, periods, zeta):
    s = shaper(name, WN, zeta)
    assert len(s) == count
    assert math.isclose(s.duration_s, periods * damped_period(WN, zeta), rel_tol=1e-13)


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("name", [n for n in CLOSED_FORM if SHAPERS[n].zero_vibration])
def test_zero_vibration_family(name, zeta):
    assert residual_vibration(*_pair(name, zeta), WN, zeta) < 1e-14


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("name", [n for n in CLOSED_FORM if SHAPERS[n].tolerance is not None])
def test_ei_family_within_tolerance(name, zeta):
    for tol in (0.01, 0.05, 0.2):
        opts = ShaperOptions(ei_vibration_tolerance=tol)
        s = shaper(name, WN, zeta, opts)
        assert s.residual_vibration(WN, zeta) <= tol * (1 + 1e-12)


@pytest.mark.parametrize("name,value", [("ei", "tol"), ("3hump_ei", "tol"), ("2hump_ei", 0.0)])
def test_ei_family_undamped_value_at_mode(name, value):
    """At zeta = 0 EI and 3-hump EI sit exactly on the tolerance at the mode, 2-hump EI at zero."""
    for tol in (0.02, 0.05, 0.1):
        s = shaper(name, WN, 0.0, ShaperOptions(ei_vibration_tolerance=tol))
        expected = tol if value == "tol" else 0.0
        assert s.residual_vibration(WN, 0.0) == pytest.approx(expected, abs=1e-14)


@pytest.mark.parametrize("name,humps", [("ei", 1), ("2hump_ei", 2), ("3hump_ei", 3)])
def test_ei_humps_touch_the_tolerance(name, humps):
    """Between the vibration zeros, V rises to exactly the tolerance in each hump (zeta = 0)."""
    tol = 0.05
    s = shaper(name, WN, 0.0)
    w = WN * np.linspace(0.4, 1.6, 240001)
    v = s.residual_vibration(w, 0.0)
    band = insensitivity_band(s, WN, 0.0, tol)
    inside = (w > band.low_rad_s) & (w < band.high_rad_s)
    vi = v[inside]
    peaks = [i for i in range(1, len(vi) - 1) if vi[i] > vi[i - 1] and vi[i] >= vi[i + 1]]
    assert len(peaks) == humps
    assert np.allclose(vi[peaks], tol, rtol=1e-6)


def _pair(name, zeta, options=DEFAULT_OPTIONS):
    s = shaper(name, WN, zeta, options)
    return s.amplitudes, s.times


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("name,order", [("zv", 0), ("zvd", 1), ("zvdd", 2), ("zvdn", 3)])
def test_zvdn_derivatives_vanish(name, order, zeta):
    """ZVD^n: the phasor and its first n derivatives vanish at the mode; derivative n+1 does not."""
    a, t = _pair(name, zeta, ShaperOptions(zvdn_order=3))
    unit = t[-1]
    for k in range(order + 1):
        assert abs(phasor(a, t, WN, zeta, order=k, time_unit_s=unit)) < 1e-13
    # the next one is five orders of magnitude above that zero threshold (heavy damping scales it down)
    assert abs(phasor(a, t, WN, zeta, order=order + 1, time_unit_s=unit)) > 1e-8


@pytest.mark.parametrize("zeta", (0.0, 0.1235))
@pytest.mark.parametrize("name,order", [("zv", 0), ("zvd", 1), ("zvdd", 2)])
def test_vibration_grows_with_the_promised_order(name, order, zeta):
    """V(wn (1 + h)) ~ h^(order + 1): halving h divides V by 2^(order + 1) (frequency and damping)."""
    a, t = _pair(name, zeta)
    for vary in ("wn", "zeta"):
        def v(h, vary=vary):
            return (residual_vibration(a, t, WN * (1 + h), zeta) if vary == "wn"
                    else residual_vibration(a, t, WN, zeta + 0.05 * h))
        ratio = v(2e-3) / v(1e-3)
        assert ratio == pytest.approx(2 ** (order + 1), rel=0.02)


def test_ei_hump_is_flat_at_the_mode():
    """EI at zeta = 0: dV/dw = 0 at the design frequency (V is a local maximum there)."""
    a, t = _pair("ei", 0.0)
    h = 1e-5
    slope = (residual_vibration(a, t, WN * (1 + h), 0.0) - residual_vibration(a, t, WN * (1 - h), 0.0)) / (2 * h)
    assert abs(slope) < 1e-8
    assert residual_vibration(a, t, WN * (1 + 1e-3), 0.0) < residual_vibration(a, t, WN, 0.0)


def test_zvd_is_the_papers_eq1_eq2_with_the_binomial_middle_impulse():
    """Eq 1-2 give t2 = Td/2, t3 = Td and F2 = K, F3 = K^2 with F1 = 1. Read literally ([1, K, K^2])
    the sequence leaves a third of the vibration; the ZVD of Singer and Seering (which the paper
    cites) has 2K in the middle and zero vibration. The engine's zvd is the latter."""
    zeta = 0.1235
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    td = damped_period(WN, zeta)
    literal = np.array([1, K, K * K]) / (1 + K + K * K)
    assert residual_vibration(literal, [0, td / 2, td], WN, zeta) > 0.1
    s = shaper("zvd", WN, zeta)
    assert np.allclose(s.amplitudes, np.array([1, 2 * K, K * K]) / (1 + K) ** 2, rtol=0, atol=1e-16)
    assert np.allclose(s.times, [0, td / 2, td], rtol=1e-15)


# ------------------------------------------------------ literature figures
# 5 % insensitivity (width of the band where V <= 5 %, divided by the design frequency) at zeta = 0.
# ZV 0.06, ZVD 0.29, EI 0.40: Singhose, Seering and Singer, "Residual vibration reduction using vector
# diagrams to generate shaping inputs", ASME J. Mech. Design 116 (1994) 654-659.
# Two-hump EI 0.73, three-hump EI 0.97: Singhose, Porter, Tuttle and Singer, "Vibration reduction using
# multi-hump input shapers", ASME J. Dyn. Sys. Meas. Control 119 (1997) 320-326.
# The figures are published to two decimals; the check allows one unit in that last digit.
LITERATURE_5PCT = [("zv", 0.06), ("zvd", 0.29), ("ei", 0.40), ("2hump_ei", 0.73), ("3hump_ei", 0.97)]


@pytest.mark.parametrize("name,published", LITERATURE_5PCT)
def test_insensitivity_matches_literature(name, published):
    band = insensitivity_band(shaper(name, WN, 0.0), WN, 0.0, 0.05)
    assert band.width == pytest.approx(published, abs=0.01)


def _closed_form_edges(name, tol=0.05):
    """Band edges (in units of wn) from the undamped V(r) of each symmetric sequence, solved here."""
    v = 0.05
    if name == "zv":
        def f(r):
            return abs(math.cos(math.pi * r / 2)) - tol
    elif name == "zvd":
        def f(r):
            return math.cos(math.pi * r / 2) ** 2 - tol
    elif name == "ei":
        def f(r):
            return abs((1 - v) / 2 + (1 + v) / 2 * math.cos(math.pi * r)) - tol
    elif name == "2hump_ei":
        x = (v * v * (math.sqrt(1 - v * v) + 1)) ** (1 / 3)
        a1 = (3 * x * x + 2 * x + 3 * v * v) / (16 * x)
        a2 = 0.5 - a1
        def f(r):
            return abs(2 * a1 * math.cos(1.5 * math.pi * r) + 2 * a2 * math.cos(0.5 * math.pi * r)) - tol
    else:
        a1 = 0.0625 * (1 + 3 * v + 2 * math.sqrt(2 * (v + 1) * v))
        a2, a3 = 0.25 * (1 - v), 0.5 * (1 + v) - 2 * a1
        def f(r):
            return abs(a3 + 2 * a2 * math.cos(math.pi * r) + 2 * a1 * math.cos(2 * math.pi * r)) - tol
    return f


@pytest.mark.parametrize("name", [n for n, _ in LITERATURE_5PCT])
def test_insensitivity_edges_match_closed_forms(name):
    """The generic band search agrees with the edges solved from each shaper's closed-form V(r)."""
    band = insensitivity_band(shaper(name, WN, 0.0), WN, 0.0, 0.05)
    f = _closed_form_edges(name)
    lo, hi = band.low_rad_s / WN, band.high_rad_s / WN
    assert abs(f(lo)) < 1e-9 and abs(f(hi)) < 1e-9
    # and just outside each edge V exceeds the tolerance
    assert f(lo - 1e-6) > 0 and f(hi + 1e-6) > 0


def test_insensitivity_grows_along_the_family():
    widths = [insensitivity_band(shaper(n, WN, 0.0), WN, 0.0, 0.05).width
              for n in ("zv", "mzv", "zvd", "ei", "zvdd", "2hump_ei", "3hump_ei")]
    assert widths == sorted(widths)


# --------------------------------------------------------------- errors
@pytest.mark.parametrize("wn,zeta", [(0.0, 0.1), (-1.0, 0.1), (1.0, 1.0), (1.0, -0.01), (1.0, 1.5),
                                     (float("nan"), 0.1)])
def test_bad_mode_raises(wn, zeta):
    for name in CLOSED_FORM:
        with pytest.raises(ValueError):
            shaper(name, wn, zeta)


def test_unknown_type_names_the_known_ones():
    with pytest.raises(KeyError, match="zvd"):
        shaper("zzz", 1.0, 0.1)


@pytest.mark.parametrize("name", ["ei", "2hump_ei", "3hump_ei"])
def test_bad_ei_tolerance_raises(name):
    for tol in (0.0, 1.0, -0.1):
        with pytest.raises(ValueError):
            shaper(name, 1.0, 0.1, ShaperOptions(ei_vibration_tolerance=tol))


def test_table_rows_are_all_registered_and_named():
    assert set(TYPE_NAMES) == {"zv", "mzv", "zvd", "zvdd", "zvdn", "ei", "2hump_ei", "3hump_ei", "si"}
    for name, row in SHAPERS.items():
        assert row.name == name and callable(row.function) and row.description
