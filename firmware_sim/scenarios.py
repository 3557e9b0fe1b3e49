"""Reference trajectories for the closed loop, sampled at the control period.

``step``
    0 before t = 0, ``amplitude`` from t = 0 (the paper's point-to-point move).
``square``
    Alternates between 0 and ``amplitude`` every half period, rising at t = 0
    (the paper's 0.3 m square wave of Figures 9d and 10).
``operator``
    A knob-like trace: holds joined by ramps of different speeds and sizes,
    as an operator turning the paper's turntable knob would give; the shape is
    fixed (so runs are comparable) and scaled by ``amplitude``. It optionally
    switches the shaper off and on mid-run (Figures 14 to 16).

Each scenario lists its *moves*: where the reference leaves one held value
and reaches the next, so that settling metrics are taken per move.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Move", "Scenario", "make_scenario", "step_count", "SCENARIOS"]

SCENARIOS = ("step", "square", "operator")

# Operator trace: (time s, position in units of the amplitude), linear in between, repeating every 60 s.
_OPERATOR_POINTS = (
    (0.0, 0.0), (1.0, 0.0), (2.2, 1.0), (12.0, 1.0), (12.8, 0.55), (22.0, 0.55), (24.5, -0.6),
    (34.0, -0.6), (34.6, -0.2), (35.4, 0.3), (46.0, 0.3), (47.5, 0.0), (60.0, 0.0),
)
_OPERATOR_PERIOD_S = 60.0


@dataclass(frozen=True)
class Move:
    """One change of the held reference.

    Attributes
    ----------
    start_s : float
        When the reference starts to change (s).
    end_s : float
        When it reaches the new value (s); equal to ``start_s`` for a step.
    until_s : float
        When the next move starts, or the end of the run (s).
    before_m, after_m : float
        Held values before and after (m).
    """

    start_s: float
    end_s: float
    until_s: float
    before_m: float
    after_m: float

    @property
    def size_m(self) -> float:
        return self.after_m - self.before_m


@dataclass(frozen=True)
class Scenario:
    """A sampled reference with its moves and optional shaper switching.

    Attributes
    ----------
    name : str
    period_s : float
        Control period (s).
    reference_m : ndarray
        Reference at t_k = k * period_s, k = 0 .. n-1 (m).
    moves : tuple of Move
    shaper_schedule : tuple of (float, bool)
        (time s, shaper enabled) switch points; empty: the run's fixed setting.
    point_schedule : tuple of (float, int)
        (time s, grid point) changes of a scheduled shaper's point (``set_shaper_point``); empty: none.
    """

    name: str
    period_s: float
    reference_m: np.ndarray = field(repr=False)
    moves: tuple[Move, ...]
    shaper_schedule: tuple[tuple[float, bool], ...] = ()
    point_schedule: tuple[tuple[float, int], ...] = ()

    @property
    def n_steps(self) -> int:
        return int(self.reference_m.shape[0])

    @property
    def duration_s(self) -> float:
        return self.n_steps * self.period_s

    def time(self) -> np.ndarray:
        return np.arange(self.n_steps) * self.period_s


def _holds(points):
    """Moves of a piecewise-linear trace: consecutive distinct held levels."""
    moves = []
    i = 0
    pts = list(points)
    while i < len(pts) - 1:
        t0, v0 = pts[i]
        j = i + 1
        if pts[j][1] == v0:
            i = j
            continue
        # A move runs until the trace holds a value again (two equal consecutive levels).
        while j < len(pts) - 1 and pts[j + 1][1] != pts[j][1]:
            j += 1
        moves.append((t0, pts[j][0], v0, pts[j][1]))
        i = j
    return moves


def step_count(duration_s: float, period_s: float) -> int:
    """Control steps of a run of ``duration_s`` at ``period_s`` (s): the duration rounded to whole periods."""
    return int(round(duration_s / period_s))


def make_scenario(name: str, *, period_s: float, duration_s: float, amplitude_m: float,
                  square_period_s: float = 40.0, toggle_shaper: bool = False) -> Scenario:
    """Sample a named scenario.

    Parameters
    ----------
    name : {"step", "square", "operator"}
    period_s : float
        Control period (s).
    duration_s : float
        Length of the run (s).
    amplitude_m : float
        Step height, square amplitude or operator scale (m).
    square_period_s : float
        Full period of the square wave (s).
    toggle_shaper : bool
        Operator only: shaper on for the first third, off for the second, on again.
    """
    n = step_count(duration_s, period_s)
    t = np.arange(n) * period_s
    A = float(amplitude_m)
    schedule: tuple = ()
    if name == "step":
        ref = np.full(n, A)
        moves = [Move(0.0, 0.0, duration_s, 0.0, A)]
    elif name == "square":
        half = square_period_s / 2.0
        k = np.floor(t / half + 1e-9).astype(np.int64)
        ref = np.where(k % 2 == 0, A, 0.0)
        moves = []
        edges = np.arange(0.0, duration_s, half)
        for i, t0 in enumerate(edges):
            before, after = (0.0, A) if i % 2 == 0 else (A, 0.0)
            moves.append(Move(float(t0), float(t0), float(min(t0 + half, duration_s)), before, after))
    elif name == "operator":
        reps = int(np.ceil(duration_s / _OPERATOR_PERIOD_S)) + 1
        pts = []
        for r in range(reps):
            for tp, vp in _OPERATOR_POINTS:
                if r > 0 and tp == 0.0:
                    continue
                pts.append((tp + r * _OPERATOR_PERIOD_S, vp * A))
        ref = np.interp(t, np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
        moves = []
        raw = _holds(pts)
        for idx, (t0, t1, v0, v1) in enumerate(raw):
            if t0 >= duration_s:
                break
            until = raw[idx + 1][0] if idx + 1 < len(raw) else duration_s
            moves.append(Move(float(t0), float(t1), float(min(until, duration_s)), float(v0), float(v1)))
        if toggle_shaper:
            schedule = ((0.0, True), (duration_s / 3.0, False), (2.0 * duration_s / 3.0, True))
    else:
        raise ValueError(f"scenario: got {name!r}, expected one of {', '.join(SCENARIOS)}")
    return Scenario(name, float(period_s), np.ascontiguousarray(ref, dtype=float), tuple(moves), schedule)
