"""Small shared pieces of the report: figure records, strict-JSON cleaning, number formatting."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from codegen.jsonsafe import clean_json  # noqa: F401  (re-exported for the report modules)

__all__ = ["Figure", "clean_json", "fmt", "ratio", "staircase", "nichols_phase_deg"]


@dataclass(frozen=True)
class Figure:
    """A PNG written by a section's ``plot`` method.

    Attributes
    ----------
    name : str
        File name inside the report's ``figures/`` folder.
    caption : str
        What the figure shows (the paper's figure number where it has one).
    """

    name: str
    caption: str


def fmt(value, digits: int = 3, unit: str = "", none: str = "n/a") -> str:
    """``value`` with ``digits`` significant digits and a unit; ``none`` for None or NaN."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return none
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        text = f"{int(value):,}"
    else:
        text = f"{float(value):.{digits}g}"
    return f"{text} {unit}".rstrip()


def ratio(a, b):
    """a / b, or None when either is missing or b is zero."""
    if a is None or b is None or b == 0:
        return None
    return float(a) / float(b)


def staircase(amplitudes, times, t) -> np.ndarray:
    """The continuous shaper's response to a unit step at times ``t`` (s): sum of A_i over t_i <= t."""
    a = np.asarray(amplitudes, dtype=float)
    ti = np.asarray(times, dtype=float)
    t = np.asarray(t, dtype=float)
    return (a[None, :] * (ti[None, :] <= t[:, None] + 1e-12)).sum(axis=1)


def nichols_phase_deg(values) -> np.ndarray:
    """Phase of complex values in degrees, in (-360, 0] as a Nichols chart draws it."""
    ph = np.degrees(np.angle(values))
    return np.where(ph > 0.0, ph - 360.0, ph)
