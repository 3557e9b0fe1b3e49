"""C literals that convert back to exactly the value the Python reference uses.

One function per numeric type, and the only place numbers become text. Floats
print as the shortest decimal that round-trips in their own type (Python's
``repr`` for binary64, numpy's shortest repr for binary32) with an ``f``
suffix for float; C compilers convert decimal literals correctly rounded, so
the constant in the object file has the same bits (tested by compiling).
"""

from __future__ import annotations

import math

import numpy as np

from codegen.errors import BuildError

__all__ = ["c_float", "c_double", "c_real", "c_int", "fit_int", "round_to", "INT_RANGES"]


def _decimal(text: str) -> str:
    if "e" not in text and "." not in text and "inf" not in text and "nan" not in text:
        text += ".0"
    elif "e" in text and "." not in text.split("e")[0]:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    return text


def _got(value) -> str:
    """The offending value for a one-line message, cut like :meth:`codegen.errors.Problem.line` cuts it."""
    if isinstance(value, (bool, np.bool_)):
        text = repr(bool(value))
    elif isinstance(value, (int, np.integer)):
        text = repr(int(value))
    elif isinstance(value, np.floating):
        text = repr(float(value))
    else:
        text = repr(value)
    return text if len(text) <= 60 else f"{text[:57]}..."


def _not_representable(value, ctype: str, field: str) -> BuildError:
    top = float(np.finfo(np.float32 if ctype == "float" else np.float64).max)
    return BuildError(f"{field}: got {_got(value)}, expected a finite value that {ctype} can hold "
                      f"(magnitude at most {top:.8g})")


def c_float(value: float, field: str = "constant") -> str:
    """A binary32 literal (``f`` suffix) for ``np.float32(value)``.

    Raises
    ------
    BuildError
        Naming ``field``, if ``value`` is not finite or overflows binary32.
    """
    try:
        with np.errstate(over="ignore", invalid="ignore"):   # an overflow is reported below, not warned
            v = np.float32(value)
    except OverflowError:       # an int beyond binary64
        raise _not_representable(value, "float", field) from None
    if not math.isfinite(float(v)):
        raise _not_representable(value, "float", field)
    text = np.format_float_scientific(v, unique=True, trim="-") if (v != 0 and (abs(v) < 1e-4 or abs(v) >= 1e8)) \
        else np.format_float_positional(v, unique=True, trim="-")
    return _decimal(text) + "f"


def c_double(value: float, field: str = "constant") -> str:
    """A binary64 literal for ``float(value)``.

    Raises
    ------
    BuildError
        Naming ``field``, if ``value`` is not finite.
    """
    try:
        v = float(value)
    except OverflowError:       # an int beyond binary64
        raise _not_representable(value, "double", field) from None
    if not math.isfinite(v):
        raise _not_representable(value, "double", field)
    return _decimal(repr(v))


def c_real(value: float, ctype: str, field: str = "constant") -> str:
    """Literal of ``value`` in ``float`` or ``double`` (``field`` names it in an error)."""
    if ctype == "float":
        return c_float(value, field)
    if ctype == "double":
        return c_double(value, field)
    raise ValueError(f"ctype: got {ctype!r}, expected 'float' or 'double'")


def round_to(value: float, ctype: str):
    """The value the C constant holds, as the reference's scalar type."""
    return np.float32(value) if ctype == "float" else float(value)


INT_RANGES = {f"{'u' if unsigned else ''}int{bits}_t": ((0, (1 << bits) - 1) if unsigned else
                                                      (-(1 << (bits - 1)), (1 << (bits - 1)) - 1))
              for bits in (8, 16, 32, 64) for unsigned in (False, True)}
"""Closed value range of each exact-width integer type the generated C uses."""


def fit_int(value, ctype: str, field: str, *, hint: str = "") -> int:
    """``value`` as a Python int, checked to fit the C type it is written into.

    Parameters
    ----------
    value : int or integer-valued numpy scalar
    ctype : str
        ``int8_t`` ... ``uint64_t``.
    field : str
        Field path for the message: the design-file field the value comes from, or the
        generated C object it initializes.
    hint : str, optional
        Appended to the message (what to change).

    Raises
    ------
    BuildError
        ``field: got VALUE, expected an integer that fits ctype (lo..hi)``: a value outside
        the type would be truncated or wrapped by the C compiler.
    """
    lo, hi = INT_RANGES[ctype]
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    v = int(value) if ok else None
    if v is None or not lo <= v <= hi:
        raise BuildError(f"{field}: got {_got(value)}, expected an integer that fits {ctype} ({lo}..{hi})"
                         + (f"; {hint}" if hint else ""))
    return v


def c_int(value, ctype: str = "int32_t", field: str = "integer literal", *, hint: str = "") -> str:
    """An integer literal of ``ctype``, range-checked (:func:`fit_int`).

    Unsigned types get a ``u`` suffix (``UINT64_C`` for 64 bits); ``int64_t`` is
    ``INT64_C``; the minimum of a signed type is its macro (``INT32_MIN``: the literal
    ``-2147483648`` is the negation of a wider type's constant).
    """
    v = fit_int(value, ctype, field, hint=hint)
    bits = int(ctype.removeprefix("u").removeprefix("int")[:-2])
    if ctype.startswith("uint"):
        return f"UINT64_C({v})" if bits == 64 else f"{v}u"
    if v == -(1 << (bits - 1)):
        return f"INT{bits}_MIN"
    return f"INT64_C({v})" if bits == 64 else str(v)
