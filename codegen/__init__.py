"""codegen: design a robust controller, prefilter and input shaper for an uncertain
plant, discretize them, and emit C proved bit for bit against a Python reference.

The Python API (:mod:`codegen.api`) is available at the top level::

    >>> import codegen
    >>> design = codegen.load_design("builtin:pendulum")
    >>> sorted(codegen.NUMERIC_TARGETS)
    ['float32', 'float64', 'q15', 'q31']

Its names are resolved on first use, so ``import codegen`` (and ``codegen --help``) stays fast.
"""

from codegen.version import __version__

_API = ("load_design", "design_from_text", "make_design", "with_controller", "design_text",
        "synthesize", "check_qft", "design_shaper", "scheduled_shaper", "discretize", "generate", "write_files",
        "build",
        "measure", "verify", "VerifyResult", "simulate", "study", "daq_run", "daq_library", "load_trace", "identify",
        "design_report",
        "NUMERIC_TARGETS")
_OTHER = {"Design": "codegen.design", "TF": "codegen.lti", "as_tf": "codegen.lti",
          "DesignError": "codegen.errors", "BuildError": "codegen.errors", "ToolchainError": "codegen.errors",
          "VerdictError": "codegen.errors",
          "numeric_target": "codegen.numeric"}

__all__ = ["__version__", *_API, *_OTHER]


def __getattr__(name: str):
    import importlib

    if name in _API:
        return getattr(importlib.import_module("codegen.api"), name)
    if name in _OTHER:
        return getattr(importlib.import_module(_OTHER[name]), name)
    raise AttributeError(f"module 'codegen' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
