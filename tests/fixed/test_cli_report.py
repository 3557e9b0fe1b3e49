"""The command line and the design report for the fixed-point targets."""

from __future__ import annotations

import json

import pytest

from codegen.cli import main
from codegen.review.fixed_point import fixed_point_section, format_fixed_text
from codegen.tables.fixed import fixed_tables


@pytest.mark.parametrize("controller", ["reference", "c"])
def test_simulate_runs_the_fixed_point_controller(controller, capsys):
    assert main(["simulate", "--controller", controller, "--target", "q31", "--duration", "12", "--shaper", "on",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["target"] == "q31" and out["controller"] == controller and out["settling_time_s"] is not None


def test_simulate_c_and_reference_agree(capsys):
    results = []
    for controller in ("reference", "c"):
        assert main(["simulate", "--controller", controller, "--target", "q15", "--duration", "6", "--json"]) == 0
        results.append(json.loads(capsys.readouterr().out))
    assert results[0]["max_abs_u"] == results[1]["max_abs_u"]
    assert results[0]["rms_payload_accel"] == results[1]["rms_payload_accel"]


def test_verify_command_reports_zero_mismatches(capsys):
    assert main(["verify", "--target", "q15", "--duration", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mismatches"] == 0 and out["steps_compared"] == 10 * 3000


def test_design_report_fixed_point_section(design):
    section = fixed_point_section(design)
    assert set(section) == {"spec", "targets"} and set(section["targets"]) == {"q31", "q15"}
    for target, t in section["targets"].items():
        ft = fixed_tables(design, target)
        assert [n["name"] for n in t["nodes"]] == [n.name for n in ft.nodes]
        for row, node in zip(t["nodes"], ft.nodes):
            assert row["format"]["name"] == node.fmt.name
            assert row["measured_peak"] <= row["guaranteed_bound"]
        assert t["stability"]["sections_stable"] and t["stability"]["loop_stable"]
        assert t["resolution"]["position_m"] == ft.error_fmt.lsb
        assert len(t["accuracy"]["runs"]) == 6
    json.dumps(section, allow_nan=False)
    text = "\n".join(format_fixed_text(section))
    assert "q15:" in text and "Q7.8" in text
