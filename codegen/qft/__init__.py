"""QFT (Quantitative Feedback Theory) design engine for uncertain SISO plants.

The flow, each stage returning an immutable result (plots are methods)::

    problem = design.qft                      # QftProblem, from the [qft] table (codegen.design.qft_section)
    tpl = compute_templates(problem)          # templates over the parameter grid
    b = compute_bounds(problem)               # exact bounds per spec and their intersection; b.plot()
    chk = check_design(problem, G, F)         # dense check over every plant; chk.plot()
    syn = synthesize(problem)                 # automatic loop shaping + prefilter; syn.G, syn.F, syn.check
    section = qft_section(design)             # the "qft" section of `codegen design --json`

Units: frequencies in rad/s, magnitudes in dB (20 log10), phases in degrees.
"""

from codegen.qft.bounds import Bounds, compute_bounds
from codegen.qft.check import CheckReport, RobustStability, SpecCheck, check_design, dense_frequencies
from codegen.qft.margins import LoopMargins, implied_margins, loop_margins
from codegen.qft.prefilter import PrefilterResult, design_prefilter
from codegen.qft.problem import (SPEC_KINDS, CheckOptions, Limit, PrefilterOptions, QftProblem, Spec, Structure,
                                 SynthesisOptions)
from codegen.qft.report import qft_section
from codegen.qft.synthesis import SynthesisError, SynthesisResult, high_frequency_gain_db, synthesize
from codegen.qft.templates import Templates, compute_templates
from codegen.qft.timeresp import TimeResponses, time_responses

__all__ = [
    "SPEC_KINDS", "QftProblem", "Spec", "Limit", "Structure", "SynthesisOptions", "PrefilterOptions", "CheckOptions",
    "Templates", "compute_templates", "templates",
    "Bounds", "compute_bounds",
    "CheckReport", "SpecCheck", "RobustStability", "check_design", "dense_frequencies",
    "LoopMargins", "loop_margins", "implied_margins",
    "SynthesisResult", "SynthesisError", "synthesize", "high_frequency_gain_db",
    "PrefilterResult", "design_prefilter",
    "TimeResponses", "time_responses",
    "qft_section",
]

#: Alias of :func:`compute_templates`.
templates = compute_templates
