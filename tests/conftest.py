"""Shared fixtures. Tests run against the checkout or the installed package alike."""

from __future__ import annotations

import os

# One BLAS thread per test process: pytest-xdist runs a worker per core, and OpenBLAS's own threads on top of
# them made the identification tests 10 to 100 times slower on a loaded 2-core machine. Set before numpy loads
# (BLAS reads these once); a value the user set is kept.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import matplotlib  # noqa: E402
import pytest  # noqa: E402

matplotlib.use("Agg")


def pytest_collection_modifyitems(config, items):
    """Benchmarks run only when asked for by name (``-m benchmark``).

    pyproject's ``-m 'not benchmark'`` is replaced by any ``-m`` on the command line, so
    without this the fast lane ``pytest -m 'not slow'`` would run the benchmarks too.
    """
    if "benchmark" in (config.getoption("markexpr") or ""):
        return
    keep = [item for item in items if item.get_closest_marker("benchmark") is None]
    if len(keep) < len(items):
        config.hook.pytest_deselected(items=[item for item in items if item.get_closest_marker("benchmark")])
        items[:] = keep


@pytest.fixture(scope="session")
def design():
    """The built-in paper design."""
    from codegen.design import load_design

    return load_design()


@pytest.fixture(scope="session")
def builtin_text() -> str:
    from importlib import resources

    return (resources.files("codegen.design") / "builtin" / "pendulum.toml").read_text()


@pytest.fixture(autouse=True, scope="session")
def _cache_dir(tmp_path_factory):
    """Keep compiled modules of the test run in one folder unless the caller chose one."""
    if "CODEGEN_CACHE_DIR" not in os.environ:
        os.environ["CODEGEN_CACHE_DIR"] = str(tmp_path_factory.getbasetemp().parent / "codegen-cache")
    yield
