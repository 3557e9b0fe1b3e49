"""The float64 reference for many plants at once (numpy, elementwise).

The reference input is the same for every plant, so the shaper and the
prefilter run once, in the scalar :class:`~codegen.reference.FloatReference`;
the encoder, error, controller, saturation and DAC stages run on arrays with
exactly the scalar arithmetic (IEEE float64 elementwise, same order), so each
column of a batch equals a scalar run bit for bit (tested). Used by the
batched simulator for Monte Carlo and payload sweeps.
"""

from __future__ import annotations

import numpy as np

from codegen.reference.float_ref import FloatReference, section_form
from codegen.tables import STATUS_BITS, ControllerTables

__all__ = ["FloatBatchReference"]

_SAT = STATUS_BITS["FORCE_SATURATED"]
_PCL = STATUS_BITS["POSITION_CLAMPED"]


def _sum(terms, n: int) -> np.ndarray:
    """Left-to-right sum of the present terms, zeros when there are none (as the scalar reference)."""
    acc = None
    for t in terms:
        if t is not None:
            acc = t if acc is None else acc + t
    return np.zeros(n) if acc is None else acc


class FloatBatchReference:
    """float64 controller block for ``n`` plants sharing one reference.

    Attributes
    ----------
    command : ndarray (n,)
        Command of the last step after saturation (plant-input units).
    status : ndarray (n,) int64

    Only a position encoder and a DAC (or centred PWM) are batched: the Monte Carlo and payload
    sweeps are the pendulum's. The step's event counters (``events_*``) are not kept here.
    """

    def __init__(self, tables: ControllerTables, n: int):
        if tables.sensor_kind != "encoder" or tables.sign_bit:
            raise ValueError(f"the batched reference runs an encoder sensor and an unsigned output code, not "
                             f"{tables.sensor_kind!r} with {tables.actuator_kind!r}")
        self.n = int(n)
        self.common = FloatReference(tables, "float64")   # shaper + prefilter, shared by all plants
        self.tables = tables
        self._mask = (1 << tables.counter_bits) - 1
        self._half = 1 << (tables.counter_bits - 1)
        acc_bits = 32 if tables.counter_bits == 16 else 64
        self._pos_max = (1 << (acc_bits - 1)) - 1
        self._pos_min = -(1 << (acc_bits - 1))
        self._coef = [s.as_tuple() for s in tables.controller_rest]
        self._steady = tables.controller_steady[:len(self._coef)]
        self._form = [section_form(c, k[1]) for c, k in zip(self._coef, self._steady)]
        self._aw = tables.anti_windup
        self.w = np.zeros(self.n)          # the integrator state under an anti-windup (N)
        self.z = np.zeros((len(self._coef), 2, self.n))
        self.last_count = np.zeros(self.n, dtype=np.int64)
        self.position_counts = np.zeros(self.n, dtype=np.int64)
        self.x0 = 0.0
        self.command = np.zeros(self.n)
        self.status = np.zeros(self.n, dtype=np.int64)

    def set_shaper(self, enabled: bool) -> None:
        self.common.set_shaper(enabled)

    def reset(self, reference: float, encoder_counts) -> None:
        c = self.common
        c.reset(reference, 0)
        self.x0 = c.x0
        self.last_count = np.asarray(encoder_counts, dtype=np.int64) & self._mask
        self.position_counts = np.zeros(self.n, dtype=np.int64)
        e = c.prefilter.dc * c.x0 - c.x0
        for i, (k1, k2) in enumerate(self._steady):
            self.z[i, 0, :] = k1 * e
            self.z[i, 1, :] = k2 * e
        self.w[:] = 0.0
        self.command[:] = 0.0
        self.status[:] = 0

    def shared_step(self, reference: float) -> float:
        """The stages every plant shares, for one period: reference check, shaper and prefilter; returns
        the prefiltered reference (measured units). :meth:`step` runs it first; the batched C loop
        (:mod:`firmware_sim.batch_loop`) takes its values for a whole run."""
        c = self.common
        c.status = 0
        r = float(reference)
        if r != r or r in (float("inf"), float("-inf")):
            r = c.last_reference
            c.status |= STATUS_BITS["REFERENCE_REJECTED"]
        else:
            r = c._clamp_reference(r)
        c.last_reference = r
        if c.stages:
            shaped = c.shaper_step(r)
            if c.shaper_enabled:
                r = shaped
                c.status |= STATUS_BITS["SHAPER_ON"]
            if c.shaper_settle > 0:
                c.status |= STATUS_BITS["SHAPER_TRANSIENT"]
        return c.prefilter.step(r)

    def step(self, reference: float, encoder_counts: np.ndarray) -> np.ndarray:
        """One control period for every plant; returns the output codes (int64 array)."""
        yf = self.shared_step(reference)
        c = self.common
        t = self.tables
        counts = np.asarray(encoder_counts, dtype=np.int64) & self._mask
        delta = ((counts - self.last_count + self._half) & self._mask) - self._half
        self.last_count = counts
        pos = np.minimum(np.maximum(self.position_counts + delta, self._pos_min), self._pos_max)
        self.position_counts = pos
        x = self.x0 + pos.astype(np.float64) * t.units_per_count
        lo, hi = t.measured_range
        status = np.full(self.n, c.status, dtype=np.int64)
        clamped = (x < lo) | (x > hi)
        status[clamped] |= _PCL
        x = np.minimum(np.maximum(x, lo), hi)

        v = yf - x
        for i, ((b0, b1, b2, a1, a2), f) in enumerate(zip(self._coef, self._form)):
            # The scalar reference's terms (section_form: zero coefficients left out), elementwise.
            z1, z2 = self.z[i, 0], self.z[i, 1]
            y = b0 * v + z1 if f.b0 else z1.copy()
            self.z[i, 0] = _sum((b1 * v if f.b1 else None, z2 if f.second else None, a1 * y if f.a1 else None), self.n)
            if f.second:
                self.z[i, 1] = _sum((b2 * v if f.b2 else None, a2 * y if f.a2 else None), self.n)
            v = y
        lim = t.command_limit
        aw = self._aw
        if aw is not None:                 # cg_integrator_step, elementwise, same order
            w = self.w
            v, dv = w + v, v
        sat = (v > lim) | (v < -lim)
        status[sat] |= _SAT
        u = np.minimum(np.maximum(v, -lim), lim)
        if aw is not None and aw.mode == "clamp":
            hold = ((u < v) & (dv > 0)) | ((u > v) & (dv < 0))
            self.w = np.minimum(np.maximum(np.where(hold, w, v), -aw.state_limit), aw.state_limit)
        elif aw is not None:
            self.w = v + aw.gain * (u - v)
        self.command = u
        self.status = status
        v = u * t.codes_per_unit + (t.zero_code + 0.5)
        codes = np.where(v > 0, v, 0.0).astype(np.int64)
        return np.minimum(codes, t.max_code)
