"""Fixtures of the fixed-point tests: tables, compiled generated C, design variants."""

from __future__ import annotations

import pytest

from codegen.emit.render import generate, render_context
from codegen.proof.fixed_cmodule import FixedCController
from codegen.tables.fixed import fixed_tables
from codegen.reference.fixed_ref import FixedReference
from codegen.proof.cmodule import load_generated

from .designs import VARIANTS, variant

FIXED = ("q31", "q15")
# (target, variant) of the per-variant tests: the fast lane runs each variant once, the targets taken in turn;
# the full run (slow included) runs all eight.
VARIANT_CASES = [(t, v) if (i + j) % 2 == 0 else pytest.param(t, v, marks=pytest.mark.slow)
                 for i, t in enumerate(FIXED) for j, v in enumerate(("wide", "plain", "cplx", "mirrored"))]
_MODULES: dict = {}


def compile_fixed(design, target, *, extra_flags=("-fno-wrapv",), files=None, suffix=""):
    """(GeneratedModule, FixedTables) of a design's generated C, compiled once per process."""
    key = (design.sha256, design.name, target, tuple(extra_flags), suffix)
    if key not in _MODULES:
        ctx = render_context(design, target)
        gen = load_generated(files or generate(design, target), ctx, extra_flags=tuple(extra_flags),
                             name_suffix=suffix)
        _MODULES[key] = (gen, fixed_tables(design, target))
    return _MODULES[key]


@pytest.fixture(params=FIXED)
def target(request) -> str:
    return request.param


@pytest.fixture(scope="session")
def variants():
    """{name: Design} of the test variants (tests/fixed/designs.py)."""
    return {name: variant(name, **kw) for name, kw in VARIANTS.items()}


@pytest.fixture
def pair(design, target):
    """(FixedReference, FixedCController, FixedTables) of the built-in design for ``target``."""
    gen, ft = compile_fixed(design, target)
    return FixedReference(ft), FixedCController(gen, ft), ft
