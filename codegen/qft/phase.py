"""Continuous phase of a transfer function on a frequency grid (templates and plots both draw it)."""

from __future__ import annotations

import numpy as np

from codegen.lti import TF

__all__ = ["continuous_phase_deg"]


def continuous_phase_deg(tf: TF, w) -> np.ndarray:
    """Phase of tf(j w) in degrees, continuous in w (sum of the factors' phases).

    Parameters
    ----------
    tf : TF
    w : array_like
        Frequencies (rad/s), > 0.

    Returns
    -------
    ndarray
        Degrees; a negative leading-coefficient ratio contributes -180.
    """
    w = np.asarray(w, dtype=float)
    s = 1j * w
    phase = np.zeros_like(w)
    for z in tf.zeros():
        phase += np.angle(s - z)
    for p in tf.poles():
        phase -= np.angle(s - p)
    deg = np.degrees(phase)
    if tf.num[0] / tf.den[0] < 0:
        deg -= 180.0
    return deg
