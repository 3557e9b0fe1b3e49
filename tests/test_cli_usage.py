"""argparse's usage errors are the one field-form line of every other error, exit 2, nothing else printed."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from codegen.cli import main
from codegen.commands import REGISTRY

FIELD = re.compile(r"^codegen( [a-z]+)?: (--[a-z-]+|COMMAND|--[a-z-]+ \S+): "
                   r"(got .+, expected .+|missing, expected .+)$")


@pytest.mark.parametrize("argv,start", [
    (["build", "--target", "q7"], "codegen build: --target: got 'q7', expected one of float32, float64, q31, q15"),
    (["build"], "codegen build: --target: missing"),
    (["simulate", "--duration", "abc"], "codegen simulate: --duration: got 'abc', expected a number"),
    (["report", "--samples", "1.5"], "codegen report: --samples: got '1.5', expected a whole number"),
    (["verify", "--target"], "codegen verify: --target: missing, expected a value after it"),
    (["simulate", "--bogus", "1"], "codegen: --bogus 1: got an unknown option"),
    (["frob"], "codegen: COMMAND: got 'frob', expected one of " + ", ".join(REGISTRY)),
    ([], "codegen: COMMAND: missing"),
])
def test_usage_errors_are_one_line(argv, start, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(start) and FIELD.match(lines[0]), lines


def test_help_still_prints_the_usage():
    proc = subprocess.run([sys.executable, "-m", "codegen", "build", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: codegen build") and "--target" in proc.stdout
