"""The impulse sequence value: amplitudes (-) at times (s).

An input shaper is a train of impulses ``sum_i A_i delta(t - t_i)``; the
shaped command is the reference convolved with it. Every stage of the shaper
package passes this one immutable value around.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ImpulseSequence"]


@dataclass(frozen=True)
class ImpulseSequence:
    """Impulses ``A_i`` at times ``t_i``, sorted by time.

    Parameters
    ----------
    amplitudes : tuple of float
        Impulse amplitudes (-). A shaper that keeps the end point of the
        command has amplitudes summing to 1.
    times : tuple of float
        Impulse times (s), non-decreasing, the first one at 0 for a shaper.

    Raises
    ------
    ValueError
        Different lengths, no impulse, a non-finite value or decreasing times.
    """

    amplitudes: tuple[float, ...]
    times: tuple[float, ...]

    def __post_init__(self):
        amps = tuple(float(a) for a in self.amplitudes)
        times = tuple(float(t) for t in self.times)
        if len(amps) != len(times) or not amps:
            raise ValueError(f"an impulse sequence needs as many amplitudes as times (>= 1); "
                             f"got {len(amps)} amplitudes and {len(times)} times")
        if not all(math.isfinite(v) for v in amps + times):
            raise ValueError("impulse amplitudes and times must be finite")
        if any(b < a for a, b in zip(times, times[1:])):
            raise ValueError(f"impulse times must be non-decreasing (s); got {times}")
        object.__setattr__(self, "amplitudes", amps)
        object.__setattr__(self, "times", times)

    @classmethod
    def from_arrays(cls, amplitudes, times) -> ImpulseSequence:
        """Build from unsorted arrays: impulses are sorted by time (stable)."""
        a = np.asarray(amplitudes, dtype=float).reshape(-1)
        t = np.asarray(times, dtype=float).reshape(-1)
        order = np.argsort(t, kind="stable")
        return cls(tuple(a[order].tolist()), tuple(t[order].tolist()))

    # ------------------------------------------------------------- properties
    def __len__(self) -> int:
        return len(self.amplitudes)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last impulse (s)."""
        return self.times[-1] - self.times[0]

    @property
    def total(self) -> float:
        """Sum of the amplitudes (-), 1 for a shaper (compensated sum)."""
        return math.fsum(self.amplitudes)

    @property
    def centroid_s(self) -> float:
        """Amplitude-weighted mean time ``sum A_i t_i / sum A_i`` (s): the shaper's mean delay."""
        return math.fsum(a * t for a, t in zip(self.amplitudes, self.times)) / self.total

    @property
    def is_positive(self) -> bool:
        """Whether every amplitude is > 0."""
        return all(a > 0 for a in self.amplitudes)

    # ---------------------------------------------------------------- helpers
    def normalized(self) -> ImpulseSequence:
        """The same sequence scaled so that its amplitudes sum to 1 and shifted to start at 0 s."""
        total = self.total
        if total == 0:
            raise ValueError("cannot normalize an impulse sequence whose amplitudes sum to 0")
        t0 = self.times[0]
        return ImpulseSequence(tuple(a / total for a in self.amplitudes), tuple(t - t0 for t in self.times))

    def residual_vibration(self, wn, zeta):
        """Residual vibration V (-) at natural frequency ``wn`` (rad/s) and damping ``zeta`` (-).

        See :func:`codegen.shaper.vibration.residual_vibration`; arrays broadcast.
        """
        from codegen.shaper.vibration import residual_vibration

        return residual_vibration(self.amplitudes, self.times, wn, zeta)

    def to_dict(self) -> dict:
        """``{"amplitudes": [-], "times": [s], "duration_s": s}``, plain floats."""
        return {"amplitudes": list(self.amplitudes), "times": list(self.times), "duration_s": self.duration_s}
