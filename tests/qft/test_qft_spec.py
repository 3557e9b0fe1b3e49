"""The [qft] table: what the built-in files hold, and one-line errors naming the field."""

import pytest

from codegen.design import load_design_text
from codegen.errors import DesignError
from codegen.lti import TF
from codegen.models.design_model import lumped_mass_plant

BASE = """
[design]
name = "qft_t"

[qft]
frequencies_rad_s = {freqs}
{qft_extra}

[qft.plant]
num = {num}
den = {den}

[qft.plant.parameters]
k = {{ nominal = 2.0, min = {kmin}, max = {kmax} }}
a = {{ min = 1.0, max = 3.0, unit = "rad/s" }}

[qft.specs.output_disturbance]
limit_db = 6.0
{band}

{extra}
"""


def doc(freqs="[0.1, 1.0, 10.0]", num='["k"]', den='[1, "a", 0]', kmin="1.0", kmax="3.0", band="", extra="",
        qft_extra=""):
    return BASE.format(freqs=freqs, num=num, den=den, kmin=kmin, kmax=kmax, band=band, extra=extra,
                       qft_extra=qft_extra).encode()


def error_line(text: bytes) -> str:
    with pytest.raises(DesignError) as info:
        load_design_text(text, "<test>")
    lines = info.value.lines()
    assert len(lines) == 1, lines
    return lines[0]


def test_minimal_qft_only_file_parses():
    d = load_design_text(doc(), "<test>")
    q = d.qft
    assert d.plant is None and d.controller is None
    assert q.spec_names == ["output_disturbance"]
    # Band defaults to the whole frequency list; nominal of "a" defaults to the midpoint.
    assert q.spec("output_disturbance").band_rad_s == (0.1, 10.0)
    assert [p.nominal for p in q.plant.parameters] == [2.0, 2.0]
    assert q.sensor == TF.gain(1.0)


def test_pendulum_qft_section_uses_the_lumped_mass_plant(pendulum):
    q = pendulum.qft
    expected = lumped_mass_plant(pendulum.plant.parameters, pendulum.plant.design_model_uncertainty)
    assert q.plant == expected
    assert q.spec_names == ["input_disturbance", "output_disturbance", "tracking"]
    assert q.spec("input_disturbance").limit.db == -15.0
    assert q.spec("output_disturbance").limit.db == 4.0
    tr = q.spec("tracking")
    assert tr.lower == TF((24.75,), (1.0, 10.0, 25.0)) and tr.upper == TF((101.0,), (1.0, 14.0, 100.0))
    assert tr.band_rad_s[0] == q.frequencies[0] and tr.band_rad_s[1] < q.frequencies[-1]
    assert len(q.frequencies) == 30 and len(q.plant_grid()) == 25
    assert (q.frequencies[0], q.frequencies[-1]) == (0.1, 100.0)


def test_example_is_qft_only(example):
    assert example.plant is None and example.qft is not None
    assert set(example.qft.spec_names) == {"stability", "output_disturbance", "control_effort", "tracking"}
    assert example.qft.spec("output_disturbance").limit.weight is not None


def test_parameter_range_min_above_max():
    line = error_line(doc(kmin="3.0", kmax="1.0"))
    assert line.startswith("qft.plant.parameters.k:") and "min <= max" in line


def test_non_proper_plant():
    line = error_line(doc(num='["k", 1, 0, 0]', den='[1, "a", 0]'))
    assert line.startswith("qft.plant:") and "proper" in line


def test_leading_zero_numerator_terms_are_not_improper():
    d = load_design_text(doc(num='[0, 0, "k"]', den='[1, "a", 0]'), "<test>")
    assert d.qft.plant.num == ("k",)


def test_empty_frequency_list():
    line = error_line(doc(freqs="[]"))
    assert line.startswith("qft.frequencies_rad_s:") and "at least 1" in line


def test_band_outside_the_frequency_list():
    line = error_line(doc(band="band_rad_s = [0.01, 1.0]"))
    assert line.startswith("qft.specs.output_disturbance.band_rad_s:") and "within the design frequencies" in line


def test_band_between_design_frequencies_holds_none_of_them():
    line = error_line(doc(band="band_rad_s = [2.0, 3.0]"))
    assert line.startswith("qft.specs.output_disturbance.band_rad_s:")


def test_structure_with_no_free_parameter():
    line = error_line(doc(extra="[qft.synthesis]\ngain = 10.0\nzeros = [-1.0]\npoles = [-5.0, -20.0]\n"))
    assert line.startswith("qft.synthesis:") and "free parameter" in line


def test_improper_structure():
    line = error_line(doc(extra='[qft.synthesis]\nzeros = ["real", "real"]\npoles = ["real"]\n'))
    assert line.startswith("qft.synthesis.zeros:")


def test_fixed_pole_in_right_half_plane():
    line = error_line(doc(extra='[qft.prefilter]\npoles = ["real", 2.0]\n'))
    assert line.startswith("qft.prefilter.poles[1]:")


def test_unknown_spec_is_an_unknown_key():
    line = error_line(doc(extra="[qft.specs.trackng]\nlimit_db = 1.0\n"))
    assert line.startswith("qft.specs.trackng:") and "unknown key" in line


def test_tracking_upper_below_lower():
    extra = ("[qft.specs.tracking]\nlower = { num = [2.0], den = [1.0, 1.0] }\n"
             "upper = { num = [1.0], den = [1.0, 1.0] }\n")
    line = error_line(doc(extra=extra))
    assert line.startswith("qft.specs.tracking.upper:")


def test_unknown_parameter_name_in_expression():
    line = error_line(doc(num='["k * b"]'))
    assert line.startswith("qft.plant.num[0]:") and "b" in line


def test_limit_and_weight_together():
    extra = "[qft.specs.stability]\nlimit_db = 2.0\nweight = { num = [1.0], den = [1.0] }\n"
    line = error_line(doc(extra=extra))
    assert line.startswith("qft.specs.stability:")


def test_missing_plant_without_pendulum():
    text = b'[design]\nname = "x"\n[qft]\nfrequencies_rad_s = [1.0]\n[qft.specs.stability]\nlimit_db = 2.0\n'
    line = error_line(text)
    assert line.startswith("qft.plant:") and "missing" in line


def test_structures_and_options_are_read():
    extra = ('[qft.synthesis]\nzeros = ["complex", -3.0]\npoles = ["real", [-2.0, 5.0]]\nintegrator = true\n'
             'margin_db = 0.1\nroot_range_rad_s = [0.5, 500.0]\n[qft.check]\npoints_per_decade = 50\n'
             'template_points = 4\n')
    q = load_design_text(doc(extra=extra, qft_extra="template_points = 3\nphase_step_deg = 2.0"), "<t>").qft
    s = q.synthesis.structure
    assert s.zeros == ("complex", complex(-3.0, 0.0)) and s.poles == ("real", complex(-2.0, 5.0))
    assert s.integrator and s.free_parameters == 1 + 2 + 1
    assert s.relative_degree == (1 + 2 + 1) - (2 + 1)
    assert q.synthesis.margin_db == 0.1 and q.synthesis.root_range_rad_s == (0.5, 500.0)
    assert q.check.points_per_decade == 50 and len(q.check_grid()) == 16 and len(q.plant_grid()) == 9
    assert len(q.phases_deg()) == 181


def test_misspelt_key_in_a_parameter_table():
    text = doc().replace(b"a = { min = 1.0", b"a = { mim = 0.5, min = 1.0")
    line = error_line(text)
    assert line.startswith("qft.plant.parameters.a.mim:") and "unknown key" in line


# ------------------------------------------- the box: proved, not sampled
def test_leading_coefficient_sign_change_between_grid_points_is_refused():
    # Positive at a = 1, 2, 3 (the 3-point grid and the nominal point) but negative on (1.2, 1.4).
    line = error_line(doc(den='["(a - 1.2)*(a - 1.4)", 1, 0]'))
    assert line.startswith("qft.plant.den[0]: got '(a - 1.2)*(a - 1.4)', expected a leading denominator "
                           "coefficient that keeps its sign over the parameter box"), line
    value = float(line.split(" but ")[1].split(" at ")[0])
    where = float(line.split("a = ")[1].rstrip(")"))
    assert value < 0 and 1.2 < where < 1.4


def test_leading_coefficient_vanishing_inside_the_box_is_refused():
    line = error_line(doc(den='["(a - 2)**2", 1, 0]'))
    assert line.startswith("qft.plant.den[0]:") and "vanishes at a = 2" in line


def test_leading_coefficient_sign_unprovable_is_refused_naming_the_sub_box():
    # (a - 1.5)**2 >= 0 touches zero at a = 1.5, which bisection of [1, 3] samples exactly: vanishes.
    line = error_line(doc(den='["(a - 1.5)**2 + 0*k", 1, 0]'))
    assert line.startswith("qft.plant.den[0]:") and "vanishes at" in line
    # touching zero at a point bisection never samples: refused as not provable, with the sub-box
    line = error_line(doc(den='["(a - 1.3)**2", 1, 0]'))
    assert line.startswith("qft.plant.den[0]:") and ("could not prove its sign on a in [" in line
                                                     or "vanishes at a = 1.3" in line), line


@pytest.mark.parametrize("den0", ["1 + a**2", "k*a", "a - 0.5", "-a", "exp(-a)", "sqrt(a) + sin(k)"])
def test_sign_definite_leading_coefficients_are_accepted(den0):
    d = load_design_text(doc(den=f'["{den0}", "a", 0]'), "<test>")
    assert d.qft.plant.den[0] == den0


@pytest.mark.parametrize("num0,where", [("k/(a - 1.5)", "a = 1.5"), ("log(a - 2)", "a = 2"),
                                        ("sqrt(2 - a)", "a = 3"), ("k/(a - a)", "a = 2"), ("log(0*k)", "k = 2"),
                                        ("((k*7**64)**64)**64", "k = 2")])
def test_coefficient_not_finite_somewhere_in_the_box_is_refused(num0, where):
    line = error_line(doc(num=f'["{num0}"]'))
    assert line.startswith(f"qft.plant.num[0]: got '{num0}', expected a coefficient that is finite over the "
                           "parameter box (not finite at"), line
    assert where in line


def test_numerator_term_zero_only_at_grid_points_is_kept():
    # (k - 1)(k - 2)(k - 3) is zero at every grid point of k in [1, 3] but not identically zero.
    d = load_design_text(doc(num='["(k - 1)*(k - 2)*(k - 3)", "k"]'), "<test>")
    assert d.qft.plant.num == ("(k - 1)*(k - 2)*(k - 3)", "k")


@pytest.mark.parametrize("payload,words", [("(lambda: 1)()", "lambda"), ("k.__class__", "attribute access"),
                                           ("9**9**9**9", "too large")])
def test_hostile_expression_is_one_line_naming_the_field(payload, words):
    line = error_line(doc(num=f'["{payload}"]'))
    assert line.startswith(f"qft.plant.num[0]: got '{payload}', expected an expression of the parameters "
                           "['a', 'k'] (") and words in line


@pytest.mark.parametrize("name", ["lambda", "True", "sqrt", "None"])
def test_a_parameter_name_no_expression_can_use_is_refused(name):
    from importlib import resources

    text = (resources.files("codegen.design") / "builtin" / "qft_example.toml").read_text()
    text = text.replace("Te = { nominal = 0.02",
                        f"{name} = {{ nominal = 0.02, min = 0.01, max = 0.03 }}\nTe = {{ nominal = 0.02", 1)
    with pytest.raises(DesignError) as info:
        load_design_text(text.encode(), "x.toml")
    assert info.value.lines()[0].startswith(f"qft.plant.parameters.{name}: got '{name}', expected a parameter name "
                                            f"matching"), info.value.lines()
    assert "not a Python keyword" in info.value.lines()[0]


def _qft_example() -> str:
    from importlib import resources

    return (resources.files("codegen.design") / "builtin" / "qft_example.toml").read_text()


@pytest.mark.parametrize("old,new,field", [
    # A marginal tracking model: a pole on the imaginary axis at a design frequency (5 rad/s).
    ("upper = { num = [26.25], den = [1.0, 7.0, 25.0] }", "upper = { num = [26.25], den = [1.0, 0.0, 25.0] }",
     "qft.specs.tracking.upper"),
    # A tracking bound of -6000 dB: the ratio of the bounds overflowed.
    ("lower = { num = [3.8], den = [1.0, 4.0, 4.0] }", "lower = { num = [1e-300], den = [1.0, 4.0, 4.0] }",
     "qft.specs.tracking.lower"),
    # A weight with a pole on a design frequency: |W| infinite there.
    ("weight = { num = [2.0, 0.0], den = [1.0, 4.0] }", "weight = { num = [2.0, 0.0], den = [1.0, 0.0, 4.0] }",
     "qft.specs.output_disturbance.weight"),
])
def test_spec_transfer_functions_are_finite_and_stable(old, new, field):
    text = _qft_example()
    assert old in text
    with pytest.raises(DesignError) as info:
        load_design_text(text.replace(old, new).encode(), "x.toml")
    lines = info.value.lines()
    assert len(lines) == 1 and lines[0].startswith(field), lines


def test_a_plant_polynomial_beyond_the_order_limit_is_refused():
    text = _qft_example().replace('den = ["Tm*Te", "Tm + Te", 1]', "den = [" + ", ".join(["1"] * 100001) + "]")
    with pytest.raises(DesignError) as info:
        load_design_text(text.encode(), "x.toml")
    lines = info.value.lines()
    assert len(lines) == 1 and lines[0].startswith("qft.plant.den: got") and "1 to 21 coefficients" in lines[0]
