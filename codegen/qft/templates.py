"""Plant templates: the uncertain plant's frequency response over the parameter grid.

At each design frequency the template is the set of points P(j w) of every
plant of the grid (a full-factorial grid of the parameter box, so every corner
and edge is included). Phases are continuous in frequency: the nominal plant's
phase is the sum of its factors' phases (no unwrapping across sparse
frequencies), and each plant's phase is the nominal phase plus
arg(P / P0) in (-180, 180] degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.qft.phase import continuous_phase_deg
from codegen.qft.problem import QftProblem, db

__all__ = ["Templates", "compute_templates", "continuous_phase_deg"]


@dataclass(frozen=True)
class Templates:
    """Templates of an uncertain plant at a set of frequencies.

    Attributes
    ----------
    frequencies : ndarray, shape (F,)
        rad/s.
    samples : ndarray, shape (n, n_parameters)
        Parameter values of each plant of the grid (columns in ``parameter_names`` order).
    parameter_names : tuple of str
    response : ndarray of complex, shape (n, F)
        P(j w) of each plant.
    nominal : ndarray of complex, shape (F,)
        P0(j w).
    nominal_phase_deg : ndarray, shape (F,)
        Continuous phase of P0 (degrees).
    """

    frequencies: np.ndarray
    samples: np.ndarray
    parameter_names: tuple[str, ...]
    response: np.ndarray
    nominal: np.ndarray
    nominal_phase_deg: np.ndarray

    @property
    def n_plants(self) -> int:
        return self.response.shape[0]

    def magnitude_db(self) -> np.ndarray:
        """|P(j w)| in dB, shape (n, F)."""
        return db(self.response)

    def phase_deg(self) -> np.ndarray:
        """Phase of P(j w) in degrees, continuous with the nominal, shape (n, F)."""
        return self.nominal_phase_deg[None, :] + np.degrees(np.angle(self.response / self.nominal[None, :]))

    def plant_dict(self, i: int) -> dict[str, float]:
        """Parameter values of plant ``i``."""
        return {n: float(v) for n, v in zip(self.parameter_names, self.samples[i])}

    def plot(self, ax=None, frequencies=None, loop=None):
        """Nichols plot of the templates (see :func:`codegen.qft.plots.plot_templates`)."""
        from codegen.qft.plots import plot_templates

        return plot_templates(self, ax=ax, frequencies=frequencies, controller=loop)


def compute_templates(problem: QftProblem, frequencies=None, points: int | None = None) -> Templates:
    """Templates of the problem's plant.

    Parameters
    ----------
    problem : QftProblem
    frequencies : array_like, optional
        rad/s; default: the design frequencies.
    points : int, optional
        Grid points per uncertain parameter (>= 2); default: ``problem.template_points``.
    """
    w = problem.frequencies if frequencies is None else np.asarray(frequencies, dtype=float)
    samples = problem.plant_grid(points)
    resp = problem.plant.freqresp(samples, w)
    P0 = problem.nominal_plant()
    return Templates(frequencies=w, samples=samples, parameter_names=tuple(problem.plant.names), response=resp,
                     nominal=P0.freqresp(w), nominal_phase_deg=continuous_phase_deg(P0, w))
