"""The runtime's DF1 kernels against CMSIS-DSP, bit for bit (the cmsisdsp package runs CMSIS's C).

Where the kernel is meant to match CMSIS (truncation, no error feedback:
``bias = 0, feedback = 0``), its outputs equal ``arm_biquad_cascade_df1_q31``,
``arm_biquad_cascade_df1_q15`` and ``arm_biquad_cascade_df1_fast_q15`` for
the same coefficients and postShift, in two blocks (state carried over). The
generator's accumulator rule (``sum |c| 2^(W-1) + 2^shift <= 2^(A-1) - 1``)
also keeps the fast q15 variant's 32-bit accumulator from wrapping, so the
three agree. Where it deliberately differs, the difference is shown: CMSIS
q31 wraps an output that leaves the word, the runtime saturates.

``arm_biquad_cascade_df1_fast_q31`` is not matched (the runtime keeps every
product exact in 64 bits); its model (:func:`models.cmsis_fast_q31`) records
what its code does where its documentation says otherwise (products rounded,
not truncated; the result wrapped, not saturated).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from codegen.fixed.realize import cascade_tf, impulse_l1
from codegen.discrete import Section

from . import models
from .runtime_module import runtime

try:
    import cmsisdsp
except ImportError:                      # pragma: no cover - depends on the environment
    if os.environ.get("CODEGEN_REQUIRE_CMSIS") == "1":
        raise
    pytest.skip("the cmsisdsp package is not installed (pip install cmsisdsp; CODEGEN_REQUIRE_CMSIS=1 makes "
                "this a failure)", allow_module_level=True)

W = {"q31": (32, 64, np.int32), "q15": (16, 32, np.int16)}


def _random_cascade(rng, n_sections, post_shift, word_bits, acc_bits):
    """Random stable biquads (poles inside radius 0.97) whose integers satisfy the accumulator rule."""
    shift = word_bits - 1 - post_shift
    limit = (1 << (acc_bits - 1)) - 1
    while True:
        secs = []
        for _ in range(n_sections):
            r, th = rng.uniform(0.0, 0.97), rng.uniform(0, np.pi)
            a1, a2 = 2 * r * np.cos(th), -r * r
            b = rng.uniform(-1, 1, 3) * (2.0 ** post_shift) * 0.45
            secs.append((b[0], b[1], b[2], a1, a2))
        ints = [tuple(int(round(c * 2**shift)) for c in s) for s in secs]
        ok = all(max(abs(c) for c in s) < 1 << (word_bits - 1) and
                 sum(abs(c) for c in s) * (1 << (word_bits - 1)) + (1 << shift) <= limit for s in ints)
        if ok:
            return ints, shift


def _safe_amplitude(ints, shift, word_bits):
    """Input amplitude that keeps every section output inside the word (l1 norm of each partial cascade)."""
    secs = [Section(*(c / 2.0**shift for c in s)) for s in ints]
    worst = max(impulse_l1(*cascade_tf(secs[:i + 1])) for i in range(len(secs)))
    return int((1 << (word_bits - 1)) / (1.2 * worst + 1.0))


def _run_runtime(target, ints, params, xs_blocks):
    ffi, lib = runtime()
    word_bits, _, dtype = W[target]
    ctype = "int32_t" if target == "q31" else "int16_t"
    coeffs = ffi.new(f"{ctype}[]", [c for s in ints for c in s])
    sections = ffi.new("cg_df1_section_t[]", [{"bias": b, "shift": s, "feedback": f} for b, s, f in params])
    state = ffi.new(f"{ctype}[]", 5 * len(ints))
    status = ffi.new("uint32_t *", 0)
    run = lib.run_df1_q31 if target == "q31" else lib.run_df1_q15
    out = []
    for xs in xs_blocks:
        x = np.ascontiguousarray(xs, dtype=dtype)
        y = np.zeros_like(x)
        run(coeffs, sections, state, len(ints), ffi.cast(f"{ctype} *", ffi.from_buffer(x)),
            ffi.cast(f"{ctype} *", ffi.from_buffer(y)), len(x), status)
        out += y.tolist()
    return out, list(state), status[0]


def _run_cmsis(fn, init, inst, ints, post_shift, xs_blocks, dtype, q15):
    S = inst()
    flat = []
    for s in ints:
        flat += [s[0], 0, s[1], s[2], s[3], s[4]] if q15 else list(s)
    init(S, len(ints), np.array(flat, dtype=dtype), np.zeros(4 * len(ints), dtype=dtype), post_shift)
    out = []
    for xs in xs_blocks:
        out += fn(S, np.asarray(xs, dtype=dtype)).tolist()
    return out


@pytest.mark.parametrize("post_shift", [0, 1, 2, 3])
@pytest.mark.parametrize("n_sections", [1, 2, 3])
def test_q31_truncation_matches_arm_biquad_cascade_df1_q31(post_shift, n_sections):
    rng = np.random.default_rng(100 * post_shift + n_sections)
    ints, shift = _random_cascade(rng, n_sections, post_shift, 32, 64)
    amp = _safe_amplitude(ints, shift, 32)
    xs = rng.integers(-amp, amp, 3000, endpoint=True)
    xs[::37] = amp
    blocks = [xs[:1234], xs[1234:]]
    mine, _, status = _run_runtime("q31", ints, [(0, shift, 0)] * n_sections, blocks)
    theirs = _run_cmsis(cmsisdsp.arm_biquad_cascade_df1_q31, cmsisdsp.arm_biquad_cascade_df1_init_q31,
                        cmsisdsp.arm_biquad_casd_df1_inst_q31, ints, post_shift, blocks, np.int32, False)
    assert mine == theirs
    assert status == 0
    assert models.cmsis_df1(ints, post_shift, [[0] * 4 for _ in ints], xs.tolist(), 32, acc_bits=64) == theirs


@pytest.mark.parametrize("fast", [False, True])
@pytest.mark.parametrize("post_shift", [0, 1, 2])
@pytest.mark.parametrize("n_sections", [1, 2, 3])
def test_q15_truncation_matches_arm_biquad_cascade_df1_q15_and_fast(post_shift, n_sections, fast):
    rng = np.random.default_rng(7 + 10 * post_shift + n_sections)
    ints, shift = _random_cascade(rng, n_sections, post_shift, 16, 32)
    amp = _safe_amplitude(ints, shift, 16)
    xs = rng.integers(-amp, amp, 3000, endpoint=True)
    blocks = [xs[:1001], xs[1001:]]
    mine, _, _ = _run_runtime("q15", ints, [(0, shift, 0)] * n_sections, blocks)
    fn = cmsisdsp.arm_biquad_cascade_df1_fast_q15 if fast else cmsisdsp.arm_biquad_cascade_df1_q15
    theirs = _run_cmsis(fn, cmsisdsp.arm_biquad_cascade_df1_init_q15, cmsisdsp.arm_biquad_casd_df1_inst_q15,
                        ints, post_shift, blocks, np.int16, True)
    assert mine == theirs
    model = models.cmsis_df1(ints, post_shift, [[0] * 4 for _ in ints], xs.tolist(), 16, acc_bits=32 if fast else 64)
    assert model == theirs


def test_q15_full_scale_inputs_still_match_both_cmsis_variants():
    """Under the accumulator rule even full-scale inputs (outputs saturating) give the same results:
    CMSIS q15 saturates its output as the runtime does, and the 32-bit accumulator cannot wrap."""
    rng = np.random.default_rng(3)
    ints, shift = _random_cascade(rng, 2, 1, 16, 32)
    xs = rng.choice([-32768, 32767], 4000)
    mine, _, status = _run_runtime("q15", ints, [(0, shift, 0)] * 2, [xs])
    for fn in (cmsisdsp.arm_biquad_cascade_df1_q15, cmsisdsp.arm_biquad_cascade_df1_fast_q15):
        theirs = _run_cmsis(fn, cmsisdsp.arm_biquad_cascade_df1_init_q15, cmsisdsp.arm_biquad_casd_df1_inst_q15,
                            ints, 1, [xs], np.int16, True)
        assert mine == theirs


def test_q31_output_overflow_cmsis_wraps_runtime_saturates():
    """The deliberate difference: a section whose output leaves the word. CMSIS q31 wraps (its documented
    behaviour, reproduced by the model), the runtime saturates and sets NODE_SATURATED."""
    ints = [(1 << 30, 0, 0, int(0.999 * (1 << 30)), 0)]          # postShift 1: y = x + 0.999 y1, DC gain 1000
    xs = [1 << 29] * 50
    theirs = _run_cmsis(cmsisdsp.arm_biquad_cascade_df1_q31, cmsisdsp.arm_biquad_cascade_df1_init_q31,
                        cmsisdsp.arm_biquad_casd_df1_inst_q31, ints, 1, [xs], np.int32, False)
    assert theirs == models.cmsis_df1(ints, 1, [[0] * 4], xs, 32, acc_bits=64)
    mine, _, status = _run_runtime("q31", ints, [(0, 30, 0)], [xs])
    assert min(theirs) < 0 < xs[0], "CMSIS wraps to negative values"
    assert max(mine) == (1 << 31) - 1 and min(mine) > 0 and status == 0x20
    assert mine == models.df1_contract(ints, [(0, 30, 0)], [[0] * 5], xs, 32)


def test_fast_q31_code_rounds_and_wraps_where_its_documentation_says_truncates_and_saturates():
    rng = np.random.default_rng(9)
    ints, shift = _random_cascade(rng, 2, 1, 32, 64)
    amp = _safe_amplitude(ints, shift, 32)
    xs = rng.integers(-amp, amp, 1003, endpoint=True).tolist()
    theirs = _run_cmsis(cmsisdsp.arm_biquad_cascade_df1_fast_q31, cmsisdsp.arm_biquad_cascade_df1_init_q31,
                        cmsisdsp.arm_biquad_casd_df1_inst_q31, ints, 1, [xs], np.int32, False)
    assert models.cmsis_fast_q31(ints, 1, [[0] * 4 for _ in ints], xs) == theirs

    def truncating(coeffs, xs):
        out, st = [], [[0] * 4 for _ in coeffs]
        for x in xs:
            for (b0, b1, b2, a1, a2), z in zip(coeffs, st):
                acc = sum((c * w) >> 32 for c, w in ((b0, x), (b1, z[0]), (b2, z[1]), (a1, z[2]), (a2, z[3])))
                y = models.wrap(acc << 2, 32)
                z[1], z[0], z[3], z[2] = z[0], x, z[2], y
                x = y
            out.append(x)
        return out

    assert truncating(ints, xs) != theirs, "the documented truncation is not what the code computes"
    mine, _, _ = _run_runtime("q31", ints, [(0, shift, 0)] * 2, [xs])
    exact = models.cmsis_df1(ints, 1, [[0] * 4 for _ in ints], xs, 32, acc_bits=64)
    assert mine == exact and mine != theirs
