"""The ``[fixed_point]`` section of the design file: settings of the q31 and q15 targets.

Fields (units in the names; defaults in brackets; the whole table is optional)::

    [fixed_point]
    headroom = 0.25                 # -, every node's format holds (1 + headroom) x its guaranteed bound  [0.25]
    position_resolution_m = 1e-4    # m, coarsest LSB allowed for a signal in metres (reference, shaper,
                                    #    prefilter, measured position, error), in [1e-12, 1]; the encoder's
                                    #    count must be at least this fine                               [1e-4]
    force_resolution_n = 0.01       # N, coarsest LSB allowed for the force command, in [1e-12, 1e3]     [0.01]
    max_post_shift = 4              # bits, largest per-section post-shift: coefficients (after the
                                    #    format change folded into b) up to 2^max_post_shift in size    [4]
    error_feedback = true           # first-order error feedback (fraction saving) in every section      [true]

A design whose guaranteed ranges do not fit these settings fails at build
time (:class:`~codegen.errors.BuildError`, one line naming the field and the
numbers); the checks are made per target by :func:`codegen.tables.fixed.fixed_tables`.
"""

from __future__ import annotations

from dataclasses import dataclass

from codegen.design.reader import Reader

__all__ = ["FixedPointSpec", "parse_fixed_point"]


@dataclass(frozen=True)
class FixedPointSpec:
    """The validated ``[fixed_point]`` section (see the module docstring).

    Attributes
    ----------
    headroom : float
        Fraction of a node's guaranteed bound its format holds above it (-).
    position_resolution_m : float
        Coarsest LSB (m) allowed for a node in metres.
    force_resolution_n : float
        Coarsest LSB (N) allowed for the force command.
    max_post_shift : int
        Largest per-section post-shift (bits).
    error_feedback : bool
        Carry each section's discarded accumulator bits into its next sample.
    """

    headroom: float = 0.25
    position_resolution_m: float = 1e-4
    force_resolution_n: float = 0.01
    max_post_shift: int = 4
    error_feedback: bool = True

    def to_dict(self) -> dict:
        return {"headroom": self.headroom, "position_resolution_m": self.position_resolution_m,
                "force_resolution_n": self.force_resolution_n, "max_post_shift": self.max_post_shift,
                "error_feedback": self.error_feedback}


def parse_fixed_point(r: Reader | None) -> FixedPointSpec | None:
    """Validate the ``[fixed_point]`` table (``None``: the table is absent, defaults apply).

    Returns None when a field is bad (the problems are recorded in ``r``).
    """
    d = FixedPointSpec()
    if r is None:
        return d
    headroom = r.number("headroom", unit="-, fraction of the guaranteed bound", default=d.headroom, ge=0, le=8)
    # Bounded to values a 16- or 32-bit word can mean for a crane: a picometre (newton) to a metre (kilonewton).
    pos = r.number("position_resolution_m", unit="m", default=d.position_resolution_m, ge=1e-12, le=1.0)
    force = r.number("force_resolution_n", unit="N", default=d.force_resolution_n, ge=1e-12, le=1e3)
    shift = r.integer("max_post_shift", unit="bits", default=d.max_post_shift, ge=0, le=12)
    feedback = r.boolean("error_feedback", default=d.error_feedback)
    if headroom is None or pos is None or force is None or shift is None or feedback is None:
        return None
    return FixedPointSpec(float(headroom), float(pos), float(force), int(shift), bool(feedback))
