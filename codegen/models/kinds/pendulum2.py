"""Plant kind ``pendulum2``: the paper's two-stage pendulum crane (:mod:`codegen.models.pendulum`).

Its signals are fixed by the model: the input is the slider force, the outputs the
slider position, the payload position and the two link angles. Its parameters are
Table 1 of the paper, every one fixed except the payload mass ``mp``, uncertain over
``[plant.payload] mass_range_kg`` (the payload inertia ``Jp`` scaling with it when
``inertia_scales_with_mass``). The simulator keeps its own kernel (no :meth:`symbolic`),
and the QFT design model to the slider is the paper's Eq 8 (:func:`lumped_mass_plant`,
M and c within +-``plant.design_model.uncertainty``), so the pendulum's results do not move.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from codegen.models.kinds.base import LinearPlant, PlantModel, Signal
from codegen.models.pendulum import PARAMETER_UNITS, PendulumParameters
from codegen.uncertain import Parameter, UncertainPlant

__all__ = ["INPUT", "STATES", "OUTPUTS", "Pendulum2Plant"]

INPUT = Signal("force", "N")
STATES = (Signal("x", "m"), Signal("theta1", "rad"), Signal("theta2", "rad"),
          Signal("x_dot", "m/s"), Signal("theta1_dot", "rad/s"), Signal("theta2_dot", "rad/s"))
OUTPUTS = (Signal("slider", "m"), Signal("payload", "m"), Signal("theta1", "rad"), Signal("theta2", "rad"))


class Pendulum2Plant(PlantModel):
    """The two-stage pendulum of a design's ``[plant]`` (``model = "pendulum2"``).

    Parameters
    ----------
    parameters : PendulumParameters
        Table 1 at the nominal payload (SI units).
    variant : str
        ``"paper"`` or ``"relative"`` (:data:`codegen.models.pendulum.VARIANTS`).
    payload_range_kg : tuple of float or None
        (min, max) payload mass (kg); None: the payload is known (``mp`` fixed).
    inertia_scales_with_mass : bool
        Whether Jp scales in proportion to the payload mass.
    design_model_uncertainty : float
        Relative half-width of Eq 8's M and c ranges (-).
    """

    kind = "pendulum2"

    def __init__(self, parameters: PendulumParameters, variant: str = "paper",
                 payload_range_kg: tuple[float, float] | None = None, inertia_scales_with_mass: bool = True,
                 design_model_uncertainty: float = 0.1):
        self.pendulum = parameters
        self.variant = variant
        self.payload_range_kg = payload_range_kg
        self.inertia_scales_with_mass = inertia_scales_with_mass
        self.design_model_uncertainty = design_model_uncertainty
        self.spec: object | None = None          # the PlantSpec it was built from (from_spec)
        values = parameters.as_dict()
        params = []
        for name in PendulumParameters.names():
            lo = hi = values[name]
            if name == "mp" and payload_range_kg is not None:
                lo, hi = payload_range_kg
            params.append(Parameter(name, values[name], lo, hi, PARAMETER_UNITS[name]))
        self.parameters = tuple(params)
        self.input = INPUT
        self.states = STATES
        self.outputs = OUTPUTS

    @classmethod
    def from_spec(cls, spec) -> Pendulum2Plant:
        """From a :class:`codegen.design.schema.PlantSpec` (read by attribute: this layer knows no schema)."""
        payload = spec.payload
        model = cls(spec.parameters, spec.variant, payload.mass_range_kg if payload is not None else None,
                    payload.inertia_scales_with_mass if payload is not None else True, spec.design_model_uncertainty)
        model.spec = spec
        return model

    def pendulum_parameters(self, values: dict[str, float] | None = None) -> PendulumParameters:
        """Table 1 at ``values`` (names of :attr:`parameters`; missing ones nominal), for the simulator.

        A payload mass ``mp`` scales ``Jp`` with it (when ``inertia_scales_with_mass``) unless ``Jp``
        is given too; every other value given replaces the nominal one.
        """
        values = dict(values or {})
        p = self.pendulum
        if "mp" in values:
            p = p.with_payload(float(values.pop("mp")), scale_inertia=self.inertia_scales_with_mass)
        return replace(p, **{k: float(v) for k, v in values.items()}) if values else p

    def held_ratio(self, measured: str, vibration: str, values: dict[str, float] | None = None) -> float:
        """1 for the slider and the payload: the links hang straight at rest, the payload under the slider
        (exactly, not through a linearization, so that the pendulum's metrics are those of before)."""
        if {measured, vibration} <= {"slider", "payload"}:
            return 1.0
        return super().held_ratio(measured, vibration, values)

    def linearize(self, values: dict[str, float] | None = None) -> LinearPlant:
        """The linearization about the hanging rest (:func:`codegen.models.linear.linear_model`).

        A, B are the state space of :meth:`LinearModel.state_space`; C holds one row per output of
        :data:`OUTPUTS` (slider and payload position as there, the two angles), D is zero.
        """
        from codegen.models.linear import linear_model

        A, B, C3, _ = linear_model(self.pendulum_parameters(values), self.variant).state_space()
        n = A.shape[0]
        C = np.vstack([C3[0], C3[1], np.eye(n)[1], np.eye(n)[2]])
        return LinearPlant(A, B, C, np.zeros((len(OUTPUTS), 1)), STATES, OUTPUTS)

    def design_plant(self, output: str) -> UncertainPlant:
        """Eq 8 (the lumped-mass model of the paper) to the slider; the linearization over mp to another output."""
        self.output(output)
        if output == "slider":
            from codegen.models.design_model import lumped_mass_plant

            return lumped_mass_plant(self.pendulum, self.design_model_uncertainty)
        from codegen.models.kinds.linearized import LinearizedDesignPlant

        return LinearizedDesignPlant.of(self, output)

    def sample_pendulums(self, n: int, seed: int) -> tuple[list[PendulumParameters], dict[str, np.ndarray]]:
        """The Monte Carlo's pendulums (:mod:`codegen.report.montecarlo`): the payload over its range and
        Eq 8's M and c by factors k_M, k_c in [1 - u, 1 + u].

        ``k_M`` scales the slider and both links (m, m1, m2) and their inertias (J1, J2), the payload
        having its own range; ``k_c`` the slider friction. Returns the pendulums and the sampled arrays
        ``payload_mass_kg``, ``k_M``, ``k_c``, ``lumped_mass_kg``, ``slider_friction_ns_per_m``.
        """
        rng = np.random.default_rng(seed)
        # A fixed axis (no payload range) draws nothing, as a study holds it (codegen.studies.sampling).
        drawn = {a.name: rng.uniform(a.min, a.max, n) if a.min < a.max else np.full(n, float(a.min))
                 for a in self.study_axes()}
        params = [self.study_point({k: float(v[i]) for k, v in drawn.items()}) for i in range(n)]
        mp, k_m, k_c = drawn["mp"], drawn["k_M"], drawn["k_c"]
        samples = {"payload_mass_kg": mp, "k_M": k_m, "k_c": k_c,
                   "lumped_mass_kg": np.array([p.total_mass for p in params]),
                   "slider_friction_ns_per_m": np.array([p.c for p in params])}
        return params, samples

    def study_axes(self) -> tuple[Parameter, ...]:
        """The payload mass ``mp`` over its range (kg; fixed at its value without one) and Eq 8's factors
        ``k_M`` and ``k_c`` (-) in [1 - u, 1 + u], in the order :meth:`sample_pendulums` draws them."""
        p0 = self.pendulum
        u = self.design_model_uncertainty
        lo, hi = self.payload_range_kg if self.payload_range_kg is not None else (p0.mp, p0.mp)
        return (Parameter("mp", p0.mp, lo, hi, PARAMETER_UNITS["mp"]),
                Parameter("k_M", 1.0, 1.0 - u, 1.0 + u, "-"),
                Parameter("k_c", 1.0, 1.0 - u, 1.0 + u, "-"))

    def study_point(self, values: dict[str, float]) -> PendulumParameters:
        """Table 1 where the payload is ``mp`` (kg; its inertia scaled with it when the design says so), the
        slider, both links and their inertias scaled by ``k_M`` and the slider friction by ``k_c`` (missing
        values nominal)."""
        p = self.pendulum.with_payload(float(values.get("mp", self.pendulum.mp)),
                                       scale_inertia=self.inertia_scales_with_mass)
        km, kc = float(values.get("k_M", 1.0)), float(values.get("k_c", 1.0))
        return replace(p, m=p.m * km, m1=p.m1 * km, m2=p.m2 * km, J1=p.J1 * km, J2=p.J2 * km, c=p.c * kc)

    def sample(self, n: int, seed: int) -> tuple[list[dict[str, float]], dict[str, np.ndarray]]:
        """Table 1 of each Monte Carlo sample (:meth:`sample_pendulums`) as parameter values."""
        params, samples = self.sample_pendulums(n, seed)
        return [p.as_dict() for p in params], samples
