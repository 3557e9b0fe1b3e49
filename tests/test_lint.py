"""Lint and type check: ``ruff check`` and ``mypy`` with the configuration in pyproject.toml.

.ci/run runs both too; here they are part of README's one test command. Each tool runs
as ``python -m TOOL`` from this interpreter (the versions the test extra installed), from
the repository root so that pyproject.toml's ``[tool.ruff]`` and ``[tool.mypy]`` apply.
The planted-finding tests prove that the configuration selects the rules it claims, so a
clean run means something.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# What .ci/run lints (examples/ joins when it exists).
RUFF_PATHS = [p for p in ("codegen", "firmware_sim", "tests", "benchmarks", "examples") if (ROOT / p).is_dir()]


def _tool(module: str) -> None:
    if not (ROOT / "pyproject.toml").exists():
        pytest.skip("not run from a source checkout")
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not installed (pip install -e '.[test]' installs it)")


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def test_ruff_finds_nothing():
    _tool("ruff")
    res = _run("ruff", "check", "--no-cache", *RUFF_PATHS)
    assert res.returncode == 0, res.stdout + res.stderr


def test_mypy_finds_nothing(tmp_path):
    _tool("mypy")
    res = _run("mypy", "--cache-dir", str(tmp_path / "mypy-cache"))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Success: no issues found" in res.stdout


def test_mypy_checks_both_packages():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert set(config["files"]) == {"codegen", "firmware_sim"}
    assert config["check_untyped_defs"] is True


PLANTED = '''\
from typing import List
import os


def f(x=[]):
    l = List
    return x == None


def g(values):
    fn = lambda v: v
    for i in range(3):
        pass
    return fn
'''
# rule family -> a code the planted file triggers (F401 unused import, E741 ambiguous name,
# E711 comparison to None, E731 lambda assignment, B006 mutable default, B007 unused loop
# variable, UP035 deprecated typing import, W292 no newline at the end).
PLANTED_CODES = {"F401", "E741", "E711", "E731", "B006", "B007", "UP035", "W292"}


def test_ruff_configuration_selects_the_rule_families(tmp_path):
    _tool("ruff")
    bad = tmp_path / "planted.py"
    bad.write_text(PLANTED.rstrip("\n"))
    res = _run("ruff", "check", "--no-cache", "--config", str(ROOT / "pyproject.toml"),
               "--output-format", "concise", str(bad), cwd=tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    found = {word for line in res.stdout.splitlines() for word in line.split() if word in PLANTED_CODES}
    assert found == PLANTED_CODES, res.stdout


def test_mypy_configuration_reports_a_type_error(tmp_path):
    _tool("mypy")
    bad = tmp_path / "planted.py"
    # Inside an unannotated function: found only with check_untyped_defs.
    bad.write_text("def f():\n    x: int = 'text'\n    return x\n")
    res = _run("mypy", "--config-file", str(ROOT / "pyproject.toml"), "--cache-dir", str(tmp_path / "cache"),
               str(bad), cwd=tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "planted.py:2: error: Incompatible types in assignment" in res.stdout, res.stdout
