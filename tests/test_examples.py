"""The API's documented examples run (issue 12, items 2 and 3).

* every ``>>>`` example in the package's docstrings, through :mod:`doctest`;
* every script in ``examples/``, as a user runs it (a fresh interpreter, in an empty folder).
"""

from __future__ import annotations

import doctest
import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _modules_with_examples() -> list[str]:
    out = []
    for pkg in ("codegen", "firmware_sim"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if ">>>" in path.read_text() and path.name != "__main__.py":
                parts = list(path.relative_to(ROOT).with_suffix("").parts)
                if parts[-1] == "__init__":
                    parts.pop()
                out.append(".".join(parts))
    return out


def test_the_api_has_examples():
    mods = _modules_with_examples()
    assert {"codegen", "codegen.api", "codegen.lti"} <= set(mods), mods


@pytest.mark.parametrize("module", _modules_with_examples())
def test_docstring_examples(module):
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, report=True,
                             verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {module}"


EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
README_BLOCKS = re.findall(r"^```python\n(.*?)^```$", (ROOT / "README.md").read_text(), re.S | re.M)


def test_the_readme_has_python_blocks():
    assert README_BLOCKS


@pytest.mark.parametrize("block", range(len(README_BLOCKS)))
def test_readme_python_block_runs(block, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONWARNINGS": "error"}
    proc = subprocess.run([sys.executable, "-c", README_BLOCKS[block]], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert not proc.stderr.strip(), proc.stderr[-3000:]


def test_there_are_examples():
    assert EXAMPLES, "examples/ has no script"


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_script_runs(script, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONWARNINGS": "error"}
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "out")], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert not proc.stderr.strip(), proc.stderr[-3000:]
    assert "identical" in proc.stdout
