"""Fixtures of the code-generation tests: generated files and compiled modules per target."""

from __future__ import annotations

import pytest

from codegen.emit.render import generate, render_context
from codegen.tables import controller_tables
from codegen.proof.cmodule import load_generated

FLOAT_TARGETS = ("float32", "float64")


@pytest.fixture(scope="session")
def tables(design):
    return controller_tables(design)


@pytest.fixture(scope="session", params=FLOAT_TARGETS)
def target(request):
    return request.param


@pytest.fixture(scope="session")
def built(design, tables):
    """{target: (files, context, GeneratedModule)} compiled once per session."""
    out = {}
    for t in FLOAT_TARGETS:
        files = generate(design, t, tables)
        ctx = render_context(design, t, tables)
        out[t] = (files, ctx, load_generated(files, ctx))
    return out
