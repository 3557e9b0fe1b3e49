"""Compile the DAQ folder's programs and library with its own Makefile, cached by content hash.

The build folder is named after a SHA-256 of the folder's files, the make goal and the
compiler's version line, so a repeated run reuses the binaries; a build happens in a private
temporary folder that is renamed into place whole (two processes building the same folder at
once cannot see a half-built one).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from codegen.cbuild import cache_dir, compiler_version
from codegen.errors import BuildError, ToolchainError

__all__ = ["build_daq", "GOALS"]

GOALS = ("sim", "comedi", "library")


def _key(files: dict[str, bytes], goal: str, cc: str) -> str:
    h = hashlib.sha256()
    h.update(f"daq-build-1\0{goal}\0{compiler_version(cc)}\0".encode())
    for name in sorted(files):
        h.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return h.hexdigest()[:32]


def _make_goal(ctx: dict, goal: str) -> str:
    return {"sim": ctx["program_sim"], "comedi": ctx["program_comedi"], "library": ctx["library"]}[goal]


def build_daq(files: dict[str, bytes], ctx: dict, goal: str) -> Path:
    """The built program (``goal`` ``"sim"`` or ``"comedi"``) or shared library (``"library"``) of a DAQ folder.

    ``files`` are :func:`codegen.daq.emit.daq_files`' output, ``ctx`` its context
    (:func:`codegen.daq.emit.daq_context`). Needs ``make`` and a C compiler (``$CC``, default ``cc``);
    the comedi program also libcomedi (Debian: libcomedi-dev).
    """
    if goal not in GOALS:
        raise ValueError(f"goal: got {goal!r}, expected one of {GOALS}")
    if goal == "comedi" and not ctx["daq_comedi"]:
        if ctx["actuator"] != "dac":
            raise BuildError(f"actuator.kind: got {ctx['actuator']!r}, expected 'dac' for the comedi backend (it "
                             "writes an analog output)")
        raise BuildError("daq.comedi.analog_in: missing, expected the ADC sensor's input channel for the comedi "
                         "backend")
    cc = os.environ.get("CC", "cc")
    for tool in ("make", cc):
        if shutil.which(tool) is None:
            raise ToolchainError(f"daq build: {tool!r} not found (Debian: apt install make gcc)")
    target = _make_goal(ctx, goal)
    folder = cache_dir() / "daq" / _key(files, goal, cc)
    built = folder / "build" / target
    if built.exists():
        return built
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=folder.parent))
    moved = False
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        p = subprocess.run(["make", "-s", f"CC={cc}", "BUILD=build", f"build/{target}"], cwd=tmp, capture_output=True,
                           text=True, timeout=300)
        if p.returncode != 0:
            detail = (p.stderr or p.stdout).strip().splitlines()
            hint = " (Debian: apt install libcomedi-dev)" if goal == "comedi" and "comedilib.h" in p.stderr else ""
            raise ToolchainError(f"daq build: make {target} failed{hint}: {detail[-1] if detail else p.returncode}")
        try:
            os.rename(tmp, folder)
            moved = True
        except OSError:
            if not built.exists():      # not another process's finished build
                raise
        return built
    finally:
        if not moved:
            shutil.rmtree(tmp, ignore_errors=True)
