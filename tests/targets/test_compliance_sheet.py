"""The compliance sheet (issue 14, item 6) and the mirrored layout on the emulated parts.

``codegen build --measure`` measures the generated C on every Cortex-M part of its target and
writes the sheet into the header and the manifest. The sheet's figures are those of an
independent measurement of the same trace (QEMU counts deterministically); its RAM is the
manifest's state size; the code is the same as an unmeasured build's; a second measured build
is byte-identical; ``codegen check`` takes a committed sheet as data, and a tampered one is
refused in one line. The mirrored layout runs bit-identical to the Python reference and the host
on every part, and costs fewer instructions than the compact one on the float targets.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import pytest

import codegen
from codegen.cli import main
from codegen.design import builtin_design_names, load_design
from codegen.emit.compliance import check_sheet, compliance_doc
from codegen.emit.render import TARGETS
from codegen.errors import BuildError, ToolchainError
from codegen.numeric import numeric_target
from codegen.proof.compliance import SHEET_STEPS
from codegen.tables import controller_tables
from codegen.proof.cortex_m import (measure_figures, measurement_trace, ram_bytes, record_trace, replay_reference,
                                    run_on_target)

DESIGNS = [d for d in builtin_design_names() if d != "qft_example"]
ROW = re.compile(r"^ \*   (\w+)\s+(-O\w)\s+([\d.]+) \((\d+)-(\d+)\)\s+(\d+)\s+(\d+)\s+(\d+)\s+(\d+)$", re.M)


def _header(folder: Path) -> str:
    return next(p for p in folder.glob("*.h") if p.name != "cg_runtime.h").read_text()


@pytest.mark.qemu
def test_measured_build_states_what_an_independent_measurement_finds(tmp_path):
    design = load_design("builtin:pendulum")
    folder = codegen.build(design, "float32", tmp_path / "out", measure=True)
    manifest = json.loads((folder / "manifest.json").read_text())
    sheet = manifest["compliance"]
    assert [(p["part"], p["opt"]) for p in sheet["parts"]] == [(m, o) for m in numeric_target("float32").parts
                                                                for o in ("-O2", "-Os")]
    # the header prints the manifest's rows
    rows = ROW.findall(_header(folder))
    assert [(r[0], r[1], float(r[2]), *map(int, r[3:])) for r in rows] == [
        (p["part"], p["opt"], p["instructions_per_step"], p["instructions_min"], p["instructions_max"],
         p["stack_bytes"], p["flash_bytes"], p["const_bytes"], p["ram_bytes"]) for p in sheet["parts"]]
    # the figures are an independent measurement's, on the same trace
    trace = measurement_trace(record_trace(design, "float32", duration_s=SHEET_STEPS / 1000 + 1.0,
                                           only=("square shaped",)), steps=SHEET_STEPS)
    f = measure_figures(design, "float32", "m4f", "-O2", trace, tmp_path / "again")
    first = sheet["parts"][0]
    assert first["instructions_per_step"] == round(f.instructions_per_step, 1)
    assert (first["instructions_min"], first["instructions_max"]) == (f.instructions_min, f.instructions_max)
    assert (first["stack_bytes"], first["flash_bytes"], first["ram_bytes"]) == (f.stack_bytes, f.flash_bytes,
                                                                               ram_bytes(f))
    assert first["ram_bytes"] == manifest["sizes"]["state_bytes"]
    if sheet["misra"]["checked"]:
        assert sheet["misra"]["outside_record"] == 0
    # the code is an unmeasured build's; the measured build is reproducible; check accepts the sheet
    plain = codegen.generate(design, "float32")
    assert (folder / "pendulum_f32.c").read_bytes() == plain["pendulum_f32.c"]
    again = codegen.build(design, "float32", tmp_path / "again-out", measure=True)
    assert {p.name: p.read_bytes() for p in again.iterdir()} == {p.name: p.read_bytes() for p in folder.iterdir()}
    for t in ("float64", "q31", "q15"):
        codegen.build(design, t, tmp_path / "out")
    assert main(["check", "--design", "builtin:pendulum", "--out", str(tmp_path / "out")]) == 0


def _sheet(design, target: str, **change) -> dict:
    """A well-formed sheet for ``design`` on ``target`` (made-up figures, the build's RAM and code digest)."""
    from codegen.emit.compliance import code_digest
    from codegen.emit.render import render_context

    ram = render_context(design, target)["state_bytes"]
    sheet = {"version": 1, "steps": 100, "code_sha256": code_digest(codegen.generate(design, target)),
             "toolchain": {"gcc": "g */ int evil;", "binutils": "b", "qemu": "q"},
             "misra": {"checked": False, "reason": "r"},
             "parts": [{"part": p, "opt": "-O2", "instructions_per_step": 1.0, "instructions_min": 1,
                        "instructions_max": 1, "stack_bytes": 1, "flash_bytes": 1, "const_bytes": 1, "ram_bytes": ram}
                       for p in numeric_target(target).parts]}
    sheet.update(change)
    return sheet


def test_a_tampered_sheet_is_refused_in_one_line(tmp_path, capsys):
    design = load_design("builtin:pendulum")
    good = _sheet(design, "float32")
    text = codegen.generate(design, "float32", compliance=good)["pendulum_f32.h"].decode()
    assert " *   compiler: g * / int evil;" in text and "*/ int evil" not in text   # the comment stays open
    for path, value, pattern in [
            ("part", "m4f */ #include <x>",
             r"^compliance\.parts\[0\]\.part: got 'm4f \*/ #include <x>', expected a part name \(lower-case"),
            ("part", "m3", r"^compliance\.parts\[0\]\.part: got 'm3', expected one of m4f$"),   # another target's part
            ("opt", "-O3", r"^compliance\.parts\[0\]\.opt: got '-O3', expected one of -O2, -Os$"),
            ("ram_bytes", 5, r"^compliance\.parts\[0\]\.ram_bytes: got 5, expected \d+, this build's state")]:
        bad = json.loads(json.dumps(good))
        bad["parts"][0][path] = value
        with pytest.raises(BuildError, match=pattern):
            codegen.generate(design, "float32", compliance=bad)
    with pytest.raises(BuildError, match=r"^compliance: got \[\], expected a table with version = 1$"):
        check_sheet([])
    # a committed manifest with a tampered sheet: `codegen check` says so in one line, exit 2
    root = tmp_path / "gen"
    for t in TARGETS:
        codegen.build(design, t, root)
    m = root / "pendulum" / "float32" / "manifest.json"
    doc = json.loads(m.read_text())
    doc["compliance"] = {**good, "steps": -5}
    m.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["check", "--design", "builtin:pendulum", "--out", str(root)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"codegen check: {m}: compliance.steps: got -5, expected"), err
    # nested too deeply for the JSON reader: the manifest is unreadable, reported by the diff (stale, exit 1)
    m.write_text("[" * 100_000 + "]" * 100_000)
    assert main(["check", "--design", "builtin:pendulum", "--out", str(root)]) == 1


def test_a_sheet_measured_on_other_code_is_stale(tmp_path, capsys):
    design = load_design("builtin:pendulum")
    root = tmp_path / "gen"
    for t in TARGETS:
        codegen.build(design, t, root)
    folder = root / "pendulum" / "q31"
    sheet = _sheet(design, "q31")
    codegen.write_files(codegen.generate(design, "q31", compliance=sheet), folder)
    assert main(["check", "--design", "builtin:pendulum", "--out", str(root)]) == 0
    # the same sheet claimed for other code: the folder is consistent, but its sheet is stale
    other = {**sheet, "code_sha256": "0" * 64}
    codegen.write_files(codegen.generate(design, "q31", compliance=other), folder)
    capsys.readouterr()
    assert main(["check", "--design", "builtin:pendulum", "--out", str(root)]) == 1
    out = capsys.readouterr().out
    assert f"stale: {folder}: its compliance sheet was measured on other code" in out
    assert "--measure`" in out


def test_without_the_toolchain_measure_says_why_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from codegen import targets

    monkeypatch.setattr(targets, "toolchain_available", lambda: (False, "not found on PATH: qemu-system-arm"))
    with pytest.raises(ToolchainError, match="qemu-system-arm"):
        codegen.measure(load_design("builtin:pendulum"), "q31")
    status = main(["build", "--target", "q31", "--out", str(tmp_path / "o"), "--measure"])
    err = capsys.readouterr().err.splitlines()
    assert status != 0 and len(err) == 1 and "qemu-system-arm" in err[0]
    assert not (tmp_path / "o").exists()


def test_measure_arguments_are_checked():
    d = load_design("builtin:pendulum")
    with pytest.raises(codegen.DesignError, match=r"^opts: got \('-O3',\)"):
        codegen.measure(d, "float32", opts=("-O3",))
    with pytest.raises(codegen.DesignError, match="^steps: got 5"):
        codegen.measure(d, "float32", steps=5)


def test_the_unmeasured_header_says_where_the_figures_come_from():
    ctx = {"state_type": "x_t", "state_bytes": 10, "file_c": "x.c", "const_table_bytes": 3}
    assert "`codegen build --measure` writes them here" in compliance_doc(ctx, None)


# Every shipped design measured, each on one target, the targets taken in turn (every target appears).
SHEET_CASES = [(d, TARGETS[i % len(TARGETS)]) for i, d in enumerate(DESIGNS)]


@pytest.mark.qemu
@pytest.mark.slow
@pytest.mark.parametrize("name,target", SHEET_CASES)
def test_every_shipped_design_gets_a_sheet(name, target):
    design = load_design(f"builtin:{name}")
    try:
        codegen.generate(design, target)
    except BuildError as e:
        pytest.skip(f"{name} {target}: refused by the generator: {e}")
    sheet = codegen.measure(design, target, opts=("-O2",), steps=500)
    from codegen.emit.render import render_context
    from codegen.targets import part_with_room

    state = render_context(design, target)["state_bytes"]
    assert [p["part"] for p in sheet["parts"]] == [part_with_room(p, state) for p in numeric_target(target).parts]
    for p in sheet["parts"]:
        assert 0 < p["instructions_min"] <= p["instructions_per_step"] <= p["instructions_max"]
        assert p["ram_bytes"] > 0 and p["flash_bytes"] > p["const_bytes"] > 0 and p["stack_bytes"] > 0
    if sheet["misra"]["checked"]:
        assert sheet["misra"]["outside_record"] == 0


def _mirrored(design):
    need = 2 * controller_tables(design).shaper.buffer_samples
    return replace(design, shaper=replace(design.shaper, layout="mirrored",
                                          max_buffer_samples=max(need, design.shaper.max_buffer_samples)))


@pytest.mark.qemu
@pytest.mark.parametrize("target", ["float32", pytest.param("q15", marks=pytest.mark.slow)])
def test_mirrored_layout_is_bit_identical_on_every_part(tmp_path, target):
    """float32 (the unrolled float stages) and q15 (the fixed-point ones, on the M3 and the M0); every target
    runs the mirrored layout against the reference on the host (test_shaper_layout.py)."""
    design = _mirrored(load_design("builtin:pendulum"))
    trace = record_trace(design, target, 4.0)
    expected = replay_reference(design, trace)
    for machine in numeric_target(target).parts:
        run = run_on_target(design, target, machine, "-O2", trace, expected, tmp_path / machine)
        assert run.mismatches_vs_reference == 0 and run.mismatches_vs_host == 0, run


@pytest.mark.qemu
@pytest.mark.parametrize("target,machine", [("float32", "m4f"), pytest.param("float64", "m7", marks=pytest.mark.slow)])
def test_mirrored_layout_costs_fewer_instructions_on_the_float_parts(tmp_path, target, machine):
    base = load_design("builtin:pendulum")
    trace = measurement_trace(record_trace(base, target, duration_s=4.0, only=("square shaped",)), steps=1500)
    compact = measure_figures(base, target, machine, "-O2", trace, tmp_path / "c")
    mirrored = measure_figures(_mirrored(base), target, machine, "-O2", trace, tmp_path / "m")
    taps = controller_tables(base).shaper.taps   # the wrap test of every tap is gone: at least 1 instruction each
    assert mirrored.instructions_per_step < compact.instructions_per_step - taps, (compact, mirrored)
    assert mirrored.state_bytes > compact.state_bytes


GENERATED = Path(__file__).resolve().parents[2] / "generated"


@pytest.mark.qemu
@pytest.mark.parametrize("target", ["float32", pytest.param("q31", marks=pytest.mark.slow)])
def test_the_committed_sheets_are_true(target):
    """The compliance sheets committed in generated/pendulum/ are what the same toolchain measures now."""
    from codegen import targets

    manifest = json.loads((GENERATED / "pendulum" / target / "manifest.json").read_text())
    committed = manifest.get("compliance")
    assert committed is not None, "generated/pendulum/ is built with --measure (README, The generated C)"
    from codegen.proof.compliance import misra_checker

    now = {k: targets.versions()[k] for k in ("gcc", "binutils", "qemu")}
    if committed["toolchain"] != now or committed["misra"].get("checker") != misra_checker():
        pytest.skip(f"the sheet was measured with {committed['toolchain']} and {committed['misra'].get('checker')}, "
                    f"this machine has {now} and {misra_checker()}")
    assert codegen.measure(load_design("builtin:pendulum"), target) == committed
