"""design_shaper, the report section, `codegen design --json`, and the plots."""

from __future__ import annotations

import json
import math

import pytest

from codegen.cli import main
from codegen.shaper import design_from_modes, shaper_section

REQUIRED = ("modes", "types", "amplitudes", "times", "duration_s", "discrete", "residual_vibration",
            "payload_robustness")


def test_design_equals_the_pure_function(builtin_shaper):
    sd = builtin_shaper
    again = design_from_modes(sd.modes, sd.types, sd.options, control_period_s=sd.control_period_s,
                              decimation=sd.decimation, grid_method=sd.grid_method, structure=sd.structure)
    assert again == sd


def test_residual_vibration_rows(builtin_shaper):
    rows = builtin_shaper.residual_vibration()
    assert len(rows) == 3
    for row, m in zip(rows, builtin_shaper.modes):
        assert (row["wn"], row["zeta"], row["source"]) == (m.wn, m.zeta, "computed")
        assert row["continuous"] < 1e-15 and row["discrete"] < 1e-9 and row["discrete_cascade"] < 1e-9


def test_discretization_table_reports_every_method(builtin_shaper):
    rows = builtin_shaper.discretization_table([0.001, 0.01])
    assert [(r["period_s"], r["method"]) for r in rows] == [
        (0.001, "nearest"), (0.001, "linear"), (0.001, "exact"), (0.01, "nearest"), (0.01, "linear"), (0.01, "exact")]
    for r in rows:
        assert r["taps_sparse"] >= 1 and r["taps_cascade"] >= 1 and len(r["residual_vibration"]) == 3
        if r["method"] == "exact":
            assert max(v["discrete"] for v in r["residual_vibration"]) < 1e-9
    nearest = [r for r in rows if r["method"] == "nearest"]
    assert all(r["taps_sparse"] <= 27 and r["taps_cascade"] == 9 for r in nearest)


def test_section_is_strict_json_with_the_interface_keys(builtin_design, builtin_shaper):
    section = shaper_section(builtin_design, builtin_shaper)
    data = json.loads(json.dumps(section, allow_nan=False))
    for key in REQUIRED:
        assert key in data
    assert data["modes"][0].keys() == {"wn", "zeta", "source"}
    assert data["discrete"].keys() == {"period_s", "taps"}
    assert data["discrete"]["taps"][0].keys() == {"delay_samples", "amplitude"}
    assert data["impulse_count"] == 27
    assert math.isclose(sum(data["amplitudes"]), 1.0, abs_tol=1e-14)
    assert data["payload_robustness"]["recommendation"]["type"] in data["payload_robustness"]["recommendation"]["types"]


def test_cli_design_json_has_the_shaper(capsys):
    assert main(["design", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["shaper"]["types"] == ["zvd", "zvd", "zvd"]
    cl = data["closed_loop_modes"]
    assert [(m["wn"], m["zeta"]) for m in data["shaper"]["modes"]] == [(m["wn"], m["zeta"]) for m in cl]


def test_cli_design_text_mentions_the_shaper(capsys):
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    assert "shaper: zvd + zvd + zvd, 27 impulses" in out and "recommended" in out


def test_plots(builtin_shaper, tmp_path):
    builtin_shaper.plot(tmp_path / "impulses.png")
    builtin_shaper.frequency_sensitivity().plot(tmp_path / "sens.png")
    for name in ("impulses.png", "sens.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10000


def test_design_mismatched_types_raise():
    from codegen.shaper import ShaperMode

    with pytest.raises(ValueError):
        design_from_modes([ShaperMode(3.0, 0.1)], ["zv", "zv"], control_period_s=0.001)


def test_filter_form_follows_the_structure(builtin_shaper):
    from dataclasses import replace

    import numpy as np

    assert builtin_shaper.structure == "cascade" and builtin_shaper.filter_form == builtin_shaper.discrete_stages
    sparse = replace(builtin_shaper, structure="sparse")
    assert sparse.filter_form == builtin_shaper.discrete
    r = np.concatenate([np.zeros(10), np.full(3000, 0.3)])
    s = builtin_shaper.streaming()
    s.reset(0.0)
    y = np.array([s.step(v) for v in r])
    assert np.allclose(y, builtin_shaper.shape(r), atol=1e-12)
    assert np.allclose(builtin_shaper.shape(r), sparse.shape(r), atol=1e-12)
    assert y[-1] == pytest.approx(0.3, abs=1e-12)


def test_computed_modes_need_plant_and_controller(builtin_design):
    from dataclasses import replace

    from codegen.errors import DesignError
    from codegen.shaper import design_shaper

    with pytest.raises(DesignError, match=r"^shaper\.mode_source: got 'computed', expected 'explicit'"):
        design_shaper(replace(builtin_design, controller=None))


def _coarse_grid_designs(text: str) -> dict[str, str]:
    """Designs whose exact grid has no positive taps, on the method the grid_method error advises."""
    import re

    def sub(t, old, new):
        assert old in t, old
        return t.replace(old, new, 1)

    nearest = 'grid_method = "nearest"'
    coarse = sub(sub(text, "period_s = 0.001                  # s, shaper", "period_s = 0.5  # s, shaper"),
                 'grid_method = "exact"', nearest)
    explicit = re.sub(r"explicit_modes = \[.*?\n\]", "explicit_modes = [{ wn_rad_s = 6283.0, zeta = 0.0 }]",
                      sub(text, 'mode_source = "computed"', 'mode_source = "explicit"'), count=1, flags=re.S)
    assert "6283.0" in explicit
    return {"coarse-period": coarse, "fast-mode": sub(explicit, 'grid_method = "exact"', nearest)}


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) for c in ("coarse-period", "fast-mode")])
def test_design_text_and_json_mark_an_unrealizable_exact_grid(builtin_toml, tmp_path, capsys, case):
    # The grid_method refusal advises 'nearest'/'linear'; the comparison table of every method used to
    # raise GridError from the exact method after that advice was taken.
    f = tmp_path / "coarse.toml"
    f.write_text(_coarse_grid_designs(builtin_toml)[case])
    assert main(["design", "--design", str(f)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    exact = [ln for ln in captured.out.splitlines() if ln.startswith("  grid exact")]
    assert len(exact) == 1 and "not realizable: no positive tap amplitudes" in exact[0], captured.out
    assert main(["design", "--json", "--design", str(f)]) == 0
    rows = json.loads(capsys.readouterr().out)["shaper"]["discretization"]
    assert [r["method"] for r in rows] == ["nearest", "linear", "exact"]
    assert rows[2].keys() == {"period_s", "method", "error"} and "no positive tap" in rows[2]["error"]
    assert all("error" not in r and r["taps_sparse"] >= 1 for r in rows[:2])
