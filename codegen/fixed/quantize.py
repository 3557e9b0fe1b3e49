"""Integer constants of the fixed-point C: sections with post-shift, scale factors, shaper taps.

Every constant is rounded by :func:`codegen.fixed.formats.to_fixed` (round
half up) except the shaper taps (:func:`codegen.shaper.quantize.quantize_amplitudes`,
which makes them sum to exactly one). Each quantizer also proves that the C
arithmetic that uses the constant cannot overflow its accumulator for *any*
values of the data words it multiplies (not only for inputs in range), so no
signed overflow can occur even outside the analysed ranges:

* a section ``acc = bias + residue + sum c_k * w_k`` needs
  ``sum |c_k| * 2^(W-1) + max(bias + residue) <= 2^(A-1) - 1``;
* a constant multiplier ``acc = x * k + 2^(s-1)`` needs
  ``max|x| * |k| + 2^(s-1) <= 2^(A-1) - 1``;

with W the word and A the accumulator width of the target.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from codegen.discrete import Section
from codegen.errors import BuildError
from codegen.fixed.formats import to_fixed
from codegen.numeric import NumericTarget as FixedTarget  # a fixed-family entry of the registry

__all__ = ["Scale", "FixedSection", "ShaperStageQ", "quantize_section", "choose_scale", "quantize_stage",
           "post_shift_needed"]


@dataclass(frozen=True)
class Scale:
    """A constant multiplier: ``y = floor((x * k + 2^(shift-1)) / 2^shift)`` (exactly ``x * k`` for shift 0).

    Attributes
    ----------
    k : int
    shift : int
    value : float
        The real factor it stands for (output units per input unit, both as integers).
    """

    k: int
    shift: int
    value: float

    @property
    def bias(self) -> int:
        return (1 << (self.shift - 1)) if self.shift > 0 else 0

    @property
    def represented(self) -> float:
        return self.k / 2.0**self.shift

    @property
    def relative_error(self) -> float:
        return abs(self.represented - self.value) / abs(self.value) if self.value else 0.0

    def apply(self, x: int) -> int:
        """The exact integer result (Python ints: floor division by a power of two)."""
        return (x * self.k + self.bias) >> self.shift

    def to_dict(self) -> dict:
        return {"k": self.k, "shift": self.shift, "value": self.value, "represented": self.represented,
                "relative_error": self.relative_error}


@dataclass(frozen=True)
class FixedSection:
    """One DF1 section as the C runs it.

    ``acc = bias + r + b0 x + b1 x1 + b2 x2 + a1 y1 + a2 y2`` (A bits, exact products),
    ``q = floor(acc / 2^shift)``, ``r' = acc - q 2^shift`` if feedback else 0,
    ``y = saturate_W(q)``.

    Attributes
    ----------
    coeffs : tuple of int
        ``(b0, b1, b2, a1, a2)``, value = integer * 2^-shift, a's negated (CMSIS), the
        change of format from input to output folded into the b's.
    shift : int
        Accumulator right shift, ``word_bits - 1 - post_shift``.
    post_shift : int
        Integer bits of the coefficient format (CMSIS's postShift).
    bias : int
        Added to the accumulator: 0 with error feedback (floor, the residue carries), 2^(shift-1)
        without (round half up).
    feedback : bool
    ideal : Section
        The real coefficients the integers approximate (format change included).
    in_frac, out_frac : int
        Fraction bits of the input and output nodes.
    steady : Scale
        Output per unit constant input at the quantized section's steady state (reset preload).
    """

    coeffs: tuple[int, int, int, int, int]
    shift: int
    post_shift: int
    bias: int
    feedback: bool
    ideal: Section
    in_frac: int
    out_frac: int
    steady: Scale

    @property
    def quantized(self) -> Section:
        """The integers as real coefficients (format change included)."""
        return Section(*(c / 2.0**self.shift for c in self.coeffs))

    @property
    def real_units(self) -> tuple[float, float, float, float, float]:
        """Quantized coefficients in the node units (format change removed from the b's)."""
        q = self.quantized
        g = 2.0 ** (self.in_frac - self.out_frac)
        return (q.b0 * g, q.b1 * g, q.b2 * g, q.a1, q.a2)

    @property
    def dc_gain(self) -> Fraction:
        """Exact DC gain of the integer recursion (output integer per input integer)."""
        b = sum(self.coeffs[:3])
        a = sum(self.coeffs[3:])
        return Fraction(b, (1 << self.shift) - a)


@dataclass(frozen=True)
class ShaperStageQ:
    """One shaper stage in integers.

    Attributes
    ----------
    delays : tuple of int
        Tap delays (shaper samples).
    amps : tuple of int
        Tap weights, value = integer * 2^-shift, summing to exactly 2^shift.
    shift : int
        Fraction bits of the weights (the tap sum is shifted right by it, round half up).
    ideal : tuple of float
    line_length : int
        A delay line longer than the taps need (samples), 0 for none (a scheduled shaper's stage:
        :class:`codegen.tables.ShaperStage`).
    """

    delays: tuple[int, ...]
    amps: tuple[int, ...]
    shift: int
    ideal: tuple[float, ...]
    line_length: int = 0

    @property
    def length(self) -> int:
        """Delay-line length (samples): largest delay + 1, or ``line_length`` when that is longer."""
        return max(self.delays[-1] + 1, self.line_length)

    @property
    def l1(self) -> float:
        return sum(abs(a) for a in self.amps) / 2.0**self.shift

    @property
    def max_error(self) -> float:
        return max(abs(q / 2.0**self.shift - a) for q, a in zip(self.amps, self.ideal))


def _section_fits(ints, t: FixedTarget, shift: int, feedback: bool) -> bool:
    if max(abs(c) for c in ints) > t.max_word:
        return False
    extra = ((1 << shift) - 1) if feedback else (1 << (shift - 1))
    return sum(abs(c) for c in ints) * (1 << (t.word_bits - 1)) + extra <= t.max_acc


def post_shift_needed(values, t: FixedTarget, feedback: bool) -> int | None:
    """Smallest post-shift (0 .. word_bits - 2) whose rounded coefficients fit (None if none)."""
    for p in range(0, t.word_bits - 1):
        shift = t.word_bits - 1 - p
        if _section_fits([to_fixed(v, shift) for v in values], t, shift, feedback):
            return p
    return None


def quantize_section(s: Section, in_frac: int, out_frac: int, t: FixedTarget, *, feedback: bool,
                     max_post_shift: int, where: str) -> FixedSection:
    """Quantize one section between two node formats (see :class:`FixedSection`).

    Raises
    ------
    BuildError
        When no post-shift up to ``max_post_shift`` holds the coefficients (one line naming
        ``fixed_point.max_post_shift`` and the numbers).
    """
    g = 2.0 ** (out_frac - in_frac)
    ideal = Section(s.b0 * g, s.b1 * g, s.b2 * g, s.a1, s.a2)
    values = ideal.as_tuple()
    p = post_shift_needed(values, t, feedback)
    if p is None or p > max_post_shift:
        biggest = max(abs(v) for v in values)
        need = "no post-shift below the word width" if p is None else f"a post-shift of {p}"
        raise BuildError(f"fixed_point.max_post_shift: got {max_post_shift}, expected a limit the {t.name} {where} "
                         f"fits: it needs {need} (largest |coefficient| {biggest:.6g}, sum of |coefficients| "
                         f"{sum(abs(v) for v in values):.6g}, the b's scaled by 2^{out_frac - in_frac} for the node "
                         f"formats)")
    shift = t.word_bits - 1 - p
    b0, b1, b2, a1, a2 = (to_fixed(v, shift) for v in values)
    ints = (b0, b1, b2, a1, a2)
    bias = 0 if feedback else 1 << (shift - 1)
    b = sum(ints[:3])
    a = sum(ints[3:])
    den = (1 << shift) - a
    if den <= 0:
        raise BuildError(f"{where.split()[0]}: got a {t.name} {where} with 1 - a1 - a2 = {den} / 2^{shift} after "
                         f"quantization, expected a section that stays stable when quantized (> 0): its poles are "
                         f"too close to z = 1 for {t.word_bits}-bit coefficients")
    steady = choose_scale(Fraction(b, den), t, max_input=-t.min_word, where=f"{where} steady-state gain",
                          field=where.split()[0])
    return FixedSection(ints, shift, p, bias, feedback, ideal, in_frac, out_frac, steady)


def choose_scale(value, t: FixedTarget, *, max_input: int, where: str, max_shift: int | None = None,
                 field: str = "fixed_point", field_value=None) -> Scale:
    """The most precise :class:`Scale` for ``value`` whose products cannot overflow.

    ``|k| <= 2^(W-1) - 1`` and ``max_input * |k| + 2^(shift-1) <= 2^(A-1) - 1``; the shift is the
    largest that satisfies both (at most ``max_shift``, default A - 2), or the smallest that
    represents ``value`` exactly. ``field`` (and its value ``field_value``, by default the
    constant) names the design-file field in the error when no scale fits.
    """
    assert t.acc_bits is not None, "a fixed-point target"   # float targets are never quantized
    top = t.acc_bits - 2 if max_shift is None else max_shift
    best = None
    for shift in range(0, top + 1):
        k = to_fixed(value, shift)
        bias = (1 << (shift - 1)) if shift else 0
        if abs(k) > t.max_word or max_input * abs(k) + bias > t.max_acc:
            break
        best = Scale(k, shift, float(value))
        if Fraction(k, 1 << shift) == Fraction(value):
            break                      # exact: no larger shift is more precise
    if best is None:
        got = f"{float(value):.6g}" if field_value is None else repr(field_value)
        raise BuildError(f"{field}: got {got}, expected a value at which the {t.name} {where} "
                         f"({float(value):.6g}) fits a {t.word_bits}-bit constant multiplying inputs up to {max_input}")
    return best


def quantize_stage(delays, amplitudes, t: FixedTarget, where: str, *, line_length: int = 0) -> ShaperStageQ:
    """Shaper taps summing to exactly one, in the most precise format whose tap sum cannot overflow
    (``line_length``: see :class:`ShaperStageQ`)."""
    from codegen.shaper.quantize import quantize_amplitudes

    for k in range(0, t.word_bits - 1):
        shift = t.word_bits - 1 - k
        try:
            amps = quantize_amplitudes(amplitudes, shift, max_int=t.max_word)
        except ValueError:
            continue
        if min(amps) < t.min_word:
            continue
        if sum(abs(a) for a in amps) * (1 << (t.word_bits - 1)) + (1 << (shift - 1)) <= t.max_acc:
            return ShaperStageQ(tuple(int(d) for d in delays), tuple(amps), shift, tuple(float(a) for a in amplitudes),
                                int(line_length))
    raise BuildError(f"shaper.type: got a {where} with amplitudes {[float(a) for a in amplitudes]!r}, expected "
                     f"amplitudes that fit a {t.name} {t.word_bits}-bit tap format")
