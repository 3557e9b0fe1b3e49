"""Controller implementations the simulator can run, by name.

``reference``: the Python reference of a numeric target (the specification the
generated C is checked against). ``c``: the generated C of that target,
compiled with cffi.
"""

from __future__ import annotations

from codegen.design import Design
from codegen.numeric import numeric_target
from codegen.tables import controller_tables

__all__ = ["make_controller", "c_controller_factory", "KINDS"]

KINDS = ("reference", "c")


def make_controller(design: Design, *, kind: str = "reference", target: str = "float64"):
    """Build a controller object with the simulator's ``Controller`` shape."""
    if kind == "reference":
        from codegen.reference import reference_for

        return reference_for(design, target)
    if kind == "c":
        return c_controller_factory(design, target)()
    raise ValueError(f"controller kind: got {kind!r}, expected one of {KINDS}")


def c_controller_factory(design: Design, target: str):
    """Compile the design's generated C once; return a function making fresh controllers."""
    from codegen.emit.render import generate, render_context
    from codegen.proof.cmodule import CController, load_generated

    t = numeric_target(target, "target")
    tables = controller_tables(design)
    # Fixed point: override Python's -fwrapv, so that the build has C's own overflow semantics.
    gen = load_generated(generate(design, t.name, tables), render_context(design, t.name, tables),
                         extra_flags=t.extra_cflags)
    if t.fixed:
        from codegen.proof.fixed_cmodule import FixedCController
        from codegen.tables.fixed import fixed_tables

        ft = fixed_tables(design, target, tables)
        return lambda: FixedCController(gen, ft)
    return lambda: CController(gen)
