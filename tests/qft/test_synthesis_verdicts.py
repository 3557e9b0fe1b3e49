"""Synthesis that cannot fail on a margin, and fails as a verdict when nothing exists (issue 18, items 1 and 4).

Also: a magnitude spec's weight may be improper (the toolbox's Example 1 output-disturbance weight).

The search tightens every spec by ``qft.synthesis.margin_db`` (0.05 dB); a tracking spec by at
most a third of the spread it allows, since a margin wider than the spread leaves nothing feasible
(the QFT toolbox's Example 2 allows 0.0106 dB at 0.1 rad/s and ended in a traceback). A structure
that admits no controller is a failed verdict: one line naming ``qft.synthesis``, exit 1, no
traceback. The cap leaves the built-in designs' searches exactly as they were.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from codegen.design import load_design
from codegen.qft import SynthesisError, synthesize
from codegen.qft.specs import TRACKING_MARGIN_FRACTION, search_tightening_db

DATA = Path(__file__).resolve().parent / "data"


def test_example2_synthesizes_with_the_margin_capped():
    design = load_design(str(DATA / "toolbox_example2.toml"))
    problem = design.qft
    spec = problem.spec("tracking")
    w = np.asarray(problem.frequencies)
    spread = spec.spread_limit_db(w)
    margin = problem.synthesis.margin_db
    assert spread[spec.in_band(w)].min() < margin          # the fixed margin alone leaves nothing feasible
    t = search_tightening_db(spec, w, margin)
    assert np.all(t <= TRACKING_MARGIN_FRACTION * spread + 1e-15) and np.all(t <= margin)
    result = synthesize(problem)
    assert result.meets_all, result.check.meets()


@pytest.mark.parametrize("name", ["pendulum", "pendulum_qft", "qft_example", "dc_motor_speed"])
def test_the_cap_leaves_the_shipped_searches_alone(name):
    problem = load_design(f"builtin:{name}", resolve=False).qft
    spec = problem.spec("tracking")
    if spec is None:
        pytest.skip(f"{name} has no tracking spec")
    got = search_tightening_db(spec, np.asarray(problem.frequencies), problem.synthesis.margin_db)
    assert isinstance(got, float) and got == problem.synthesis.margin_db     # the scalar itself: bit for bit


def test_no_admissible_controller_is_a_verdict():
    problem = load_design(str(DATA / "unstable_fixed_gain.toml")).qft
    start = r"^qft\.synthesis: got the structure \{'gain': 0\.01, .*\}, expected "
    with pytest.raises(SynthesisError, match=start) as e:
        synthesize(problem)
    # the line says why: no shape of the structure with that gain stabilizes every plant
    assert "(round 1: no sampled shape with the gain 0.01 makes every plant's closed loop stable)" in str(e.value)


def test_the_command_line_says_it_in_one_line():
    design = str(DATA / "unstable_fixed_gain.toml")
    proc = subprocess.run([sys.executable, "-m", "codegen", "design", "--design", design, "--loop-shape", "auto"],
                          capture_output=True, text=True, timeout=300)
    lines = proc.stderr.splitlines()
    assert proc.returncode == 1 and proc.stdout == "", proc.stderr[-2000:]
    assert len(lines) == 1 and lines[0].startswith("codegen design: qft.synthesis: got the structure "), lines


def test_a_magnitude_weight_may_be_improper():
    """Example 1's output-disturbance weight is cubic over quadratic: read, checked and met."""
    design = load_design(str(DATA / "toolbox_example1.toml"))
    spec = design.qft.spec("output_disturbance")
    w = spec.limit.weight
    assert len(w.num) - 1 == 3 and len(w.den) - 1 == 2
    result = synthesize(design.qft)
    assert result.meets_all, result.check.meets()
    c = result.check.specs["output_disturbance"]
    assert c.meets and c.margin_db >= 0
