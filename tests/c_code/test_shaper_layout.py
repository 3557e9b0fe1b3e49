"""The mirrored shaper layout (``shaper.layout = "mirrored"``, issue 14 item 1), on every shipped
design and target.

The mirrored layout stores each stage's delay line twice (``2 * length`` samples: the input at
``head`` and ``head + length``) so that no tap wraps its index; it changes memory and speed, never
a result. The compiled C of each shipped design in that layout agrees with the Python reference
(which knows no layout) on every step's output code and status, on the public shaper block, and
across a reset in the middle of a run; both halves of every delay line stay equal; the state's
first halves are the reference's delay lines (fixed point: the whole state compared); and the
manifest's state size grows by exactly the second halves. The design-file field is validated like
every other, and ``shaper.max_buffer_samples`` counts the stored samples.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from codegen.design import builtin_design_names, load_design, load_design_text
from codegen.emit.layout import SIZES
from codegen.emit.render import TARGETS, generate, render_context
from codegen.errors import BuildError, DesignError
from codegen.fixed.interface import reference_code
from codegen.numeric import numeric_target
from codegen.proof.cmodule import CController, load_generated
from codegen.proof.fixed_cmodule import FixedCController
from codegen.reference import reference_for
from codegen.tables import controller_tables
from codegen.tables.fixed import fixed_tables

from fixed.states import c_state, compact_shaper_buf, mirror_halves, ref_state
from shipped import event_inputs, without_tables

DESIGNS = [d for d in builtin_design_names() if d != "qft_example"]
# The fast lane: the pendulum on every target; the full run: every shipped design.
CASES = [pytest.param(d, t, marks=() if d == "pendulum" else pytest.mark.slow) for d in DESIGNS for t in TARGETS]


def mirrored(design):
    """``design`` with the mirrored layout, its buffer guard raised to what the layout stores."""
    need = 2 * controller_tables(design).shaper.buffer_samples
    return replace(design, shaper=replace(design.shaper, layout="mirrored",
                                          max_buffer_samples=max(need, design.shaper.max_buffer_samples)))


def unscheduled(design):
    """A scheduled shaper runs on compact lines only (``shaper.layout``), so the gantry crane's is taken
    without its schedule here: the fixed shaper at its nominal cable length."""
    return replace(design, shaper=replace(design.shaper, schedule=None))


def _build(name: str, target: str):
    base = unscheduled(load_design(f"builtin:{name}"))
    design = mirrored(base)
    try:
        files = generate(design, target)
    except BuildError as e:   # the refusal is the compact layout's too (pendulum_qft on q15)
        with pytest.raises(BuildError):
            generate(base, target)
        pytest.skip(f"{name} {target}: refused by the generator: {e}")
    return base, design, files


@pytest.mark.parametrize("name,target", CASES)
def test_mirrored_layout_agrees_with_the_reference_step_for_step(name, target):
    base, design, files = _build(name, target)
    ctx = render_context(design, target)
    gen = load_generated(files, ctx, name_suffix="_mirrored")
    fixed = numeric_target(target).fixed
    ft = fixed_tables(design, target) if fixed else None
    c = FixedCController(gen, ft) if fixed else CController(gen)
    ref = reference_for(design, target)
    sh = controller_tables(design).shaper
    lo, hi = controller_tables(design).reference_range
    c.reset(0.5 * (lo + hi), 0)
    ref.reset(0.5 * (lo + hi), 0)
    for k, (r, raw) in enumerate(event_inputs(design, 2500, seed=11)):
        if k == 1500:   # a reset in the middle of a run refills both halves
            c.reset(lo + 0.25 * (hi - lo), raw)
            ref.reset(lo + 0.25 * (hi - lo), raw)
        if k % 11 == 4:   # the public block function: the runtime's mirrored kernel
            v = 0.5 * (lo + hi) if math.isnan(r) or math.isinf(r) else max(lo, min(hi, r))
            word = reference_code(ft, v) if fixed else ref.T(v)
            assert gen.fn("shaper_step")(c.s, word) == ref.shaper_step(word), k
        assert c.step(r, raw) == ref.step(r, raw), k
        assert c.status == ref.status, k
        if k % 500 == 0:
            halves = mirror_halves(c.s.shaper_buf, sh)
            assert all(a == b for a, b in halves), f"step {k}: the two halves of a delay line differ"
            line = compact_shaper_buf(c.s.shaper_buf, sh)
            assert line == [v for st in ref.stages for v in st.buf], k
    if fixed and name == "pendulum":   # the whole-state helpers know the pendulum's members
        assert c_state(c) == ref_state(ref)
    # RAM: the state grows by the second halves exactly, and the manifest says so.
    word = SIZES[ctx["ctype"]] if not fixed else numeric_target(target).word_bits // 8
    compact_bytes = render_context(base, target)["state_bytes"]
    grown = ctx["state_bytes"] - compact_bytes
    assert sh.buffer_samples * word <= grown < sh.buffer_samples * word + 8, (grown, sh.buffer_samples)
    assert ctx["shaper"]["layout"] == "mirrored" and ctx["shaper"]["buffer_samples"] == sh.memory_samples


@pytest.mark.slow
@pytest.mark.parametrize("target", ["float32", "q31"])
def test_mirrored_layout_drives_the_nonlinear_plant_like_the_reference(target):
    """`codegen verify` on the host: the mirrored gantry crane in closed loop, bit for bit (a float and a
    fixed-point target; the step-for-step test above covers every target)."""
    import codegen

    design = mirrored(unscheduled(load_design("builtin:gantry_crane")))
    result = codegen.verify(design, target, duration_s=4.0)
    assert result.identical, result.to_dict()


@pytest.mark.parametrize("target", TARGETS)
def test_the_compact_layout_is_the_default(target):
    """A file that says layout = "compact" gets the C of one that says nothing (bar the design hash),
    and the mirrored C differs from it."""
    plain = load_design_text(_text_with(""), "<test>")
    explicit = load_design_text(_text_with('layout = "compact"'), "<test>")
    assert plain.shaper.layout == explicit.shaper.layout == "compact"
    name = render_context(plain, target)["file_c"]

    def code(d):
        return [line for line in generate(d, target)[name].decode().splitlines() if "design sha256" not in line]
    assert code(explicit) == code(plain)
    assert code(mirrored(plain)) != code(plain)


def _text_with(field_line: str) -> bytes:
    from importlib import resources

    text = (resources.files("codegen.design") / "builtin" / "gantry_crane.toml").read_text()
    text = without_tables(text, "[shaper.schedule]")        # see unscheduled()
    assert "\nstructure = " in text
    return text.replace("\nstructure = ", f"\n{field_line}\nstructure = ", 1).encode()


def test_the_layout_field_is_validated():
    with pytest.raises(DesignError) as e:
        load_design_text(_text_with('layout = "interleaved"'), "<test>")
    assert str(e.value).splitlines()[0].startswith("shaper.layout: got 'interleaved', expected one of")
    with pytest.raises(DesignError) as e:
        load_design_text(_text_with("layout = 2"), "<test>")
    assert "shaper.layout: got 2" in str(e.value)
    assert load_design_text(_text_with('layout = "mirrored"'), "<test>").shaper.layout == "mirrored"


def test_max_buffer_samples_counts_both_halves():
    design = unscheduled(load_design("builtin:gantry_crane"))
    need = controller_tables(design).shaper.buffer_samples
    tight = replace(design, shaper=replace(design.shaper, layout="mirrored", max_buffer_samples=2 * need - 1))
    with pytest.raises(DesignError) as e:
        controller_tables(tight)
    msg = str(e.value)
    assert msg.startswith(f"shaper.max_buffer_samples: got {2 * need - 1}, expected at least {2 * need} samples")
    assert "mirrored" in msg
    fits = replace(tight, shaper=replace(tight.shaper, max_buffer_samples=2 * need))
    assert controller_tables(fits).shaper.memory_samples == 2 * need
