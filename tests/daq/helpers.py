"""Shared pieces of the DAQ target's tests: the shipped designs with a plant, and the tools they need."""

from __future__ import annotations

import os
import shutil
from importlib import resources

import pytest

import codegen

# CI installs make, gcc and libcomedi-dev: there a missing tool fails the tests instead of skipping them.
REQUIRED = os.environ.get("CODEGEN_REQUIRE_BUILD_TOOLS") == "1"


def shipped_with_plant() -> list[str]:
    """Every built-in design that has a plant (the DAQ loop runs the design's controller on it)."""
    names = sorted(p.name.removesuffix(".toml") for p in resources.files("codegen.design").joinpath("builtin").iterdir()
                   if p.name.endswith(".toml"))
    return [n for n in names if codegen.load_design(f"builtin:{n}").plant_model is not None]


def need(*tools: str) -> None:
    missing = [t for t in tools if shutil.which(t) is None]
    if missing and REQUIRED:
        pytest.fail(f"CODEGEN_REQUIRE_BUILD_TOOLS=1 but {', '.join(missing)} not found")
    if missing:
        pytest.skip(f"{', '.join(missing)} not found")


def need_comedi() -> None:
    if not os.path.exists("/usr/include/comedilib.h"):
        if REQUIRED:
            pytest.fail("CODEGEN_REQUIRE_BUILD_TOOLS=1 but comedilib.h is missing (Debian: libcomedi-dev)")
        pytest.skip("libcomedi-dev not installed")
