"""Input shapers: the family, multi-mode convolution, the sample grid, robustness.

The pipeline, each step a pure function returning an immutable value::

    modes (computed or explicit)                      modes.py
      -> one stage per mode from the family table     family.py, si.py
      -> convolved sequence (and the stages kept)     multimode.py
      -> discrete stages and their convolution        grid.py
      -> integer taps per fixed-point target          quantize.py
      -> payload robustness table                     robustness.py

:func:`design_shaper` runs it for a design file's ``[shaper]`` table
(:mod:`codegen.design.shaper_section`); :func:`shaper_section` is its part of
``codegen design --json``. Units: times in s, frequencies in rad/s,
amplitudes and vibration dimensionless.
"""

from codegen.shaper.design import ShaperDesign, design_from_modes, design_shaper
from codegen.shaper.family import SHAPERS, TYPE_NAMES, ShaperOptions, ShaperType, shaper
from codegen.shaper.filtering import StreamingShaper, apply, apply_at_control_rate, apply_cascade
from codegen.shaper.grid import GRID_METHODS, DiscreteShaper, GridError, Tap, convolve_discrete, discretize
from codegen.shaper.modes import ShaperMode, computed_modes, design_modes
from codegen.shaper.multimode import cascade_vibration, convolve, merge_coincident
from codegen.shaper.quantize import quantize_amplitudes
from codegen.shaper.report import shaper_section
from codegen.shaper.robustness import RobustnessTable, payload_robustness, robustness_table
from codegen.shaper.sequence import ImpulseSequence
from codegen.shaper.vibration import (InsensitivityBand, SensitivityCurve, damping_sensitivity,
                                      frequency_sensitivity, insensitivity_band, phasor, residual_vibration)

__all__ = [
    "ShaperDesign", "design_shaper", "design_from_modes",
    "SHAPERS", "TYPE_NAMES", "ShaperOptions", "ShaperType", "shaper",
    "StreamingShaper", "apply", "apply_at_control_rate", "apply_cascade",
    "GRID_METHODS", "DiscreteShaper", "GridError", "Tap", "convolve_discrete", "discretize",
    "ShaperMode", "computed_modes", "design_modes",
    "cascade_vibration", "convolve", "merge_coincident",
    "quantize_amplitudes",
    "shaper_section",
    "RobustnessTable", "payload_robustness", "robustness_table",
    "ImpulseSequence",
    "InsensitivityBand", "SensitivityCurve", "damping_sensitivity", "frequency_sensitivity",
    "insensitivity_band", "phasor", "residual_vibration",
]
