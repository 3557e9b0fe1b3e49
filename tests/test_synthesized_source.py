"""``[controller] source = "synthesized"`` (issue 12, item 1): the QFT engine's G and F reach the C.

The expected G and F are computed here with the QFT engine (:func:`codegen.qft.synthesis.synthesize` on the
design's own problem), not copied from a file; the C's coefficients are the discretization of them.
"""

from __future__ import annotations

import json
import re
import os
import shutil
import time
from dataclasses import replace
from importlib import resources
from pathlib import Path

import pytest

from codegen.cli import main
from codegen.design import load_design, load_design_text
from codegen.design import synthesis_cache
from codegen.design.synthesis_record import RECORD_FILE, SynthesisRecord
from codegen.design.synthesized import parse_record, record_key, resolve_sources
from codegen.discrete import discretize
from codegen.emit.literals import c_real
from codegen.emit.render import TARGETS, generate
from codegen.emit.writer import MANIFEST
from codegen.errors import BuildError, DesignError
from codegen.qft import synthesis as qsyn

ROOT = Path(__file__).resolve().parents[1]
NAME = "builtin:pendulum_qft"
SHIPPED_TARGETS = ("float32", "float64", "q31")     # q15 refuses the synthesized F (see the design file)


def _text(name: str) -> str:
    return (resources.files("codegen.design") / "builtin" / f"{name}.toml").read_text()


@pytest.fixture(scope="module")
def engine():
    """G and F from the QFT engine itself, on the design's problem, and how long that took (s)."""
    problem = load_design(NAME, resolve=False).qft
    t0 = time.perf_counter()
    syn = qsyn.synthesize(problem)
    return syn, time.perf_counter() - t0


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory):
    """One cache folder for the module's loads (the synthesis runs once for all of them)."""
    return tmp_path_factory.mktemp("synthesis-cache")


@pytest.fixture
def cache(shared_cache, monkeypatch):
    monkeypatch.setenv("CODEGEN_CACHE_DIR", str(shared_cache))
    return shared_cache


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CODEGEN_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture
def counted(monkeypatch):
    """Count the QFT syntheses run."""
    calls = []
    real = qsyn.synthesize

    def spy(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(qsyn, "synthesize", spy)
    return calls


def _forbid_synthesis(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("synthesized again")

    monkeypatch.setattr(qsyn, "synthesize", refuse)


@pytest.fixture
def design(cache):
    return load_design(NAME)


# ----------------------------------------------------------------------- the pair reaches the C
def test_every_command_gets_the_synthesized_pair(design, engine):
    syn, _ = engine
    assert design.controller_source == design.prefilter_source == "synthesized"
    assert design.controller == syn.G and design.prefilter == syn.F        # exactly, coefficient for coefficient
    paper = load_design()
    assert design.controller != paper.controller and design.prefilter != paper.prefilter
    assert design.synthesis.controller == syn.G and design.synthesis.key == record_key(design)


@pytest.mark.parametrize("target,ctype", [("float64", "double"), ("float32", "float")])
def test_the_c_coefficients_are_the_synthesized_tf_discretized(design, engine, target, ctype):
    syn, _ = engine
    files = generate(design, target)
    ctx = json.loads(files["manifest.json"])["context"]
    source = files[ctx["file_c"]].decode()
    s = design.sampling
    for key, tf in (("ctl_coeffs", syn.G), ("pre_coeffs", syn.F)):
        sections = discretize(tf, s.control_period_s, s.method, s.prewarp_rad_s).sections
        want = [c_real(v, ctype) for sec in sections for v in sec.as_tuple()]
        assert ctx[key] == want
        for lit in want:
            assert lit in source
    paper_ctx = json.loads(generate(load_design(), target)["manifest.json"])["context"]
    assert paper_ctx["ctl_coeffs"] != ctx["ctl_coeffs"]


def test_the_header_says_where_g_and_f_came_from(design):
    for target in SHIPPED_TARGETS:
        files = generate(design, target)
        sfx = {"float32": "f32", "float64": "f64", "q31": "q31"}[target]
        text = files[f"pendulum_qft_{sfx}.h"].decode()
        seed = design.qft.synthesis.seed
        assert f" * controller: synthesized by QFT loop shaping (seed {seed}; structure: gain free, zeros (real), " \
               f"poles (real, real))" in text
        assert f" * prefilter: synthesized by QFT prefilter design (seed {design.qft.prefilter.seed})" in text
        manifest = json.loads(files["manifest.json"])
        assert manifest["design"]["sources"] == {"controller": "synthesized", "prefilter": "synthesized"}
        assert json.loads(files[RECORD_FILE]) == design.synthesis.to_dict()
    paper = generate(load_design(), "float64")
    assert b"synthesized" not in paper["pendulum_f64.h"] and RECORD_FILE not in paper


def test_a_file_design_is_unchanged(cache):
    d = load_design()
    assert d.controller_source == d.prefilter_source == "file" and d.synthesis is None and d.resolved


# ----------------------------------------------------------------------------------- the cache
def test_second_load_does_not_synthesize(fresh_cache, counted, monkeypatch):
    first = load_design(NAME)
    assert len(counted) == 1
    entry = fresh_cache / "synthesis" / f"{record_key(first)}.json"
    assert entry.is_file() and (entry.stat().st_mode & 0o777) == 0o600
    _forbid_synthesis(monkeypatch)
    second = load_design(NAME)
    assert second.controller == first.controller and second.prefilter == first.prefilter
    assert second == first


def test_a_file_with_the_same_bytes_shares_the_entry(cache, tmp_path, monkeypatch):
    load_design(NAME)                       # fills the cache
    _forbid_synthesis(monkeypatch)
    copy = tmp_path / "copy.toml"
    copy.write_text(_text("pendulum_qft"))
    assert load_design(str(copy)).controller == load_design(NAME).controller


def test_a_changed_design_synthesizes_again(cache, tmp_path, counted):
    edited = tmp_path / "edited.toml"
    edited.write_text(_text("pendulum_qft").replace("seed = 0", "seed = 1"))
    d = load_design(str(edited))
    assert len(counted) == 1 and d.synthesis.settings["controller"]["seed"] == 1


def _corruptions(good: bytes) -> dict[str, bytes]:
    doc = json.loads(good)
    out = {"empty": b"", "truncated": good[: len(good) // 2], "not utf-8": b"\xff\xfe" + good,
           "not an object": b"[1, 2]", "nan": good.replace(b"1.0,", b"NaN,", 1),
           "too big": good + b" " * synthesis_cache.MAX_ENTRY_BYTES}
    for what, change in {
        "wrong key": lambda d: d.update(key="0" * 64),
        "other version": lambda d: d.update(generator_version="0.0.1"),
        "other hash": lambda d: d.update(design_sha256="1" * 64),
        "other seed": lambda d: d["settings"]["controller"].update(seed=7),
        "extra key": lambda d: d.update(note="hi"),
        "missing prefilter": lambda d: d.pop("prefilter"),
        "integer coefficient": lambda d: d["controller"]["num"].__setitem__(0, 444),
        "string coefficient": lambda d: d["controller"]["num"].__setitem__(0, "444.5"),
        "wrong degree": lambda d: d["controller"]["num"].append(1.0),
        "zero leading": lambda d: d["controller"]["den"].__setitem__(0, 0.0),
    }.items():
        d = json.loads(json.dumps(doc))
        change(d)
        out[what] = json.dumps(d).encode()
    out["duplicate key"] = good.replace(b'"format"', b'"key": "x", "format"', 1)
    # a literal json reads as inf (json.dumps would write Infinity, which is the "nan" case again)
    first = json.dumps(doc["controller"]["num"][0]).encode()
    out["huge exponent"] = good.replace(first, b"1e400", 1)
    assert out["huge exponent"] != good
    return out


def test_a_corrupt_or_foreign_record_is_refused(design):
    good = design.synthesis.to_bytes()
    assert parse_record(good, design) == design.synthesis
    bare = load_design(NAME, resolve=False)
    for what, data in _corruptions(good).items():
        assert parse_record(data, bare) is None, what


def test_a_corrupt_cache_entry_is_ignored_and_rewritten(fresh_cache, counted):
    first = load_design(NAME)
    entry = fresh_cache / "synthesis" / f"{first.synthesis.key}.json"
    entry.write_bytes(entry.read_bytes()[:100])
    again = load_design(NAME)
    assert len(counted) == 2 and again.controller == first.controller
    assert parse_record(entry.read_bytes(), again) == first.synthesis


def test_the_cache_does_not_follow_links_or_trust_a_shared_folder(design, fresh_cache, tmp_path):
    key = design.synthesis.key
    folder = fresh_cache / "synthesis"
    folder.mkdir(parents=True)
    elsewhere = tmp_path / "elsewhere.json"
    elsewhere.write_bytes(design.synthesis.to_bytes())
    (folder / f"{key}.json").symlink_to(elsewhere)
    assert synthesis_cache.read_entry(key) is None                   # O_NOFOLLOW
    assert synthesis_cache.write_entry(key, b"{}")                   # replaces the link, not its target
    assert not (folder / f"{key}.json").is_symlink() and elsewhere.read_bytes() == design.synthesis.to_bytes()
    assert synthesis_cache.read_entry(key) == b"{}"
    folder.chmod(0o777)
    assert synthesis_cache.read_entry(key) is None and not synthesis_cache.write_entry(key, b"{}")
    folder.chmod(0o700)
    os.replace(folder, tmp_path / "moved")
    folder.symlink_to(tmp_path / "moved", target_is_directory=True)
    assert synthesis_cache.read_entry(key) is None                   # the folder itself is not followed either


def test_an_unusable_cache_only_costs_time(tmp_path, monkeypatch, counted):
    (tmp_path / "file").write_text("keep")
    monkeypatch.setenv("CODEGEN_CACHE_DIR", str(tmp_path / "file" / "cache"))
    d = load_design(NAME)
    assert d.synthesis is not None and len(counted) == 1
    assert (tmp_path / "file").read_text() == "keep"


# ------------------------------------------------------------------- checks on the synthesized pair
def test_a_committed_record_is_checked_like_the_files_numbers(cache):
    """A planted record (the right key, an unstable G): the physics checks run on what it holds."""
    bare = load_design(NAME, resolve=False)
    good = load_design(NAME).synthesis
    flipped = replace(good.controller, num=tuple(-v for v in good.controller.num))
    planted = replace(good, controller=flipped).to_bytes()
    with pytest.raises(DesignError) as err:
        resolve_sources(bare, committed=planted, use_cache=False)
    lines = err.value.lines()
    assert len(lines) == 1 and lines[0].startswith("controller.source: got 'synthesized', expected a controller that "
                                                   "stabilizes the linearized plant")


def test_an_unresolved_design_is_not_generated(cache):
    with pytest.raises(BuildError, match="unresolved synthesized"):
        generate(load_design(NAME, resolve=False), "float64")


def test_a_synthesis_that_misses_a_spec_is_refused(fresh_cache, tmp_path, capsys, monkeypatch):
    """The engine's answer is checked, not trusted: a G (here the engine's, at a tenth of its gain) that misses
    the disturbance specs on the dense check is one line on controller.source, and nothing is written."""
    from codegen.qft.check import check_design

    real = qsyn.synthesize

    def weak(problem, *a, **k):
        syn = real(problem, *a, **k)
        G = replace(syn.G, num=tuple(0.1 * v for v in syn.G.num))
        return replace(syn, G=G, check=check_design(problem, G, syn.F))

    monkeypatch.setattr(qsyn, "synthesize", weak)
    out = tmp_path / "out"
    assert main(["build", "--design", NAME, "--target", "float64", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # one line per problem: G misses the disturbance specs, and F (designed for the engine's G) tracking
    assert len(err) == 2, err
    assert err[0].startswith("codegen build: controller.source: got 'synthesized', expected a [qft] problem whose "
                             "synthesized G") and "input_disturbance margin -" in err[0]
    assert err[1].startswith("codegen build: prefilter.source: got 'synthesized', expected a [qft] problem whose "
                             "synthesized F") and "tracking" in err[1]
    assert not out.exists()
    assert not (fresh_cache / "synthesis").exists()          # a refused synthesis is not cached


def test_a_synthesis_without_a_solution_is_one_line(cache, monkeypatch):
    def none(*a, **k):
        raise qsyn.SynthesisError("qft.synthesis: got the structure {...}, expected ... (round 1: why)",
                                  "no sampled shape with the gain 0.01 makes every plant's closed loop stable")

    monkeypatch.setattr(qsyn, "synthesize", none)
    bare = load_design(NAME, resolve=False)
    with pytest.raises(DesignError) as err:
        resolve_sources(bare, use_cache=False)
    structure = bare.qft.synthesis.structure.to_dict()
    assert err.value.lines() == [f"controller.source: got 'synthesized', expected a [qft.synthesis] structure "
                                 f"{structure} that admits a controller (no sampled shape with the gain 0.01 makes "
                                 f"every plant's closed loop stable)"]


def test_q15_refuses_the_synthesized_prefilter_with_the_reason(design):
    with pytest.raises(BuildError) as err:
        generate(design, "q15")
    msg = str(err.value)
    assert msg.startswith("prefilter.source: got 'synthesized', expected a synthesized prefilter that q15 can hold")
    assert re.search(r"prefilter: got a q15 prefilter section \d+ with 1 - a1 - a2 = 0 / 2\^\d+", msg), msg
    assert "too close to z = 1" in msg



def test_a_synthesized_filter_whose_bound_needs_a_coarse_format_says_so(design, monkeypatch):
    """A format too coarse for a synthesized filter's bound names the field that buys resolution, and says
    that the bound comes from numbers that are not in the file."""
    from codegen.tables import fixed

    line = ("fixed_point.measured_resolution: got 0.0001, expected a resolution >= 0.00391 m, the LSB of the q15 "
            "prefilter[0] format Q7.8 for its guaranteed bound of 56.3609 m (or a smaller range or headroom)")

    def refuse(*a, **k):
        raise BuildError(line)

    monkeypatch.setattr(fixed, "_fixed_tables", refuse)
    with pytest.raises(BuildError) as err:
        fixed.fixed_tables(design, "q15")
    assert str(err.value) == (line + "; the prefilter is synthesized (prefilter.source), so another target or "
                                     "another [qft] structure also changes that bound")


def test_q15_refuses_a_file_prefilter_with_poles_too_close_to_one():
    text = (resources.files("codegen.design") / "builtin" / "pendulum.toml").read_text()
    i = text.index("[prefilter]")
    j = text.index("\n[", i + 1)
    slow = text[:i] + "[prefilter]\nnum = [0.0025]\nden = [1.0, 0.07, 0.0025]\n" + text[j:]   # wn = 0.05 rad/s
    with pytest.raises(BuildError) as err:
        generate(load_design_text(slow.encode(), "slow.toml"), "q15")
    assert re.fullmatch(r"prefilter: got a q15 prefilter section 0 with 1 - a1 - a2 = 0 / 2\^\d+ after quantization, "
                        r"expected a section that stays stable when quantized \(> 0\): its poles are too close to "
                        r"z = 1 for 16-bit coefficients", str(err.value)), str(err.value)

# ---------------------------------------------------------------------------- field-form errors
def _lines(text: str) -> list[str]:
    with pytest.raises(DesignError) as err:
        load_design_text(text.encode(), "t.toml")
    return err.value.lines()


@pytest.mark.parametrize("base", ["pendulum", "qft_example"])
def test_numbers_beside_source_synthesized_are_one_line(base):
    text = _text(base).replace("[controller]", '[controller]\nsource = "synthesized"', 1)
    lines = _lines(text)
    assert len(lines) == 1 and lines[0].startswith("controller: got ['gain', 'poles', 'source', 'zeros'], expected "
                                                   "either source = \"synthesized\"") and "not both" in lines[0]


@pytest.mark.parametrize("table", ["controller", "prefilter"])
def test_a_bad_source_is_one_line(table):
    text = _text("pendulum_qft")
    at = text.index('source = "synthesized"', text.index(f"\n[{table}]"))
    text = text[:at] + 'source = "qft"' + text[at + len('source = "synthesized"'):]
    lines = _lines(text)
    assert lines == [f"{table}.source: got 'qft', expected one of 'file', 'synthesized'"]


def test_synthesized_needs_the_synthesis_settings():
    text = _text("pendulum_qft")
    start = text.index("\n[qft.synthesis]")
    end = text.index("\n[qft.check]")
    lines = _lines(text[:start] + text[end:])
    assert lines == ["controller.source: got 'synthesized', expected 'file', or a design with a [qft] table and its "
                     "[qft.synthesis] table (the QFT problem and the structure of G to synthesize)"]


def test_synthesized_needs_a_qft_table():
    text = _text("pendulum").replace("[controller]                      # G(s) of the paper: k (s - zeros) / (s - "
                                     "poles), roots in rad/s\ngain = 1955.8085\nzeros = [-1.616]\npoles = [-17.46, "
                                     "-29.17]", '[controller]\nsource = "synthesized"')
    text = text[:text.index("\n# ----")] + text[text.index("\n[shaper]"):]
    lines = _lines(text)
    assert lines == ["controller.source: got 'synthesized', expected 'file', or a design with a [qft] table and its "
                     "[qft.synthesis] table (the QFT problem and the structure of G to synthesize)"]


def test_a_synthesized_prefilter_needs_the_tracking_spec():
    text = _text("qft_example").replace("[prefilter]                       # F(s) on the speed reference: 2.5 / "
                                        "(s + 2.5)\ngain = 2.5\nzeros = []\npoles = [-2.5]",
                                        '[prefilter]\nsource = "synthesized"')
    start = text.index("\n[qft.specs.tracking]")
    end = text.index("\n[qft.synthesis]")
    lines = _lines(text[:start] + text[end:])
    assert lines == ["prefilter.source: got 'synthesized', expected 'file', or a design with a [qft] table and its "
                     "[qft.specs.tracking] table (the prefilter is designed to meet the tracking spec)"]


def test_a_qft_only_design_synthesizes_at_load(cache, counted):
    """builtin:qft_example with source = "synthesized": G from the engine, F designed for it."""
    text = _text("qft_example")
    for table in ("controller", "prefilter"):
        start = text.index(f"\n[{table}]")
        end = text.index("\n\n", start + 1)
        text = text[:start] + f'\n[{table}]\nsource = "synthesized"' + text[end:]
    d = load_design_text(text.encode(), "dc.toml")
    syn = qsyn.synthesize(load_design_text(text.encode(), "dc.toml", resolve=False).qft)
    assert d.controller == syn.G and d.prefilter == syn.F and len(counted) == 2


# ------------------------------------------------------------------------- commands and generated/
def test_the_committed_folders_hold_the_synthesis(design):
    """The committed record is what the seeded engine computes here: a reproducibility check of the
    synthesis on this machine's floating point (``check`` itself never synthesizes; it reads the record)."""
    base = ROOT / "generated" / "pendulum_qft"
    if not base.is_dir():
        pytest.skip("not run from a source checkout")
    assert sorted(p.name for p in base.iterdir()) == sorted(SHIPPED_TARGETS)
    for target in SHIPPED_TARGETS:
        committed = (base / target / RECORD_FILE).read_bytes()
        assert committed == design.synthesis.to_bytes()
        assert f"  {RECORD_FILE}\n" in (base / target / MANIFEST).read_text()


def test_check_takes_the_committed_record_and_is_deterministic(tmp_path, monkeypatch, capsys, fresh_cache):
    if not (ROOT / "generated" / "pendulum_qft").is_dir():
        pytest.skip("not run from a source checkout")
    gen = tmp_path / "generated"
    shutil.copytree(ROOT / "generated", gen)
    _forbid_synthesis(monkeypatch)               # an empty cache: only the committed record can answer
    outs = []
    for _ in range(2):
        assert main(["check", "--out", str(gen)]) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1]
    # every shipped design with a committed folder, each with the targets committed for it
    from codegen.design import builtin_design_names

    names = ["pendulum"] + [n for n in builtin_design_names() if n != "pendulum" and (gen / n).is_dir()]
    listed = "; ".join(f"{n} ({', '.join(t for t in TARGETS if (gen / n / t).is_dir())})" for n in names)
    assert outs[0].splitlines()[-1] == f"{gen}/ is up to date: {listed}"
    assert f"pendulum_qft ({', '.join(SHIPPED_TARGETS)})" in listed
    assert "pendulum_qft q15: not built, the generator refuses it: prefilter.source: got 'synthesized'" in outs[0]
    assert not (fresh_cache / "synthesis").exists()
    # the committed record is the truth: a different (valid) G in it makes every C file stale
    rec = json.loads((gen / "pendulum_qft" / "float32" / RECORD_FILE).read_text())
    rec["controller"]["num"][0] *= 1.001
    (gen / "pendulum_qft" / "float32" / RECORD_FILE).write_text(json.dumps(rec))
    assert main(["check", "--out", str(gen)]) == 1
    out = capsys.readouterr().out
    assert f"differs: {gen / 'pendulum_qft' / 'float64' / 'pendulum_qft_f64.c'}" in out
    assert f"differs: {gen / 'pendulum_qft' / 'float64' / RECORD_FILE}" in out


def test_check_reports_a_committed_folder_the_generator_refuses(tmp_path, cache, capsys):
    gen = tmp_path / "generated"
    assert main(["build", "--design", NAME, "--target", "float64", "--out", str(gen)]) == 0
    (gen / "pendulum_qft" / "q15").mkdir()
    (gen / "pendulum_qft" / "q15" / "x.c").write_text("")
    capsys.readouterr()
    assert main(["check", "--design", NAME, "--out", str(gen)]) == 1
    out = capsys.readouterr().out
    assert f"refused: {gen / 'pendulum_qft' / 'q15'} is committed" in out
    assert f"missing: {gen / 'pendulum_qft' / 'float32'}" in out


def test_design_report_names_the_source(cache, capsys):
    assert main(["design", "--design", NAME, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    d = load_design(NAME)
    assert report["controller_source"] == report["prefilter_source"] == "qft synthesis"
    assert report["controller"] == d.controller.to_dict() and report["qft"]["loop_shape"] == "file"
    assert report["qft"]["meets_all"] is True
    assert report["fixed_point"]["targets"]["q15"]["error"].startswith("prefilter.source: got 'synthesized'")
    assert "error" not in report["fixed_point"]["targets"]["q31"]


def test_verify_float64_is_bit_exact(cache, capsys):
    assert main(["verify", "--design", NAME, "--target", "float64", "--duration", "5", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["mismatches"] == 0 and result["identical"] and result["steps_compared"] > 0


@pytest.mark.parametrize("target", TARGETS)
def test_simulate_with_the_c_in_the_loop_matches_the_reference(cache, capsys, target):
    if target == "q15":
        assert main(["simulate", "--design", NAME, "--controller", "c", "--target", target, "--duration", "1"]) == 2
        return
    for ctl in ("reference", "c"):
        assert main(["simulate", "--design", NAME, "--controller", ctl, "--target", target, "--duration", "2",
                     "--json"]) == 0
    ref, c = (json.loads(block) for block in _json_blocks(capsys.readouterr().out))
    assert ref["settling_time_s"] == c["settling_time_s"] and ref["max_abs_u"] == c["max_abs_u"]


def _json_blocks(text: str) -> list[str]:
    dec = json.JSONDecoder()
    out, i = [], 0
    while i < len(text):
        if text[i].isspace():
            i += 1
            continue
        obj, j = dec.raw_decode(text, i)
        out.append(json.dumps(obj))
        i = j
    return out


def test_the_record_round_trips_exactly(design):
    rec = design.synthesis
    assert isinstance(rec, SynthesisRecord)
    assert parse_record(rec.to_bytes(), design).to_bytes() == rec.to_bytes()
