"""The points a study draws: the report's Monte Carlo points by default, each distribution inside its range."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.design import builtin_design_names, load_design
from codegen.errors import DesignError
from codegen.report.montecarlo import sample_parameters
from codegen.studies.sampling import parse_distribution, plan_points
from codegen.uncertain import Parameter

PLANT_DESIGNS = [n for n in builtin_design_names() if load_design(f"builtin:{n}").plant_model is not None]
AXIS = Parameter("m", 2.0, 1.0, 3.0, "kg")


def test_every_shipped_plant_design_is_studied():
    assert {"pendulum", "pendulum_qft", "gantry_crane", "flexible_joint", "dc_motor_speed"} <= set(PLANT_DESIGNS)


@pytest.mark.parametrize("name", PLANT_DESIGNS)
def test_default_points_are_the_monte_carlo_points(name):
    """Uniform over every declared range, drawn in axis order: the report's points for the same seed."""
    d = load_design(f"builtin:{name}")
    model = d.plant_model
    plan = plan_points(model.study_axes(), None, 37, 11)
    params, _ = sample_parameters(d, 37, 11)
    assert plan.runs == 37
    for i in (0, 17, 36):
        assert model.study_point(plan.point(i)) == params[i]
    for j, a in enumerate(plan.axes):
        assert a.min <= plan.values[:, j].min() and plan.values[:, j].max() <= a.max


def test_a_pendulum_without_a_payload_range_is_the_monte_carlo_too():
    """A fixed payload draws nothing in the report's sampling either: the runs are the report's samples."""
    from dataclasses import replace

    d = load_design("builtin:pendulum")
    d = replace(d, plant=replace(d.plant, payload=None))
    model = d.plant_model if d.plant_model.payload_range_kg is None else None
    if model is None:       # the model is derived from the PlantSpec
        from codegen.models.kinds import Pendulum2Plant

        model = Pendulum2Plant.from_spec(d.plant)
    assert model.payload_range_kg is None
    plan = plan_points(model.study_axes(), None, 9, 4)
    params, samples = sample_parameters(d, 9, 4)
    assert [model.study_point(plan.point(i)) for i in range(9)] == params
    assert np.array_equal(samples["k_M"], plan.values[:, 1])


def test_uniform_subrange_and_value():
    plan = plan_points((AXIS, Parameter("k", 1.0, 0.5, 1.5, "-")), {"m": "uniform(1.5, 2.5)", "k": "1.25"}, 500, 0)
    m, k = plan.values[:, 0], plan.values[:, 1]
    assert 1.5 <= m.min() < 1.6 and 2.4 < m.max() <= 2.5
    assert np.all(k == 1.25)


def test_normal_is_truncated_to_the_range():
    plan = plan_points((AXIS,), {"m": "normal(2.9, 0.5)"}, 20000, 3)
    v = plan.values[:, 0]
    assert v.min() >= 1.0 and v.max() <= 3.0
    assert abs(np.median(v) - 2.9) > 0.05          # the mass beyond 3 kg is cut, not piled at the bound
    assert np.count_nonzero(v == 3.0) <= 1
    # The truncated normal's median, computed: the point where half the mass inside [1, 3] lies below.
    from scipy.stats import truncnorm

    a, b = (1.0 - 2.9) / 0.5, (3.0 - 2.9) / 0.5
    assert abs(np.median(v) - truncnorm.median(a, b, loc=2.9, scale=0.5)) < 0.01


def test_grid_axes_form_a_full_factorial_with_samples_at_each_point():
    axes = (AXIS, Parameter("k", 1.0, 0.5, 1.5, "-"), Parameter("c", 0.0, -1.0, 1.0, "N s/m"))
    plan = plan_points(axes, {"m": "grid(3)", "c": "grid(2)"}, 4, 0)
    assert plan.runs == 4 * 3 * 2
    pairs = {(float(r[0]), float(r[2])) for r in plan.values}
    assert pairs == {(m, c) for m in (1.0, 2.0, 3.0) for c in (-1.0, 1.0)}
    # Each grid point holds its 4 random draws of k, consecutive runs.
    for g in range(6):
        block = plan.values[4 * g:4 * g + 4]
        assert len({(float(r[0]), float(r[2])) for r in block}) == 1
    assert len(set(plan.values[:, 1])) == plan.runs


@pytest.mark.parametrize("text,expected", [
    ("uniform(0.5, 2)", "inside m's declared range [1, 3] kg"),
    ("uniform(2, 2)", "a < b"),
    ("normal(4, 1)", "the mean inside"),
    ("normal(2, 0)", "0 < std <= 200"),
    ("normal(2, 1e13)", "0 < std <= 200 (100 x the range"),
    ("normal(2, nan)", "uniform, uniform(a, b)"),
    ("grid(1)", "2 <= k <= 1000"),
    ("grid(5000)", "2 <= k <= 1000"),
    ("grid(99999999)", "2 <= k <= 1000"),
    ("7", "a value inside"),
    ("__import__('os')", "uniform, uniform(a, b), normal(mean, std), grid(k) or a number"),
    ("uniform(1, 2) + 1", "uniform, uniform(a, b)"),
])
def test_bad_distributions_are_one_problem_naming_the_field(text, expected):
    with pytest.raises(DesignError) as e:
        parse_distribution(text, AXIS)
    (p,) = e.value.problems
    assert p.path == "params" and p.value == f"m={text}" and expected in p.expected and p.argument


def test_a_fixed_axis_is_refused_a_distribution():
    with pytest.raises(DesignError, match="fixed in the design"):
        parse_distribution("uniform", Parameter("g", 9.81, 9.81, 9.81, "m/s^2"))


def test_unknown_names_samples_and_seed_are_all_reported():
    with pytest.raises(DesignError) as e:
        plan_points((AXIS,), {"zz": "uniform", "m": "grid(1)"}, 0, -1)
    assert [p.path for p in e.value.problems] == ["params", "samples", "seed", "params"]


def test_too_many_runs_is_refused_before_drawing():
    with pytest.raises(DesignError, match="at most 10,000,000 runs"):
        plan_points((AXIS, Parameter("k", 1.0, 0.5, 1.5, "-")), {"m": "grid(1000)", "k": "grid(1000)"}, 11, 0)
