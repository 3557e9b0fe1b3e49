"""The [shaper] section: defaults, the built-in choice, and one-line errors naming the field."""

from __future__ import annotations

import re

import pytest

from codegen.cli import main
from codegen.design import load_design_text
from codegen.errors import DesignError
from codegen.shaper import design_shaper
from codegen.design.shaper_section import DEFAULT_CANDIDATES


def _with_shaper(builtin_toml: str, body: str) -> bytes:
    """The built-in design with its [shaper] tables replaced by ``body``."""
    head = builtin_toml.split("\n[shaper]", 1)[0]
    return (head + "\n" + body).encode()


def _errors(data: bytes) -> list[str]:
    with pytest.raises(DesignError) as info:
        design_shaper(load_design_text(data, "test.toml"))
    return info.value.lines()


def test_builtin_choice_is_the_papers(builtin_design):
    spec = builtin_design.shaper
    assert spec.mode_source == "computed"
    assert spec.types == ("zvd",) and not spec.types_is_list
    assert spec.period_s == builtin_design.sampling.control_period_s and spec.decimation == 1
    assert spec.grid_method == "exact"
    assert [(m.wn, m.zeta) for m in spec.explicit_modes] == [(2.83, 0.0935), (6.82, 0.215), (17.1, 0.0813)]
    assert spec.robustness.vibration_tolerance == 0.05 and spec.robustness.payload_samples == 50


def test_defaults_of_an_empty_section(builtin_toml):
    d = load_design_text(_with_shaper(builtin_toml, "[shaper]\n"), "t.toml")
    spec = d.shaper
    assert (spec.mode_source, spec.types, spec.grid_method, spec.structure, spec.max_buffer_samples) == \
        ("computed", ("zvd",), "exact", "cascade", 4096)
    assert spec.period_s == 0.001 and spec.decimation == 1
    assert spec.robustness.candidate_types == DEFAULT_CANDIDATES


def test_explicit_paper_modes_and_a_ten_ms_shaper(builtin_toml):
    body = ("[shaper]\nmode_source = \"explicit\"\nexplicit_modes = [{wn_rad_s = 2.83, zeta = 0.0935}, "
            "{wn_rad_s = 6.82, zeta = 0.215}, {wn_rad_s = 17.1, zeta = 0.0813}]\nperiod_s = 0.01\n"
            "structure = \"sparse\"\n")
    d = load_design_text(_with_shaper(builtin_toml, body), "t.toml")
    assert d.shaper.decimation == 10
    sd = design_shaper(d)
    assert [m.source for m in sd.modes] == ["explicit"] * 3
    assert sd.discrete.period_s == 0.01 and sd.discrete.decimation == 10
    assert sd.structure == "sparse"


def test_per_mode_type_list(builtin_toml):
    d = load_design_text(_with_shaper(builtin_toml, '[shaper]\ntype = ["ei", "zvd", "zv"]\n'), "t.toml")
    sd = design_shaper(d)
    assert sd.types == ("ei", "zvd", "zv")
    assert [len(s) for s in sd.stages] == [3, 3, 2]


BAD = [
    ('mode_source = "explicit"\nexplicit_modes = [{wn_rad_s = 3.0, zeta = 1.0}]', "shaper.explicit_modes[0].zeta"),
    ('mode_source = "explicit"\nexplicit_modes = [{wn_rad_s = 3.0, zeta = 1.5}]', "shaper.explicit_modes[0].zeta"),
    ('explicit_modes = [{wn_rad_s = 3.0, zeta = 0.1}, {wn_rad_s = 5.0, zeta = -0.01}]',
     "shaper.explicit_modes[1].zeta"),
    ('explicit_modes = [{wn_rad_s = 0.0, zeta = 0.1}]', "shaper.explicit_modes[0].wn_rad_s"),
    ('explicit_modes = [{wn_rad_s = -2.0, zeta = 0.1}]', "shaper.explicit_modes[0].wn_rad_s"),
    ("period_s = 0.0015", "shaper.period_s"),
    ("period_s = 0.0005", "shaper.period_s"),
    ("period_s = 0.0", "shaper.period_s"),
    ('mode_source = "explicit"', "shaper.explicit_modes"),
    ('type = "zvx"', "shaper.type"),
    ('type = []', "shaper.type"),
    ('mode_source = "explicit"\nexplicit_modes = [{wn_rad_s = 3.0, zeta = 0.1}]\ntype = ["zv", "zvd"]', "shaper.type"),
    ('grid_method = "round"', "shaper.grid_method"),
    ('structure = "dense"', "shaper.structure"),
    ("max_buffer_samples = 0", "shaper.max_buffer_samples"),
    ("colour = 1", "shaper.colour"),
    ("[shaper.options]\nei_vibration_tolerance = 1.2", "shaper.options.ei_vibration_tolerance"),
    ("[shaper.options]\nzvdn_order = 0", "shaper.options.zvdn_order"),
    ("[shaper.options]\nsi_band_width = 2.5", "shaper.options.si_band_width"),
    ("[shaper.robustness]\nvibration_tolerance = 0", "shaper.robustness.vibration_tolerance"),
    ("[shaper.robustness]\ncandidate_types = [\"zv\", \"nope\"]", "shaper.robustness.candidate_types"),
    ("[shaper.robustness]\npayload_samples = 1", "shaper.robustness.payload_samples"),
]


@pytest.mark.parametrize("body,path", BAD)
def test_bad_field_is_one_line_naming_it(builtin_toml, body, path):
    with pytest.raises(DesignError) as info:
        load_design_text(_with_shaper(builtin_toml, "[shaper]\n" + body + "\n"), "t.toml")
    lines = info.value.lines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(path + ": ")
    assert "\n" not in lines[0]


def test_period_error_gives_the_ratio(builtin_toml):
    with pytest.raises(DesignError, match=r"shaper.period_s: got 0.0015, expected a whole multiple of "
                                          r"sampling.control_period_s = 0.001 s \(period_s / control_period_s = 1.5\)"):
        load_design_text(_with_shaper(builtin_toml, "[shaper]\nperiod_s = 0.0015\n"), "t.toml")


def test_period_multiple_within_relative_tolerance(builtin_toml):
    d = load_design_text(_with_shaper(builtin_toml, "[shaper]\nperiod_s = 0.007000000000001\n"), "t.toml")
    assert d.shaper.decimation == 7


def test_buffer_too_small_is_reported_after_design(builtin_toml, builtin_shaper):
    need = builtin_shaper.buffer_samples("cascade")
    lines = _errors(_with_shaper(builtin_toml, f"[shaper]\nmax_buffer_samples = {need - 1}\n"))
    assert len(lines) == 1
    assert lines[0].startswith(f"shaper.max_buffer_samples: got {need - 1}, expected at least {need} samples")
    # exactly enough passes
    design_shaper(load_design_text(_with_shaper(builtin_toml, f"[shaper]\nmax_buffer_samples = {need}\n"), "t"))


def test_buffer_limit_counts_the_chosen_structure(builtin_toml, builtin_shaper):
    sparse_need = builtin_shaper.buffer_samples("sparse")
    assert sparse_need < builtin_shaper.buffer_samples("cascade")
    design_shaper(load_design_text(
        _with_shaper(builtin_toml, f"[shaper]\nstructure = \"sparse\"\nmax_buffer_samples = {sparse_need}\n"), "t"))


def test_type_list_length_against_computed_modes(builtin_toml):
    lines = _errors(_with_shaper(builtin_toml, '[shaper]\ntype = ["zvd", "zvd"]\n'))
    assert lines == ["shaper.type: got ['zvd', 'zvd'], expected one type, or a list of 3 types (one per computed mode)"]


def test_cli_exits_2_with_one_line(builtin_toml, tmp_path, capsys):
    path = tmp_path / "small_buffer.toml"
    path.write_bytes(_with_shaper(builtin_toml, "[shaper]\nmax_buffer_samples = 100\n"))
    assert main(["design", "--design", str(path), "--json"]) == 2
    err = capsys.readouterr()
    assert err.out == ""
    lines = err.err.strip().splitlines()
    assert len(lines) == 1 and re.match(r"codegen design: shaper\.max_buffer_samples: got 100, expected at least",
                                        lines[0])
