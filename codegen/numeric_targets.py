"""The names of the numeric targets, with nothing else imported.

``codegen --help`` lists them (``--target`` choices) without importing the code
generator, so they live here, below everything that uses them:
:mod:`codegen.emit.render` re-exports them as ``TARGETS``.
"""

from __future__ import annotations

__all__ = ["TARGETS"]

TARGETS = ("float32", "float64", "q31", "q15")
