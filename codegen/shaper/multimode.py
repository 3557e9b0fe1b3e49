"""Multi-mode shapers: convolution of per-mode stages, and the cascade form.

Convolving impulse sequences multiplies their phasors, so the residual
vibration of the convolved shaper at any mode is the product of the stages'
vibrations there (:func:`cascade_vibration`): a stage that cancels its mode
cancels it in the product. The convolved ("sparse") form of three 3-impulse
stages has up to 27 impulses; the cascade keeps the stages apart (9
multiply-adds per sample) and gives the same output.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from codegen.errors import DesignError
from codegen.shaper.sequence import ImpulseSequence

__all__ = ["convolve", "merge_coincident", "cascade_vibration", "DEFAULT_MERGE_TOLERANCE", "MAX_CONVOLVED_IMPULSES"]

DEFAULT_MERGE_TOLERANCE = 1e-9
MAX_CONVOLVED_IMPULSES = 100_000   # impulses of a convolution before merging (memory: 16 bytes each, several arrays)
"""Impulses closer than this fraction of the sequence's duration (-) are merged."""


def merge_coincident(amplitudes, times, *, tolerance: float = DEFAULT_MERGE_TOLERANCE) -> ImpulseSequence:
    """Sort impulses by time and merge those whose times coincide.

    Parameters
    ----------
    amplitudes : array_like
        Impulse amplitudes (-).
    times : array_like
        Impulse times (s), in any order.
    tolerance : float
        Times closer than ``tolerance * (max(times) - min(times))`` (s) to the
        first impulse of a group join it (its time is kept; amplitudes add,
        with a compensated sum).

    Returns
    -------
    ImpulseSequence
    """
    a = np.asarray(amplitudes, dtype=float).reshape(-1)
    t = np.asarray(times, dtype=float).reshape(-1)
    order = np.argsort(t, kind="stable")
    a, t = a[order], t[order]
    span = float(t[-1] - t[0]) if len(t) else 0.0
    gap = tolerance * span
    out_a: list[float] = []
    out_t: list[float] = []
    group: list[float] = []
    for ai, ti in zip(a.tolist(), t.tolist()):
        if group and ti - out_t[-1] <= gap:
            group.append(ai)
            continue
        if group:
            out_a.append(math.fsum(group))
        group = [ai]
        out_t.append(ti)
    if group:
        out_a.append(math.fsum(group))
    return ImpulseSequence(tuple(out_a), tuple(out_t))


def convolve(stages: Sequence[ImpulseSequence], *, tolerance: float = DEFAULT_MERGE_TOLERANCE) -> ImpulseSequence:
    """The convolution of impulse sequences, coincident impulses merged.

    Parameters
    ----------
    stages : sequence of ImpulseSequence
        One per mode; amplitudes (-), times (s).
    tolerance : float
        Merge tolerance as a fraction of the total duration (-), see :func:`merge_coincident`.

    Returns
    -------
    ImpulseSequence
        Amplitudes are the products of one amplitude per stage, times their sums
        (s): ``prod(len(stage))`` impulses before merging.
    """
    if not stages:
        raise ValueError("convolve needs at least one impulse sequence")
    sizes = [len(st.amplitudes) for st in stages]
    if math.prod(sizes) > MAX_CONVOLVED_IMPULSES:
        # The convolution holds prod(len) impulses before merging: beyond this it runs out of memory.
        raise DesignError.single("shaper.type", f"stages of {sizes} impulses",
                                 f"types whose convolution holds at most {MAX_CONVOLVED_IMPULSES} impulses "
                                 f"(these give {math.prod(sizes):.3g}): shorter types or fewer modes")
    a = np.array([1.0])
    t = np.array([0.0])
    for st in stages:
        a = np.multiply.outer(a, np.asarray(st.amplitudes)).reshape(-1)
        t = np.add.outer(t, np.asarray(st.times)).reshape(-1)
    return merge_coincident(a, t, tolerance=tolerance)


def cascade_vibration(stages: Sequence[ImpulseSequence], wn, zeta):
    """Residual vibration (-) of the cascade of ``stages`` at modes (wn rad/s, zeta -): the product of theirs."""
    out = 1.0
    for st in stages:
        out = out * st.residual_vibration(wn, zeta)
    return out
