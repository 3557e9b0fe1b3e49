"""Closed-loop equivalence of the generated q31/q15 C and the Python integer reference.

The same runs as ``codegen verify`` (:func:`codegen.proof.equivalence.run_equivalence`):
step, square and operator scenarios, shaped and unshaped, the counter wrapping,
the shaper toggled. Every DAC code, every force (integer view) and every plant
state must be identical; at the end of each run the whole state of the C
block must equal the reference's. A negative control moves one coefficient
by one LSB in the generated C and must be caught.
"""

from __future__ import annotations

import os

import pytest

from codegen.emit.render import generate, render_context
from codegen.proof.fixed_cmodule import FixedCController
from codegen.tables.fixed import fixed_tables
from codegen.reference.fixed_ref import FixedReference
from codegen.proof.cmodule import load_generated
from codegen.proof.equivalence import compare_runs, equivalence_runs, run_equivalence
from firmware_sim.harness import simulate

from .conftest import FIXED, VARIANT_CASES, compile_fixed
from .states import c_state, ref_state

DURATION_S = float(os.environ.get("CODEGEN_EQUIVALENCE_S", "20"))


@pytest.mark.parametrize("target", FIXED)
def test_closed_loop_identical_and_states_equal(design, target):
    gen, ft = compile_fixed(design, target)
    total = 0
    for name, sc, shaper, start in equivalence_runs(design, DURATION_S):
        ref, c = FixedReference(ft), FixedCController(gen, ft)
        a = simulate(design, ref, sc, shaper=shaper, start_count=start)
        b = simulate(design, c, sc, shaper=shaper, start_count=start)
        cmp = compare_runs(name, a, b, target)
        assert cmp.identical, cmp.to_dict()
        assert ref_state(ref) == c_state(c), name
        total += cmp.steps
    assert total == len(equivalence_runs(design, DURATION_S)) * round(DURATION_S / design.sampling.control_period_s)


@pytest.mark.parametrize("target,variant_name", VARIANT_CASES)
def test_variants_closed_loop_identical(variants, target, variant_name):
    d = variants[variant_name]
    gen, ft = compile_fixed(d, target)
    results = run_equivalence(d, lambda: FixedReference(ft), lambda: FixedCController(gen, ft), target, 8.0)
    assert all(r.identical for r in results), [r.to_dict() for r in results if not r.identical]


@pytest.mark.slow
@pytest.mark.parametrize("target", FIXED)
def test_verify_command_60_s(design, target, capsys):
    from codegen.cli import main

    assert main(["verify", "--target", target]) == 0
    out = capsys.readouterr().out
    assert "mismatches: 0" in out


@pytest.mark.parametrize("target", FIXED)
def test_negative_control_one_lsb_is_caught(design, target):
    """Move the controller's first b0 by one LSB in the generated C: the closed loop must differ."""
    ft = fixed_tables(design, target)
    files = generate(design, target)
    name = f"{design.name}_{target}.c"
    b0 = ft.controller[0].coeffs[0]
    text = files[name].decode()
    needle = f"ctl_coeffs[{5 * len(ft.controller)}] = {{ {b0}, "
    assert needle in text
    files[name] = text.replace(needle, f"ctl_coeffs[{5 * len(ft.controller)}] = {{ {b0 - 1}, ").encode()
    gen = load_generated(files, render_context(design, target), extra_flags=("-fno-wrapv",), name_suffix="_moved")
    run = [r for r in equivalence_runs(design, 10.0) if r[0] == "step unshaped"][0]
    _, sc, shaper, start = run
    a = simulate(design, FixedReference(ft), sc, shaper=shaper, start_count=start)
    b = simulate(design, FixedCController(gen, ft), sc, shaper=shaper, start_count=start)
    cmp = compare_runs("moved", a, b, target)
    assert not cmp.identical and cmp.force_mismatches > 0
