"""The proof of a real-time run: its recorded inputs through the Python reference, outputs compared.

The loop's glue (``<design>_daq.c``) resets the controller with the initial reading, then every
period sets the shaper from the sample's control bit and steps; the replay does the same with
:func:`codegen.reference.reference_for` and counts the periods whose actuator code, command
(its bits in the target's type), status or direction differ from the recorded ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.daq.record import CTL_SHAPER, Record
from codegen.design import Design
from codegen.proof.equivalence import bit_view

__all__ = ["Replay", "replay_record"]


@dataclass(frozen=True)
class Replay:
    """The comparison of a record with the Python reference.

    Attributes
    ----------
    periods : int
        Periods compared.
    mismatches : int
        Periods where any output differs.
    first_mismatch : int or None
    """

    periods: int
    mismatches: int
    first_mismatch: int | None


def replay_record(design: Design, target: str, record: Record) -> Replay:
    """Replay ``record`` through the Python reference of ``target``."""
    from codegen.reference import reference_for

    ref = reference_for(design, target)
    p = record.periods
    n = int(p.size)
    codes = np.empty(n, dtype=np.int64)
    command = np.empty(n)
    status = np.empty(n, dtype=np.int64)
    direction = np.empty(n, dtype=np.int64)
    ref.reset(record.reset_reference, record.reset_raw)
    refs, raws, ctl = p["reference"].tolist(), p["raw"].tolist(), p["control"].tolist()
    for k in range(n):
        ref.set_shaper(bool(ctl[k] & CTL_SHAPER))
        codes[k] = ref.step(refs[k], raws[k])
        command[k] = float(ref.command)
        status[k] = ref.status
        direction[k] = ref.direction
    diff = ((codes != p["code"].astype(np.int64)) | (status != p["status"].astype(np.int64))
            | (direction != p["direction"].astype(np.int64))
            | (bit_view(command, target) != bit_view(p["command"], target)))
    first = int(np.argmax(diff)) if diff.any() else None
    return Replay(n, int(diff.sum()), first)
