"""Run fuzz cases through the real command line, in one process, and judge each.

Usage: ``python -m tests.fuzz.worker CASES.json RESULTS.jsonl`` (from the
repository root, or with the folder holding ``tests`` on ``sys.path``). The
worker caps its own address space (``CODEGEN_FUZZ_MEMORY_GIB``, default 3) so that
a case that would allocate without bound fails with MemoryError instead of
taking the machine, and times every case with ``SIGALRM``
(``CODEGEN_FUZZ_CASE_S``, default 60 s). Each case's verdict is appended to
the results file as soon as it is known, so the parent sees how far a worker
that died got.

For every case, in a fresh empty folder: ``codegen design --json``,
``codegen build --target T --out out`` (T is the case's ``target``, else it rotates over the four) and
``codegen simulate --json --duration 3`` (the closed loop on the plant). A
case passes when each command either

* exits 0, prints nothing on stderr, and (build) wrote C that compiles with
  gcc under the README's strict flags (``-std=c99 -Wall -Wextra -Wpedantic
  -Wconversion -Wshadow -Werror -ffp-contract=off``), or
* exits 2 with one or more stderr lines, each ``codegen CMD: path: got VALUE,
  expected WHAT`` (or ``path: missing, expected WHAT``), having written nothing;

and never raises (a traceback), issues a Python warning, or exceeds the time
or memory bound.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

TARGETS = ("float32", "float64", "q31", "q15")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow", "-Werror",
          "-ffp-contract=off", "-O1", "-c"]
LINE = re.compile(r"^codegen (design|build|simulate): \S.*: (got .+|missing), expected .+$")


class CaseTimeout(Exception):
    pass


def _alarm(signum, frame):
    raise CaseTimeout()


def _tree(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _run(argv: list[str], cwd: Path) -> dict:
    from codegen import cli

    out, err = io.StringIO(), io.StringIO()
    before = _tree(cwd)
    t0 = time.perf_counter()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with warnings.catch_warnings(record=True) as caught, \
                contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            warnings.simplefilter("always")
            try:
                rc = cli.main(argv)
                exc = None
            except SystemExit as e:   # argparse
                rc, exc = e.code, None
            except CaseTimeout:
                rc, exc = None, "timeout"
            except BaseException as e:  # noqa: BLE001 - any escape is the defect being looked for
                rc, exc = None, f"{type(e).__name__}: {str(e)[:300]}"
    finally:
        os.chdir(old)
    return {"argv": argv, "rc": rc, "exception": exc, "stderr": err.getvalue()[:4000],
            "warnings": [f"{w.category.__name__}: {str(w.message)[:200]}" for w in caught],
            "written": sorted(set(_tree(cwd)) - set(before)), "seconds": round(time.perf_counter() - t0, 2)}


def _problems(cmd: str, r: dict) -> list[str]:
    bad = []
    if r["exception"]:
        bad.append(f"{cmd}: raised {r['exception']}")
        return bad
    if r["warnings"]:
        bad.append(f"{cmd}: Python warnings {r['warnings'][:3]}")
    if r["rc"] == 0:
        if r["stderr"].strip():
            bad.append(f"{cmd}: exit 0 with stderr {r['stderr'][:300]!r}")
    elif r["rc"] == 2:
        lines = r["stderr"].splitlines()
        if not lines:
            bad.append(f"{cmd}: exit 2 with nothing on stderr")
        for line in lines:
            if not LINE.match(line):
                bad.append(f"{cmd}: stderr line not in the 'path: got VALUE, expected WHAT' form: {line[:300]!r}")
                break
        if r["written"]:
            bad.append(f"{cmd}: exit 2 but wrote {r['written'][:5]}")
    else:
        bad.append(f"{cmd}: exit status {r['rc']!r} (expected 0 or 2); stderr {r['stderr'][:300]!r}")
    return bad


def _compile(folder: Path) -> list[str]:
    bad = []
    sources = sorted(folder.rglob("*.c"))
    if not sources:
        return [f"build: exit 0 but no .c file under {folder}"]
    for src in sources:
        proc = subprocess.run(["gcc", *STRICT, "-I", str(src.parent), str(src), "-o", os.devnull],
                              capture_output=True, text=True, timeout=120)
        if proc.returncode != 0:
            bad.append(f"build: {src.name} does not compile under the strict flags: {proc.stderr[:400]!r}")
    return bad


def run_case(case: dict, index: int, tmp: Path) -> dict:
    work = tmp / f"case{index}"
    work.mkdir()
    design = tmp / f"case{index}.toml"
    design.write_text(case["text"], encoding="utf-8")
    target = case.get("target") or TARGETS[index % len(TARGETS)]
    bad: list[str] = []
    timings: dict[str, float] = {}
    exits: dict[str, object] = {}
    limit = int(os.environ.get("CODEGEN_FUZZ_CASE_S", "60"))
    for cmd, argv in (("design", ["design", "--json", "--design", str(design)]),
                      ("build", ["build", "--target", target, "--out", "out", "--design", str(design)]),
                      ("simulate", ["simulate", "--json", "--duration", "3", "--design", str(design)])):
        signal.alarm(limit)
        try:
            r = _run(argv, work)
        finally:
            signal.alarm(0)
        timings[cmd] = r["seconds"]
        exits[cmd] = r["rc"]
        bad += _problems(cmd, r)
        # design never writes; build writes only under --out (a payload's `touch pwned` shows up here).
        stray = [w for w in r["written"] if cmd != "build" or not (w == "out" or w.startswith("out/"))]
        if stray:
            bad.append(f"{cmd}: wrote outside its output: {stray[:5]}")
        if cmd == "build" and r["rc"] == 0 and not r["exception"]:
            bad += _compile(work / "out")
    return {"id": case["id"], "class": case["class"], "path": case["path"], "target": target,
            "problems": bad, "seconds": timings, "exits": exits}


def main(cases_file: str, results_file: str) -> int:
    gib = float(os.environ.get("CODEGEN_FUZZ_MEMORY_GIB", "3"))
    cap = int(gib * (1 << 30))
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    signal.signal(signal.SIGALRM, _alarm)
    cases = json.loads(Path(cases_file).read_text())
    with tempfile.TemporaryDirectory(prefix="codegen-fuzz-") as tmp, open(results_file, "a") as res:
        for i, case in enumerate(cases):
            res.write(json.dumps({"started": case["id"]}) + "\n")
            res.flush()
            verdict = run_case(case, i, Path(tmp))
            res.write(json.dumps(verdict) + "\n")
            res.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
