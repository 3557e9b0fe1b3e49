"""The generated files: warning-free under gcc and clang, exact literals, reproducible
bytes, a provenance header without timestamps, the committed generated/ folder, and
the README's firmware loop compiled against the header alone."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from codegen.cbuild import build_module
from codegen.cli import main
from codegen.design import load_design_text
from codegen.emit.literals import c_double, c_float
from codegen.emit.render import api_section, generate, render_context
from codegen.emit.writer import write_tree
from shipped import without_tables

ROOT = Path(__file__).resolve().parents[2]
WARNINGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow", "-Werror",
            "-ffp-contract=off", "-O2", "-c"]


def _variant(builtin_text: str, *edits: tuple[str, str]):
    text = builtin_text
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    return load_design_text(text.encode(), "variant.toml")


def _no_shaper(text: str) -> str:
    """The design text without its [shaper] tables."""
    return without_tables(text, "[shaper")


@pytest.fixture(scope="module")
def variants(design, builtin_text):
    return {
        "builtin": design,
        "sparse-10ms": _variant(builtin_text, ('structure = "cascade"', 'structure = "sparse"'),
                                ("\nperiod_s = 0.001  ", "\nperiod_s = 0.01   ")),
        "counter32": _variant(builtin_text, ("counter_bits = 16", "counter_bits = 32")),
        "no-shaper": load_design_text(_no_shaper(builtin_text).encode(), "variant.toml"),
    }


# The fast lane: every variant with gcc and the built-in design with clang; the full run: every pair.
@pytest.mark.parametrize("variant,cc", [(v, cc) if cc == "gcc" or v == "builtin"
                                        else pytest.param(v, cc, marks=pytest.mark.slow)
                                        for cc in ("gcc", "clang")
                                        for v in ("builtin", "sparse-10ms", "counter32", "no-shaper")])
def test_compiles_without_a_warning(tmp_path, variants, target, cc, variant):
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} is not installed")
    files = generate(variants[variant], target)
    write_tree(tmp_path / "out", files)
    c_files = sorted(p.name for p in (tmp_path / "out").glob("*.c"))
    proc = subprocess.run([cc, *WARNINGS, *c_files], cwd=tmp_path / "out", capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_literals_convert_back_to_the_same_bits():
    rng = np.random.default_rng(5)
    values = np.concatenate([rng.normal(size=300) * 10.0 ** rng.integers(-12, 12, 300),
                             [0.0, -0.0, 1.0, 5e-6, 1310.72, 32768.5, 2.0 ** -126, 3.4028234e38, 1e-45]])
    f32 = ",".join(c_float(v) for v in values)
    f64 = ",".join(c_double(v) for v in values)
    n = len(values)
    mod = build_module("literal_check", f"extern const float F[{n}]; extern const double D[{n}];",
                       f"const float F[{n}] = {{{f32}}}; const double D[{n}] = {{{f64}}};")
    got32 = np.frombuffer(mod.ffi.buffer(mod.lib.F), dtype=np.float32)
    got64 = np.frombuffer(mod.ffi.buffer(mod.lib.D), dtype=np.float64)
    assert np.array_equal(got32.view(np.uint32), values.astype(np.float32).view(np.uint32))
    assert np.array_equal(got64.view(np.uint64), values.astype(np.float64).view(np.uint64))


def test_output_is_reproducible_and_has_provenance(design, target):
    a = generate(design, target)
    b = generate(design, target)
    assert a == b
    ctx = render_context(design, target)
    header = a[ctx["file_h"]].decode()
    assert design.sha256 in header and "codegen" in header
    for name, data in a.items():
        text = data.decode()
        assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", text), f"{name} looks time-stamped"
        assert "\r" not in text
    manifest = json.loads(a["manifest.json"])
    assert manifest["design"]["sha256"] == design.sha256
    assert set(manifest["files"]) == set(a) - {"manifest.json"}


@pytest.mark.slow   # two builds in fresh processes; the fast lane's `codegen check` test compares with committed bytes
def test_generation_in_a_fresh_process_gives_the_same_bytes(tmp_path, design, target):
    one, two = tmp_path / "one", tmp_path / "two"
    for out in (one, two):
        subprocess.run([sys.executable, "-m", "codegen", "build", "--target", target, "--out", str(out)], check=True,
                       capture_output=True)
    files_one = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
    assert files_one == sorted(p.relative_to(two) for p in two.rglob("*") if p.is_file())
    assert all((one / f).read_bytes() == (two / f).read_bytes() for f in files_one)
    assert write_tree(one / design.name / target, generate(design, target)) is False, "rebuild must change nothing"


def test_state_size_in_manifest_is_the_compilers(built, target):
    files, ctx, gen = built[target]
    assert gen.ffi.sizeof(ctx["state_type"]) == ctx["state_bytes"]
    manifest = json.loads(files["manifest.json"])
    assert manifest["sizes"]["state_bytes"] == ctx["state_bytes"]


def test_cdef_is_the_headers_api_section(built, target):
    files, ctx, gen = built[target]
    api = api_section(files[ctx["file_h"]].decode())
    for fn in ("init", "reset", "step", "set_shaper", "sensor_update", "shaper_step", "prefilter_step",
               "controller_step"):
        assert f"{ctx['prefix']}_{fn}_{ctx['sfx']}(" in api
        assert callable(gen.fn(fn))
    assert "#" not in api, "the API section must be plain declarations"


def test_committed_generated_folder_is_current():
    if not (ROOT / "generated").is_dir():
        pytest.skip("not run from a source checkout")
    proc = subprocess.run([sys.executable, "-m", "codegen", "check", "--out", str(ROOT / "generated")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_check_detects_a_stale_file(tmp_path, design):
    from codegen.emit.render import TARGETS

    out = tmp_path / "gen"
    for t in TARGETS:
        write_tree(out / design.name / t, generate(design, t))
    assert main(["check", "--out", str(out)]) == 0
    victim = out / design.name / "float32" / "pendulum_f32.c"
    victim.write_text(victim.read_text().replace("0.956277f", "0.956278f"))
    assert main(["check", "--out", str(out)]) == 1


def test_bad_design_writes_nothing(tmp_path, builtin_text, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(builtin_text.replace("counter_bits = 16", "counter_bits = 17"))
    out = tmp_path / "out"
    assert main(["build", "--target", "float32", "--design", str(bad), "--out", str(out)]) == 2
    assert not out.exists()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def _readme_firmware_loop() -> str:
    readme = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- firmware-loop -->\s*```c\n(.*?)```", readme, re.S)
    assert m, "README.md must hold the firmware loop between <!-- firmware-loop --> and a ```c block"
    return m.group(1)


def test_readme_firmware_loop_runs_from_the_header_alone(tmp_path, design):
    if not (ROOT / "README.md").exists():
        pytest.skip("not run from a source checkout")
    loop = _readme_firmware_loop()
    assert len(loop.strip().splitlines()) <= 24
    out = tmp_path / "fw"
    write_tree(out, generate(design, "float32"))
    (out / "main.c").write_text(loop)
    # The board: a counter that follows the commanded force crudely, a knob at 0.3 m, 5,000 ticks.
    (out / "board.c").write_text("""
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
static uint32_t ticks, counter = 40000u, last_code;
uint32_t read_encoder_counter(void) { return counter; }
float read_operator_knob_m(void) { return 0.3f; }
void write_dac(uint32_t code) { last_code = code; counter += (code > 32768u) ? 3u : 0u; }
void wait_for_1ms_tick(void) {
    if (++ticks > 5000u) { printf("%u %u\\n", (unsigned)last_code, (unsigned)counter); exit(0); }
}
""")
    exe = out / "fw"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-O2", "-o", str(exe),
                    "main.c", "board.c", "pendulum_f32.c", "cg_encoder.c", "cg_f32.c", "-lm"], cwd=out, check=True)
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=10)
    assert proc.returncode == 0
    code, counter = map(int, proc.stdout.split())
    assert counter > 40000, "the loop must have pushed the axis towards the 0.3 m reference"
    assert 0 <= code <= 65535


def test_builds_are_cached_by_content(design, tmp_path, monkeypatch):
    from codegen.proof.cmodule import load_generated

    monkeypatch.setenv("CODEGEN_CACHE_DIR", str(tmp_path / "cache"))
    files = generate(design, "float64")
    ctx = render_context(design, "float64")
    first = load_generated(files, ctx, name_suffix="_cachetest")
    again = load_generated(files, ctx, name_suffix="_cachetest")
    assert first.module.compiled and not again.module.compiled
    assert first.module.path == again.module.path
    changed = dict(files)
    changed[ctx["file_c"]] = files[ctx["file_c"]] + b"\n/* a change */\n"
    other = load_generated(changed, ctx, name_suffix="_cachetest")
    assert other.module.compiled and other.module.path != first.module.path
