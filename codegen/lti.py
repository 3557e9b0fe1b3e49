"""A small immutable continuous-time transfer function value.

The design pipeline passes transfer functions between stages as plain data
(coefficient tuples), so that a render context or a JSON report can hold them
and a frozen dataclass can be hashed. :meth:`TF.to_control` gives a
python-control object where its algorithms are wanted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.errors import DesignError, Problem

__all__ = ["TF", "tf2ss", "as_tf"]


def _trim(coeffs) -> tuple[float, ...]:
    c = [float(v) for v in coeffs]
    while len(c) > 1 and c[0] == 0.0:
        c.pop(0)
    return tuple(c)


@dataclass(frozen=True)
class TF:
    """G(s) = num(s) / den(s), coefficients in descending powers of s.

    Parameters
    ----------
    num, den : tuple of float
        Polynomial coefficients, highest power first. Leading zeros are dropped.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "num", _trim(self.num))
        object.__setattr__(self, "den", _trim(self.den))
        if all(v == 0.0 for v in self.den):
            raise ValueError("transfer function denominator is zero")

    # ----------------------------------------------------------- constructors
    @classmethod
    def from_zpk(cls, zeros, poles, gain: float) -> TF:
        """k * prod(s - z) / prod(s - p); complex roots must come in conjugate pairs."""
        num = np.real_if_close(gain * np.poly(np.asarray(zeros, dtype=complex)) if len(zeros) else np.array([gain]))
        den = np.real_if_close(np.poly(np.asarray(poles, dtype=complex)) if len(poles) else np.array([1.0]))
        if np.iscomplexobj(num) or np.iscomplexobj(den):
            raise ValueError("complex zeros and poles must come in conjugate pairs")
        return cls(tuple(num.tolist()), tuple(den.tolist()))

    @classmethod
    def gain(cls, k: float) -> TF:
        return cls((k,), (1.0,))

    # ------------------------------------------------------------- properties
    @property
    def order(self) -> int:
        """Degree of the denominator."""
        return len(self.den) - 1

    @property
    def relative_degree(self) -> int:
        """deg(den) - deg(num); >= 0 means proper."""
        return (len(self.den) - 1) - (len(self.num) - 1)

    def is_proper(self) -> bool:
        return self.relative_degree >= 0

    def poles(self) -> np.ndarray:
        return np.roots(self.den) if len(self.den) > 1 else np.zeros(0, dtype=complex)

    def zeros(self) -> np.ndarray:
        return np.roots(self.num) if len(self.num) > 1 else np.zeros(0, dtype=complex)

    def dc_gain(self) -> float:
        """G(0); ``inf`` for a pole at the origin."""
        d = self.den[-1]
        return float("inf") if d == 0.0 else self.num[-1] / d

    def high_frequency_gain(self) -> float:
        """lim s^r G(s) as s -> inf, r the relative degree: the leading coefficient ratio."""
        return self.num[0] / self.den[0]

    # ------------------------------------------------------------- evaluation
    def __call__(self, s):
        """Evaluate at complex frequency ``s`` (scalar or array)."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def freqresp(self, w) -> np.ndarray:
        """G(j w) for angular frequencies ``w`` (rad/s)."""
        return self(1j * np.asarray(w, dtype=float))

    def __mul__(self, other: TF) -> TF:
        """The series connection self * other."""
        return TF(tuple(np.polymul(self.num, other.num)), tuple(np.polymul(self.den, other.den)))

    def to_control(self):
        """A :class:`control.TransferFunction`."""
        import control

        return control.tf(list(self.num), list(self.den))

    def to_dict(self) -> dict:
        """``{"num": [...], "den": [...]}``, descending powers of s."""
        return {"num": list(self.num), "den": list(self.den)}

    @classmethod
    def from_dict(cls, d: dict) -> TF:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(d["num"]), tuple(d["den"]))


def tf2ss(num, den):
    """``scipy.signal.tf2ss`` with the numerator's leading zeros stripped first.

    tf2ss strips them itself and pads the numerator back to the denominator's
    length, so the realization is the same; stripped here, it raises no
    BadCoefficients warning for what is only a relative degree (a strictly
    proper discrete G, a delay).
    """
    import scipy.signal

    num = np.asarray(num, dtype=float)
    if num.ndim == 1 and np.any(num != 0.0):
        num = np.trim_zeros(num, "f")
    return scipy.signal.tf2ss(num, den)


def as_tf(value, field: str = "transfer function") -> TF:
    """A :class:`TF` from what a user has at hand.

    Parameters
    ----------
    value : TF, control.TransferFunction, control.StateSpace, (num, den) or a number
        A continuous-time single-input single-output system: python-control's objects (a state-space
        model is converted with ``control.ss2tf``), a pair of coefficient sequences in descending powers
        of s, or a static gain.
    field : str
        What to call ``value`` in the error (an argument or design-field name).

    Raises
    ------
    codegen.errors.DesignError
        ``field: got ..., expected ...`` for anything else (MIMO, discrete time, non-finite coefficients).

    Examples
    --------
    >>> import control
    >>> as_tf(control.tf([2.0], [1.0, 3.0]))
    TF(num=(2.0,), den=(1.0, 3.0))
    >>> as_tf(([1, 0], [1, 2, 1])).order
    2
    """
    if isinstance(value, TF):       # the common case first: engines call this on every entry
        return value
    expected = ("a continuous-time SISO system: a control.TransferFunction or control.StateSpace, "
                "a (num, den) pair of coefficient lists, or a number")
    module = type(value).__module__ or ""
    try:
        if module.split(".")[0] == "control":
            import control

            if not isinstance(value, (control.TransferFunction, control.StateSpace)):
                raise ValueError("not an LTI system")
            if value.ninputs != 1 or value.noutputs != 1:
                raise DesignError(Problem(field, f"a {value.noutputs}x{value.ninputs} system", expected))
            if not control.isctime(value):
                raise DesignError(Problem(field, f"a discrete-time system (dt = {value.dt})", expected))
            tf = control.ss2tf(value) if isinstance(value, control.StateSpace) else value
            num, den = tf.num[0][0], tf.den[0][0]
        elif isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
            num, den = [float(value)], [1.0]
        elif isinstance(value, (tuple, list)) and len(value) == 2:
            num, den = value
        else:
            raise ValueError("unsupported")
        num = [float(c) for c in np.atleast_1d(np.asarray(num, dtype=float))]
        den = [float(c) for c in np.atleast_1d(np.asarray(den, dtype=float))]
    except DesignError:
        raise
    except (ValueError, TypeError):
        raise DesignError(Problem(field, value, expected)) from None
    if not (all(np.isfinite(num)) and all(np.isfinite(den))) or not any(den):
        raise DesignError(Problem(field, {"num": num, "den": den}, "finite coefficients and a nonzero denominator"))
    return TF(tuple(num), tuple(den))
