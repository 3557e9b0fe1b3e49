"""The two measures of a controller's cost (issue 18, item 4): the leading-coefficient ratio, and the
gain over the noise band, which a zero parked far above every frequency that matters cannot lower."""

from __future__ import annotations

import numpy as np
import scipy.signal

from codegen.design import load_design
from codegen.lti import TF
from codegen.qft.synthesis import NOISE_BAND_DECADES, high_frequency_gain_db, noise_band, noise_gain


def test_a_parked_zero_games_the_ratio_but_not_the_noise_band():
    K, p, parked = 2000.0, 50.0, 1e5
    plain = TF((K,), (1.0, p))
    gamed = TF((K / parked, K), (1.0, p))           # K (s / 1e5 + 1) / (s + p): the same |G| below 1e4 rad/s
    band = (1.0, 1000.0)
    assert high_frequency_gain_db(plain) - high_frequency_gain_db(gamed) > 99.9    # 100 dB "lower"
    a, b = noise_gain(plain, band), noise_gain(gamed, band)
    assert abs(a["max_db"] - b["max_db"]) < 20 * np.log10(np.hypot(1.0, 1000.0 / parked)) + 1e-9


def test_the_noise_gain_is_the_band_maximum():
    # zeta = 0.1 at 25 rad/s: the maximum is the resonance inside the band, not an end of it
    G = TF.from_zpk([-3.0, -40.0], [-1.0, -2.5 + 24.875j, -2.5 - 24.875j], 900.0)
    band = (2.0, 400.0)
    got = noise_gain(G, band)
    w = np.geomspace(*band, 200001)                 # independent: scipy on a 1000x finer grid
    _, h = scipy.signal.freqs(G.num, G.den, worN=w)
    mag = 20 * np.log10(np.abs(h))
    assert got["band_rad_s"] == [2.0, 400.0]
    assert abs(got["max_db"] - mag.max()) < 1e-3 and got["max_db"] <= mag.max() + 1e-9
    assert abs(np.log10(got["at_rad_s"] / w[np.argmax(mag)])) < 0.01
    assert 20.0 < got["at_rad_s"] < 30.0 and got["max_db"] > mag[0] + 3.0 and got["max_db"] > mag[-1] + 3.0


def test_the_design_report_gives_it_over_the_stated_band():
    from codegen import api

    design = load_design("builtin:pendulum")
    q = api.design_report(design)["qft"]
    problem = design.qft
    assert q["noise_gain"]["band_rad_s"] == [q["margins"]["crossover_rad_s"],
                                             problem.frequencies[-1] * 10 ** NOISE_BAND_DECADES]
    assert list(noise_band(problem, q["margins"]["crossover_rad_s"])) == q["noise_gain"]["band_rad_s"]
    assert q["noise_gain"] == noise_gain(design.controller, tuple(q["noise_gain"]["band_rad_s"]))


def _example2_spare_zeros(cost: str):
    """Example 2 with three free zeros and three free poles, pinned: zeros to spare. Its tracking spec
    alone: robust stability holds at every frequency, and the designs with a zero parked at the root
    range's ceiling miss |T| <= 1.2 beyond the band (or leave no prefilter that meets tracking), so
    with it the leading-coefficient search finds no design to compare."""
    from pathlib import Path

    from codegen.design import load_design_text

    text = (Path(__file__).parent / "data" / "toolbox_example2.toml").read_text()
    stability = "[qft.specs.stability]\nlimit_db = 1.5836\nband_rad_s = [0.1, 100.0]\n"
    assert stability in text
    text = text.replace(stability, "")
    new = text.replace('zeros = ["real"]\npoles = ["real"]',
                       f'zeros = ["real", "real", "real"]\npoles = ["real", "real", "real"]\ncost = "{cost}"\n'
                       'grow = false')
    assert new != text
    return load_design_text(new.encode(), "<test>").qft


def test_the_noise_band_cost_keeps_spare_zeros_where_they_act(monkeypatch):
    """The leading-coefficient objective parks spare zeros at the root range's ceiling (each divides the
    ratio by its magnitude); the noise-band objective keeps them inside the band and lowers |G| there. The
    default search therefore searches a round that parked a zero again on the noise band: with the rule
    switched off (PARKED_FRACTION above 1) the parked design comes back, with it the noise band's."""
    from codegen.qft import synthesis as synthesis_module
    from codegen.qft import synthesize

    def run(cost):
        q = _example2_spare_zeros(cost)
        r = synthesize(q)
        assert r.meets_all, (cost, r.verdict())
        ceiling = q.root_range(q.synthesis.root_range_rad_s)[1]
        band = noise_band(q, r.check.margins.crossover_rad_s)
        return r, np.abs(r.G.zeros()), ceiling, noise_gain(r.G, band)["max_db"], high_frequency_gain_db(r.G)

    with monkeypatch.context() as m:
        m.setattr(synthesis_module, "PARKED_FRACTION", 2.0)
        gamed, zl, ceiling, noise_l, ratio_l = run("leading_coefficient")
    default, zd, _, noise_d, ratio_d = run("leading_coefficient")
    banded, zn, _, noise_n, ratio_n = run("noise_band")
    assert np.sum(zl > 0.99 * ceiling) >= 1                 # parked
    assert not any(rd["parked_zero_researched"] for rd in gamed.rounds)
    assert np.all(zn < 0.5 * ceiling)                       # where they act
    assert noise_n < noise_l                                # the measure it minimizes is lower
    assert ratio_l < ratio_n                                # while the gamed ratio looks better
    # the default: the parked round was searched again, and no zero is left at the ceiling
    assert default.rounds[0]["parked_zero_researched"]
    assert np.all(zd < synthesis_module.PARKED_FRACTION * ceiling)
    assert noise_d < noise_l


def test_a_bad_cost_is_one_line():
    import pytest

    from codegen.design import load_design_text
    from codegen.errors import DesignError

    from pathlib import Path

    text = (Path(__file__).parent / "data" / "toolbox_example2.toml").read_text().replace(
        'integrator = false', 'integrator = false\ncost = "cheap"')
    with pytest.raises(DesignError) as info:
        load_design_text(text.encode(), "<test>")
    assert info.value.lines() == ["qft.synthesis.cost: got 'cheap', expected one of 'leading_coefficient', "
                                  "'noise_band'"]


def test_a_zero_is_parked_below_a_root_range_configured_beyond_the_noise_band():
    """With the root range's ceiling above the noise band's top (a configured range), a zero between the
    two acts nowhere the band measures and still divides the ratio: it is parked. Found by review: the rule
    compared with the ceiling alone, so a zero at 0.98 of a ceiling 100x the band's top was left there."""
    from codegen.qft.shapes import ShapeModel
    from codegen.qft.synthesis import PARKED_FRACTION, noise_band_top, parks_a_zero

    q = _example2_spare_zeros("leading_coefficient")
    top = noise_band_top(q)
    assert top == q.frequencies[-1] * 10 ** NOISE_BAND_DECADES
    for ceiling in (top, 100.0 * top):
        model = ShapeModel(q.synthesis.structure, (0.01, ceiling))
        x = np.array([np.mean(b) for b in model.bounds()])
        col = 1 if model.searches_gain else 0                   # the searched zeros' log10 |z| follow
        n_zeros = len(model.free_zero_magnitudes(x))
        assert n_zeros == 3
        x[col:col + n_zeros] = np.log10(0.1 * top)              # the other zeros well inside the band
        for magnitude, parked in ((0.5 * top, False), (PARKED_FRACTION * top * 0.999, False),
                                  (PARKED_FRACTION * top, True), (0.98 * ceiling, ceiling > top)):
            x[col] = np.log10(magnitude)
            assert parks_a_zero(q, model, x) is parked, (ceiling, magnitude)
