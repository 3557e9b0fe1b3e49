"""Python references of the generated C: the specifications it is checked against.

* :class:`FloatReference`: float32 in numpy float32 scalars, float64 in Python floats, in the C's
  exact order of operations;
* :class:`~codegen.reference.fixed_ref.FixedReference`: q31 and q15 in Python integers.

:func:`reference_for` builds the one a numeric target names (:attr:`codegen.numeric.NumericTarget.reference`).
"""

from __future__ import annotations

from codegen.numeric import NumericTarget, numeric_target
from codegen.reference.fixed_ref import FixedReference
from codegen.reference.float_ref import FloatReference
from codegen.tables import ControllerTables, controller_tables

__all__ = ["FloatReference", "FixedReference", "REFERENCES", "reference_for"]

REFERENCES = {"FloatReference": FloatReference, "FixedReference": FixedReference}


def reference_for(design, target: str | NumericTarget,
                  tables: ControllerTables | None = None) -> FloatReference | FixedReference:
    """A fresh Python reference controller of ``design`` for ``target``.

    Parameters
    ----------
    design : Design
    target : str or NumericTarget
        A numeric target (:data:`codegen.numeric.NUMERIC_TARGETS`).
    tables : ControllerTables, optional
        The design's float tables, when the caller has them already.
    """
    t = numeric_target(target, "target")
    tables = tables or controller_tables(design)
    cls = REFERENCES[t.reference]
    if t.fixed:
        from codegen.tables.fixed import fixed_tables

        return cls(fixed_tables(design, t.name, tables))
    return cls(tables, t.name)
