"""Which C names a design may not take as its ``[design] name``.

The design name is the prefix of every identifier, macro and file the generator
writes for it: ``<name>_<sfx>.h`` and ``.c``, ``<name>_step_<sfx>()``,
``<name>_state_<sfx>_t``, ``<NAME>_<SFX>_PERIOD_S`` and so on, where ``<sfx>`` is
the target (f32, f64, q31, q15). Because every one of them ends in the target
suffix, a name can only collide with a name that ends the same way. Those are:

* the hand-written runtime copied beside the generated files, whose files
  (``cg_f32.c``, ``cg_q15.c``, ...), functions (``cg_shaper_step_f32``, ...) and
  macros (``CG_STATUS_*``) all start with ``cg``: a design named ``cg`` writes its
  source over ``cg_f32.c``, one named ``cg_shaper`` defines ``cg_shaper_step_f32``;
* CMSIS-DSP, which the generated tables are laid out for and which firmware links beside
  them: its functions all start with ``arm_`` (a design named ``arm_biquad_cascade_df1``
  would define ``arm_biquad_cascade_df1_init_q31``, and a static library's copy would
  silently give way to it), so ``arm`` and ``arm_*`` are refused as well;
* identifiers the language reserves: ``__`` anywhere (C++ compiles the header
  too, inside ``extern "C"``), which a trailing ``_`` would also produce
  (``name__step``); a leading ``_`` is refused by the schema's pattern (lower-case letter first).

The keywords of C89 to C23 (and the lower-case standard macros that behave like
keywords: ``bool``, ``true``, ``static_assert``, ...) are refused as well, so that
the name remains usable as a bare identifier. Standard header and library
names (``math``, ``stdint``, ``assert``, ``errno``) need no rule: ``math`` writes
``math_f32.h``, not ``math.h``, and ``assert_step_f32`` is not the ``assert``
macro. The C23 "potentially reserved" prefixes (``is``, ``to``, ``str``, ``mem``,
``int``...``_t``) are not refused either: they conflict only with names an
implementation actually defines, and refusing them would refuse ``tower_crane``.

This module is the design package's knowledge of the runtime's names (the
design package does not import the emitter); ``tests/c_code/test_c_safety.py``
cross-checks it against every identifier and file name in ``templates/`` and
every name the generated files define, so that it cannot drift.
"""

from __future__ import annotations

__all__ = ["RESERVED_RULE", "RUNTIME_PREFIX", "CMSIS_PREFIX", "C_KEYWORDS", "reserved_name_reason"]

RUNTIME_PREFIX = "cg"
"""The prefix of every file, function, type and macro of ``templates/runtime/`` (``cg_``, ``CG_``)."""

CMSIS_PREFIX = "arm"
"""The prefix of every CMSIS-DSP function (``arm_biquad_cascade_df2T_f32``, ...)."""

C_KEYWORDS = frozenset("""
    auto break case char const continue default do double else enum extern float for goto if int long
    register return short signed sizeof static struct switch typedef union unsigned void volatile while
    inline restrict _Bool _Complex _Imaginary
    _Alignas _Alignof _Atomic _Generic _Noreturn _Static_assert _Thread_local
    alignas alignof bool constexpr false nullptr static_assert thread_local true typeof typeof_unqual
    _BitInt _Decimal32 _Decimal64 _Decimal128
    complex imaginary noreturn asm fortran
""".split())
"""Keywords of C89, C99, C11 and C23, the C99/C11 lower-case macros that C23 made keywords or that
act as such (``complex``, ``imaginary``, ``noreturn``), and the common extensions ``asm`` and ``fortran``
(C Annex J.5)."""

RESERVED_RULE = (f"not a C keyword, without '__' or a trailing '_', that is not a name the runtime uses "
                 f"({RUNTIME_PREFIX}, {RUNTIME_PREFIX}_*) or CMSIS-DSP uses ({CMSIS_PREFIX}, {CMSIS_PREFIX}_*)")
"""The rule :func:`reserved_name_reason` applies, for the one-line message."""


def reserved_name_reason(name: str) -> str | None:
    """Why ``name`` cannot be a design name, or None if it can.

    Parameters
    ----------
    name : str
        A candidate design name, already a lower-case C identifier
        (:data:`codegen.design.schema.NAME_PATTERN`).

    Returns
    -------
    str or None
        A short reason ("'int' is a C keyword"), or None for a usable name.
    """
    if name in C_KEYWORDS:
        return f"{name!r} is a C keyword"
    if name == RUNTIME_PREFIX or name.startswith(RUNTIME_PREFIX + "_"):
        return (f"{name!r} would collide with the runtime's files and symbols "
                f"({RUNTIME_PREFIX}_f32.c, {RUNTIME_PREFIX}_shaper_step_f32, ...)")
    if name == CMSIS_PREFIX or name.startswith(CMSIS_PREFIX + "_"):
        return (f"{name!r} would put the generated functions among CMSIS-DSP's "
                f"({CMSIS_PREFIX}_biquad_cascade_df1_init_q31, ...)")
    if "__" in name or name.endswith("_"):
        return f"{name!r} would give identifiers with '__', which C and C++ reserve"
    return None
