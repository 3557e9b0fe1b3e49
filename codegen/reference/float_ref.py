"""The Python reference of the float targets: exactly the generated C's arithmetic.

This is the specification the generated ``float32`` and ``float64`` C is
checked against, bit for bit. Every operation below has a counterpart in the
C runtime (``templates/runtime/``) in the same order; constants are the same
values the C literals hold (rounded once from the float64 tables). For
float32 every value is a ``numpy.float32`` scalar, so each ``*`` and ``+``
rounds to single precision exactly as the C does with ``-ffp-contract=off``;
for float64 they are Python floats (IEEE binary64, round to nearest).

Per control step (:meth:`FloatReference.step`):

1. reference (measured units): a non-finite value is rejected (the last valid
   one is reused), then clamped to ``reference_range``;
2. sensor (:meth:`FloatReference.sensor_update`), then clamped to ``measured_range``:
   encoder: the counter's change since the last step, taken modulo 2^bits and
   sign-extended, is added to a saturating position accumulator (int32 for a
   16-bit counter, int64 for a 32-bit one); ``x = x0 + (T)counts * units_per_count``;
   encoder_speed: ``x = (T)change * units_per_count`` (units per count / T, rounded once);
   adc: ``x = (T)min(code, max) * units_per_count + units_at_code0``;
3. shaper: on every ``decimation``-th step the reference enters the delay line
   and the tap sum is formed (taps in increasing delay, accumulated left to
   right); the output is held in between; it drives the loop when enabled;
   an input that differs from the previous one starts ``span_samples`` shaper
   samples of SHAPER_TRANSIENT;
4. prefilter: DF2T sections, CMSIS order (``y = b0 x + z1; z1 = b1 x + z2 + a1 y;
   z2 = b2 x + a2 y``), each term whose coefficient is zero left out (:func:`section_form`:
   a first-order section has no ``z2``);
5. error ``e = y_F - x``; controller: the same sections on e; a G with an integrator
   under an anti-windup runs the sections before the integrator, then
   :class:`_Integrator` (``u = w + v``, clip, the state update of
   :class:`codegen.tables.AntiWindup`, in that order), which returns the clipped command;
6. command (plant-input units): clipped to +-command_limit; output code
   ``(uint32)(u * codes_per_unit + (zero_code + 0.5))``, 0 if that sum is not
   positive, then limited to max_code; a sign-bit PWM takes ``|u|`` (zero code 0)
   and sets ``direction`` to 1 for ``u < 0``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from codegen.numeric import NUMERIC_TARGETS
from codegen.tables import EVENT_COUNTERS, STATUS_BITS, ControllerTables

__all__ = ["FloatReference", "TYPES", "SCALARS", "SectionForm", "section_form"]

# The Python scalar whose arithmetic rounds like the C's, per IEEE 754 format: np.float32 for
# binary32, Python's float for binary64.
SCALARS: dict[str, type] = {"binary32": np.float32, "binary64": float}
# ... and per float target of the registry.
TYPES: dict[str, type] = {t.name: SCALARS[t.ieee] for t in NUMERIC_TARGETS.values() if t.ieee is not None}

_SAT = STATUS_BITS["FORCE_SATURATED"]
_REJ = STATUS_BITS["REFERENCE_REJECTED"]
_RCL = STATUS_BITS["REFERENCE_CLAMPED"]
_PCL = STATUS_BITS["POSITION_CLAMPED"]
_SON = STATUS_BITS["SHAPER_ON"]
_STR = STATUS_BITS["SHAPER_TRANSIENT"]


def event_table(counters: dict[str, str], bits: dict[str, int]) -> tuple[int, tuple[tuple[int, str], ...]]:
    """(mask of the counted bits, ((bit, member), ...)) for :func:`count_events`."""
    pairs = tuple((bits[b], name) for b, name in counters.items())
    return sum(bit for bit, _ in pairs), pairs


def count_events(owner, table: tuple[int, tuple[tuple[int, str], ...]]) -> None:
    """Add one to ``owner.events[name]`` for every event bit set in ``owner.status`` (the step's
    ``events_*`` members); like the C, one test of the mask when no event happened."""
    mask, pairs = table
    status = owner.status
    if status & mask:
        for bit, name in pairs:
            if status & bit:
                owner.events[name] = (owner.events[name] + 1) & 0xFFFFFFFF


_EVENTS = event_table(EVENT_COUNTERS, STATUS_BITS)


class SectionForm(NamedTuple):
    """Which terms of a DF2T section the generated C evaluates (the others have a zero coefficient).

    The generator folds a coefficient that is exactly zero in the target type out of the
    code, as a hand-writer would; this reference skips the same terms, so both agree bit
    for bit (for a finite ``x``, skipping ``0 * x`` can change the sign of a zero, never another value;
    the step's inputs are clamped, so they are finite).
    ``second``: the section has a second state (``b2``, ``a2`` or its steady ``z2`` is nonzero).
    """

    b0: bool
    b1: bool
    b2: bool
    a1: bool
    a2: bool
    second: bool


def section_form(coef, steady_z2) -> SectionForm:
    """The :class:`SectionForm` of one section, from its coefficients and steady ``z2`` in the target type."""
    b0, b1, b2, a1, a2 = (bool(c != 0) for c in coef)
    return SectionForm(b0, b1, b2, a1, a2, bool(b2 or a2 or steady_z2 != 0))


def _sum(terms, zero):
    """Left-to-right sum of the present terms (C's ``t0 + t1 + ...``), ``zero`` when there are none."""
    acc = None
    for t in terms:
        acc = t if acc is None else acc + t
    return zero if acc is None else acc


def _full_section(c, f, z, zero, x):
    b0, b1, b2, a1, a2 = c
    y = b0 * x + z[0]
    z[0] = b1 * x + z[1] + a1 * y
    z[1] = b2 * x + a2 * y
    return y


def _first_order_section(c, f, z, zero, x):
    b0, b1, _, a1, _ = c
    y = b0 * x + z[0]
    z[0] = b1 * x + a1 * y
    return y


def _generic_section(c, f, z, zero, x):
    b0, b1, b2, a1, a2 = c
    y = b0 * x + z[0] if f.b0 else z[0]
    z0 = (b1 * x if f.b1 else None, z[1] if f.second else None, a1 * y if f.a1 else None)
    z[0] = _sum((t for t in z0 if t is not None), zero)
    if f.second:
        z[1] = _sum((t for t in (b2 * x if f.b2 else None, a2 * y if f.a2 else None) if t is not None), zero)
    return y


# The two forms nearly every section has, as straight code (the others take the generic term lists).
_SECTION_STEPS = {SectionForm(True, True, True, True, True, True): _full_section,
                  SectionForm(True, True, False, True, False, False): _first_order_section}


class _Cascade:
    """DF2T section cascade in the target type (one per filter), zero-coefficient terms skipped."""

    def __init__(self, sections, steady, dc, T):
        self.coef = [tuple(T(c) for c in s.as_tuple()) for s in sections]
        self.steady = [(T(z1), T(z2)) for z1, z2 in steady]
        self.form = [section_form(c, k[1]) for c, k in zip(self.coef, self.steady)]
        self.dc = T(dc)
        self.zero = T(0.0)
        self.z = [[self.zero, self.zero] for _ in sections]
        # (step function, coefficients, form, state) per section; the state lists are updated in place
        # (reset and init assign their items). Module-level functions: the reference stays picklable.
        self._steps = [(_SECTION_STEPS.get(f, _generic_section), c, f, z)
                       for c, f, z in zip(self.coef, self.form, self.z)]

    def reset(self, value) -> None:
        for z, (k1, k2) in zip(self.z, self.steady):
            z[0] = k1 * value
            z[1] = k2 * value

    def step(self, x):
        zero = self.zero
        for section, c, f, z in self._steps:
            x = section(c, f, z, zero, x)
        return x


class _Integrator:
    """The integrator that ends G, with its anti-windup (``cg_integrator_step``, same order)."""

    def __init__(self, aw, T):
        self.clamp = aw.mode == "clamp"
        self.lo, self.hi = T(-aw.limit), T(aw.limit)
        self.w_lo, self.w_hi = T(-aw.state_limit), T(aw.state_limit)
        self.kb = T(aw.gain)
        self.zero = T(0.0)
        self.w = self.zero

    def step(self, v, owner):
        u = self.w + v
        us = u
        if u < self.lo:
            us = self.lo
            owner.status |= _SAT
        elif u > self.hi:
            us = self.hi
            owner.status |= _SAT
        if self.clamp:
            nxt = self.w if ((us < u and v > 0) or (us > u and v < 0)) else u
            if nxt < self.w_lo:
                nxt = self.w_lo
            elif nxt > self.w_hi:
                nxt = self.w_hi
            self.w = nxt
        else:
            self.w = u + self.kb * (us - u)
        return us


class _ShaperStage:
    """One stage: a delay line and its taps. ``delta`` (a scheduled shaper's form): the taps weigh each
    sample's difference from the newest one, ``y = x + sum a_k (line[head - d_k] - x)``, so that a line
    at rest gives exactly its value whatever the taps (the tables switch without a jump)."""

    def __init__(self, stage, T, *, delta: bool = False):
        self.T = T
        self.delta = delta
        self.length = stage.length
        self.set_taps(stage)
        self.buf = [T(0.0)] * self.length
        self.head = 0

    def set_taps(self, stage) -> None:
        """Use the taps of ``stage`` (same line length); the line keeps its samples."""
        self.delays = list(stage.delays)
        self.amps = [self.T(a) for a in stage.amplitudes]
        # (delay, amplitude) of the taps after the first, for the accumulation loop.
        self._d0, self._a0 = self.delays[0], self.amps[0]
        self._rest = list(zip(self.delays[1:], self.amps[1:]))

    def reset(self, value) -> None:
        self.buf = [value] * self.length
        self.head = 0

    def step(self, x):
        L = self.length
        head = self.head + 1
        if head == L:
            head = 0
        self.head = head
        buf = self.buf
        buf[head] = x
        # Python's negative indices wrap exactly as the C's "+ length" does (head - d > -L).
        if self.delta:
            acc = self._a0 * (buf[head - self._d0] - x)
            for d, a in self._rest:
                acc = acc + a * (buf[head - d] - x)
            return x + acc
        acc = self._a0 * buf[head - self._d0]
        for d, a in self._rest:
            acc = acc + a * buf[head - d]
        return acc


class FloatReference:
    """The float32 or float64 controller block, usable as a simulator ``Controller``.

    Parameters
    ----------
    tables : ControllerTables
    target : {"float32", "float64"}

    Attributes
    ----------
    command : float
        Command of the last step after saturation (plant-input units).
    direction : int
        Sign-bit PWM direction of the last step (1: u < 0), else 0.
    status : int
        Status bits of the last step (:data:`codegen.tables.STATUS_BITS`).
    events : dict
        Steps since ``init`` whose status had each event bit (``events_*`` of
        :data:`codegen.tables.EVENT_COUNTERS`), modulo 2^32.
    shaper_settle : int
        Shaper samples for which the output still moves (SHAPER_TRANSIENT while > 0).
    shaper_enabled : bool
    """

    def __init__(self, tables: ControllerTables, target: str = "float64"):
        T = TYPES[target]
        self.target = target
        self.T = T
        self.tables = tables
        self._kind = tables.sensor_kind
        self._sign_bit = tables.sign_bit
        self._mpc = T(tables.units_per_count)
        self._code0 = T(tables.units_at_code0)
        self._adc_max = tables.adc_max_code
        self._ref_lo, self._ref_hi = T(tables.reference_range[0]), T(tables.reference_range[1])
        self._x_lo, self._x_hi = T(tables.measured_range[0]), T(tables.measured_range[1])
        self._flim = T(tables.command_limit)
        self._nflim = T(-tables.command_limit)
        self._cpn = T(tables.codes_per_unit)
        self._zc_half = T(tables.zero_code + 0.5)
        self._max_code = tables.max_code
        self._bits = tables.counter_bits
        self._mask = (1 << tables.counter_bits) - 1
        self._half = 1 << (tables.counter_bits - 1)
        acc_bits = 32 if tables.counter_bits == 16 else 64
        self._pos_max = (1 << (acc_bits - 1)) - 1
        self._pos_min = -(1 << (acc_bits - 1))
        self.prefilter = _Cascade(tables.prefilter.sections, tables.prefilter_steady, tables.prefilter_dc, T)
        rest = tables.controller_rest
        self.controller = _Cascade(rest, tables.controller_steady[:len(rest)], tables.controller_dc, T)
        self.integrator = _Integrator(tables.anti_windup, T) if tables.anti_windup is not None else None
        sh = tables.shaper
        self._schedule = sh.schedule if sh is not None else None
        delta = self._schedule is not None         # a scheduled shaper's difference form
        self.stages = [_ShaperStage(s, T, delta=delta) for s in sh.stages] if sh is not None else []
        self._decimation = sh.decimation if sh is not None else 1
        self._span = sh.span_samples if sh is not None else 0
        self.init()

    # --------------------------------------------------------------- lifecycle
    def init(self) -> None:
        """Zero every state (as ``<prefix>_init``)."""
        T = self.T
        z = T(0.0)
        self.last_count = 0
        self.position_counts = 0
        self.x0 = z
        self.last_reference = z
        self.shaped = z
        self.tick = 0
        self.command = z
        self.direction = 0
        self.status = 0
        self.shaper_enabled = bool(self.stages)
        self.shaper_settle = 0
        self.shaper_point = 0
        if self._schedule is not None:
            self.set_shaper_point(self._schedule.initial)
        self.events = dict.fromkeys(EVENT_COUNTERS.values(), 0)
        for c in (self.prefilter, self.controller):
            for s in c.z:
                s[0] = z
                s[1] = z
        for st in self.stages:
            st.reset(z)
        if self.integrator is not None:
            self.integrator.w = z

    def reset(self, reference, raw: int) -> None:
        """Start at rest at ``reference`` (measured units) with the sensor reading ``raw``.

        Every delay line is preloaded so that the block holds that value: the
        shaper's buffers hold the reference, the prefilter's and controller's
        states are at their steady state for it.
        """
        T = self.T
        r = T(reference)
        if not math.isfinite(float(r)):
            r = T(0.0)
        r = self._clamp_reference(r)
        self.last_reference = r
        self.last_count = int(raw) & self._mask if self._kind != "adc" else 0
        self.position_counts = 0
        self.x0 = r
        self.shaped = r
        self.tick = 0
        self.shaper_settle = 0
        for st in self.stages:
            st.reset(r)
        self.prefilter.reset(r)
        yf = self.prefilter.dc * r
        e = yf - r
        self.controller.reset(e)
        if self.integrator is not None:
            self.integrator.w = T(0.0)
        self.command = T(0.0)
        self.direction = 0
        self.status = 0

    def set_shaper(self, enabled: bool) -> None:
        """Select the shaped (True) or the raw (False) reference; the shaper keeps running either way."""
        self.shaper_enabled = bool(enabled) and bool(self.stages)

    def set_shaper_point(self, point: int) -> bool:
        """A scheduled shaper: use the taps of grid point ``point`` from the next shaper sample on (the
        delay lines keep their samples). Returns False, changing nothing, for a point outside the grid
        or a shaper that is not scheduled (as ``<prefix>_set_shaper_point``)."""
        sch = self._schedule
        if sch is None or not 0 <= int(point) < len(sch.points):
            return False
        self.shaper_point = int(point)
        for st, table in zip(self.stages, sch.points[self.shaper_point]):
            st.set_taps(table)
        return True

    # ------------------------------------------------------------------ blocks
    def _clamp_reference(self, r):
        if r < self._ref_lo:
            self.status |= _RCL
            return self._ref_lo
        if r > self._ref_hi:
            self.status |= _RCL
            return self._ref_hi
        return r

    def _delta(self, count: int) -> int:
        """The counter's change since the last reading, modulo 2^bits and sign-extended."""
        count = int(count) & self._mask
        delta = ((count - self.last_count + self._half) & self._mask) - self._half
        self.last_count = count
        return delta

    def sensor_update(self, raw: int):
        """Read the sensor (an encoder count or an ADC code) and return the measured value (measured units)."""
        if self._kind == "encoder":
            pos = self.position_counts + self._delta(raw)
            if pos > self._pos_max:
                pos = self._pos_max
            elif pos < self._pos_min:
                pos = self._pos_min
            self.position_counts = pos
            x = self.x0 + self.T(pos) * self._mpc
        elif self._kind == "encoder_speed":
            x = self.T(self._delta(raw)) * self._mpc
        else:
            code = int(raw)
            x = self.T(self._adc_max if code > self._adc_max else code) * self._mpc + self._code0
        if x < self._x_lo:
            self.status |= _PCL
            x = self._x_lo
        elif x > self._x_hi:
            self.status |= _PCL
            x = self._x_hi
        return x

    def shaper_step(self, r):
        """Advance the shaper by one control step; returns its (held) output."""
        if self.tick == 0:
            # SHAPER_TRANSIENT: the output moves for span samples after the input last changed.
            if self.stages and r != self.stages[0].buf[self.stages[0].head]:
                self.shaper_settle = self._span
            elif self.shaper_settle > 0:
                self.shaper_settle -= 1
            v = r
            for st in self.stages:
                v = st.step(v)
            self.shaped = v
            self.tick = self._decimation
        self.tick -= 1
        return self.shaped

    def controller_step(self, e):
        """G on the error e (m): the cascade, then the integrator with its anti-windup when G has one (N)."""
        u = self.controller.step(e)
        return self.integrator.step(u, self) if self.integrator is not None else u

    # -------------------------------------------------------------------- step
    def step(self, reference, raw: int) -> int:
        """One control period; returns the output code and updates ``command``, ``direction``, ``status``."""
        self.status = 0
        r = self.T(reference)
        if not math.isfinite(float(r)):
            r = self.last_reference
            self.status |= _REJ
        else:
            r = self._clamp_reference(r)
        self.last_reference = r
        x = self.sensor_update(raw)
        if self.stages:
            shaped = self.shaper_step(r)
            if self.shaper_enabled:
                r = shaped
                self.status |= _SON
            if self.shaper_settle > 0:
                self.status |= _STR
        yf = self.prefilter.step(r)
        u = self.controller_step(yf - x)
        if u > self._flim:
            u = self._flim
            self.status |= _SAT
        elif u < self._nflim:
            u = self._nflim
            self.status |= _SAT
        self.command = u
        count_events(self, _EVENTS)
        return self.output_code(u)

    def output_code(self, u) -> int:
        """The actuator block: the output code of the saturated command ``u`` (sets ``direction``)."""
        if self._sign_bit:
            self.direction = 1 if u < 0 else 0
            u = -u if u < 0 else u
        v = u * self._cpn + self._zc_half
        if not v > 0:
            return 0
        code = int(v)
        return self._max_code if code > self._max_code else code
