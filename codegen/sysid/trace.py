"""A recorded trace: a time column, the excitation (command or reference) and measured outputs.

Read from CSV (a header row naming the columns; ``#`` lines are comments; a column's unit
may follow its name in brackets, ``payload_accel [m/s^2]``). The time column's unit is s unless
its header says ``ms`` or ``us`` (then converted to s; any other unit is refused: the modes' wn
are per second); the other columns' units are kept as labels (wn and zeta do not depend on
them). Validated before any fit: the
time strictly increasing and uniformly sampled (a DAQ's clock: within 1 % of the median
step), every value finite, the excitation not constant, every output moving.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass

import numpy as np

from codegen.errors import DesignError, Problem

__all__ = ["Trace", "read_trace", "trace_from_arrays", "MAX_TRACE_BYTES", "MIN_SAMPLES"]

TIME_UNITS = {"": 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "\u00b5s": 1e-6}
"""Units the time column's header may give (s per unit): none (s), s, ms, us or µs."""
MAX_TRACE_BYTES = 64 * 1024 * 1024
"""Largest trace file read (bytes)."""
MIN_SAMPLES = 64
_UNIT = re.compile(r"^(?P<name>.*?)\s*\[(?P<unit>[^\]]*)\]\s*$")


@dataclass(frozen=True)
class Trace:
    """A uniformly sampled record.

    Attributes
    ----------
    t : ndarray (n,)
        Time (s), strictly increasing.
    u : ndarray (n,)
        The excitation (the input's unit).
    y : ndarray (n, outputs)
        The measured outputs (each in its unit).
    input_name : str
    output_names : tuple of str
    units : dict
        Column name -> unit ("" when the header gives none).
    dt : float
        Sample period (s): the median time step.
    sha256 : str
        Of the file read ("" for arrays).
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    input_name: str
    output_names: tuple
    units: dict
    dt: float
    sha256: str = ""

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])


def trace_from_arrays(t, u, y, *, input_name: str = "u", output_names=None, units=None, sha256: str = "",
                      path: str = "trace", lines=None) -> Trace:
    """A validated :class:`Trace` from arrays (``y``: (n,) or (n, outputs)); problems are named ``path.COLUMN``
    and name a sample by its row (1 for the first), or by its file line where ``lines`` gives them."""
    t = np.asarray(t, dtype=float).reshape(-1)
    u = np.asarray(u, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float)
    y = y.reshape(-1, 1) if y.ndim == 1 else y
    names = tuple(output_names) if output_names is not None else tuple(f"y{i}" for i in range(y.shape[1]))
    problems = []

    def where(i: int) -> str:
        return f"line {lines[i]}" if lines is not None else f"row {i + 1}"

    if not (t.size == u.size == y.shape[0]) or len(names) != y.shape[1]:
        raise DesignError([Problem(path, f"{t.size} times, {u.size} inputs, {y.shape} outputs",
                                   "columns of one length", argument=True)])
    if t.size < MIN_SAMPLES:
        raise DesignError([Problem(path, f"{t.size} samples", f"at least {MIN_SAMPLES} samples", argument=True)])
    for name, col in (("time", t), (input_name, u), *((n, y[:, i]) for i, n in enumerate(names))):
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            problems.append(Problem(f"{path}.{name}", f"{float(col[bad[0]])} in {where(int(bad[0]))}",
                                    "finite numbers",
                                    argument=True))
    if problems:
        raise DesignError(problems)
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise DesignError([Problem(f"{path}.time", f"{float(t[k + 1])!r} after {float(t[k])!r} in "
                                   f"{where(k + 1)}",
                                   "strictly increasing times (s)", argument=True)])
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) > 0.01 * dt:
        k = int(np.argmax(np.abs(steps - dt)))
        raise DesignError([Problem(f"{path}.time", f"a step of {steps[k]:.6g} s in {where(k + 1)}",
                                   f"uniform sampling (every step within 1 % of {dt:.6g} s)", argument=True)])
    if float(np.ptp(u)) == 0.0:
        problems.append(Problem(f"{path}.{input_name}", f"constant {float(u[0])!r}", "an excitation that moves (no "
                                                                            "excitation, nothing to identify)",
                                argument=True))
    for i, n in enumerate(names):
        if float(np.ptp(y[:, i])) == 0.0:
            problems.append(Problem(f"{path}.{n}", f"constant {float(y[0, i])!r}", "a measured output that moves",
                                    argument=True))
    if problems:
        raise DesignError(problems)
    return Trace(t, u, y, input_name, names, dict(units or {}), dt, sha256)


def _header(cells: list[str]) -> tuple[list[str], dict[str, str]]:
    names, units = [], {}
    for c in cells:
        c = c.strip()
        m = _UNIT.match(c)
        name = m["name"].strip() if m else c
        names.append(name)
        units[name] = m["unit"].strip() if m else ""
    return names, units


def read_trace(path, *, time: str | None = None, input: str | None = None, outputs=None) -> Trace:
    """The trace in the CSV file ``path``: ``time`` (default the first column), ``input`` (default the second)
    and ``outputs`` (default every other column), by header name.

    Problems (one line each) are named ``trace`` (the file) or ``trace.COLUMN``, and the options by their
    argument names (``time``, ``input``, ``outputs``).
    """
    import hashlib

    from codegen.fsfaults import fs_problem

    try:
        with open(path, "rb") as f:
            data = f.read(MAX_TRACE_BYTES + 1)
    except OSError as exc:
        raise DesignError([fs_problem(path, exc, "a readable CSV trace file (given as trace)")]) from None
    if len(data) > MAX_TRACE_BYTES:
        raise DesignError([Problem("trace", str(path), f"a file of at most {MAX_TRACE_BYTES >> 20} MiB",
                                   argument=True)])
    try:
        text = data.decode("utf-8-sig")       # a byte-order mark (spreadsheet exports) is not part of a name
    except UnicodeDecodeError:
        raise DesignError([Problem("trace", str(path), "a UTF-8 text CSV file", argument=True)]) from None
    numbered = [(k + 1, ln) for k, ln in enumerate(text.split("\n"))
                if ln.strip() and not ln.lstrip().startswith("#")]
    line_of = [k for k, _ in numbered]          # file line of each kept row (comments and blanks skipped)
    rows = list(csv.reader(ln.rstrip("\r") for _, ln in numbered))
    if len(rows) < 2:
        raise DesignError([Problem("trace", str(path), "a header row and data rows", argument=True)])
    names, units = _header(rows[0])
    if len(set(names)) != len(names) or any(not n for n in names):
        raise DesignError([Problem("trace", rows[0], "distinct, non-empty column names in the header",
                                   argument=True)])
    problems = []
    t_name: str = time if time is not None else names[0]
    u_name: str = input if input is not None else (names[1] if len(names) > 1 else "")
    given_outputs = list(outputs) if outputs else None
    for arg, value in (("time", t_name), ("input", u_name), *(("outputs", o) for o in (given_outputs or []))):
        if value not in names:
            problems.append(Problem(arg, value, f"a column of the trace ({', '.join(names)})", argument=True))
    if u_name == t_name:
        problems.append(Problem("input", u_name, "a column other than the time column", argument=True))
    for o in given_outputs or []:
        if o in (t_name, u_name):
            problems.append(Problem("outputs", o, "a column other than the time and input columns", argument=True))
    if given_outputs and len(set(given_outputs)) != len(given_outputs):
        problems.append(Problem("outputs", given_outputs, "each output column once", argument=True))
    if problems:
        raise DesignError(problems)
    t_unit = units.get(t_name, "")
    if t_unit not in TIME_UNITS:
        raise DesignError([Problem("time", f"{t_name} [{t_unit}]", "a time column in s, ms or us (its header's "
                                   "unit in brackets; none: s)", argument=True)])
    y_names = given_outputs or [n for n in names if n not in (t_name, u_name)]
    if not y_names:
        raise DesignError([Problem("outputs", [], "at least one measured output column", argument=True)])
    cols = {n: names.index(n) for n in (t_name, u_name, *y_names)}
    values = np.empty((len(rows) - 1, len(cols)))
    for r, row in enumerate(rows[1:]):
        if len(row) != len(names):
            raise DesignError([Problem("trace", f"{len(row)} cells in line {line_of[r + 1]}",
                                       f"{len(names)} cells per row", argument=True)])
        for j, (n, c) in enumerate(cols.items()):
            try:
                values[r, j] = float(row[c])
            except ValueError:
                raise DesignError([Problem(f"trace.{n}", f"{row[c][:40]!r} in line {line_of[r + 1]}", "a number",
                                           argument=True)]) from None
    units = {**units, t_name: "s"}      # the times are converted to seconds below
    return trace_from_arrays(values[:, 0] * TIME_UNITS[t_unit], values[:, 1], values[:, 2:], input_name=u_name,
                             output_names=y_names, units=units, sha256=hashlib.sha256(data).hexdigest(),
                             lines=line_of[1:])
