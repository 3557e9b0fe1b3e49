"""``codegen study`` on the command line: a summary and a table, bad input one line and exit 2."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time

import pytest

from codegen.cli import main

FIELD = re.compile(r"^codegen study: (--[a-z-]+|plant): (got .+, expected .+|missing, expected .+)$")
BASE = ["study", "--design", "builtin:gantry_crane", "--duration", "2", "--workers", "1", "--chunk-runs", "4"]


def test_summary_and_table(tmp_path, capsys):
    import signal

    out = tmp_path / "runs.csv"
    before = signal.getsignal(signal.SIGTERM)
    assert main([*BASE, "--samples", "4", "--shaper", "none", "--shaper", "zvd", "--json", "--out", str(out)]) == 0
    assert signal.getsignal(signal.SIGTERM) is before        # the command's handler did not outlive it
    s = json.loads(capsys.readouterr().out)
    assert set(s["cases"]) == {"none", "zvd"} and s["runs"] == 4 and s["chunk_runs"] == 4
    assert s["axes"]["L"] == {"unit": "m", "distribution": "uniform(0.4, 0.8)", "range": [0.4, 0.8]}
    for case in s["cases"].values():
        assert set(case) == {"settling_time_s", "overshoot_pct", "max_abs_u", "rms_vibration_accel"}
    assert len(out.read_text().splitlines()) == 2 + 2 * 4


def test_text_summary(tmp_path, capsys):
    assert main([*BASE, "--samples", "3", "--param", "mp=0.5", "--param", "L=grid(2)", "--duration", "6"]) == 0
    text = capsys.readouterr().out
    assert "6 runs per shaper case" in text and "mp: 0.5 kg" in text and "L: grid(2) m" in text
    assert re.search(r"^  design: 3 % settling \(s\) [0-9.]+ \[", text, re.M)


@pytest.mark.parametrize("args,start", [
    (["--samples", "3", "--param", "zz=1"], "--param: got 'zz', expected one of mp, L"),
    (["--samples", "3", "--param", "mp=normal(5, 1)"], "--param: got 'mp=normal(5, 1)', expected normal(mean"),
    (["--samples", "3", "--param", "mp"], "--param: got 'mp', expected NAME=DISTRIBUTION"),
    (["--samples", "3", "--param", "mp=1", "--param", "mp=uniform"], "--param: got 'mp=uniform', expected one"),
    (["--samples", "0"], "--samples: got 0, expected a whole number from 1"),
    (["--samples", "3", "--shaper", "foo"], "--shaper: got 'foo', expected one of none, design, zv"),
    (["--samples", "3", "--resume"], "--resume: got True, expected a table to resume"),
    (["--samples", "3", "--out", "runs.txt"], "--out: got 'runs.txt', expected a file name ending in .csv"),
    (["--samples", "3", "--scheduler", "ftp://x"], "--scheduler: got 'ftp://x', expected one of processes, local"),
    (["--samples", "3", "--duration", "1e9"], "--duration: got 1000000000.0, expected a number from"),
])
def test_bad_input_is_one_line_and_exit_2(args, start, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*BASE, *args]) == 2
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 1 and FIELD.match(lines[0]) and lines[0].startswith("codegen study: " + start), \
        lines
    assert list(tmp_path.iterdir()) == []


def test_a_design_without_a_plant(capsys):
    assert main(["study", "--design", "builtin:qft_example", "--samples", "3"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("codegen study: plant: missing, expected a [plant] and a [controller]")


def test_an_unreachable_scheduler_is_one_line_in_bounded_time(tmp_path):
    pytest.importorskip("dask.distributed")
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "codegen", *BASE, "--samples", "2", "--scheduler",
                        "tcp://127.0.0.1:9", "--out", str(tmp_path / "r.csv")], capture_output=True, text=True,
                       env=env, timeout=120)
    wall = time.perf_counter() - t0
    assert p.returncode == 2 and p.stdout == ""
    (line,) = [ln for ln in p.stderr.splitlines() if not ln.startswith("study [")]
    assert line.startswith("codegen study: --scheduler: got 'tcp://127.0.0.1:9', expected a reachable Dask "
                           "scheduler address"), p.stderr
    assert wall < 60
    assert list(tmp_path.iterdir()) == []          # neither the table nor its parts folder


@pytest.mark.slow
def test_sigterm_stops_the_study_with_one_line_and_keeps_the_finished_chunks(tmp_path):
    import signal

    out = tmp_path / "r.csv"
    p = subprocess.Popen([sys.executable, "-m", "codegen", "study", "--samples", "400", "--duration", "30",
                          "--workers", "2", "--chunk-runs", "10", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parts = tmp_path / "r.csv.parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(parts.glob("*.npy")):
        time.sleep(0.2)
    assert list(parts.glob("*.npy")), "no chunk finished in 2 minutes"
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate(timeout=60)
    lines = [ln for ln in stderr.splitlines() if not ln.startswith("study [")]
    assert p.returncode == 1 and stdout == ""
    assert len(lines) == 1 and re.match(r"^codegen study: study stopped after \d+ of \d+ tasks \(interrupted\); "
                                        r"the \d+ finished chunks are kept in .*r\.csv\.parts", lines[0]), stderr
    assert not out.exists() and list(parts.glob("*.npy"))
