"""What the paper reports, as labelled comparison values (never used as results).

Every number here is copied from the paper (``shared/seed``, see
``shared/PAPER_NOTES.md``) and appears in the report only beside a number this
project recomputes, under a ``paper_reported`` key or a "paper reported"
column. Nothing in the report's own results is read from this module.
"""

from __future__ import annotations

from typing import Any

__all__ = ["PAPER_REPORTED", "PUBLISHED_MODES", "paper_reported"]

PUBLISHED_MODES = ((2.83, 0.0935), (6.82, 0.215), (17.1, 0.0813))
"""Closed-loop modes the paper publishes, (wn rad/s, zeta -), 'Input shaper design' section."""

PAPER_REPORTED: dict[str, dict[str, Any]] = {
    "closed_loop_modes": {
        "value": [{"wn": wn, "zeta": z} for wn, z in PUBLISHED_MODES],
        "unit": "rad/s, -",
        "source": "paper, 'Input shaper design': from the true model linearized, closed with G",
    },
    "settling_time_unshaped_s": {
        "value": 17.0, "unit": "s",
        "source": "paper, Figure 10 text: 3 % settling time of the payload, simulation on Eq 6, 0.3 m square wave",
    },
    "settling_time_shaped_s": {
        "value": 4.0, "unit": "s",
        "source": "paper, Figure 10 text: with the 27-impulse shaper",
    },
    "control_effort": {
        "value": "substantially less control effort with shaping (no number given)", "unit": None,
        "source": "paper, Figure 11 text",
    },
    "rms_accel_ratio_unshaped_to_shaped": {
        "value": 4.0, "unit": "-",
        "source": "paper, Figure 15 text: experiment, operator knob, RMS of the tip accelerometer "
                  "four times higher while unshaped",
    },
    "shaper_impulses": {"value": 27, "unit": "impulses", "source": "paper: three ZVD shapers convolved"},
    "shaper_span_s": {
        "value": 4.5, "unit": "s",
        "source": "paper, Results: 450 shift registers at 0.01 s (experiment; modes from system identification)",
    },
    "shaper_period_s": {"value": 0.01, "unit": "s", "source": "paper, Results: LabVIEW shaper step"},
    "control_period_s": {"value": 0.001, "unit": "s", "source": "paper, Results: hardware sampling time"},
    "square_wave_amplitude_m": {"value": 0.3, "unit": "m", "source": "paper, Figures 9d and 10"},
}


def paper_reported(key: str):
    """The paper's value for ``key`` (see :data:`PAPER_REPORTED`)."""
    return PAPER_REPORTED[key]["value"]
