"""Residual vibration, phasor, sensitivity curves and the insensitivity band."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codegen.shaper import ImpulseSequence, convolve, insensitivity_band, residual_vibration, shaper
from codegen.shaper.vibration import damping_sensitivity, frequency_sensitivity, phasor


def test_one_impulse_is_the_unshaped_reference():
    assert residual_vibration([1.0], [0.0], 3.0, 0.2) == pytest.approx(1.0, abs=1e-15)
    # an impulse later in time is the same command, delayed
    assert residual_vibration([1.0], [0.7], 3.0, 0.2) == pytest.approx(1.0, abs=1e-15)


def test_matches_singer_seering_formula():
    """V = exp(-zeta wn tN) sqrt(C^2 + S^2), C, S the weighted cos/sin sums (Singer and Seering 1990)."""
    rng = np.random.default_rng(1)
    a = rng.random(6)
    a /= a.sum()
    t = np.sort(rng.random(6)) * 2.0
    for wn, zeta in [(2.0, 0.0), (5.0, 0.1), (13.0, 0.4)]:
        wd = wn * math.sqrt(1 - zeta**2)
        C = sum(ai * math.exp(zeta * wn * ti) * math.cos(wd * ti) for ai, ti in zip(a, t))
        S = sum(ai * math.exp(zeta * wn * ti) * math.sin(wd * ti) for ai, ti in zip(a, t))
        expected = math.exp(-zeta * wn * t[-1]) * math.hypot(C, S)
        assert residual_vibration(a, t, wn, zeta) == pytest.approx(expected, rel=1e-12)


def test_broadcasts_over_modes():
    s = shaper("zvd", 4.0, 0.1)
    w = np.linspace(1, 10, 7)
    z = np.array([[0.0], [0.2]])
    v = s.residual_vibration(w, z)
    assert v.shape == (2, 7)
    assert v[1, 3] == pytest.approx(s.residual_vibration(w[3], 0.2), rel=1e-15)


@pytest.mark.parametrize("wn,zeta", [(0.0, 0.1), (1.0, 1.0), (1.0, -0.1)])
def test_bad_mode(wn, zeta):
    with pytest.raises(ValueError):
        residual_vibration([1.0], [0.0], wn, zeta)


def test_phasor_derivative_is_the_derivative_in_lambda():
    """phasor(order=1) equals d/d(lambda) of the phasor (finite difference in wd at fixed sigma)."""
    a, t = [0.2, 0.5, 0.3], [0.0, 0.4, 0.9]
    wn, zeta = 6.0, 0.15
    sigma, wd = zeta * wn, wn * math.sqrt(1 - zeta**2)
    h = 1e-6

    def H(wd_):
        return sum(ai * np.exp((sigma + 1j * wd_) * ti) for ai, ti in zip(a, t)) * math.exp(-sigma * t[-1])

    d = (H(wd + h) - H(wd - h)) / (2j * h)
    assert phasor(a, t, wn, zeta, order=1) == pytest.approx(d, rel=1e-8)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.05, 1.0), st.floats(0.0, 3.0)), min_size=1, max_size=5),
       st.lists(st.tuples(st.floats(0.05, 1.0), st.floats(0.0, 3.0)), min_size=1, max_size=5),
       st.floats(0.5, 30.0), st.floats(0.0, 0.9))
def test_convolution_multiplies_vibration(x, y, wn, zeta):
    sx = ImpulseSequence.from_arrays([p[0] for p in x], [p[1] for p in x]).normalized()
    sy = ImpulseSequence.from_arrays([p[0] for p in y], [p[1] for p in y]).normalized()
    # The product is exact without the default merge of impulses closer than 1e-9 of the span (which moves
    # an impulse by up to that much: hypothesis found two impulses 1e-9 s apart); equal times still add.
    conv = convolve([sx, sy], tolerance=0.0)
    assert conv.total == pytest.approx(1.0, abs=1e-12)
    assert conv.residual_vibration(wn, zeta) == pytest.approx(
        sx.residual_vibration(wn, zeta) * sy.residual_vibration(wn, zeta), rel=1e-9, abs=1e-12)


def test_duration_and_centroid():
    s = ImpulseSequence((0.25, 0.5, 0.25), (0.0, 1.0, 2.0))
    assert s.duration_s == 2.0
    assert s.centroid_s == pytest.approx(1.0, abs=1e-15)
    zv = shaper("zv", 2.0, 0.0)
    assert zv.centroid_s == pytest.approx(zv.duration_s / 2, rel=1e-15)  # equal halves at 0 and Td/2


def test_sequence_validation():
    with pytest.raises(ValueError):
        ImpulseSequence((1.0,), (0.0, 1.0))
    with pytest.raises(ValueError):
        ImpulseSequence((0.5, 0.5), (1.0, 0.0))
    with pytest.raises(ValueError):
        ImpulseSequence((float("nan"),), (0.0,))


def test_insensitivity_band_of_zv_is_its_closed_form():
    """ZV at zeta = 0: V(r) = |cos(pi r / 2)|, so the 5 % band is 2 - (4/pi) acos(0.05)."""
    wn = 3.0
    band = insensitivity_band(shaper("zv", wn, 0.0), wn, 0.0, 0.05)
    assert band.width == pytest.approx(2 - 4 / math.pi * math.acos(0.05), rel=1e-9)
    assert band.low_rad_s < wn < band.high_rad_s


def test_insensitivity_band_none_when_vibration_is_large():
    assert insensitivity_band(ImpulseSequence((1.0,), (0.0,)), 3.0, 0.1, 0.05) is None


def test_sensitivity_curves_and_plots(tmp_path):
    s = shaper("zvd", 5.0, 0.1)
    fc = frequency_sensitivity(s, np.linspace(1, 10, 200), [0.0, 0.1], marks=[(5.0, 0.1)], tolerance=0.05)
    assert fc.vibration.shape == (2, 200)
    assert fc.vibration[1, np.argmin(abs(fc.x - 5.0))] < 1e-3
    dc = damping_sensitivity(s, np.linspace(0, 0.5, 51), [5.0])
    assert dc.vibration.shape == (1, 51) and dc.vibration[0, 10] < 1e-12  # zeta = 0.1 is the 11th point
    for curve, name in ((fc, "f.png"), (dc, "d.png")):
        curve.plot(tmp_path / name)
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
