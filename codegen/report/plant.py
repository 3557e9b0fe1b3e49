"""Section 1, the plant: parameters, variant, linearized modes, and the Eq 8 template (the paper's Figure 7).

Besides the template of the control-design model ``1/(M s^2 + c s)`` with M and
c within +-u (the paper's Figure 7), the section computes, at every frequency,
the *equivalent lumped parameters* of the linearized true model: writing its
X/F as ``1/(M_eq(w) (jw)^2 + c_eq(w) jw)`` gives
``c_eq = Re(1/(jw P))`` and ``M_eq = Im(1/(jw P)) / w``. The true model lies
inside the template at ``w`` exactly when both are within the box, which says
where the paper's "+-10 % covers the difference to Eq 6" holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.models import closed_loop_poles, linear_model, lumped_mass_plant
from codegen.models.closed_loop import Mode, modes_from_poles
from codegen.models.pendulum import PARAMETER_UNITS, VARIANTS
from codegen.report.common import Figure, nichols_phase_deg
from codegen.report.paper import PUBLISHED_MODES

__all__ = ["PlantResult", "compute_plant", "nichols_phase_deg", "TEMPLATE_FREQUENCIES_RAD_S"]

TEMPLATE_FREQUENCIES_RAD_S = (0.1, 1.0, 2.0, 5.0, 100.0)
"""The five frequencies (rad/s) shown on the template chart, as the paper shows five."""


@dataclass(frozen=True)
class VariantModes:
    """Linearized poles and modes of one model variant.

    Attributes
    ----------
    variant : str
    open_loop_poles, closed_loop_poles : ndarray of complex
        Poles (rad/s); closed loop: the x loop closed by G with unity feedback.
    open_loop_modes, closed_loop_modes : list of Mode
        Underdamped pairs (wn rad/s, zeta -), sorted by wn.
    """

    variant: str
    open_loop_poles: np.ndarray
    closed_loop_poles: np.ndarray
    open_loop_modes: list
    closed_loop_modes: list


@dataclass(frozen=True)
class PlantResult:
    """The plant section.

    Attributes
    ----------
    model, variant : str
    parameters : dict
        Name -> value (SI, units in :data:`codegen.models.pendulum.PARAMETER_UNITS`).
    lumped_mass_kg : float
        M = m + m1 + m2 + mp (kg).
    uncertainty : float
        Relative half-width of the M and c ranges (-).
    payload_range_kg : tuple or None
    variants : tuple of VariantModes
        The design's variant first.
    published_modes : tuple of Mode
        The paper's (comparison only).
    template_w : ndarray
        Frequencies of the chart (rad/s).
    template_grid, template_corners : ndarray of complex, shape (plants, frequencies)
        Eq 8 over a 5 x 5 grid and over the 4 corners of the box.
    template_nominal, true_response : ndarray of complex, shape (frequencies,)
        Eq 8 at the nominal point; the linearized true model's X/F.
    w_dense : ndarray
        Frequencies (rad/s) of the equivalent-parameter sweep.
    m_eq_kg, c_eq_ns_per_m : ndarray
        Equivalent lumped mass (kg) and friction (N s/m) of the true model at ``w_dense``.
    """

    model: str
    variant: str
    parameters: dict
    lumped_mass_kg: float
    uncertainty: float
    payload_range_kg: tuple | None
    variants: tuple
    published_modes: tuple
    template_w: np.ndarray
    template_grid: np.ndarray
    template_corners: np.ndarray
    template_nominal: np.ndarray
    true_response: np.ndarray
    w_dense: np.ndarray
    m_eq_kg: np.ndarray
    c_eq_ns_per_m: np.ndarray

    @property
    def nominal_c(self) -> float:
        return float(self.parameters["c"])

    def inside_template(self) -> np.ndarray:
        """Whether the true model lies inside the +-u box at each of ``w_dense`` (bool)."""
        u = self.uncertainty
        m_ok = np.abs(self.m_eq_kg / self.lumped_mass_kg - 1.0) <= u
        c_ok = np.abs(self.c_eq_ns_per_m / self.nominal_c - 1.0) <= u if self.nominal_c else np.zeros_like(m_ok)
        return m_ok & c_ok

    def inside_bands(self) -> list[tuple[float, float]]:
        """Contiguous frequency ranges (rad/s) where the true model is inside the template."""
        inside = self.inside_template()
        bands: list[tuple[float, float]] = []
        start: float | None = None
        prev: float | None = None
        for w, ok in zip(self.w_dense, inside):
            if ok and start is None:
                start = w
            if not ok and start is not None:
                assert prev is not None             # set on the step that set start
                bands.append((float(start), float(prev)))
                start = None
            prev = w
        if start is not None:
            bands.append((float(start), float(self.w_dense[-1])))
        return bands

    def to_dict(self) -> dict:
        def modes(ms):
            return [{"wn_rad_s": m.wn, "zeta": m.zeta} for m in ms]

        def poles(ps):
            return [[float(np.real(p)), float(np.imag(p))] for p in ps]

        at_chart = []
        for i, w in enumerate(self.template_w):
            p = self.true_response[i]
            at_chart.append({"w_rad_s": float(w), "true_model_db": 20 * np.log10(abs(p)),
                             "true_model_phase_deg": float(nichols_phase_deg(p)),
                             "nominal_eq8_db": 20 * np.log10(abs(self.template_nominal[i]))})
        return {
            "model": self.model, "variant": self.variant,
            "parameters": {k: {"value": v, "unit": PARAMETER_UNITS.get(k, "")} for k, v in self.parameters.items()},
            "lumped_mass_kg": self.lumped_mass_kg,
            "design_model_uncertainty": self.uncertainty,
            "payload_mass_range_kg": list(self.payload_range_kg) if self.payload_range_kg else None,
            "variants": {v.variant: {"open_loop_poles": poles(v.open_loop_poles),
                                     "open_loop_modes": modes(v.open_loop_modes),
                                     "closed_loop_poles": poles(v.closed_loop_poles),
                                     "closed_loop_modes": modes(v.closed_loop_modes)} for v in self.variants},
            "closed_loop_modes": modes(self.variants[0].closed_loop_modes),
            "paper_reported": {"closed_loop_modes": modes(self.published_modes)},
            "template": {"frequencies_rad_s": self.template_w, "points": at_chart,
                         "true_model_inside_bands_rad_s": [list(b) for b in self.inside_bands()]},
        }

    def plot(self, folder) -> list[Figure]:
        """Write the template chart and the equivalent-parameter sweep (PNG) into ``folder``."""
        from codegen.report.plots_plant import plot_equivalent_parameters, plot_template

        plot_template(self, folder / "plant_template.png")
        plot_equivalent_parameters(self, folder / "plant_equivalent.png")
        return [
            Figure("plant_template.png",
                   f"Eq 8 template on the Nichols plane (the paper's Figure 7): +-{self.uncertainty:.0%} in M and c, "
                   "corners (4 points, as in the paper) and a 5 x 5 grid, nominal plant (asterisk), and the "
                   "linearized true model (x) at the same frequencies."),
            Figure("plant_equivalent.png",
                   "Equivalent lumped mass and friction of the linearized true model against frequency, relative "
                   "to the nominal M and c; the shaded band is the template's box."),
        ]


def _variant_modes(params, variant: str, controller) -> VariantModes:
    lm = linear_model(params, variant)
    ol = lm.open_loop_poles()
    cl = closed_loop_poles(lm, controller)
    return VariantModes(variant, ol, cl, modes_from_poles(ol), modes_from_poles(cl))


def compute_plant(design) -> PlantResult:
    """The plant section of ``design`` (needs a plant and a controller)."""
    plant = design.plant
    params = plant.parameters
    order = [plant.variant] + [v for v in VARIANTS if v != plant.variant]
    variants = tuple(_variant_modes(params, v, design.controller) for v in order)
    up = lumped_mass_plant(params, plant.design_model_uncertainty)
    w = np.asarray(TEMPLATE_FREQUENCIES_RAD_S, dtype=float)
    grid = up.freqresp(up.grid(5), w)
    corners = up.freqresp(up.grid(2), w)
    nominal = up.freqresp(up.nominal_point()[None, :], w)[0]
    true_tf = linear_model(params, plant.variant).transfer_to_x()
    w_dense = np.geomspace(0.1, 100.0, 600)
    p_dense = true_tf.freqresp(w_dense)
    inv = 1.0 / (1j * w_dense * p_dense)
    return PlantResult(
        model=plant.model, variant=plant.variant, parameters=params.as_dict(), lumped_mass_kg=params.total_mass,
        uncertainty=plant.design_model_uncertainty,
        payload_range_kg=tuple(plant.payload.mass_range_kg) if plant.payload else None,
        variants=variants, published_modes=tuple(Mode(wn, z) for wn, z in PUBLISHED_MODES),
        template_w=w, template_grid=grid, template_corners=corners, template_nominal=nominal,
        true_response=true_tf.freqresp(w), w_dense=w_dense, m_eq_kg=inv.imag / w_dense, c_eq_ns_per_m=inv.real,
    )

