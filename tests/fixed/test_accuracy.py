"""What fixed point costs against float64 on the nonlinear plant, and measured peaks against the bounds.

q31 must keep the 3 % settling time and the peak force within 1 % of float64
in every run of the study; q15's cost is computed and reported (the design
report's ``fixed_point.targets.q15.accuracy``), and must leave the loop
settling in every run.
"""

from __future__ import annotations

import pytest

from codegen.fixed.accuracy import run_set
from codegen.fixed.report import fixed_point_section
from codegen.fixed.tables import fixed_tables


@pytest.fixture(scope="module")
def study(design):
    """The design report's accuracy study (computed once per process and shared with the report test)."""
    section = fixed_point_section(design)["targets"]
    return {t: dict(section[t]["accuracy"], measured_peaks={n["name"]: n["measured_peak"] for n in section[t]["nodes"]})
            for t in ("q31", "q15")}


def test_q31_settling_time_and_peak_force_within_one_percent(study, design):
    runs = study["q31"]["runs"]
    assert len(runs) == len(run_set(design)) == 6
    for r in runs:
        st = r["settling_time_s"]
        assert st["float64"] is not None and st["fixed"] is not None, r["run"]
        assert abs(st["fixed"] - st["float64"]) <= 0.01 * st["float64"], r["run"]
        pk = r["max_abs_u"]
        assert abs(pk["fixed"] - pk["float64"]) <= 0.01 * pk["float64"], r["run"]


def test_q15_cost_is_computed_and_the_loop_settles(study):
    s = study["q15"]["summary"]
    for r in study["q15"]["runs"]:
        assert r["settling_time_s"]["fixed"] is not None, r["run"]
        assert r["force_snr_db"] is not None and r["open_loop"]["force_snr_db"] is not None
    # q15 is coarser than q31 in every figure (computed, both from the same runs)
    q = study["q31"]["summary"]
    assert s["open_loop_force_error_max_n"] > q["open_loop_force_error_max_n"]
    assert s["open_loop_force_snr_db_min"] < q["open_loop_force_snr_db_min"]


@pytest.mark.parametrize("target", ["q31", "q15"])
def test_measured_peaks_never_exceed_the_guaranteed_bounds(study, design, target):
    ft = fixed_tables(design, target)
    peaks = study[target]["measured_peaks"]
    for n in ft.nodes:
        assert 0 < peaks[n.name] <= n.bound.total, n.name


def test_error_feedback_is_what_lets_q15_settle(design, study):
    """The design decision in numbers: the same q15 design without error feedback (sections rounded half up)
    stalls in the dead band of its slow poles, and the payload ends up far from where float64 puts it."""
    from codegen.design import load_design_text
    from codegen.fixed.accuracy import compare
    from codegen.reference import FloatReference
    from codegen.reference.fixed_ref import FixedReference
    from firmware_sim.harness import simulate

    from .designs import builtin_text

    plain = load_design_text((builtin_text() + "\n[fixed_point]\nerror_feedback = false\n").encode(), "<no-fb>")
    ft = fixed_tables(plain, "q15")
    name, sc, sh = run_set(design)[0]
    ref = simulate(design, FloatReference(ft.base, "float64"), sc, shaper=sh)
    q = simulate(plain, FixedReference(ft), sc, shaper=sh)
    without = compare(name, ref, q, ft)
    with_fb = [r for r in study["q15"]["runs"] if r["run"] == name][0]
    assert with_fb["settling_time_s"]["fixed"] is not None
    assert abs(without["final_position_error_m"]) > 20 * abs(with_fb["final_position_error_m"])
    assert without["settling_time_s"]["fixed"] is None or \
        without["settling_time_s"]["fixed"] > with_fb["settling_time_s"]["fixed"]
