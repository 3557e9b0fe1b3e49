"""Fuzz test of the design file: hostile and careless input never gets past the tool.

A seeded mutation corpus (:mod:`tests.fuzz.corpus`) over both shipped designs
and every field class runs through ``codegen design``, ``codegen build`` and
``codegen simulate`` in worker processes that cap their own memory and time
every case (:mod:`tests.fuzz.worker`). Every case must end in exit 0 (with C
that compiles under the strict flags, for build) or exit 2 with one line per
problem and nothing written; never a traceback, a Python warning, a hang or
unbounded memory.

``CODEGEN_FUZZ_CASES`` sets the cases per design (default 32, about a minute
on 2 cores; the deep lane is ``CODEGEN_FUZZ_CASES=400``); ``CODEGEN_FUZZ_SEED``
draws another corpus.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from .corpus import DESIGNS, make_cases

CASES = int(os.environ.get("CODEGEN_FUZZ_CASES", "32"))
SEED = int(os.environ.get("CODEGEN_FUZZ_SEED", "11"))
WORKERS = 2
WORKER = Path(__file__).with_name("worker.py")


def test_corpus_covers_every_field_class():
    # The classes are drawn round-robin: 16 cases per design hold every one (a smaller
    # CODEGEN_FUZZ_CASES, for a quick look, runs a subset).
    cases = make_cases(max(CASES, 16), SEED)
    for design in DESIGNS:
        classes = {c["class"] for c in cases if c["design"] == design}
        assert {"type", "extreme", "perturb", "list", "text", "free_text", "missing", "unknown",
                "nesting"} <= classes, (design, classes)
    assert "expression" in {c["class"] for c in cases if c["design"] == "qft_example"}
    assert make_cases(max(CASES, 16), SEED) == cases  # reproducible from the seed


@pytest.fixture(scope="module")
def verdicts(tmp_path_factory):
    """Run the whole corpus on two worker processes at once; {case id: verdict}."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to compile what the fuzzed builds emit")
    tmp = tmp_path_factory.mktemp("fuzz")
    cases = make_cases(CASES, SEED)
    env = dict(os.environ, PYTHONWARNINGS="always")
    procs = []
    for w in range(WORKERS):
        share = cases[w::WORKERS]
        (tmp / f"cases{w}.json").write_text(json.dumps(share))
        procs.append((share, tmp / f"results{w}.jsonl", subprocess.Popen(
            [sys.executable, str(WORKER), str(tmp / f"cases{w}.json"), str(tmp / f"results{w}.jsonl")],
            cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
    out: dict[str, dict] = {}
    for share, results, proc in procs:
        try:
            _, err = proc.communicate(timeout=60 * len(share) + 120)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
        records = [json.loads(line) for line in results.read_text().splitlines()] if results.exists() else []
        done = {r["id"]: r for r in records if "problems" in r}
        for r in records:
            if "started" in r and r["started"] not in done:   # the case the worker died or hung in
                done[r["started"]] = {"id": r["started"], "class": "?", "path": "?", "target": "?", "exits": {},
                                      "problems": [f"the worker died in this case (exit {proc.returncode}): "
                                                   f"{err[-1500:]}"]}
        assert proc.returncode == 0 or done, f"fuzz worker failed to start: {err[-2000:]}"
        out.update(done)
    return out


@pytest.mark.parametrize("design", DESIGNS)
def test_fuzzed_design_files(design, verdicts):
    ids = [c["id"] for c in make_cases(CASES, SEED) if c["design"] == design]
    missing = [i for i in ids if i not in verdicts]
    assert not missing, f"no verdict for {missing[:10]}"
    mine = [verdicts[i] for i in ids]
    failures = [f"{v['id']} [{v['class']} {v['path']} -> {v['target']}]: {p}" for v in mine for p in v["problems"]]
    assert not failures, f"{len(failures)} problem(s):\n" + "\n".join(failures[:40])


def test_the_corpus_reaches_the_compiler_and_the_closed_loop(verdicts):
    """A corpus that only ever hits validation proves little: some cases must build and run."""
    pend = [v for v in verdicts.values() if v["id"].startswith("pendulum/")]
    built = sum(v["exits"].get("build") == 0 for v in verdicts.values())
    simulated = sum(v["exits"].get("simulate") == 0 for v in pend)
    refused = sum(v["exits"].get("design") == 2 for v in verdicts.values())
    assert built >= CASES // 8 and simulated >= CASES // 16 and refused >= CASES // 2, (built, simulated, refused)
