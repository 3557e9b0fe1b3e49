"""The design file's limits: every value the parser and the schema can meet is one line, and the
schema's extremes run within the stated budget (README, "Design-file limits").

Each bad value below used to end in a traceback (OverflowError, ValueError, RecursionError,
LinAlgError, MemoryError) or a hang; the extremes run ``codegen`` in a subprocess under a 2 GiB
address-space limit and a timeout.
"""

from __future__ import annotations

import math
import os
import re
import resource
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

from codegen.design import load_design_text
from codegen.design.physics import MAX_SIMULATION_STEPS
from codegen.errors import DesignError
from codegen.design import qft_section as qspec

LINE = re.compile(r"^(?P<path>[^:]+): (got .+|missing), expected .+$")
MEMORY_CAP = 2 << 30          # bytes: the budget of README "Design-file limits"
TIME_CAP_S = 60


def _text(name: str) -> str:
    return (resources.files("codegen.design") / "builtin" / f"{name}.toml").read_text()


def _sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def _problems(text: str) -> list[str]:
    """The problem lines of a design text; [] when it loads."""
    try:
        load_design_text(text.encode(), "case.toml")
    except DesignError as exc:
        lines = exc.lines()
        assert all(LINE.match(ln) for ln in lines), lines
        return lines
    return []


def _one_problem(text: str, path: str) -> str:
    lines = _problems(text)
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{path}: "), lines[0]
    return lines[0]


# ---------------------------------------------------------------- the loader
HUGE = "1" + "0" * 400          # an integer beyond the float range (1e400)


@pytest.mark.parametrize("base,old,new,path", [
    ("pendulum", "m  = 0.1", f"m  = {HUGE}", "plant.parameters.m"),
    ("pendulum", "control_period_s = 0.001", f"control_period_s = {HUGE}", "sampling.control_period_s"),
    ("pendulum", "gain = 1955.8085", f"gain = {HUGE}", "controller.gain"),
    ("pendulum", "zeros = [-1.616]", f"zeros = [-{HUGE}]", "controller.zeros[0]"),
    ("pendulum", "frequencies_rad_s = [0.1,", f"frequencies_rad_s = [{HUGE},", "qft.frequencies_rad_s"),
    ("qft_example", "max = 12.0", f"max = {HUGE}", "qft.plant.parameters.K.max"),
    ("qft_example", 'num = ["K"]', f"num = [{HUGE}]", "qft.plant.num[0]"),
    ("qft_example", "den = [1.0, 4.0] }", f"den = [1.0, {HUGE}] }}", "qft.specs.output_disturbance.weight.den"),
], ids=["param", "period", "gain", "root", "list", "qft-param", "qft-coefficient", "weight"])
def test_an_integer_beyond_float_range_is_one_line(base, old, new, path):
    _one_problem(_sub(_text(base), old, new), path)


def test_an_integer_of_more_than_4300_digits_is_one_line():
    line = _one_problem(_sub(_text("pendulum"), "m  = 0.1", "m  = 1" + "0" * 4400), "case.toml")
    assert "4300 digits" in line


def test_nesting_1000_deep_is_one_line():
    deep = "[" * 1000 + "]" * 1000
    line = _one_problem(_sub(_text("pendulum"), "[plant]\n", f"[plant]\nx = {deep}\n"), "case.toml")
    assert "nested" in line


def test_nesting_that_tomllib_accepts_is_an_unknown_key():
    deep = "[" * 300 + "]" * 300
    _one_problem(_sub(_text("pendulum"), "[plant]\n", f"[plant]\nx = {deep}\n"), "plant.x")


# ------------------------------------------- accepted once, then crashed or hung
@pytest.mark.parametrize("base,old,new,path", [
    ("pendulum", "l2 = 0.7", "l2 = 1e300", "plant.parameters.l2"),
    ("pendulum", "mp = 0.2", "mp = 1e30", "plant.parameters.mp"),
    ("pendulum", "mp = 0.2", "mp = 1e-308", "plant.parameters.mp"),
    ("pendulum", "square_period_s = 40.0", "square_period_s = 1e-308", "simulation.square_period_s"),
    ("pendulum", "phase_step_deg = 1.0", "phase_step_deg = 1e-308", "qft.phase_step_deg"),
    ("pendulum", "phase_step_deg = 1.0", "phase_step_deg = 1e-4", "qft.phase_step_deg"),
    ("pendulum", "template_points = 5 ", "template_points = 50 ", "qft.template_points"),
    ("qft_example", "template_points = 3 ", "template_points = 50 ", "qft.template_points"),
    ("qft_example", "max = 12.0", "max = 1e308", "qft.plant.parameters.K.max"),
    ("pendulum", "gain = 6.0688", "gain = 1e300", "prefilter"),
    ("pendulum", "control_period_s = 0.001", "control_period_s = 1e-9", "sampling.control_period_s"),
    ("pendulum", "duration_s = 30.0", "duration_s = 1e5", "simulation.duration_s"),
])
def test_values_that_crashed_the_engines_are_refused_up_front(base, old, new, path):
    _one_problem(_sub(_text(base), old, new), path)


def test_100000_frequencies_are_one_line():
    freqs = ", ".join(repr(0.1 * 1.0001 ** i) for i in range(100_000))
    text = _sub(_text("qft_example"), "frequencies_rad_s = [0.1, 0.2,", f"frequencies_rad_s = [{freqs}, 1e9, 0.2,")
    _one_problem(text, "qft.frequencies_rad_s")


# ------------------------------------------------------------ the QFT budget
def _qft_counts(design) -> tuple[int, int, int, int]:
    """(rows x frequencies, rows x frequencies x phases, check plants, check plants x check frequencies)."""
    from codegen.qft.check import dense_frequencies

    from codegen.qft.templates import MAX_OUTER_POINTS

    q = design.qft
    n = min(len(q.plant_grid()), MAX_OUTER_POINTS)     # a larger template constrains through its outer boundary
    rows = n * n if q.spec("tracking") else n
    f = len(q.frequencies)
    return (rows * f, rows * f * len(q.phases_deg()), len(q.check_grid()),
            len(q.check_grid()) * len(dense_frequencies(q)))


def _largest_accepted(text: str, old: str, template: str, values) -> tuple[int, str, str]:
    """The largest value of ``values`` (increasing) the schema accepts, the text with it, and the line past it."""
    best = None
    for v in values:
        t = _sub(text, old, template.format(v))
        lines = _problems(t)
        if lines:
            assert best is not None, lines
            assert len(lines) == 1, lines
            return best[0], best[1], lines[0]
        best = (v, t)
    raise AssertionError(f"every value of {list(values)} accepted")


def _run_capped(args: list[str], text: str, tmp_path) -> tuple[int, str]:
    path = tmp_path / "extreme.toml"
    path.write_text(text)

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "-m", "codegen", *args, "--design", str(path)], capture_output=True,
                          text=True, timeout=TIME_CAP_S, preexec_fn=cap, env=env, cwd=tmp_path)
    return proc.returncode, proc.stderr


def _assert_completes(args, text, tmp_path):
    """Exit 0, or exit 2 with one well-formed line per problem: never a traceback or MemoryError."""
    rc, err = _run_capped(args, text, tmp_path)
    assert "Traceback" not in err, err[-2000:]
    assert rc in (0, 2), err[-2000:]
    if rc == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert lines and all(LINE.match(ln.split(": ", 1)[1]) for ln in lines), err


@pytest.mark.parametrize("what", ["template", *(pytest.param(w, marks=pytest.mark.slow)    # fast lane: one bound
                                                for w in ("phases", "check plants", "check density", "frequencies"))])
def test_qft_extremes_run_within_the_budget_and_one_past_is_refused(what, tmp_path):
    text = _text("qft_example")
    if what == "template":
        v, t, past = _largest_accepted(text, "template_points = 3 ", "template_points = {} ", range(2, 60))
        assert past.startswith("qft.template_points: got ")
    elif what == "phases":
        # The finest phase step the product bound allows on the example's grid (3^3 plants, tracking: pairs).
        rows_f = 27 * 27 * 15
        phases = qspec.MAX_BOUND_WORK // rows_f
        step = 360.0 / (phases - 1) * (1 + 1e-6)
        t = _sub(text, "[qft]\n", f"[qft]\nphase_step_deg = {step!r}\n")
        assert _problems(t) == []
        past = _one_problem(_sub(text, "[qft]\n", f"[qft]\nphase_step_deg = {360.0 / (phases + 1)!r}\n"),
                            "qft.phase_step_deg")
    elif what == "check plants":
        v, t, past = _largest_accepted(text, "template_points = 5 ", "template_points = {} ", range(5, 60))
        assert past.startswith("qft.check.template_points: got ")
    elif what == "check density":
        # 10000 points per decade is the field's own maximum; with more check plants the product refuses it.
        t = _sub(text, "points_per_decade = 100", "points_per_decade = 10000")
        assert _problems(t) == []
        past = _one_problem(_sub(t, "template_points = 5 ", "template_points = 6 "), "qft.check.template_points")
    else:
        n = qspec.MAX_FREQUENCIES
        freqs = ", ".join([repr(0.1 * 2000.0 ** (i / (n - 1))) for i in range(n - 1)] + ["200.0"])
        t = _sub(text, "frequencies_rad_s = [0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0, "
                       "100.0, 200.0]", f"frequencies_rad_s = [{freqs}]")
        t = _sub(_sub(t, "template_points = 3 ", "template_points = 2 "),
                 "template_points = 5 ", "template_points = 2 ")
        assert _problems(t) == []
        past = _one_problem(t.replace(f"{freqs}]", f"{freqs}, 300.0]"), "qft.frequencies_rad_s")
    design = load_design_text(t.encode(), "x.toml")
    work, bound_work, n_check, check_work = _qft_counts(design)
    assert work <= qspec.MAX_TEMPLATE_WORK and bound_work <= qspec.MAX_BOUND_WORK
    assert n_check <= qspec.MAX_PLANTS and check_work <= qspec.MAX_CHECK_WORK
    _assert_completes(["design"], t, tmp_path)


@pytest.mark.slow
def test_pendulum_template_at_its_largest_runs_design_and_build(tmp_path):
    v, t, past = _largest_accepted(_text("pendulum"), "template_points = 5 ", "template_points = {} ", range(5, 60))
    assert past.startswith("qft.template_points: got ")
    _assert_completes(["design"], t, tmp_path)
    _assert_completes(["build", "--target", "float32", "--out", str(tmp_path / "out")], t, tmp_path)


# ---------------------------------------------------- the physical ranges
PENDULUM_FIELDS = ["m", "m1", "m2", "mp", "J1", "J2", "Jp", "l1", "l2", "c", "c1", "c2", "g"]


@pytest.mark.parametrize("name", PENDULUM_FIELDS)
def test_each_plant_parameter_at_its_bounds_loads_or_is_one_line(name):
    from codegen.design import plant_section

    text = _text("pendulum")
    line = next(ln for ln in text.splitlines() if re.match(rf"{name}\s+=", ln))
    lo, hi = plant_section.GRAVITY_RANGE_M_S2 if name == "g" else plant_section.MAGNITUDE_RANGE
    if name in ("c", "c1", "c2"):
        lo = 0.0
    for value in (lo, hi):
        # At an extreme the loop may not be stable: a clean one-line refusal, not a traceback.
        lines = _problems(_sub(text, line, f"{name} = {value!r}"))
        assert len(lines) <= 1, lines
    for value in (lo * (1 - 1e-9) if lo else -1e-9, hi * (1 + 1e-9)):
        _one_problem(_sub(text, line, f"{name} = {value!r}"), f"plant.parameters.{name}")


def test_control_period_and_steps_at_their_limits():
    from codegen.design import schema

    text = _text("pendulum")
    lo = schema.MIN_CONTROL_PERIOD_S
    # At the shortest period the run must be short enough for the step budget and the poles fast enough.
    fast = _sub(text, "control_period_s = 0.001", f"control_period_s = {lo!r}")
    lines = _problems(fast)
    assert any(ln.startswith("simulation.duration_s: ") for ln in lines), lines
    allowed = ("simulation.duration_s: ", "controller.", "prefilter.", "shaper.")
    assert all(ln.startswith(allowed) for ln in lines), lines
    _one_problem(_sub(text, "control_period_s = 0.001", f"control_period_s = {lo * 0.999!r}"),
                 "sampling.control_period_s")
    longest = MAX_SIMULATION_STEPS * 0.001
    assert _problems(_sub(text, "duration_s = 30.0", f"duration_s = {longest!r}")) == []
    _one_problem(_sub(text, "duration_s = 30.0", f"duration_s = {longest * 1.001!r}"), "simulation.duration_s")
    assert math.isclose(longest, 100.0)


def test_the_budget_is_stated_in_the_readme():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert "Design-file limits" in text and "2 GiB" in text


# ------------------------------------------------------------ filters and the shaper
def test_a_filter_of_order_above_20_is_one_line():
    from codegen.design.tfspec import MAX_ORDER

    zeros = ", ".join(["-1.0"] * 100_000)
    _one_problem(_sub(_text("pendulum"), "zeros = [-1.616]", f"zeros = [{zeros}]"), "controller.zeros")
    pairs = ", ".join(["[-1.0, 2.0]"] * (MAX_ORDER // 2 + 1))
    _one_problem(_sub(_text("pendulum"), "poles = [-17.46, -29.17]", f"poles = [{pairs}]"), "controller")
    den = ", ".join(["1.0"] * (MAX_ORDER + 2))
    _one_problem(_sub(_text("qft_example"), "den = [1.0, 4.0] }", f"den = [{den}] }}"),
                 "qft.specs.output_disturbance.weight.den")


def _explicit_shaper(n_modes: int, kind: str) -> str:
    text = _text("pendulum")
    i = text.index("explicit_modes = [")
    j = text.index("]\ntype = ", i)
    modes = ", ".join(f"{{ wn_rad_s = {2 + 1.7 * k:g}, zeta = 0.05 }}" for k in range(n_modes))
    text = text[:i] + f"explicit_modes = [{modes}" + text[j:]
    text = _sub(_sub(text, 'mode_source = "computed"', 'mode_source = "explicit"'), 'type = "zvd"', f'type = "{kind}"')
    return _sub(text, "zvdn_order = 3", "zvdn_order = 20")


def test_too_many_explicit_modes_are_one_line():
    from codegen.design.shaper_section import MAX_EXPLICIT_MODES

    _one_problem(_explicit_shaper(MAX_EXPLICIT_MODES + 1, "zv"), "shaper.explicit_modes")


def test_a_shaper_convolution_beyond_its_bound_is_one_line(tmp_path, capsys):
    # Six 22-impulse ZVDN stages convolve to 1.1e8 impulses: this was a MemoryError.
    from codegen.cli import main

    path = tmp_path / "shaper.toml"
    path.write_text(_explicit_shaper(6, "zvdn"))
    assert main(["build", "--target", "float32", "--design", str(path), "--out", str(tmp_path / "o")]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("codegen build: shaper.type: got "), lines
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_simulate_at_the_longest_run_completes_within_the_budget(tmp_path):
    # MAX_SIMULATION_STEPS control periods of the shipped design (100 s at 1 kHz).
    longest = MAX_SIMULATION_STEPS * 0.001
    text = _sub(_text("pendulum"), "duration_s = 30.0", f"duration_s = {longest!r}")
    rc, err = _run_capped(["simulate"], text, tmp_path)
    assert rc == 0 and "Traceback" not in err, err[-2000:]


@pytest.mark.parametrize("line,value", [("m  = 0.1 ", 1e6), pytest.param("l2 = 0.7", 1e-6, marks=pytest.mark.slow)])
def test_plant_parameter_extremes_simulate_and_build_or_are_one_line(tmp_path, line, value):
    name = line.split()[0]
    text = _sub(_text("pendulum"), line, f"{name} = {value!r}")
    _assert_completes(["simulate", "--duration", "5"], text, tmp_path)
    _assert_completes(["build", "--target", "q15", "--out", str(tmp_path / "out")], text, tmp_path)
