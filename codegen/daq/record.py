"""The binary formats the real-time loop shares with Python: its run record and the sim backend's
shared memory (``cg_daq_record_t``, ``cg_daq_record_header_t`` and ``cg_daq_sim_shm_t`` in
``templates/daq/cg_daq.h``).

The layouts here are checked against the compiled program's own (``--layout``) before a run,
so that a change on one side cannot pass unnoticed.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from codegen.errors import VerdictError

__all__ = ["RECORD_DTYPE", "HEADER_DTYPE", "SHM_DTYPE", "VERSION", "Record", "read_record", "check_layout",
           "CTL_SHAPER", "CTL_STOP", "STATUS_ENCODER_JUMP", "STATUS_LATE", "SIM_RESET", "SIM_STEP", "SIM_STOP",
           "MAX_RECORD_PERIODS"]

VERSION = 2                          # CG_DAQ_VERSION in cg_daq.h
CTL_SHAPER, CTL_STOP = 0x01, 0x02
STATUS_ENCODER_JUMP, STATUS_LATE = 0x01, 0x02
MAX_RECORD_PERIODS = 10_000_000      # CG_DAQ_MAX_RECORD in cg_daq.c
SIM_RESET, SIM_STEP, SIM_STOP = 1, 2, 3

RECORD_DTYPE = np.dtype([("reference", "<f8"), ("command", "<f8"), ("analog_in", "<f8"), ("deadline_ns", "<i8"),
                         ("wake_ns", "<i8"), ("end_ns", "<i8"),
                         ("raw", "<u4"), ("control", "<u4"), ("code", "<u4"), ("direction", "<u4"),
                         ("status", "<u4"), ("daq_status", "<u4"), ("latency_ns", "<u4"), ("compute_ns", "<u4"),
                         ("io_ns", "<u4"), ("reserved", "<u4")])
HEADER_DTYPE = np.dtype([("magic", "S8"), ("version", "<u4"), ("record_bytes", "<u4"), ("period_ns", "<u8"),
                         ("periods", "<u8"), ("t0_ns", "<i8"), ("reset_reference", "<f8"), ("reset_raw", "<u4"),
                         ("reserved", "<u4")])
SHM_DTYPE = np.dtype([("magic", "S8"), ("version", "<u4"), ("kind", "<u4"), ("seq", "<u8"), ("reference", "<f8"),
                      ("analog_in", "<f8"), ("raw", "<u4"), ("control", "<u4"), ("command", "<f8"), ("code", "<u4"),
                      ("direction", "<u4"), ("status", "<u4"), ("daq_status", "<u4"), ("ack_seq", "<u8"),
                      ("stop_code", "<u4"), ("stop_direction", "<u4")])


def _layout_of(dtype: np.dtype) -> dict[str, int]:
    fields = dtype.fields
    assert fields is not None
    out = {"size": dtype.itemsize}
    out.update({name: int(spec[1]) for name, spec in fields.items() if name != "reserved"})
    return out


def check_layout(program: Path) -> None:
    """The program's layouts (``--layout``) are this module's; a VerdictError naming the first difference."""
    p = subprocess.run([str(program), "--layout"], capture_output=True, text=True, timeout=30)
    if p.returncode != 0:
        raise VerdictError(f"{program.name} --layout: exit {p.returncode}: {p.stderr.strip()[:200]}")
    theirs = json.loads(p.stdout)
    if theirs.get("version") != VERSION:
        raise VerdictError(f"{program.name}: got layout version {theirs.get('version')}, expected {VERSION}")
    for key, dtype in (("record", RECORD_DTYPE), ("header", HEADER_DTYPE), ("shm", SHM_DTYPE)):
        mine = _layout_of(dtype)
        if theirs.get(key) != mine:
            raise VerdictError(f"{program.name}: the C's {key} layout {theirs.get(key)} is not Python's {mine}")


@dataclass(frozen=True)
class Record:
    """A real-time run's record: the reset's inputs and every period's inputs, outputs and timing.

    Attributes
    ----------
    period_ns : int
    t0_ns : int
        The first deadline (CLOCK_MONOTONIC, ns); the periods' times are since it.
    reset_reference : float
        The reference the controller was reset with (measured units).
    reset_raw : int
        The sensor reading at the reset.
    periods : ndarray of RECORD_DTYPE
        One entry per recorded period (see ``cg_daq_record_t``).
    """

    period_ns: int
    t0_ns: int
    reset_reference: float
    reset_raw: int
    periods: np.ndarray


def read_record(path: Path) -> Record:
    """Read a record file the loop wrote (``--record``); a VerdictError when it is not one."""
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(HEADER_DTYPE.itemsize)
    if len(head) < HEADER_DTYPE.itemsize:
        raise VerdictError(f"daq record {path}: got {size} bytes, expected a header of {HEADER_DTYPE.itemsize}")
    h = np.frombuffer(head, HEADER_DTYPE, count=1)[0]
    n = int(h["periods"])
    if (h["magic"] != b"CGDAQREC" or int(h["version"]) != VERSION or int(h["record_bytes"]) != RECORD_DTYPE.itemsize
            or size != HEADER_DTYPE.itemsize + n * RECORD_DTYPE.itemsize):
        raise VerdictError(f"daq record {path}: got a file that is not a version {VERSION} cg_daq record of "
                           f"{n} periods")
    periods = np.fromfile(path, RECORD_DTYPE, count=n, offset=HEADER_DTYPE.itemsize)     # one copy in memory
    return Record(int(h["period_ns"]), int(h["t0_ns"]), float(h["reset_reference"]), int(h["reset_raw"]), periods)
