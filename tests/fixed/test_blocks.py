"""Per-block bit-exactness of the generated q31/q15 C against the Python integer reference.

Each block (encoder unwrap and scaling, shaper, prefilter, error, controller,
the whole step) runs on random, extreme and saturating inputs, in two halves:
after each half the return values, the status bits and the *whole* state of
the C struct must equal the reference's, so state carried from one half into
the next is checked too.
"""

from __future__ import annotations

import numpy as np
import pytest

from codegen.proof.fixed_cmodule import FixedCController
from codegen.tables.fixed import FIXED_STATUS_BITS
from codegen.reference.fixed_ref import FixedReference

from .conftest import FIXED, compile_fixed
from .states import c_state, ref_state

N = 4000
NSAT = FIXED_STATUS_BITS["NODE_SATURATED"]


def _blocks(design, target):
    gen, ft = compile_fixed(design, target)
    ref, c = FixedReference(ft), FixedCController(gen, ft)
    return ref, c, gen, ft


def _run_halves(ref, c, inputs, call_ref, call_c):
    """Feed ``inputs`` in two halves; compare every output and status, and the whole state after each half."""
    outs = []
    for half in (inputs[: len(inputs) // 2], inputs[len(inputs) // 2:]):
        for v in half:
            ref.status = 0
            c.s.status = 0
            a = call_ref(v)
            b = call_c(v)
            assert a == b, f"input {v}: reference {a}, C {b}"
            assert ref.status == c.s.status, f"input {v}: status {ref.status:#x} vs {c.s.status:#x}"
            outs.append(a)
        assert ref_state(ref) == c_state(c)
    return outs


def _word_inputs(rng, t, n):
    """Random words: uniform over the type, plus the extremes and runs of them (saturating)."""
    lo, hi = t.min_word, t.max_word
    v = rng.integers(lo, hi, n, endpoint=True).tolist()
    v[::17] = [hi] * len(v[::17])
    v[5::23] = [lo] * len(v[5::23])
    v[: n // 8] = [hi] * (n // 16) + [lo] * (n // 8 - n // 16)       # a saturating stretch at the start
    return [int(x) for x in v]


@pytest.mark.parametrize("variant_name", [None, "wide", "plain", "cplx"])
@pytest.mark.parametrize("target", FIXED)
def test_cascades_and_error_bit_exact(design, variants, target, variant_name):
    d = design if variant_name is None else variants[variant_name]
    ref, c, gen, ft = _blocks(d, target)
    rng = np.random.default_rng(11)
    t = ft.target
    for block in ("prefilter_step", "controller_step"):
        fn = gen.fn(block)
        _run_halves(ref, c, _word_inputs(rng, t, N), getattr(ref, block), lambda v, fn=fn: fn(c.s, v))
    err = gen.fn("error")
    pairs = list(zip(_word_inputs(rng, t, N), _word_inputs(rng, t, N)[::-1]))
    outs = _run_halves(ref, c, pairs, lambda p: ref.error(*p), lambda p: err(c.s, *p))
    # y_F - x of two full-scale words of opposite sign leaves the error format: it saturates
    assert max(outs) == t.max_word


@pytest.mark.parametrize("target", FIXED)
def test_error_saturation_sets_node_saturated(design, target):
    ref, c, gen, ft = _blocks(design, target)
    t = ft.target
    c.s.status = 0
    assert gen.fn("error")(c.s, t.max_word, t.min_word) == t.max_word
    assert c.s.status == NSAT
    c.s.status = 0
    gen.fn("error")(c.s, ft.ref_hi, ft.x_lo)        # the guaranteed range: no saturation
    assert c.s.status == 0


@pytest.mark.parametrize("variant_name", [None, "wide", "mirrored"])
@pytest.mark.parametrize("target", FIXED)
def test_shaper_bit_exact(design, variants, target, variant_name):
    d = design if variant_name is None else variants[variant_name]
    ref, c, gen, ft = _blocks(d, target)
    rng = np.random.default_rng(5)
    fn = gen.fn("shaper_step")
    inputs = _word_inputs(rng, ft.target, 3 * N)
    _run_halves(ref, c, inputs, ref.shaper_step, lambda v: fn(c.s, v))


@pytest.mark.parametrize("variant_name", [None, "wide"])
@pytest.mark.parametrize("target", FIXED)
def test_encoder_bit_exact(design, variants, target, variant_name):
    """Small moves, wraps in both directions, jumps of up to half the counter, runs far past the travel."""
    d = design if variant_name is None else variants[variant_name]
    ref, c, gen, ft = _blocks(d, target)
    bits = ft.base.counter_bits
    mask = (1 << bits) - 1
    rng = np.random.default_rng(3)
    half = 1 << (bits - 1)
    steps = np.concatenate([rng.integers(-40, 41, N), rng.integers(-half + 1, half, N // 4),
                            np.full(N // 4, half - 1), np.full(N // 2, -(half - 1))])
    counts = ((int(rng.integers(0, mask)) + np.cumsum(steps)) & mask).tolist()
    ref.reset_code(ft.ref_hi // 3, counts[0])
    c.reset_code(ft.ref_hi // 3, counts[0])
    fn = gen.fn("sensor_update")
    outs = _run_halves(ref, c, counts[1:], ref.sensor_update, lambda v: fn(c.s, v))
    assert max(outs) == ft.x_hi and min(outs) == ft.x_lo, "the runs past the travel must clamp at both ends"


@pytest.mark.parametrize("variant_name", [None, "wide", "plain"])
@pytest.mark.parametrize("target", FIXED)
def test_step_bit_exact_on_random_and_extreme_inputs(design, variants, target, variant_name):
    """Whole steps with references anywhere in the word (the reject code included), wild counts,
    the shaper switched and the block reset at random moments."""
    d = design if variant_name is None else variants[variant_name]
    ref, c, gen, ft = _blocks(d, target)
    rng = np.random.default_rng(17)
    t = ft.target
    refs = _word_inputs(rng, t, N)
    refs[3::29] = [ft.reject] * len(refs[3::29])
    mask = (1 << ft.base.counter_bits) - 1
    counts = rng.integers(0, mask, N, endpoint=True).tolist()
    counts[N // 2:] = ((counts[N // 2] + np.cumsum(rng.integers(-30, 31, N - N // 2))) & mask).tolist()
    ops = rng.random(N)
    ref.reset_code(refs[0], counts[0])
    c.reset_code(refs[0], counts[0])
    assert ref_state(ref) == c_state(c)

    def both(i, fn_ref, fn_c):
        return fn_ref(i), fn_c(i)

    for part in (range(0, N // 2), range(N // 2, N)):
        for i in part:
            if ops[i] < 0.01:
                ref.reset_code(refs[i], counts[i])
                c.reset_code(refs[i], counts[i])
            elif ops[i] < 0.03:
                on = bool(ops[i] < 0.02)
                ref.set_shaper(on)
                c.set_shaper(on)
            a = ref.step_code(refs[i], counts[i])
            b = c.step_code(refs[i], counts[i])
            assert (a, ref.status, ref.force) == (b, c.s.status, c.s.force), f"step {i}"
        assert ref_state(ref) == c_state(c)
