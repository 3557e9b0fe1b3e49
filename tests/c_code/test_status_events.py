"""Status usable from a slower loop (issue 14, item 4), on every shipped design and target.

The generated step keeps, beside the per-step status word, one counter per event bit
(``events_*``: written by the step only, never cleared) and sets SHAPER_TRANSIENT while the
shaper's output still moves. The compiled C and the Python reference agree on the status of
every step, on every counter and on the shaper's settle count after a run that provokes the
input events (non-finite and out-of-range references, measured values beyond their range) and
drives the command hard (saturating it where the design's gains can); SHAPER_TRANSIENT lasts
exactly the shaper's span after a reference change.
"""

from __future__ import annotations

import math

import pytest

from codegen.design import builtin_design_names, load_design
from codegen.emit.render import TARGETS, generate, render_context
from codegen.fixed.interface import reference_code
from codegen.numeric import numeric_target
from codegen.proof.cmodule import CController, load_generated
from codegen.proof.fixed_cmodule import FixedCController
from codegen.reference import reference_for
from codegen.tables import STATUS_BITS, controller_tables
from codegen.tables.fixed import FIXED_EVENT_COUNTERS, fixed_tables

from shipped import event_inputs, generate_or_skip

DESIGNS = [d for d in builtin_design_names() if d != "qft_example"]
TRANSIENT = STATUS_BITS["SHAPER_TRANSIENT"]


def _pair(name: str, target: str):
    design, files = generate_or_skip(name, target)
    ctx = render_context(design, target)
    gen = load_generated(files, ctx, name_suffix="_events")
    fixed = numeric_target(target).fixed
    c = FixedCController(gen, fixed_tables(design, target)) if fixed else CController(gen)
    return design, c, reference_for(design, target), fixed


@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("target", TARGETS)
def test_events_and_transient_agree_with_the_reference(name, target):
    design, c, ref, fixed = _pair(name, target)
    c.reset(0.0, 0)
    ref.reset(0.0, 0)
    seen = 0
    for r, raw in event_inputs(design, 3000, seed=14):
        assert c.step(r, raw) == ref.step(r, raw)
        assert c.status == ref.status
        seen |= ref.status
    for field, count in ref.events.items():
        assert getattr(c.s, field) == count, field
    counted = FIXED_EVENT_COUNTERS if fixed else {k: v for k, v in FIXED_EVENT_COUNTERS.items()
                                                  if k != "NODE_SATURATED"}
    assert set(ref.events) == set(counted.values())
    # The run provokes the input events on every design (a saturated command depends on the design's
    # gains: the pendulum's G cannot reach 20 N from errors within its ranges; NODE_SATURATED is proved
    # not to happen in range); every counter, provoked or not, equals the reference's.
    for bit in ("REFERENCE_REJECTED", "REFERENCE_CLAMPED", "POSITION_CLAMPED"):
        assert ref.events[counted[bit]] > 0, bit
    if controller_tables(design).shaper is not None:
        assert c.s.shaper_settle == ref.shaper_settle
        assert seen & TRANSIENT


@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("target", ["float32", "q31"])
def test_shaper_transient_lasts_the_span_after_a_change(name, target):
    design, c, ref, _ = _pair(name, target)
    sh = controller_tables(design).shaper
    if sh is None:
        pytest.skip(f"{name} has no shaper")
    lo, hi = controller_tables(design).reference_range
    c.reset(lo * 0.1, 0)
    span_steps = sh.span_samples * sh.decimation
    target_r = hi * 0.1
    flags = []
    for _ in range(span_steps + 3 * sh.decimation):
        c.step(target_r, 0)
        flags.append(bool(c.status & TRANSIENT))
    # On from the change through the span's last sample, then off (held between shaper samples).
    assert all(flags[:span_steps]) and not any(flags[span_steps:]), (flags.index(False), span_steps)
    # Events are never cleared by the step: they only grow.
    before = {f: getattr(c.s, f) for f in ref.events}
    c.step(math.nan if not numeric_target(target).fixed else hi * 10, 0)
    after = {f: getattr(c.s, f) for f in ref.events}
    assert all(after[f] >= before[f] for f in before) and after != before


def _variant(structure: str, grid: str, period_factor: int):
    from dataclasses import replace

    base = load_design()
    period = base.sampling.control_period_s * period_factor
    return replace(base, shaper=replace(base.shaper, structure=structure, grid_method=grid, period_s=period,
                                        decimation=period_factor))


# An 81-tap sparse stage (the table-driven kernel path of the float step) and a shaper sampled every
# third control period (the held output, the settle count between samples).
VARIANTS = {"sparse-exact": ("sparse", "exact", 1), "cascade-every-3": ("cascade", "exact", 3)}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("target", TARGETS)
def test_shaper_variants_and_block_calls_agree_with_the_reference(variant, target):
    design = _variant(*VARIANTS[variant])
    files = generate(design, target)
    gen = load_generated(files, render_context(design, target), name_suffix=f"_ev_{variant.replace('-', '_')}")
    fixed = numeric_target(target).fixed
    c = FixedCController(gen, fixed_tables(design, target)) if fixed else CController(gen)
    ref = reference_for(design, target)
    c.reset(0.05, 0)
    ref.reset(0.05, 0)
    ft = fixed_tables(design, target) if fixed else None
    for k, (r, raw) in enumerate(event_inputs(design, 3000, seed=3)):
        if k % 7 == 3:   # a public block function between two steps, on both sides
            v = 0.1 if math.isnan(r) or math.isinf(r) else max(-0.4, min(0.4, r))
            word = reference_code(ft, v) if fixed else ref.T(v)
            assert gen.fn("shaper_step")(c.s, word) == ref.shaper_step(word)
        assert c.step(r, raw) == ref.step(r, raw)
        assert c.status == ref.status
        assert c.s.shaper_settle == ref.shaper_settle and c.s.shaper_tick == ref.tick
    for field, count in ref.events.items():
        assert getattr(c.s, field) == count, field
