"""The comedi backend (issue 16, items 1 and 5): it builds against Debian's libcomedi-dev; without a
card a missing device is one line and exit status 2 before the loop; against a stand-in library
(``fake_comedi.c``: a card with an analog input, an analog output and a counter) the channel
checks, the loop, the encoder jump check and the zero code at the end are exercised."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

import codegen
from codegen.cli import main
from codegen.daq.emit import daq_context, daq_files
from codegen.daq.record import STATUS_ENCODER_JUMP, read_record
from codegen.daq.replay import replay_record
from codegen.emit.render import generate
from helpers import need, need_comedi

HERE = Path(__file__).resolve().parent
FAKE = "/dev/fake-comedi0"


@pytest.fixture(autouse=True)
def _tools():
    need("make", "cc")
    need_comedi()


def _design(extra: str = "", name: str = "pendulum"):
    from importlib import resources

    text = (resources.files("codegen.design") / "builtin" / f"{name}.toml").read_text()
    return codegen.design_from_text(text + "\n" + extra)


def _fake_program(design, tmp_path: Path, target: str = "float64") -> Path:
    """The comedi loop linked against the stand-in library instead of -lcomedi."""
    files = daq_files(design, target, generate(design, target))
    ctx = daq_context(design, target)
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    sources = [ctx["daq_file_c"], "cg_daq.c", "cg_daq_comedi.c", *ctx["c_files"], str(HERE / "fake_comedi.c")]
    prog = tmp_path / "loop"
    subprocess.run(["cc", "-O2", "-std=c11", "-ffp-contract=off", "-I.", *sources, "-o", str(prog)], cwd=tmp_path,
                   check=True, capture_output=True)
    return prog


def _run(prog: Path, tmp_path: Path, *args: str, **env: str):
    e = {**os.environ, "FAKE_LOG": str(tmp_path / "fake.log"), **env}
    return subprocess.run([str(prog), "--device", FAKE, "--priority", "0", *args], capture_output=True, text=True,
                          env=e, timeout=60)


def test_the_comedi_loop_builds_against_libcomedi_and_a_missing_device_is_one_line(capsys):
    assert main(["daq", "run", "--backend", "comedi", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["codegen daq: daq.comedi.device: got /dev/comedi0, expected a comedi device (No such file or "
                   "directory)"]
    assert main(["daq", "run", "--backend", "comedi", "--duration", "1", "--device", "/dev/none0"]) == 2
    assert capsys.readouterr().err.strip() == ("codegen daq: --device: got /dev/none0, expected a comedi device (No "
                                               "such file or directory)")


@pytest.mark.parametrize("extra, line", [
    ("[daq.comedi]\ncounter = { subdevice = 1, channel = 0 }\n",
     f"daq: daq.comedi.counter.subdevice: got 1, expected a counter subdevice of {FAKE} (it is analog output)"),
    ("[daq.comedi]\ncounter = { subdevice = 2, channel = 3 }\n",
     f"daq: daq.comedi.counter.channel: got 3, expected a channel of subdevice 2 of {FAKE} (it has 1)"),
    ("[daq.comedi]\nanalog_out = { subdevice = 1, channel = 0, range = 2 }\n",
     f"daq: daq.comedi.analog_out.range: got 2, expected a range of channel 0 of subdevice 1 of {FAKE} (it has 1)"),
    ("[daq.comedi]\nanalog_out = { subdevice = 7, channel = 0 }\n",
     f"daq: daq.comedi.analog_out.subdevice: got 7, expected a subdevice of {FAKE} (it has 3)"),
    ("[daq.comedi]\nanalog_in = { subdevice = 2, channel = 0 }\n",
     f"daq: daq.comedi.analog_in.subdevice: got 2, expected an analog input subdevice of {FAKE} (it is counter)"),
])
def test_a_missing_channel_is_one_line_and_exit_2_before_the_loop(extra, line, tmp_path):
    prog = _fake_program(_design(extra), tmp_path)
    p = _run(prog, tmp_path, "--periods", "10")
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [line]
    assert p.stdout == ""
    assert not (tmp_path / "fake.log").exists() or "writes=0" in (tmp_path / "fake.log").read_text()


def test_a_counter_narrower_than_the_design_s_is_refused(tmp_path):
    prog = _fake_program(_design(name="gantry_crane"), tmp_path)      # a 32-bit counter design
    p = _run(prog, tmp_path, "--periods", "10", FAKE_COUNTER_BITS="24")
    assert p.returncode == 2
    assert p.stderr.strip() == ("daq: daq.comedi.counter: got a counter of 16777216 values, expected a multiple of "
                                "2^32 (sensor.counter_bits)")


def test_a_dac_narrower_than_the_actuator_is_refused(tmp_path):
    prog = _fake_program(_design(), tmp_path)
    p = _run(prog, tmp_path, "--periods", "10", FAKE_AO_BITS="12")
    assert p.returncode == 2
    assert p.stderr.strip() == ("daq: daq.comedi.analog_out: got an output of largest code 4095, expected at least the "
                                "actuator's largest code 65535 (actuator.bits)")


def test_a_run_on_the_card_is_replayed_and_ends_on_the_zero_code(tmp_path):
    design = _design("[daq]\nmax_speed = 1.0\n[daq.comedi]\nanalog_in = { subdevice = 0, channel = 1 }\n")
    prog = _fake_program(design, tmp_path)
    ref = tmp_path / "ref.f64"
    import numpy as np

    np.concatenate([np.zeros(100), np.full(200, 0.05)]).astype("<f8").tofile(ref)
    # the counter jumps by 2000 counts (10 mm in 1 ms: 10 m/s, beyond max_speed) at read 150 and stays there
    p = _run(prog, tmp_path, "--periods", "300", "--reference", str(ref), "--record", str(tmp_path / "rec"),
             FAKE_COUNT="100", FAKE_JUMP="2000", FAKE_JUMP_AT="150")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    # 300 periods of wall time: every deadline a step or a miss (a loaded machine may miss at priority 0)
    assert s["backend"] == "comedi" and s["stopped_by"] == "periods"
    assert s["periods"] <= 300 <= s["periods"] + s["deadline_misses"] and s["periods"] > 250
    assert s["encoder_jumps"] == 1
    rec = read_record(tmp_path / "rec")
    flagged = np.flatnonzero(rec.periods["daq_status"] & STATUS_ENCODER_JUMP)
    assert flagged.tolist() == [149]                   # read 0 is the reset's; the loop's 150th read jumps
    assert np.all(rec.periods["analog_in"] == pytest.approx(-10.0 + 20.0 * 32768 / 65535))
    assert replay_record(design, "float64", rec).mismatches == 0
    log = (tmp_path / "fake.log").read_text().split()
    # the zero code at open, every step, the zero code at close
    assert log == [f"writes={s['periods'] + 2}", f"last={design.actuator.zero_code}"]


def test_sigint_on_the_card_writes_the_zero_code_and_prints_the_summary(tmp_path):
    import signal
    import time

    design = _design()
    prog = _fake_program(design, tmp_path)
    e = {**os.environ, "FAKE_LOG": str(tmp_path / "fake.log"), "FAKE_COUNT": "40"}
    proc = subprocess.Popen([str(prog), "--device", FAKE, "--priority", "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=e)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    s = json.loads(out)
    assert s["stopped_by"] == "signal" and s["periods"] > 0
    assert (tmp_path / "fake.log").read_text().split()[1] == f"last={design.actuator.zero_code}"


def test_sigterm_to_codegen_daq_run_on_the_card_writes_the_zero_code(tmp_path):
    """Hardware safety through the command: SIGTERM to ``codegen daq run --backend comedi`` reaches the loop as
    SIGTERM (not a kill), so the card's output ends on the zero code; the stand-in library is preloaded."""
    import signal
    import sys
    import time

    so = tmp_path / "libfake_comedi.so"
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", str(HERE / "fake_comedi.c"), "-o", str(so)], check=True,
                   capture_output=True)
    env = {**os.environ, "LD_PRELOAD": str(so), "FAKE_LOG": str(tmp_path / "fake.log"), "FAKE_COUNT": "7"}
    proc = subprocess.Popen([sys.executable, "-m", "codegen", "daq", "run", "--backend", "comedi", "--device", FAKE,
                             "--duration", "60", "--json", "--priority", "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    time.sleep(8.0)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    r = json.loads(out)
    assert r["stopped_by"] == "signal" and r["periods"] > 0 and r["mismatches"] == 0
    design = codegen.load_design()
    assert (tmp_path / "fake.log").read_text().split()[1] == f"last={design.actuator.zero_code}"


def test_misses_past_the_run_s_end_are_not_counted(tmp_path):
    """--periods N is N deadlines: a last step that overruns counts only the deadlines of the run."""
    prog = _fake_program(_design(), tmp_path)
    p = _run(prog, tmp_path, "--periods", "100", "--load-ns", "3500000")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["periods"] + s["deadline_misses"] == 100 and s["deadline_misses"] > 50


def test_the_jitter_s_effect_on_a_card_that_misses_deadlines(tmp_path):
    """On a real plant a missed deadline is a command a period late: the effect is still computed."""
    so = tmp_path / "libfake_comedi.so"
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", str(HERE / "fake_comedi.c"), "-o", str(so)], check=True,
                   capture_output=True)
    import sys

    env = {**os.environ, "LD_PRELOAD": str(so), "FAKE_LOG": str(tmp_path / "fake.log")}
    p = subprocess.run([sys.executable, "-m", "codegen", "daq", "run", "--backend", "comedi", "--device", FAKE,
                        "--duration", "0.5", "--json", "--priority", "0", "--load-ns", "1500000"],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["deadline_misses"] > 0 and r["periods"] + r["deadline_misses"] == 500
    je = r["jitter_effect"]
    assert je is not None and je["missed_periods"] == r["deadline_misses"]
    assert set(je["difference"]) == {"settling_time_s", "overshoot_pct", "max_abs_u", "rms_vibration_accel"}


def test_without_the_rights_for_sched_fifo_and_mlockall_the_loop_says_so_and_runs(tmp_path):
    need("setpriv")
    if os.geteuid() != 0:
        pytest.skip("needs root to drop to another user")
    prog = _fake_program(_design(), tmp_path)
    os.chmod(tmp_path, 0o755)
    p = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--inh-caps=-all",
                        str(prog), "--device", FAKE, "--periods", "50", "--priority", "50"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    lines = p.stderr.strip().splitlines()
    assert any(line.startswith("daq: SCHED_FIFO priority 50 not permitted (Operation not permitted)")
               for line in lines), lines
    s = json.loads(p.stdout)
    assert s["scheduler"] == "SCHED_OTHER" and s["periods"] <= 50 <= s["periods"] + s["deadline_misses"]
