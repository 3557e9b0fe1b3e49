"""``codegen --help`` is fast because building the parser imports no numerics.

The parser needs only each command's help text and arguments; a command imports
its implementation (and scipy, sympy, jinja2, ...) when it runs. Timing ``--help``
on a shared machine would be flaky, so the tests check what it imports, which is
what makes it fast and is deterministic (the wall times are in
``benchmarks/bench_cli.py``).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from codegen.commands import REGISTRY

# numpy alone costs about 0.1 s to import; the others seconds between them (scipy.signal 2 s, sympy 0.7 s).
HEAVY = ("numpy", "scipy", "sympy", "matplotlib", "control", "cffi", "jinja2", "firmware_sim")


def _imported_after(code: str) -> set[str]:
    """Top-level packages in ``sys.modules`` of a fresh interpreter after running ``code``."""
    probe = (f"import json, sys\n{code}\n"
             "print(json.dumps(sorted({name.split('.')[0] for name in sys.modules})))\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.splitlines()[-1]))


def _help_of(argv: list[str]) -> str:
    """Code that prints the help of ``codegen ARGV`` to a throw-away stream the way the console script does."""
    return ("import contextlib, io\n"
            "from codegen.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n"
            f"        main({argv!r})\n"
            "    except SystemExit as exc:\n"
            "        assert exc.code == 0, exc.code\n")


def test_import_codegen_is_light():
    assert not _imported_after("import codegen") & set(HEAVY)


def test_building_the_parser_imports_no_numerics():
    imported = _imported_after("import codegen.cli\ncodegen.cli.build_parser()")
    assert not imported & set(HEAVY), sorted(imported & set(HEAVY))


@pytest.mark.parametrize("argv", [["--help"], ["--version"]] + [[name, "--help"] for name in REGISTRY],
                         ids=lambda argv: " ".join(argv))
def test_help_and_version_import_no_numerics(argv):
    imported = _imported_after(_help_of(argv))
    assert not imported & set(HEAVY), sorted(imported & set(HEAVY))


def test_a_command_imports_its_implementation_when_it_runs():
    # The other side of the rule: running a command reaches the heavy modules (here verify imports the
    # design reader, which then finds no such file: exit 2).
    imported = _imported_after("import contextlib, io\nfrom codegen.cli import main\n"
                               "with contextlib.redirect_stderr(io.StringIO()):\n"
                               "    assert main(['verify', '--target', 'q15', '--design', 'no-such.toml']) == 2\n")
    assert {"numpy", "scipy", "sympy"} <= imported
