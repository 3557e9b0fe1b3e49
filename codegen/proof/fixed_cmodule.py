"""The compiled q31/q15 block with the simulator's ``Controller`` shape.

The same interface conversion as the Python reference
(:func:`codegen.fixed.interface.reference_code` in, :func:`~codegen.fixed.interface.force_newtons`
out), so the two can be compared bit for bit in the closed loop.
"""

from __future__ import annotations

from codegen.fixed.interface import force_newtons, reference_code
from codegen.tables.fixed import FixedTables
from codegen.proof.cmodule import CController, GeneratedModule

__all__ = ["FixedCController"]


class FixedCController(CController):
    """:class:`~codegen.proof.cmodule.CController` for a fixed-point target folder."""

    def __init__(self, gen: GeneratedModule, tables: FixedTables):
        self.tables = tables
        super().__init__(gen)

    def _bind(self, fn):
        s = self.s
        tables = self.tables

        def step(reference_m, encoder_count):
            return fn(s, reference_code(tables, reference_m), encoder_count)

        return step

    def step_code(self, reference: int, encoder_count: int) -> int:
        """One period with the reference already an integer (reference format)."""
        return self.gen.fn("step")(self.s, reference, encoder_count)

    @property
    def force(self) -> int:
        return self.s.force

    @property
    def force_n(self) -> float:
        return force_newtons(self.tables, self.s.force)

    def reset(self, reference_m: float, encoder_count: int) -> None:
        self._reset(self.s, reference_code(self.tables, reference_m), encoder_count)

    def reset_code(self, reference: int, encoder_count: int) -> None:
        self._reset(self.s, reference, encoder_count)
