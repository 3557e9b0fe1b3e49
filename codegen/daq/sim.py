"""The sim backend: the generated real-time loop against the nonlinear plant in another process.

This process runs the plant: :func:`firmware_sim.harness.simulate` with a controller that
forwards every ``reset`` and ``step`` to the compiled loop (``<design>_daq_sim``) through the
shared memory of ``cg_daq_sim_shm_t`` and one byte on a pipe each way. The loop keeps its own
deadlines and measures its timing as on hardware; the plant advances one control period per
sample, so the closed loop is the one ``codegen simulate`` runs with the Python reference: the
run is compared with it step by step (codes, commands, plant states), and the loop's record is
replayed through the reference (:mod:`codegen.daq.replay`).
"""

from __future__ import annotations

import json
import mmap
import os
import select
import signal
import struct
import subprocess
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from codegen.daq.record import CTL_SHAPER, SHM_DTYPE, SIM_RESET, SIM_STEP, SIM_STOP, VERSION, check_layout, read_record
from codegen.daq.record import Record
from codegen.design import Design
from codegen.errors import BuildError, VerdictError
from firmware_sim.harness import SimResult

__all__ = ["DaqRun", "run_sim", "LoopStopped", "ANSWER_TIMEOUT_S", "loop_failed", "loop_options"]

ANSWER_TIMEOUT_S = 10.0      # s: the loop answers a sample within a period; this is a dead loop


class LoopStopped(Exception):
    """The loop ended before the scenario did (a signal, an error); ``code`` its last (zero) code."""

    def __init__(self, code: int | None):
        super().__init__(code)
        self.code = code


def _field(name: str) -> tuple[int, str]:
    fields = SHM_DTYPE.fields
    assert fields is not None
    dtype, offset = fields[name][:2]
    return offset, "<" + dtype.char


class _LoopController:
    """The simulator's ``Controller`` whose steps run in the real-time loop's process.

    The shared memory is read and written with :mod:`struct` at the layout's offsets (no buffer
    export, so the map closes cleanly whatever is raised).
    """

    _F = {name: _field(name) for name in ("kind", "seq", "reference", "raw", "control", "command", "code",
                                          "direction", "status", "daq_status", "ack_seq", "stop_code")}

    def __init__(self, mm: mmap.mmap, to_loop: int, from_loop: int, raw_fault: tuple[int, int] | None = None):
        self._mm = mm
        self._fault = raw_fault
        self._steps = 0
        self._to, self._from = to_loop, from_loop
        self._seq = 0
        self._control = CTL_SHAPER            # the C's init enables the shaper
        self.command = 0.0
        self.direction = 0
        self.status = 0
        self.last_code: int | None = None

    def _put(self, name: str, value) -> None:
        offset, fmt = self._F[name]
        struct.pack_into(fmt, self._mm, offset, value)

    def _get(self, name: str):
        offset, fmt = self._F[name]
        return struct.unpack_from(fmt, self._mm, offset)[0]

    def _send(self, kind: int, reference: float, raw: int) -> None:
        self._seq += 1
        self._put("kind", kind)
        self._put("seq", self._seq)
        self._put("reference", reference)
        self._put("raw", raw)
        self._put("control", self._control)
        try:
            os.write(self._to, b"s")
        except OSError:                     # the loop is gone (EPIPE): it stopped, or never started
            raise LoopStopped(self._stop_code()) from None
        self._await()

    def _stop_code(self) -> int | None:
        """The zero code of a loop that has gone: its stop byte 'z' is among what it left in the output pipe
        (read to the end: the loop closed its side), else None (it never stopped cleanly)."""
        seen = b""
        while True:
            ready, _, _ = select.select([self._from], [], [], ANSWER_TIMEOUT_S)
            chunk = os.read(self._from, 4096) if ready else b""
            if not chunk:
                break
            seen += chunk
        return self._get("stop_code") if b"z" in seen else None

    def _await(self) -> None:
        ready, _, _ = select.select([self._from], [], [], ANSWER_TIMEOUT_S)
        if not ready:
            raise VerdictError(f"the real-time loop did not answer sample {self._seq} in {ANSWER_TIMEOUT_S:g} s")
        b = os.read(self._from, 1)
        if not b:                           # the loop exited without its stop message
            raise LoopStopped(None)
        if b == b"z":                       # the loop stopped: its zero code is in the stop fields
            raise LoopStopped(self._get("stop_code"))
        if self._get("ack_seq") != self._seq:
            raise VerdictError(f"the loop answered message {self._get('ack_seq')}, expected {self._seq}")

    def reset(self, reference: float, raw: int) -> None:
        self._send(SIM_RESET, reference, raw)

    def set_shaper(self, enabled: bool) -> None:
        self._control = CTL_SHAPER if enabled else 0

    def step(self, reference: float, raw: int) -> int:
        if self._fault is not None and self._steps == self._fault[0]:
            raw = (raw + self._fault[1]) & 0xFFFFFFFF
        self._steps += 1
        self._send(SIM_STEP, reference, raw)
        self.command = self._get("command")
        self.direction = self._get("direction")
        self.status = self._get("status")
        self.last_code = self._get("code")
        return self.last_code

    def stop(self) -> None:
        """Tell the loop the scenario is over and wait for its answer."""
        self._send(SIM_STOP, 0.0, 0)


@dataclass
class DaqRun:
    """A real-time run on the sim backend.

    Attributes
    ----------
    summary : dict
        The loop's timing summary (``periods``, ``deadline_misses``, ``latency_us``, ``compute_us``
        with ``min``/``p50``/``p99``/``max`` in microseconds, ``encoder_jumps``, ``scheduler``,
        ``memory_locked``, ``stopped_by``).
    record : codegen.daq.record.Record
    result : firmware_sim.harness.SimResult or None
        The closed loop as the plant saw it; None when the loop stopped first.
    stopped_code : int or None
        The actuator code the loop's stop wrote (its zero code), when it stopped before the scenario ended.
    notes : list of str
        The loop's lines on stderr (a scheduler or memory lock not permitted).
    interrupted : bool
        This process got SIGINT (or SIGTERM as KeyboardInterrupt) and stopped the loop with SIGINT.
    """

    summary: dict
    record: Record
    result: SimResult | None
    stopped_code: int | None = None
    notes: list[str] = field(default_factory=list)
    interrupted: bool = False


def _shm_folder() -> str | None:
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK | os.X_OK) else None


def _new_shm(path: Path) -> None:
    blank = np.zeros((), SHM_DTYPE)
    blank["magic"] = b"CGDAQSHM"
    blank["version"] = VERSION
    path.write_bytes(blank.tobytes())


def run_sim(design: Design, target: str, program: Path, scenario, *, shaper: bool = True,
            priority: int | None = None, cpu: int | None = None, load_ns: int = 0,
            signal_after_s: float | None = None, raw_fault: tuple[int, int] | None = None) -> DaqRun:
    """Run ``scenario`` with the compiled sim-backend loop ``program`` driving the nonlinear plant.

    ``priority``/``cpu`` override ``[daq]``; ``load_ns`` adds busy time to every period (a period the
    machine cannot hold); ``signal_after_s`` sends the loop SIGTERM after that many seconds (the stop path);
    ``raw_fault = (k, counts)`` adds ``counts`` to the sensor reading the loop gets at step ``k`` only (fault
    injection: an encoder glitch, which the loop's jump check must report).
    """
    from firmware_sim.harness import simulate

    check_layout(program)
    n = scenario.n_steps
    with tempfile.TemporaryDirectory(prefix="codegen-daq-", dir=_shm_folder()) as tmp:
        shm_path, rec_path = Path(tmp) / "shm", Path(tmp) / "record"
        _new_shm(shm_path)
        sample_r, sample_w = os.pipe()
        out_r, out_w = os.pipe()
        args = [str(program), "--shm", str(shm_path), "--fd-in", str(sample_r), "--fd-out", str(out_w),
                "--periods", "0", "--record", str(rec_path), "--record-periods", str(n + 1),
                *loop_options(priority, cpu, load_ns)]
        try:
            proc = subprocess.Popen(args, pass_fds=(sample_r, out_w), stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
        finally:
            os.close(sample_r)
            os.close(out_w)
        timer = None
        if signal_after_s is not None:
            timer = threading.Timer(signal_after_s, proc.send_signal, (signal.SIGTERM,))
            timer.start()
        result, stopped, interrupted = None, None, False
        try:
            with open(shm_path, "r+b") as f, mmap.mmap(f.fileno(), SHM_DTYPE.itemsize) as mm:
                ctl = _LoopController(mm, sample_w, out_r, raw_fault)
                try:
                    result = simulate(design, ctl, scenario, shaper=shaper)
                    ctl.stop()
                except LoopStopped as exc:
                    stopped = exc
                except KeyboardInterrupt:
                    # stop the loop as a signal to it would: it writes the zero code, its stop byte and its
                    # summary; its answers in flight come first, so read to the end of its pipe for the stop
                    interrupted = True
                    if proc.poll() is None:
                        proc.send_signal(signal.SIGINT)
                    stopped = LoopStopped(ctl._stop_code())
        finally:
            if timer is not None:
                timer.cancel()
            os.close(sample_w)      # a loop still waiting for a sample sees the end
            try:
                out, err = proc.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, err = proc.communicate()
            os.close(out_r)
        notes = [line for line in err.splitlines() if line.strip()]
        loop_failed(proc.returncode, out, notes)
        summary = json.loads(out.strip().splitlines()[-1])
        record = read_record(rec_path)
    return DaqRun(summary=summary, record=record, result=result,
                  stopped_code=None if stopped is None else stopped.code, notes=notes, interrupted=interrupted)


def loop_options(priority: int | None, cpu: int | None, load_ns: int) -> list[str]:
    """The loop program's scheduling options (none for a value left to the design's ``[daq]``)."""
    args = []
    if priority is not None:
        args += ["--priority", str(priority)]
    if cpu is not None:
        args += ["--cpu", str(cpu)]
    if load_ns:
        args += ["--load-ns", str(load_ns)]
    return args


def loop_failed(returncode: int, out: str, notes: list[str]) -> None:
    """Raise for a loop that refused to start (exit 2: :class:`BuildError` with its line, a field of the design
    or an option) or failed during its run (:class:`VerdictError`); nothing for a loop that printed its summary."""
    line = notes[-1].removeprefix("daq: ") if notes else ""
    if returncode == 2:
        raise BuildError(line or "the real-time loop refused to start")
    if returncode != 0 or not out.strip():
        raise VerdictError(f"the real-time loop exited with status {returncode}" + (f": {line}" if line else ""))
