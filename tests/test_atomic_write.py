"""A write killed at any step leaves the target folder in place with the old or the new complete set.

Each case writes an old set, then runs the write of a new set in a subprocess
that SIGKILLs itself at one step (:data:`codegen.emit.writer._STEP_HOOK`), in
both ways of replacing (one directory exchange; file by file where the file
system cannot exchange). After the kill the folder exists and holds a complete
set; the next write removes or completes the leftovers.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from codegen.emit import writer
from codegen.emit.writer import INCOMING, MANIFEST, foreign_files, read_tree, with_manifest, write_tree

ROOT = Path(__file__).resolve().parents[1]

OLD = {"a.c": b"old a\n", "sub/b.h": b"old b\n", "gone.txt": b"only in the old set\n"}
NEW = {"a.c": b"new a\n", "sub/b.h": b"new b\n", "sub/deeper/c.inc": b"added\n", "z.mk": b"z\n"}

KILLER = """
import json, os, signal, sys
from pathlib import Path
from codegen.emit import writer

folder, files, step, nth, mode = sys.argv[1:6]
files = {k: v.encode() for k, v in json.loads(files).items()}
seen = [0]

def hook(name):
    if name == step:
        seen[0] += 1
        if seen[0] == int(nth):
            os.kill(os.getpid(), signal.SIGKILL)

writer._STEP_HOOK = hook
if mode == "file-by-file":
    writer._exchange = lambda a, b: False
writer.write_tree(Path(folder), files)
sys.exit(3)  # the step was never reached
"""

STEPS = {
    "exchange": [("sibling-created", 1), ("file-written", 1), ("file-written", 3), ("manifest-written", 1),
                 ("exchanged", 1), ("remove-file", 1), ("remove-file", 3), ("done", 1)],
    "file-by-file": [("sibling-created", 1), ("file-written", 2), ("manifest-written", 1), ("committed", 1),
                     ("move-file", 1), ("move-file", 3), ("remove-file", 1), ("manifest-moved", 1), ("done", 1)],
}
CASES = [(mode, step, nth) for mode, steps in STEPS.items() for step, nth in steps]


def _run_killed(folder: Path, files: dict, step: str, nth: int, mode: str) -> subprocess.CompletedProcess:
    text = json.dumps({k: v.decode() for k, v in files.items()})
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-c", KILLER, str(folder), text, step, str(nth), mode],
                          capture_output=True, text=True, timeout=60, env=env)


def _visible(folder: Path) -> dict:
    return {k: v for k, v in read_tree(folder).items() if not k.startswith(INCOMING + "/")}


@pytest.mark.parametrize("mode, step, nth", CASES, ids=[f"{m}-{s}-{n}" for m, s, n in CASES])
def test_kill_at_every_step_leaves_a_complete_set(tmp_path, monkeypatch, mode, step, nth):
    if mode == "file-by-file":
        monkeypatch.setattr(writer, "_exchange", lambda a, b: False)
    folder = tmp_path / "out" / "target"
    assert write_tree(folder, OLD)
    old, new = with_manifest(OLD), with_manifest(NEW)
    proc = _run_killed(folder, NEW, step, nth, mode)
    assert proc.returncode == -signal.SIGKILL, proc.stderr

    assert folder.is_dir()                       # never missing
    visible = _visible(folder)
    if mode == "exchange" or not (folder / INCOMING).exists():
        assert visible in (old, new)             # exactly one complete set under the final names
    else:                                        # committed: the new set is complete, part of it still incoming
        merged = {**visible, **read_tree(folder / INCOMING)}
        assert {k: merged.get(k) for k in NEW} == NEW
    assert foreign_files(folder) == []           # still recognized as codegen's: the rerun is not refused

    write_tree(folder, NEW)                      # the rerun (it may find its work done by the recovery)
    assert read_tree(folder) == new
    assert sorted(os.listdir(folder.parent)) == ["target"]   # leftovers removed
    assert not (folder / INCOMING).exists() and not (folder / "gone.txt").exists()


def test_kill_of_a_real_build_between_exchange_and_cleanup(tmp_path, builtin_text):
    """``codegen build`` of a changed design, killed right after the swap: the new set, and a rerun cleans up."""
    from codegen.cli import main

    out = tmp_path / "gen"
    assert main(["build", "--target", "float32", "--out", str(out)]) == 0
    target = out / "pendulum" / "float32"
    old = read_tree(target)
    variant = tmp_path / "variant.toml"
    assert "counter_bits = 16" in builtin_text
    variant.write_text(builtin_text.replace("counter_bits = 16", "counter_bits = 32", 1))
    script = ("import os, signal, sys\nfrom codegen.emit import writer\n"
              "writer._STEP_HOOK = lambda s: s == 'exchanged' and os.kill(os.getpid(), signal.SIGKILL)\n"
              "from codegen.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run([sys.executable, "-c", script, "build", "--target", "float32", "--design", str(variant),
                           "--out", str(out)], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    killed = read_tree(target)
    assert killed != old and MANIFEST in killed and foreign_files(target) == []
    assert len([p for p in os.listdir(target.parent) if p != "float32"]) == 1      # the old set, awaiting removal
    assert main(["build", "--target", "float32", "--design", str(variant), "--out", str(out)]) == 0
    assert read_tree(target) == killed and sorted(os.listdir(target.parent)) == ["float32"]


def test_a_failing_write_leaves_the_old_folder_and_nothing_else(tmp_path, monkeypatch):
    folder = tmp_path / "target"
    write_tree(folder, OLD)
    real = writer._write_file
    calls = []

    def full_disk(path, data):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device", str(path))
        real(path, data)

    monkeypatch.setattr(writer, "_write_file", full_disk)
    with pytest.raises(writer.BuildError) as exc:
        write_tree(folder, NEW, option="--out")
    assert str(exc.value) == (f"{folder}: got ENOSPC (No space left on device), expected a folder codegen can write "
                              f"(given by --out)")
    assert read_tree(folder) == with_manifest(OLD) and sorted(os.listdir(tmp_path)) == ["target"]
    with pytest.raises(writer.BuildError):
        calls.clear()
        write_tree(tmp_path / "a" / "b" / "new", NEW)
    assert sorted(os.listdir(tmp_path)) == ["target"]          # the parents it made are gone again
