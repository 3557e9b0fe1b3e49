"""The structure search (issue 18, item 2): a structure that cannot meet the specs grows.

The search adds a real pole, a real zero, a lead or lag pair, a complex pole pair or a notch, one
pole degree at a time up to ``[qft.synthesis] max_order``, and keeps, at the first degree where some
G meets every spec, the one with the least gain over the noise band. ``grow = false`` pins the
structure.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from codegen.design import load_design, load_design_text
from codegen.errors import DesignError
from codegen.qft import check_design, synthesize
from codegen.qft.problem import Structure
from codegen.qft.synthesis import GROWTH, grown_structures, noise_band, noise_gain

DATA = Path(__file__).parent / "data"


def _example1(tmp_path, extra: str = "") -> Path:
    """Example 1 with G = k / (s + p), a structure that cannot meet its specs."""
    text = (DATA / "toolbox_example1.toml").read_text()
    assert text.count('zeros = ["real"]') == 1
    path = tmp_path / "example1_one_pole.toml"
    path.write_text(text.replace('zeros = ["real"]', "zeros = []" + extra))
    return path


def test_grown_structures_are_proper_ordered_and_reach_every_growth_step():
    base = Structure(None, (), ("real",))
    levels = grown_structures(base, 3)
    assert [lv[0].pole_degree for lv in levels] == [1, 2, 3]
    seen = set()
    for lv in levels:
        assert len({s.pole_degree for s in lv}) == 1
        assert [s.free_parameters for s in lv] == sorted(s.free_parameters for s in lv)
        for s in lv:
            assert s.zero_degree <= s.pole_degree <= 3 and s != base
            key = (tuple(sorted(s.zeros)), tuple(sorted(s.poles)))
            assert key not in seen
            seen.add(key)
    # every growth step, applied once to the base, is among them when it fits the order
    for (zeros, poles), _ in GROWTH:
        grown = (tuple(sorted(zeros)), tuple(sorted(("real", *poles))))
        if Structure(None, zeros, ("real", *poles)).pole_degree <= 3:
            assert grown in seen, grown


def test_a_structure_too_poor_grows_until_one_meets_every_spec(tmp_path):
    problem = load_design(str(_example1(tmp_path))).qft
    pinned = synthesize(problem, grow=False)
    assert not pinned.meets_all and not pinned.structure_search
    r = synthesize(problem)
    assert r.meets_all, r.verdict()
    assert r.structure != problem.synthesis.structure
    search = r.structure_search
    assert search[0]["structure"] == problem.synthesis.structure.to_dict() and not search[0]["meets"]
    chosen = [t for t in search if t["chosen"]]
    assert len(chosen) == 1 and chosen[0]["structure"] == r.structure.to_dict()
    # the lowest pole degree that meets: nothing of a lower degree met
    assert all(not t["meets"] for t in search if t["pole_degree"] < chosen[0]["pole_degree"])
    # and the least noise-band gain among those of its degree that met, recomputed here
    same = [t for t in search if t["meets"] and t["pole_degree"] == chosen[0]["pole_degree"]]
    assert chosen[0]["noise_gain_db"] == min(t["noise_gain_db"] for t in same)
    band = noise_band(problem, r.check.margins.crossover_rad_s)
    assert noise_gain(r.G, band)["max_db"] == pytest.approx(chosen[0]["noise_gain_db"], abs=1e-12)
    # the result holds on its own check
    assert check_design(problem, r.G, r.F).meets_all
    assert r.to_dict()["structure_search"] == list(search)


def test_an_unstable_plant_with_a_fixed_gain_is_stabilized_by_a_grown_structure():
    text = (DATA / "unstable_fixed_gain.toml").read_text().replace("grow = false", "grow = true")
    problem = load_design_text(text.encode(), "<test>").qft
    r = synthesize(problem)
    assert r.meets_all and r.check.stability.stable
    assert r.G.num[0] / r.G.den[0] == pytest.approx(0.01)          # the fixed gain stays the leading ratio
    assert r.structure_search[0]["error"].startswith("qft.synthesis: got the structure")


def test_max_order_bounds_the_search_and_is_validated(tmp_path):
    problem = load_design(str(_example1(tmp_path, "\nmax_order = 1"))).qft
    r = synthesize(problem)
    assert all(t["pole_degree"] <= 1 for t in r.structure_search)
    with pytest.raises(DesignError) as info:
        load_design(str(_example1(tmp_path, "\nmax_order = 0")))
    assert info.value.lines()[0].startswith("qft.synthesis.max_order: got 0, expected an integer >= 1")
    text = _example1(tmp_path).read_text().replace('poles = ["real"]', 'poles = ["real", "real"]\nmax_order = 1')
    with pytest.raises(DesignError) as info:
        load_design_text(text.encode(), "<test>")
    assert info.value.lines() == ["qft.synthesis.max_order: got 1, expected an order >= the structure's pole "
                                  "degree (2)"]


def test_the_command_line_reports_the_search(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "codegen", "design", "--design", str(_example1(tmp_path)),
                           "--loop-shape", "auto", "--json"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr[-2000:]
    syn = json.loads(proc.stdout)["qft"]["synthesis"]
    assert syn["meets_all"] and any(t["chosen"] for t in syn["structure_search"])


def test_a_grown_design_that_misses_is_the_verdict_when_the_file_structure_admits_none(tmp_path):
    # Found by review: the file's structure admits no stabilizing gain, a grown one stabilizes but misses a
    # spec; the search used to re-raise the file's error and lose the grown design.
    text = (DATA / "unstable_fixed_gain.toml").read_text().replace("grow = false", "grow = true\nmax_order = 2")
    problem = load_design_text(text.encode(), "<test>").qft
    r = synthesize(problem)
    assert not r.meets_all and r.check.stability.stable
    assert r.verdict() is not None and r.verdict().startswith("qft.synthesis: got the structure ")
    chosen = [t for t in r.structure_search if t["chosen"]]
    assert len(chosen) == 1 and chosen[0]["structure"] == r.structure.to_dict() and not chosen[0]["meets"]
    assert r.structure_search[0]["error"] is not None
    path = tmp_path / "ufg.toml"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "codegen", "design", "--design", str(path), "--loop-shape", "auto",
                           "--json"], capture_output=True, text=True, timeout=600)
    lines = proc.stderr.splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and lines[0] == "codegen design: " + r.verdict(), lines
    assert json.loads(proc.stdout)["qft"]["synthesis"]["structure_search"] == [
        json.loads(json.dumps(t)) for t in r.structure_search]


def test_max_order_on_a_pinned_structure_is_refused(tmp_path):
    # Found by review: it was accepted and silently ignored.
    with pytest.raises(DesignError) as info:
        load_design(str(_example1(tmp_path, "\ngrow = false\nmax_order = 3")))
    assert info.value.lines() == ["qft.synthesis.max_order: got 3, expected no max_order with grow = false (a "
                                  "pinned structure does not grow)"]


def test_every_result_reports_the_check_of_its_own_g_and_f(tmp_path):
    """The synthesis reuses the last round's check (G with F = 1) as the result's when it designs no prefilter:
    whatever the path (pinned, grown, none meeting), the check reported is the dense check of the G and F
    reported."""
    from codegen.qft.check import dense_frequencies

    def fresh(problem, r):
        return check_design(problem, r.G, r.F, frequencies=dense_frequencies(problem), samples=problem.check_grid())

    example1 = load_design(str(_example1(tmp_path))).qft                 # grows (no tracking spec: F = 1)
    example2 = load_design(str(DATA / "toolbox_example2.toml")).qft       # tracking: a prefilter
    # nothing meets |T| <= 0.01 dB up to one pole: the file's structure is the result, its prefilter
    # designed after the search
    text = (DATA / "toolbox_example2.toml").read_text()
    hopeless = text.replace('zeros = ["real"]\npoles = ["real"]', 'zeros = []\npoles = ["real"]\nmax_order = 1')
    hopeless = hopeless.replace("limit_db = 1.5836", "limit_db = 0.01")
    assert hopeless.count("max_order") == 1 and "limit_db = 0.01" in hopeless
    none_meets = load_design_text(hopeless.encode(), "<test>").qft
    # no zero: the file's structure fails, a grown one meets and gets its prefilter
    poor = text.replace('zeros = ["real"]\npoles = ["real"]', 'zeros = []\npoles = ["real"]\nmax_order = 2')
    grown = load_design_text(poor.encode(), "<test>").qft
    for problem, kw in ((example1, {}), (example2, {}), (example2, {"design_prefilter_too": False}),
                        (example2, {"grow": False}), (none_meets, {}), (grown, {})):
        r = synthesize(problem, **kw)
        if problem is grown:
            assert r.meets_all and r.structure != problem.synthesis.structure
        if problem is none_meets:
            assert not r.meets_all and len(r.structure_search) > 1
            assert r.structure == problem.synthesis.structure and not any(t["chosen"] for t in r.structure_search)
        again = fresh(problem, r)
        assert r.check.specs == again.specs and r.check.stability == again.stability, kw
        # a prefilter designed exactly when asked for and there is a tracking spec to place
        designed = kw.get("design_prefilter_too", True) and problem.spec("tracking") is not None
        assert (r.prefilter.frequencies.size > 0) == designed, kw
