"""Section 3, the shaper: impulse sequence (continuous and on the grid), sensitivity, the convolution of Figure 13.

Everything is recomputed from the design's ``[shaper]`` table by
:func:`codegen.shaper.design_shaper`. The paper's published modes enter only as
comparison marks (how this shaper does at them) and to give the length of the
paper's own shaper (three ZVD at the published modes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from codegen.report.common import Figure, staircase
from codegen.report.paper import PUBLISHED_MODES, paper_reported

if TYPE_CHECKING:
    from codegen.shaper.design import ShaperDesign
    from codegen.shaper.schedule import ScheduleVibration
    from codegen.shaper.vibration import SensitivityCurve

__all__ = ["ShaperResult", "compute_shaper", "staircase"]
# staircase lives in common (plots_shaper needs it and this module imports plots_shaper)


@dataclass
class ShaperResult:
    """The shaper section.

    Attributes
    ----------
    design : ShaperDesign
    tolerance : float
        Vibration tolerance of the design's robustness study (-), drawn on the sensitivity plot.
    residual : list of dict
        V (-) at each design mode: continuous, discrete sparse, discrete cascade.
    discretization : list of dict
        Each grid method at the design's shaper period and at the paper's 10 ms (when a multiple
        of the control period): taps and V at the design modes.
    sensitivity : SensitivityCurve
        V (-) of the convolved continuous sequence against frequency (rad/s).
    at_published_modes : list of dict
        V (-) of this shaper at the paper's published modes.
    paper_shaper_duration_s : float
        Length of three ZVD at the published modes (s).
    step_amplitude_m : float
    conv_t, conv_shaped : ndarray
        Time (s) and the discrete shaper's output (m) for a step of ``step_amplitude_m``.
    conv_instant_s : float
        The instant t of the Figure 13c panel (s).
    paper : bool
        The paper's pendulum: the published modes and the paper's shaper are compared.
    reference_label : str
        Axis label of the reference, with its unit.
    """

    design: ShaperDesign
    tolerance: float
    residual: list
    discretization: list
    sensitivity: SensitivityCurve
    at_published_modes: list
    paper_shaper_duration_s: float
    step_amplitude_m: float
    conv_t: np.ndarray
    conv_shaped: np.ndarray
    conv_instant_s: float
    paper: bool = True
    reference_label: str = "reference (m)"
    schedule: ScheduleVibration | None = None
    """A scheduled shaper's residual vibration over its parameter's range, or None."""

    def to_dict(self) -> dict:
        sd = self.design
        out = {
            "modes": [{"wn_rad_s": m.wn, "zeta": m.zeta, "source": m.source} for m in sd.modes],
            "types": list(sd.types),
            "impulses": len(sd.amplitudes),
            "amplitudes": list(sd.amplitudes),
            "times_s": list(sd.times),
            "duration_s": sd.duration_s,
            "centroid_s": sd.centroid_s,
            "period_s": sd.period_s,
            "grid_method": sd.grid_method,
            "structure": sd.structure,
            "taps_sparse": len(sd.discrete.taps),
            "taps_cascade": sum(len(s.taps) for s in sd.discrete_stages),
            "buffer_samples": sd.buffer_samples(),
            "discrete": sd.discrete.to_dict(),
            "residual_vibration": self.residual,
            "discretization": self.discretization,
        }
        if self.schedule is not None:
            out["schedule_vibration"] = self.schedule.to_dict()
        if not self.paper:
            return out
        return {
            **out,
            "vibration_at_published_modes": self.at_published_modes,
            "three_zvd_at_published_modes_duration_s": self.paper_shaper_duration_s,
            "paper_reported": {"impulses": paper_reported("shaper_impulses"),
                               "span_s": paper_reported("shaper_span_s"),
                               "shaper_period_s": paper_reported("shaper_period_s")},
        }

    def plot(self, folder) -> list[Figure]:
        """Write the impulse, sensitivity and convolution figures (PNG) into ``folder``."""
        from codegen.report import plots_shaper as p

        p.plot_impulses(self, folder / "shaper_impulses.png")
        p.plot_sensitivity(self, folder / "shaper_sensitivity.png")
        p.plot_convolution(self, folder / "shaper_convolution.png")
        sd = self.design
        conv = ("The convolution of the paper's Figure 13 for a step" if self.paper else
                f"The convolution of the shaper with a step of {self.step_amplitude_m:g} "
                f"{self.reference_label.split('(')[-1].rstrip(')')}")
        marks = "design modes (dotted) and the paper's published modes (dashed) marked" if self.paper else \
            "design modes (dotted) marked"
        extra = []
        if self.schedule is not None:
            sv = self.schedule
            self.schedule.plot(folder / "shaper_schedule.png")
            worst = {k: sv.worst(k) for k in sv.curves}
            fixed = ", ".join(f"{k} {v:.3g}" for k, v in worst.items() if k != "scheduled")
            extra.append(Figure(
                "shaper_schedule.png",
                f"Residual vibration (worst over the modes, floored at 1e-6) against {sv.parameter} over "
                f"{sv.values[0]:g} to {sv.values[-1]:g} {sv.unit}: the scheduled shaper at the grid point nearest "
                f"each value ({len(sv.points)} points, dotted; worst {worst['scheduled']:.3g}) beside fixed shapers "
                f"designed at the nominal modes (worst {fixed})."))
        return [
            Figure("shaper_impulses.png",
                   f"The impulse sequence: {len(sd.amplitudes)} continuous impulses over {sd.duration_s:.3f} s "
                   f"(top) and the {len(sd.discrete.taps)} taps of the sparse shaper on the {sd.period_s:g} s grid, "
                   f"method '{sd.grid_method}' (bottom)."),
            Figure("shaper_sensitivity.png",
                   "Residual vibration of the convolved shaper against frequency, one curve per design damping; "
                   f"{marks}."),
            Figure("shaper_convolution.png",
                   f"{conv}: (a) IS(tau) and r(tau); (b) r(-tau); "
                   "(c) r(t - tau) at one instant t over IS(tau); (d) IS * r, continuous and on the grid."),
            *extra,
        ]


def compute_shaper(design, sd=None) -> ShaperResult:
    """The shaper section of ``design`` (``sd``: an already designed shaper, else designed here)."""
    from codegen.report.quantities import quantities
    from codegen.shaper import design_shaper, shaper

    q = quantities(design)
    sd = sd or design_shaper(design)
    tol = design.shaper.robustness.vibration_tolerance
    periods = [sd.period_s]
    at_published: list[dict] = []
    paper_len = 0.0
    if q.paper:
        paper_period = paper_reported("shaper_period_s")
        ratio = paper_period / sd.control_period_s
        if abs(ratio - round(ratio)) < 1e-9 and abs(paper_period - sd.period_s) > 1e-12:
            periods.append(paper_period)
        at_published = [{"wn_rad_s": wn, "zeta": z, "vibration": float(sd.sequence.residual_vibration(wn, z))}
                        for wn, z in PUBLISHED_MODES]
        paper_len = float(sum(shaper("zvd", wn, z, sd.options).duration_s for wn, z in PUBLISHED_MODES))
    amp = design.simulation.amplitude
    T = sd.control_period_s
    n = int(round((sd.duration_s + 1.0) / T)) + 1
    t = np.arange(n) * T
    shaped = sd.shape(np.full(n, amp), initial=0.0)
    schedule = None
    if design.shaper.schedule is not None:
        from codegen.shaper.schedule import schedule_vibration

        schedule = schedule_vibration(design)
    return ShaperResult(sd, tol, sd.residual_vibration(), sd.discretization_table(periods),
                        sd.frequency_sensitivity(tolerance=tol), at_published, paper_len, amp, t, shaped,
                        round(0.6 * sd.duration_s, 3), q.paper, f"{q.reference.name} ({q.reference.unit})", schedule)
