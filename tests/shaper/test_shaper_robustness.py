"""The payload robustness table: modes against mass, worst-case V per type, recommendation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from codegen.shaper import payload_robustness, shaper
from codegen.shaper.modes import computed_modes


@pytest.fixture(scope="module")
def table(builtin_design, builtin_shaper):
    return payload_robustness(builtin_design, builtin_shaper)


def test_masses_span_the_payload_range(builtin_design, table):
    lo, hi = builtin_design.plant.payload.mass_range_kg
    assert len(table.masses_kg) == builtin_design.shaper.robustness.payload_samples
    assert table.masses_kg[0] == lo and table.masses_kg[-1] == hi


def test_modes_at_each_mass_are_the_closed_loop_modes(builtin_design, table):
    plant = builtin_design.plant
    for i in (0, 17, len(table.masses_kg) - 1):
        params = plant.parameters.with_payload(table.masses_kg[i], scale_inertia=plant.payload.inertia_scales_with_mass)
        direct = computed_modes(params, plant.variant, builtin_design.controller)
        assert np.allclose(table.wn_rad_s[i], [m.wn for m in direct], rtol=1e-12)
        assert np.allclose(table.zeta[i], [m.zeta for m in direct], rtol=1e-12)


def test_tracked_modes_move_smoothly(table):
    step = np.abs(np.diff(np.log(table.wn_rad_s), axis=0))
    assert step.max() < 0.02  # no jump from one mode to another between neighbouring masses


def test_worst_case_matches_a_direct_evaluation(builtin_shaper, table):
    for cand in table.candidates:
        stages = [shaper(cand.types[k], m.wn, m.zeta, builtin_shaper.options)
                  for k, m in enumerate(builtin_shaper.modes)]
        worst = 0.0
        for i in range(len(table.masses_kg)):
            for j in range(table.wn_rad_s.shape[1]):
                v = np.prod([s.residual_vibration(table.wn_rad_s[i, j], table.zeta[i, j]) for s in stages])
                worst = max(worst, v)
        assert cand.worst_vibration == pytest.approx(worst, rel=1e-12)


def test_recommendation_is_the_shortest_under_the_tolerance(table):
    ok = [c for c in table.candidates if c.worst_vibration <= table.tolerance]
    assert ok, "some candidate should meet 5 % over the built-in payload range"
    rec = table.recommendation
    assert rec.candidate.duration_s == min(c.duration_s for c in ok)
    assert rec.candidate.worst_vibration <= table.tolerance
    zvd = next(c for c in table.candidates if c.name == "zvd")
    assert rec.zvd_duration_s == pytest.approx(zvd.duration_s, rel=1e-15)
    d = rec.to_dict()
    assert d["extra_duration_vs_zvd_s"] == pytest.approx(rec.candidate.duration_s - zvd.duration_s, abs=1e-15)


def test_per_mode_recommendation_is_no_longer_than_the_uniform_one(table):
    per = table.recommendation_per_mode.candidate
    assert per.duration_s <= table.recommendation.candidate.duration_s + 1e-12
    assert per.worst_vibration <= table.tolerance


def test_designed_shaper_row(builtin_shaper, table):
    assert table.designed.types == builtin_shaper.types
    zvd = next(c for c in table.candidates if c.name == "zvd")
    assert table.designed.worst_vibration == pytest.approx(zvd.worst_vibration, rel=1e-9)
    # the exact grid barely changes the robustness of the continuous shaper
    assert table.designed_discrete_vibration.max() == pytest.approx(table.designed.worst_vibration, rel=0.05)


def test_zv_is_not_robust_enough(table):
    """ZV has no derivative zero: the payload's mode shift pushes it over 5 %."""
    zv = next(c for c in table.candidates if c.name == "zv")
    assert not zv.meets_tolerance


def test_json_and_plot(table, tmp_path):
    text = json.dumps(table.to_dict(), allow_nan=False)
    data = json.loads(text)
    assert len(data["modes_wn_rad_s"]) == 3 and len(data["modes_wn_rad_s"][0]) == len(table.masses_kg)
    table.plot(tmp_path / "rob.png")
    assert (tmp_path / "rob.png").read_bytes()[:4] == b"\x89PNG"


def test_no_payload_range_no_table(builtin_design, builtin_shaper):
    from dataclasses import replace

    plant = replace(builtin_design.plant, payload=None)
    assert payload_robustness(replace(builtin_design, plant=plant), builtin_shaper) is None


def test_si_candidate_covers_the_payload_band(builtin_design, builtin_shaper):

    from codegen.shaper.robustness import robustness_table

    masses = np.linspace(*builtin_design.plant.payload.mass_range_kg, 9)
    t = robustness_table(builtin_design, builtin_shaper, masses, tolerance=0.05, candidate_types=("zvd", "si"))
    si = next(c for c in t.candidates if c.name == "si")
    assert si.worst_vibration <= 0.05
    assert si.duration_s < next(c for c in t.candidates if c.name == "zvd").duration_s
