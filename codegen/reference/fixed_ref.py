"""The Python reference of the fixed-point targets (q31, q15): exactly the generated C's integers.

This is the specification the generated ``q31`` and ``q15`` C is checked
against, bit for bit. Every value is a Python ``int`` (arbitrary precision:
nothing wraps silently, unlike numpy's int64), and every operation is the
one the C runtime (``templates/runtime/cg_q31.c``, ``cg_q15.c``) performs,
in the same order, on the integers of :class:`~codegen.tables.fixed.FixedTables`.
``>>`` on a Python int is floor division by a power of two, which is what the
C helpers ``cg_asr32`` / ``cg_asr64`` compute for negative values too.

Per control step (:meth:`FixedReference.step_code`), W the word width:

1. reference (reference format): the reject code (the word's minimum) is
   replaced by the last valid reference (REFERENCE_REJECTED); any other value
   is clamped to ``[ref_lo, ref_hi]`` (REFERENCE_CLAMPED);
2. sensor, then clamped to ``[x_lo, x_hi]`` (POSITION_CLAMPED): an encoder's
   counter unwrapped exactly as the float targets do (saturating int32 / int64
   count), clamped to ``+-count_limit``, ``x = x0 + floor((count * k + 2^(s-1)) / 2^s)``;
   a speed encoder's change per period the same way with ``x0 = 0``; an ADC's
   code limited to its top, ``x = floor((code * k + adc_offset) / 2^s)``;
3. shaper: every ``decimation``-th step the reference enters each stage's
   delay line and ``floor((2^(s-1) + sum amp * sample) / 2^s)`` (taps in
   increasing delay, saturated to W bits) is the stage's output; held in
   between; drives the loop while enabled (SHAPER_ON);
4. prefilter: DF1 sections, ``acc = bias + r + b0 x + b1 x1 + b2 x2 + a1 y1 + a2 y2``,
   ``q = floor(acc / 2^s)``, ``r = acc - q 2^s`` with error feedback (else 0),
   ``y = saturate_W(q)``; states shift ``x2 = x1, x1 = x, y2 = y1, y1 = y``;
5. error ``e = saturate_W(floor((y_F 2^a - x 2^b + 2^(s-1)) / 2^s))``; the
   controller: the same sections on e; with an integrator under an anti-windup,
   those are the sections before it, then :class:`_Integrator` (``u = saturate_W(w + v)``,
   the clamp, the state update, in ``cg_integrator_step``'s order);
6. command: clamped to ``[force_lo, force_hi]`` (FORCE_SATURATED); output code
   ``zero_code + floor((u k + 2^(s-1)) / 2^s)`` limited to ``[0, max_code]``; a
   sign-bit PWM scales ``|u|`` (zero code 0) and sets ``direction`` for ``u < 0``.

Any saturation of a node to its word (which the range analysis proves cannot
happen for inputs in range) sets NODE_SATURATED.
"""

from __future__ import annotations

from codegen.fixed.interface import command_units, reference_code
from codegen.reference.float_ref import count_events, event_table
from codegen.tables.fixed import FIXED_EVENT_COUNTERS, FIXED_STATUS_BITS, FixedTables

__all__ = ["FixedReference"]

_SAT = FIXED_STATUS_BITS["FORCE_SATURATED"]
_REJ = FIXED_STATUS_BITS["REFERENCE_REJECTED"]
_RCL = FIXED_STATUS_BITS["REFERENCE_CLAMPED"]
_PCL = FIXED_STATUS_BITS["POSITION_CLAMPED"]
_SON = FIXED_STATUS_BITS["SHAPER_ON"]
_STR = FIXED_STATUS_BITS["SHAPER_TRANSIENT"]
_EVENTS = event_table(FIXED_EVENT_COUNTERS, FIXED_STATUS_BITS)
_NSAT = FIXED_STATUS_BITS["NODE_SATURATED"]


class _Cascade:
    """DF1 section cascade in integers; state per section [x1, x2, y1, y2, residue]."""

    def __init__(self, sections, owner):
        self.secs = [(*s.coeffs, s.shift, s.bias, s.feedback, s.steady) for s in sections]
        self.z = [[0, 0, 0, 0, 0] for _ in sections]
        self.owner = owner

    def zero(self) -> None:
        for z in self.z:
            z[:] = [0, 0, 0, 0, 0]

    def preload(self, v: int) -> int:
        """Steady state for the constant input v: x-states v, y-states the section's steady output."""
        sat = self.owner.sat
        for (_, _, _, _, _, _, _, _, steady), z in zip(self.secs, self.z):
            y = sat(steady.apply(v))
            z[:] = [v, v, y, y, 0]
            v = y
        return v

    def step(self, x: int) -> int:
        sat = self.owner.sat
        for (b0, b1, b2, a1, a2, shift, bias, feedback, _), z in zip(self.secs, self.z):
            acc = bias + z[4] + b0 * x + b1 * z[0] + b2 * z[1] + a1 * z[2] + a2 * z[3]
            q = acc >> shift
            z[4] = acc - (q << shift) if feedback else 0
            y = sat(q)
            z[1] = z[0]
            z[0] = x
            z[3] = z[2]
            z[2] = y
            x = y
        return x


class _Integrator:
    """The integrator that ends G with its anti-windup, on integers of the force format."""

    def __init__(self, it, owner):
        self.it = it
        self.owner = owner
        self.w = 0

    def step(self, v: int) -> int:
        it, o = self.it, self.owner
        u = o.sat(self.w + v)
        us = o._clamp(u, it.u_lo, it.u_hi, _SAT)
        if it.mode == "clamp":
            nxt = self.w if ((us < u and v > 0) or (us > u and v < 0)) else u
            self.w = it.w_lo if nxt < it.w_lo else it.w_hi if nxt > it.w_hi else nxt
        else:
            self.w = o.sat(u + it.kb.apply(us - u))
        return us


class _Stage:
    def __init__(self, st, owner):
        self.set_taps(st)
        self.length = st.length
        self.buf = [0] * self.length
        self.head = 0
        self.owner = owner

    def set_taps(self, st) -> None:
        """Use the taps and shift of ``st`` (same line length); the line keeps its samples."""
        self.delays = list(st.delays)
        self.amps = list(st.amps)
        self.shift = st.shift
        self.bias = 1 << (st.shift - 1)

    def fill(self, v: int) -> None:
        self.buf = [v] * self.length
        self.head = 0

    def step(self, x: int) -> int:
        L = self.length
        head = self.head + 1
        if head == L:
            head = 0
        self.head = head
        buf = self.buf
        buf[head] = x
        acc = self.bias
        for d, a in zip(self.delays, self.amps):
            i = head - d
            if i < 0:
                i += L
            acc += a * buf[i]
        return self.owner.sat(acc >> self.shift)


class FixedReference:
    """The q31 or q15 controller block, usable as a simulator ``Controller``.

    ``step(reference, raw)`` converts the reference (measured units) with
    :func:`codegen.fixed.interface.reference_code` and runs :meth:`step_code`.

    Attributes
    ----------
    force : int
        Command of the last step after the limit (command format).
    command : float
        The same in plant-input units (exact).
    direction : int
        Sign-bit PWM direction of the last step (1: u < 0), else 0.
    status : int
        Status bits of the last step (:data:`codegen.tables.fixed.FIXED_STATUS_BITS`).
    shaper_enabled : bool
    """

    def __init__(self, tables: FixedTables):
        self.tables = tables
        t = tables.target
        self.target = t.name
        self._lo, self._hi = t.min_word, t.max_word
        bits = tables.base.counter_bits
        self._kind = tables.base.sensor_kind
        self._sign_bit = tables.base.sign_bit
        self._mask = (1 << bits) - 1
        self._half = 1 << (bits - 1)
        acc_bits = 32 if bits == 16 else 64
        self._pos_max = (1 << (acc_bits - 1)) - 1
        self._pos_min = -(1 << (acc_bits - 1))
        self.prefilter = _Cascade(tables.prefilter, self)
        self.controller = _Cascade(tables.controller, self)
        self.integrator = _Integrator(tables.integrator, self) if tables.integrator is not None else None
        sh = tables.shaper
        self.stages = [_Stage(s, self) for s in sh.stages] if sh is not None else []
        self._points = sh.points if sh is not None else ()
        base_schedule = tables.base.shaper.schedule if tables.base.shaper is not None else None
        self._initial = base_schedule.initial if base_schedule is not None else 0
        self._decimation = sh.decimation if sh is not None else 1
        self._span = sh.span_samples if sh is not None else 0
        self.init()

    # ----------------------------------------------------------------- helpers
    def sat(self, v: int) -> int:
        """Saturate to the word; sets NODE_SATURATED when it clips."""
        if v > self._hi:
            self.status |= _NSAT
            return self._hi
        if v < self._lo:
            self.status |= _NSAT
            return self._lo
        return v

    def _clamp(self, v: int, lo: int, hi: int, bit: int) -> int:
        if v < lo:
            self.status |= bit
            return lo
        if v > hi:
            self.status |= bit
            return hi
        return v

    @property
    def command(self) -> float:
        return command_units(self.tables, self.force)

    # --------------------------------------------------------------- lifecycle
    def init(self) -> None:
        """Zero every state (as ``<prefix>_init``); the shaper is enabled if there is one."""
        self.last_count = 0
        self.position_counts = 0
        self.x0 = 0
        self.last_reference = 0
        self.shaped = 0
        self.tick = 0
        self.force = 0
        self.direction = 0
        self.status = 0
        self.shaper_enabled = bool(self.stages)
        self.shaper_settle = 0
        self.shaper_point = 0
        if self._points:
            self.set_shaper_point(self._initial)
        self.events = dict.fromkeys(FIXED_EVENT_COUNTERS.values(), 0)
        self.prefilter.zero()
        self.controller.zero()
        if self.integrator is not None:
            self.integrator.w = 0
        for st in self.stages:
            st.fill(0)

    def reset(self, reference, raw: int) -> None:
        """``reset_code`` with the reference converted from measured units."""
        self.reset_code(reference_code(self.tables, reference), raw)

    def reset_code(self, reference: int, raw: int) -> None:
        """Start at rest at ``reference`` (reference format) with the sensor reading ``raw``."""
        t = self.tables
        r = 0 if reference == t.reject else int(reference)
        r = self._clamp(r, t.ref_lo, t.ref_hi, _RCL)
        self.last_reference = r
        self.last_count = int(raw) & self._mask if self._kind != "adc" else 0
        self.position_counts = 0
        self.x0 = self.sat(t.reset_scale.apply(r))
        self.shaped = r
        self.tick = 0
        self.shaper_settle = 0
        for st in self.stages:
            st.fill(r)
        yf = self.prefilter.preload(r)
        self.controller.preload(self.error(yf, self.x0))
        if self.integrator is not None:
            self.integrator.w = 0
        self.force = 0
        self.direction = 0
        self.status = 0

    def set_shaper(self, enabled: bool) -> None:
        """Select the shaped (True) or the raw (False) reference; the shaper keeps running either way."""
        self.shaper_enabled = bool(enabled) and bool(self.stages)

    def set_shaper_point(self, point: int) -> bool:
        """A scheduled shaper: use the taps of grid point ``point`` from the next shaper sample on (the
        delay lines keep their samples). Returns False, changing nothing, for a point outside the grid
        or a shaper that is not scheduled (as ``<prefix>_set_shaper_point``)."""
        if not self._points or not 0 <= int(point) < len(self._points):
            return False
        self.shaper_point = int(point)
        for st, table in zip(self.stages, self._points[self.shaper_point]):
            st.set_taps(table)
        return True

    # ------------------------------------------------------------------ blocks
    def _delta(self, count: int) -> int:
        count = int(count) & self._mask
        delta = ((count - self.last_count + self._half) & self._mask) - self._half
        self.last_count = count
        return delta

    def sensor_update(self, raw: int) -> int:
        """Read the sensor (encoder count or ADC code) and return the measured value (position format)."""
        t = self.tables
        if self._kind == "adc":
            code = int(raw)
            code = t.count_limit if code > t.count_limit else code
            x = (code * t.count_scale.k + t.adc_offset) >> t.count_scale.shift
            return self._clamp(x, t.x_lo, t.x_hi, _PCL)
        if self._kind == "encoder_speed":
            pos, x0 = self._delta(raw), 0
        else:
            pos = self.position_counts + self._delta(raw)
            if pos > self._pos_max:
                pos = self._pos_max
            elif pos < self._pos_min:
                pos = self._pos_min
            self.position_counts = pos
            x0 = self.x0
        c = max(-t.count_limit, min(t.count_limit, pos))
        x = x0 + t.count_scale.apply(c)
        return self._clamp(x, t.x_lo, t.x_hi, _PCL)

    def shaper_step(self, r: int) -> int:
        """Advance the shaper by one control step; returns its (held) output (reference format)."""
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

    def prefilter_step(self, r: int) -> int:
        return self.prefilter.step(r)

    def error(self, yf: int, x: int) -> int:
        """``e = y_F - x`` in the error format (rounded half up, saturated)."""
        e = self.tables.error
        return self.sat(((yf << e.yf_lsl) - (x << e.x_lsl) + e.bias) >> e.shift)

    def controller_step(self, e: int) -> int:
        """G on the error (error format -> force format); ends with the integrator's anti-windup when G has one."""
        v = self.controller.step(e)
        return self.integrator.step(v) if self.integrator is not None else v

    # -------------------------------------------------------------------- step
    def step_code(self, reference: int, raw: int) -> int:
        """One control period on integers; returns the output code, updates ``force``, ``direction``, ``status``."""
        t = self.tables
        self.status = 0
        if reference == t.reject:
            r = self.last_reference
            self.status |= _REJ
        else:
            r = self._clamp(int(reference), t.ref_lo, t.ref_hi, _RCL)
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
        u = self.controller_step(self.error(yf, x))
        u = self._clamp(u, t.force_lo, t.force_hi, _SAT)
        self.force = u
        count_events(self, _EVENTS)
        if self._sign_bit:
            self.direction = 1 if u < 0 else 0
            u = -u if u < 0 else u
        v = t.zero_code + t.dac.apply(u)
        if v < 0:
            return 0
        return t.max_code if v > t.max_code else v

    def step(self, reference, raw: int) -> int:
        """One control period with the reference in measured units (the simulator's ``Controller`` shape)."""
        return self.step_code(reference_code(self.tables, reference), raw)
