"""Transfer functions in a design file.

Two spellings, both in rad/s:

* polynomial: ``{ num = [b0, b1, ...], den = [a0, a1, ...] }``, descending powers of s;
* factored: ``{ gain = k, zeros = [...], poles = [...] }`` meaning
  ``k * prod(s - z) / prod(s - p)``. A real root is a number; a complex pair is
  written once as ``[re, im]`` and its conjugate is implied.

The paper's controller ``1955.8085 (s + 1.616) / ((s + 17.46)(s + 29.17))`` is
``{ gain = 1955.8085, zeros = [-1.616], poles = [-17.46, -29.17] }``.
"""

from __future__ import annotations

from codegen.design.reader import Reader, is_finite_number
from codegen.lti import TF

__all__ = ["read_tf", "read_roots", "MAX_ORDER", "TF_KEYS"]

# Degree of num and den at most: a filter of higher order is no controller, prefilter, sensor or
# weight a design needs, its coefficients lose every digit (a polynomial of degree n from its
# roots amplifies their errors like 2^n), and np.poly of n roots costs n^2.
MAX_ORDER = 20

_FORMS = "either num and den (descending powers of s) or gain, zeros and poles (rad/s)"


TF_KEYS = ("num", "den", "gain", "zeros", "poles")   # the two spellings of a transfer function's table


def read_roots(r: Reader, key: str) -> list[complex] | None:
    """A list of roots: numbers (real) or [re, im] pairs (a conjugate pair each)."""
    expected = "a list of roots: numbers, or [re, im] pairs for complex pairs (rad/s)"
    value = r.raw(key, default=[], expected=expected)
    if not isinstance(value, list) or len(value) > MAX_ORDER:
        r.problem(key, value, f"{expected}, at most {MAX_ORDER}")
        return None
    roots: list[complex] = []
    for i, item in enumerate(value):
        if is_finite_number(item):
            roots.append(complex(float(item), 0.0))
        elif isinstance(item, list) and len(item) == 2 and all(is_finite_number(v) for v in item) and item[1] != 0:
            roots.append(complex(float(item[0]), float(item[1])))
            roots.append(complex(float(item[0]), -float(item[1])))
        else:
            r.problem(f"{key}[{i}]", item, "a number or an [re, im] pair with im != 0 (rad/s)")
            return None
    return roots


def read_tf(r: Reader | None, *, proper: bool = True) -> TF | None:
    """Read a transfer function from the table ``r`` (either spelling).

    Parameters
    ----------
    r : Reader or None
        The table; ``None`` (absent or not a table) gives ``None``.
    proper : bool
        Require deg(num) <= deg(den).
    """
    if r is None:
        return None
    has_poly = r.has("num") or r.has("den")
    has_zpk = r.has("gain") or r.has("zeros") or r.has("poles")
    if has_poly and has_zpk:
        r.problem(None, sorted(r.keys()), _FORMS + ", not both")
        # Mark the keys read so they are not reported again as unknown.
        for k in TF_KEYS:
            r.raw(k, default=None)
        return None
    if has_poly:
        num = r.number_list("num", unit="coefficients, descending powers of s", min_len=1, max_len=MAX_ORDER + 1)
        den = r.number_list("den", unit="coefficients, descending powers of s", min_len=1, max_len=MAX_ORDER + 1)
        if num is None or den is None:
            return None
        if all(v == 0 for v in den):
            r.problem("den", den, "a polynomial that is not identically zero")
            return None
        tf = TF(tuple(num), tuple(den))
    elif has_zpk:
        gain = r.number("gain", unit="-")
        zeros = read_roots(r, "zeros")
        poles = read_roots(r, "poles")
        if gain is None or zeros is None or poles is None:
            return None
        if max(len(zeros), len(poles)) > MAX_ORDER:      # [re, im] pairs count twice
            r.problem(None, {"zeros": len(zeros), "poles": len(poles)}, f"at most {MAX_ORDER} zeros and poles")
            return None
        tf = TF.from_zpk(zeros, poles, gain)
    else:
        r.problem(None, {}, _FORMS)
        return None
    if proper and not tf.is_proper():
        r.problem(None, tf.to_dict(), "a proper transfer function (degree of num <= degree of den)")
        return None
    return tf
