"""The numeric targets: the one registry of what float32, float64, q31 and q15 are.

A *numeric target* is the arithmetic the generated C computes in (its C type, its function
suffix, its runtime file, its Python reference, the Cortex-M parts that run it). A *part* is a
Cortex-M core and board (:mod:`codegen.targets.machines`); the two are never called by each
other's name.

Everything about a target is a field of :class:`NumericTarget`. Code that does something with a
target asks for its entry (:func:`numeric_target`) and reads a field, or dispatches on
:attr:`NumericTarget.family` in the one module that does that thing:

* the Python reference class: :func:`codegen.reference.reference_for` (``FloatReference`` for the
  float family, ``FixedReference`` for the fixed one, named by :attr:`NumericTarget.reference`);
* the render context: :func:`codegen.emit.render.render_context` (the ``float`` and ``fixed``
  template folders, :attr:`NumericTarget.family`);
* the integer tables: :func:`codegen.tables.fixed.fixed_tables` (fixed family only).

This module imports only :mod:`codegen.errors`, so every layer can read it.
"""

from __future__ import annotations

from dataclasses import dataclass

from codegen.errors import DesignError, Problem

__all__ = ["NumericTarget", "NUMERIC_TARGETS", "TARGET_NAMES", "FLOAT_TARGET_NAMES", "FIXED_TARGET_NAMES",
           "numeric_target"]


@dataclass(frozen=True)
class NumericTarget:
    """One numeric target.

    Attributes
    ----------
    name : str
        The target's name (``float32``, ``float64``, ``q31``, ``q15``): the ``--target`` value and
        the folder under ``generated/<design>/``.
    family : {"float", "fixed"}
        IEEE 754 arithmetic, or integers with a proved no-overflow scaling.
    c_type : str
        C type of every stored signal, coefficient and state (``float``, ``double``, ``int32_t``, ...).
    suffix : str
        Suffix of the generated files and functions (``<design>_<suffix>.h``, ``<design>_step_<suffix>``).
    word_bits : int
        Width of ``c_type`` (bits).
    acc_bits : int or None
        Width of the fixed-point accumulators and products (bits); None for float.
    ieee : str or None
        IEEE 754 format name (``binary32``, ``binary64``); None for fixed point.
    runtime : str
        The target's own hand-written runtime file in ``templates/runtime/`` (copied verbatim).
    parts : tuple of str
        Cortex-M parts (:data:`codegen.targets.machines.PARTS`) that run this target's C; the first
        one is where ``verify --qemu`` and the report measure it.
    reference : str
        Name of the Python reference class in :mod:`codegen.reference` that computes this target
        bit for bit (float32 in numpy float32 scalars, fixed point in Python integers).
    trace_code : str
        :mod:`struct` code of the reference value in the Cortex-M trace records (``f``, ``d``, ``i``).
    extra_cflags : tuple of str
        Compiler flags the C needs beyond the project's ``-ffp-contract=off`` (fixed point: wrapping is
        never relied on, so ``-fno-wrapv`` keeps the compiler from assuming it).
    """

    name: str
    family: str
    c_type: str
    suffix: str
    word_bits: int
    acc_bits: int | None
    ieee: str | None
    runtime: str
    parts: tuple[str, ...]
    reference: str
    trace_code: str
    extra_cflags: tuple[str, ...] = ()

    @property
    def fixed(self) -> bool:
        """True for the fixed-point family (q31, q15)."""
        return self.family == "fixed"

    # Integer ranges of a fixed-point target (used by the quantizer and its proofs).
    @property
    def acc_t(self) -> str:
        if self.acc_bits is None:
            raise ValueError(f"{self.name} has no accumulator type (float target)")
        return f"int{self.acc_bits}_t"

    @property
    def max_word(self) -> int:
        return (1 << (self.word_bits - 1)) - 1

    @property
    def min_word(self) -> int:
        return -(1 << (self.word_bits - 1))

    @property
    def max_acc(self) -> int:
        if self.acc_bits is None:
            raise ValueError(f"{self.name} has no accumulator (float target)")
        return (1 << (self.acc_bits - 1)) - 1


NUMERIC_TARGETS: dict[str, NumericTarget] = {t.name: t for t in (
    NumericTarget("float32", "float", "float", "f32", 32, None, "binary32", "cg_f32.c", ("m4f",),
                  "FloatReference", "f"),
    NumericTarget("float64", "float", "double", "f64", 64, None, "binary64", "cg_f64.c", ("m7",),
                  "FloatReference", "d"),
    NumericTarget("q31", "fixed", "int32_t", "q31", 32, 64, None, "cg_q31.c", ("m3", "m0"),
                  "FixedReference", "i", ("-fno-wrapv",)),
    NumericTarget("q15", "fixed", "int16_t", "q15", 16, 32, None, "cg_q15.c", ("m3", "m0"),
                  "FixedReference", "i", ("-fno-wrapv",)),
)}

TARGET_NAMES: tuple[str, ...] = tuple(NUMERIC_TARGETS)
FLOAT_TARGET_NAMES: tuple[str, ...] = tuple(n for n, t in NUMERIC_TARGETS.items() if not t.fixed)
FIXED_TARGET_NAMES: tuple[str, ...] = tuple(n for n, t in NUMERIC_TARGETS.items() if t.fixed)


def numeric_target(name: str | NumericTarget, field: str = "target", family: str | None = None) -> NumericTarget:
    """The registry entry of ``name`` (an entry is returned as is).

    Parameters
    ----------
    name : str or NumericTarget
    field : str
        What to call the value in the error (a function argument or design field, never a CLI flag).
    family : {"float", "fixed"} or None
        Accept only targets of this family.

    Raises
    ------
    DesignError
        ``field: got 'x', expected one of ...`` (a :class:`~codegen.errors.DesignError`, so a
        :class:`ValueError`).
    """
    target: NumericTarget | None
    if isinstance(name, NumericTarget):
        target = name
    else:
        target = NUMERIC_TARGETS.get(name) if isinstance(name, str) else None
    names = tuple(n for n, t in NUMERIC_TARGETS.items() if family is None or t.family == family)
    if target is None or target.name not in names:
        raise DesignError(Problem(field, name, f"one of {', '.join(names)}", argument=True))
    return target
