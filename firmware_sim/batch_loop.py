"""The batched closed loop in one C call per chunk of plants (``batch_loop.c``).

:func:`firmware_sim.batch.simulate_batch` runs its loop here when the controller is the float64
reference of the design's tables (what studies and the report's Monte Carlo run): the sensor,
the per-plant controller, the actuator, the plant and the metrics of every period are C, over
blocks of :data:`LANES` plants laid out lane by lane so the plant's arithmetic is vectorized
across plants. The stages every plant shares (reference check, shaper, prefilter) run once in
Python (:meth:`FloatBatchReference.shared_step`) and are kept per process for the next chunk of
the same run (keyed by the controller tables' content, the reference and the shaper schedule). The
result is the Python loop's (``loop="python"``), bit for bit (tested on every shipped design).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np

from codegen.reference.float_batch import FloatBatchReference
from firmware_sim.sensors import Actuator, Encoder

__all__ = ["LANES", "run_loop", "supports"]

LANES = 8
"""Plants per block (``batch_loop.c``): one AVX-512 vector of doubles, two AVX2 ones."""

_SHARED: OrderedDict = OrderedDict()     # (design, reference, schedule) -> prefiltered reference, per process
_SHARED_KEEP = 8


def supports(sensor, actuator, controller) -> bool:
    """Whether the C loop models this sensor, actuator and controller (a position encoder, a DAC or unsigned
    PWM code, the float64 batch reference)."""
    return (type(sensor) is Encoder and type(actuator) is Actuator and not actuator.spec.sign_bit
            and type(controller) is FloatBatchReference)


def _shared_sequence(ctrl: FloatBatchReference, key: tuple, refs, schedule: dict) -> np.ndarray:
    """The prefiltered reference of every period (the shared stages of :meth:`FloatBatchReference.step`),
    advancing ``ctrl``'s shared state exactly as the Python loop would; kept per process under ``key``."""
    held = _SHARED.get(key)
    if held is not None:
        _SHARED.move_to_end(key)
        return held
    yf = np.empty(len(refs))
    for k, r in enumerate(refs):
        if k in schedule:
            ctrl.set_shaper(schedule[k])
        yf[k] = ctrl.shared_step(r)
    _SHARED[key] = yf
    while len(_SHARED) > _SHARED_KEEP:
        _SHARED.popitem(last=False)
    return yf


def _lanes(a: np.ndarray, blocks: int) -> np.ndarray:
    """(n_padded, k) -> (blocks, k, LANES), contiguous: element i of plant l of a block at [i, l]."""
    return np.ascontiguousarray(a.reshape(blocks, LANES, -1).transpose(0, 2, 1))


def _unlanes(a: np.ndarray, n: int) -> np.ndarray:
    """(blocks, k, LANES) -> (n, k)."""
    return a.transpose(0, 2, 1).reshape(-1, a.shape[1])[:n]


def _pad(a: np.ndarray, n_pad: int) -> np.ndarray:
    """Rows up to ``n_pad`` by repeating the last (the padding plants' results are dropped)."""
    if len(a) == n_pad:
        return a
    return np.concatenate([a, np.repeat(a[-1:], n_pad - len(a), axis=0)])


def run_loop(kernel, coef: np.ndarray, state: np.ndarray, *, period_s: float, substeps: int, sensor, actuator,
             ctrl: FloatBatchReference, refs: list, schedule: dict, move_of_step: np.ndarray,
             moves, band: float, held: np.ndarray, vib: int, measured: int):
    """Run the whole scenario for the plants of ``coef`` / ``state`` (rows: plants, in the kernel's layout).

    ``ctrl`` is reset for these plants; ``refs`` the reference of every period, ``schedule`` period ->
    shaper on; ``move_of_step`` each period's move (-1: none), ``held`` each plant's held ratio, ``vib`` and
    ``measured`` the indices of the vibration and measured outputs in the kernel's outputs.

    Returns (last_out, over, max_u, acc_sq): the last period each move was outside its band (-1: never) and
    its largest overshoot (%), per plant x move; the largest |plant input| and the sum of the squared
    vibration acceleration, per plant. ``state`` (rows: plants) and ``ctrl``'s per-plant state (``z``, ``w``,
    ``last_count``, ``position_counts``) are left where the run ends, as the Python loop leaves them.
    """
    ffi, lib = kernel.ffi, kernel.lib
    n = coef.shape[0]
    blocks = -(-n // LANES)
    n_pad = blocks * LANES
    n_moves = len(moves)
    # The shared stages follow from the tables alone (frozen dataclasses of tuples: their repr is all of them),
    # the reference and the shaper schedule; ctrl has just been reset like every chunk's.
    key = (hashlib.sha256(repr(ctrl.tables).encode()).hexdigest(),
           hashlib.sha256(np.asarray(refs, dtype=float).tobytes()).hexdigest(), tuple(sorted(schedule.items())))
    yf = _shared_sequence(ctrl, key, refs, schedule)

    def ptr(ctype: str, a: np.ndarray):
        return ffi.cast(ctype, ffi.from_buffer(a))

    keep: list = []                        # the arrays the C structs point into

    def held_ptr(ctype: str, a) -> object:
        a = np.ascontiguousarray(a)
        keep.append(a)
        return ptr(ctype, a)

    sn = ffi.new("struct loop_sensor *")
    sn.start, sn.counts_per_unit, sn.mask = sensor.start_count, sensor.spec.counts_per_unit, sensor.mask
    sn.index = int(measured)
    t = ctrl.tables
    sections = len(ctrl._coef)
    ct = ffi.new("struct loop_controller *")
    ct.mask, ct.half, ct.pos_min, ct.pos_max = ctrl._mask, ctrl._half, ctrl._pos_min, ctrl._pos_max
    ct.x0, ct.units_per_count = ctrl.x0, t.units_per_count
    ct.lo, ct.hi = t.measured_range
    ct.sections = sections
    ct.coef = held_ptr("const double *", np.array(ctrl._coef, dtype=float).reshape(-1) if sections
                       else np.zeros(1))
    ct.form = held_ptr("const int32_t *", np.array([tuple(f) for f in ctrl._form], dtype=np.int32).reshape(-1)
                       if sections else np.zeros(1, dtype=np.int32))
    aw = ctrl._aw
    ct.aw_mode = 0 if aw is None else aw.code           # the C runtime's CG_AW_* numbering
    ct.aw_limit = 0.0 if aw is None or aw.mode != "clamp" else aw.state_limit
    ct.aw_gain = 0.0 if aw is None or aw.mode == "clamp" else aw.gain
    ct.limit, ct.codes_per_unit, ct.code_offset = t.command_limit, t.codes_per_unit, t.zero_code + 0.5
    ct.max_code = t.max_code
    ac = ffi.new("struct loop_actuator *")
    spec = actuator.spec
    ac.max_code, ac.zero_code, ac.units_per_code = spec.max_code, spec.zero_code, spec.units_per_code
    mv = ffi.new("struct loop_moves *")
    mv.count = n_moves
    mv.move_of_step = held_ptr("const int32_t *", move_of_step.astype(np.int32))
    mv.size = held_ptr("const double *", np.array([m.size_m for m in moves] or [0.0], dtype=float))
    mv.after = held_ptr("const double *", np.array([m.after_m for m in moves] or [0.0], dtype=float))
    mv.band = band

    lane_state = _lanes(_pad(np.asarray(state, dtype=float), n_pad), blocks)
    lane_coef = _lanes(_pad(np.asarray(coef, dtype=float), n_pad), blocks)
    z = _pad(ctrl.z.reshape(2 * sections, n).T, n_pad)          # plants x (section, z1 | z2)
    lane_z = _lanes(z, blocks) if sections else np.zeros((blocks, 1, LANES))
    w = np.ascontiguousarray(_pad(ctrl.w.astype(float), n_pad))
    last_count = np.ascontiguousarray(_pad(ctrl.last_count.astype(np.int64), n_pad))
    position = np.ascontiguousarray(_pad(ctrl.position_counts.astype(np.int64), n_pad))
    lane_held = np.ascontiguousarray(_pad(np.asarray(held, dtype=float), n_pad))
    u_held = np.zeros(n_pad)
    last_out = np.full((blocks, max(n_moves, 1), LANES), -1, dtype=np.int64)
    over = np.zeros((blocks, max(n_moves, 1), LANES))
    max_u = np.zeros(n_pad)
    acc_sq = np.zeros(n_pad)
    lib.plant_batch_loop(blocks, len(refs), int(substeps), float(period_s), sn, ct, ac, mv,
                         ptr("const double *", yf), ptr("const double *", lane_held), int(vib),
                         ptr("double *", lane_state), ptr("const double *", lane_coef), ptr("double *", u_held),
                         ptr("double *", lane_z), ptr("double *", w), ptr("int64_t *", last_count),
                         ptr("int64_t *", position), ptr("int64_t *", last_out), ptr("double *", over),
                         ptr("double *", max_u), ptr("double *", acc_sq))
    state[...] = _unlanes(lane_state, n)
    if sections:
        ctrl.z[...] = _unlanes(lane_z, n).T.reshape(sections, 2, n)
    ctrl.w = w[:n].copy()
    ctrl.last_count = last_count[:n].copy()
    ctrl.position_counts = position[:n].copy()
    return (_unlanes(last_out, n)[:, :n_moves], _unlanes(over, n)[:, :n_moves], max_u[:n], acc_sq[:n])
