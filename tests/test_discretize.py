"""Discretization of G and F and their realization as CMSIS-order sections."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.signal

from codegen.discrete import discretize
from codegen.lti import TF

PAPER_G = TF.from_zpk([-1.616], [-17.46, -29.17], 1955.8085)
PAPER_F = TF.from_zpk([], [-6.069], 6.0688)
RESONANT = TF((2.0, 3.0, 400.0), (1.0, 0.8, 400.0, 0.0))    # a pole at 0 and a lightly damped pair


def _control_c2d(tf: TF, T: float, method: str, prewarp=None):
    sysd = control.sample_system(tf.to_control(), T, method=method, prewarp_frequency=prewarp)
    num = np.ravel(sysd.num[0][0])
    den = np.ravel(sysd.den[0][0])
    return num / den[0], den / den[0]


# python-control's matched transform divides by zero for a pole at s = 0, so the resonant
# plant's matched case is checked by test_matched_maps_roots_and_gain instead.
COMPARED = [(tf, m, pw) for tf in (PAPER_G, PAPER_F, RESONANT)
            for m, pw in (("tustin", None), ("tustin", 20.0), ("zoh", None), ("matched", None))
            if not (m == "matched" and tf is RESONANT)]


@pytest.mark.parametrize("tf,method,prewarp", COMPARED)
def test_matches_python_control(tf, method, prewarp):
    T = 1e-3
    mine = discretize(tf, T, method, prewarp)
    w = np.array([0.3, 3.0, 30.0, 300.0])
    num, den = _control_c2d(tf, T, method, prewarp)
    z = np.exp(1j * w * T)
    ref = np.polyval(num, z) / np.polyval(den, z)
    np.testing.assert_allclose(mine.freqresp(w), ref, rtol=1e-8)


@pytest.mark.parametrize("tf", [PAPER_G, PAPER_F, RESONANT], ids=["G", "F", "resonant"])
def test_sections_realize_the_discrete_transfer_function(tf):
    d = discretize(tf, 1e-3, "tustin")
    rng = np.random.default_rng(1)
    x = rng.normal(size=500)
    y_tf = scipy.signal.lfilter(d.num, d.den, x)
    y = x
    for s in d.sections:
        # CMSIS sign convention: a1, a2 are the negated denominator coefficients.
        y = scipy.signal.lfilter([s.b0, s.b1, s.b2], [1.0, -s.a1, -s.a2], y)
    np.testing.assert_allclose(y, y_tf, rtol=0, atol=1e-9 * np.max(np.abs(y_tf)))


def test_matched_maps_roots_and_gain():
    T = 1e-3
    d = discretize(RESONANT, T, "matched")
    np.testing.assert_allclose(np.sort_complex(d.poles()), np.sort_complex(np.exp(RESONANT.poles() * T)), atol=1e-12)
    finite = np.exp(RESONANT.zeros() * T)
    assert all(np.min(np.abs(d.zeros() - z)) < 1e-9 for z in finite)
    # With a pole at s = 0 the gain is matched at 0.1 / T instead of DC.
    w = 0.1 / T
    assert abs(d.freqresp([w])[0]) == pytest.approx(abs(RESONANT.freqresp([w])[0]), rel=1e-12)


def test_tustin_prewarp_is_exact_at_the_prewarp_frequency():
    w0 = 17.0
    d = discretize(PAPER_G, 0.01, "tustin", prewarp_rad_s=w0)
    assert d.freqresp([w0])[0] == pytest.approx(PAPER_G.freqresp([w0])[0], rel=1e-12)
    plain = discretize(PAPER_G, 0.01, "tustin")
    assert abs(plain.freqresp([w0])[0] - PAPER_G.freqresp([w0])[0]) > 1e-4


def test_paper_controller_is_stable_and_keeps_its_dc_gain():
    d = discretize(PAPER_G, 1e-3, "tustin")
    assert d.is_stable()
    assert d.dc_gain() == pytest.approx(PAPER_G.dc_gain(), rel=1e-12)
    assert len(d.sections) == 1


def test_improper_is_refused():
    with pytest.raises(ValueError):
        discretize(TF((1.0, 0.0, 0.0), (1.0, 1.0)), 1e-3)
