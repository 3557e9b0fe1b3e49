"""The Monte Carlo run over the plant's uncertain parameters.

For a plant of kind ``ode`` or ``lti``, every uncertain parameter is sampled uniform and
independent over its [min, max], seeded (:meth:`PlantModel.sample`). The pendulum's
sampling is its own (:meth:`Pendulum2Plant.sample_pendulums`): the uncertain payload and the
+-u uncertainty of M and c (uniform, independent, seeded; ``u`` =
``plant.design_model.uncertainty``):

* payload mass ``mp`` over ``plant.payload.mass_range_kg`` (nominal when the design gives no
  range), its inertia ``Jp`` scaled with it when ``inertia_scales_with_mass``;
* the paper's "M +-10 %": M = m + m1 + m2 + mp is the lumped mass of Eq 8. The payload
  already has its own range, so the factor ``k_M`` in [1 - u, 1 + u] scales the *rest* of
  M, the slider and both links (m, m1, m2), together with the links' inertias J1 and J2
  (same geometry, inertia proportional to mass). The lumped M of each sample is reported;
  its spread is wider than +-u because the payload range adds to it;
* the slider friction ``c`` by a factor ``k_c`` in [1 - u, 1 + u] (the joints' c1, c2 stay).

Each sample runs the same reference (a step of the design's amplitude) unshaped and
shaped, with :func:`firmware_sim.batch.simulate_batch` (the float64 batched reference,
equal column by column to the scalar reference, itself bit-identical to the float64 C).
The batch is split into chunks so that a progress bar can follow it. A plant of another kind
is batched the same way (each sample's settling and overshoot measured where its own vibration
output rests: ``PlantModel.held_ratio`` at the sample's parameters), when the batch runs its
sensor and actuator (:func:`batchable`: a position encoder, an output code without a direction
bit); otherwise (a speed encoder, a PWM with a direction bit) each sample runs one closed loop
of :func:`firmware_sim.harness.simulate` with the float64 generated C (bit for bit the float64
reference). The runs are a study on local processes (:func:`codegen.studies.run_study`, what
``codegen study`` runs): the report's figures and a study's rows are the same for the same seed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from codegen.report.quantities import quantities
from codegen.studies.runs import batchable
from codegen.studies.summary import summary_stats

__all__ = ["MonteCarloResult", "sample_parameters", "run_monte_carlo", "summary_stats", "CHUNK_PLANTS"]

CHUNK_PLANTS = 500
"""Plants per :func:`simulate_batch` call (progress granularity against per-call cost)."""

METRICS = ("settling_time_s", "overshoot_pct", "max_abs_u", "rms_payload_accel")

BATCHED = "float64 batched reference (firmware_sim.batch.simulate_batch)"
SCALAR = ("float64 generated C, one closed loop per sample (firmware_sim.harness.simulate; bit for bit the float64 "
          "reference, as codegen verify proves; the batched simulator runs a position encoder and an output code "
          "without a direction bit)")
SCALAR_CHUNK = 25
"""Samples per task of the per-sample runs (progress granularity)."""


def sample_parameters(design, n: int, seed: int):
    """``(params, samples)``: the n sampled plants and a dict of the sampled arrays (see module docstring).

    For the pendulum, ``params`` are PendulumParameters and ``samples`` holds ``payload_mass_kg``,
    ``k_M`` (-), ``k_c`` (-) and the resulting ``lumped_mass_kg`` and ``slider_friction_ns_per_m``
    (the same numbers for the same seed as before plant kinds). For another kind, ``params`` are
    dicts of every parameter's value by name and ``samples`` one array per uncertain parameter,
    by its name (its unit).
    """
    from codegen.models.kinds import Pendulum2Plant

    if design.plant is not None:
        # From the PlantSpec itself: a report variant replaces Design.plant (dataclasses.replace).
        return Pendulum2Plant.from_spec(design.plant).sample_pendulums(n, seed)
    model = getattr(design, "plant_model", None)
    if model is None:
        raise ValueError("a Monte Carlo needs a design with a [plant]")
    return model.sample(n, seed)


@dataclass
class MonteCarloResult:
    """Per-sample metrics, unshaped and shaped.

    Attributes
    ----------
    samples : dict of ndarray
        The sampled factors (see :func:`sample_parameters`).
    metrics : dict
        ``{"unshaped"|"shaped": {metric: ndarray}}``; settling time NaN where a run did not settle.
    seed : int
    duration_s : float
        Length of each run (s).
    amplitude_m : float
        Step height (the reference's unit; m for the pendulum).
    workers : int
    wall_s : float
        Wall time of the batch runs (s).
    plant_steps : int
        Plant control steps simulated (plants x steps x 2 cases).
    """

    samples: dict
    metrics: dict
    seed: int
    duration_s: float
    amplitude_m: float
    workers: int
    wall_s: float
    plant_steps: int
    amplitude_key: str = "amplitude_m"
    runner: str = BATCHED

    @property
    def n(self) -> int:
        return int(len(next(iter(self.samples.values())))) if self.samples else 0

    def settling_ratio(self) -> np.ndarray:
        """Shaped over unshaped settling time of each sample (-)."""
        return self.metrics["shaped"]["settling_time_s"] / self.metrics["unshaped"]["settling_time_s"]

    def to_dict(self) -> dict:
        return {
            "samples": self.n, "seed": self.seed, "duration_s": self.duration_s, self.amplitude_key: self.amplitude_m,
            "controller": self.runner,
            "workers": self.workers,
            "sampled_ranges": {k: [float(np.min(v)), float(np.max(v))] for k, v in self.samples.items()},
            "stats": {case: {m: summary_stats(vals) for m, vals in per.items()} for case, per in self.metrics.items()},
            "settling_ratio_shaped_to_unshaped": summary_stats(self.settling_ratio()),
            "plant_steps": self.plant_steps,
        }

    def timing(self) -> dict:
        """Wall time of the batch runs (s) and per plant step (ns): measured, so not part of :meth:`to_dict`."""
        return {"batch_s": self.wall_s,
                "ns_per_plant_step": self.wall_s / self.plant_steps * 1e9 if self.plant_steps else None}


def run_monte_carlo(design, n: int, *, seed: int = 0, duration_s: float, workers: int = 2,
                    stream=None) -> MonteCarloResult:
    """Sample ``n`` plants and run each unshaped and shaped for ``duration_s`` (s); progress on ``stream``.

    The runs are a study (:func:`codegen.studies.run_study`: the same points for the same seed, the same
    executor as ``codegen study``), in chunks of :data:`CHUNK_PLANTS` batched plants or
    :data:`SCALAR_CHUNK` generated-C loops.
    """
    from codegen.studies import run_study

    q = quantities(design)
    _, samples = sample_parameters(design, n, seed)
    batched = batchable(design)
    t0 = time.perf_counter()
    study = run_study(design, n, seed=seed, workers=workers, duration_s=duration_s, shapers=("none", "design"),
                      chunk_runs=CHUNK_PLANTS if batched else SCALAR_CHUNK, progress=stream, label="monte carlo")
    wall = time.perf_counter() - t0
    keys = q.metric_keys       # the study's METRICS, the RMS named as the report names it
    metrics = {case: {k: study.metrics[c, :, j] for j, k in enumerate(keys)}
               for c, case in enumerate(("unshaped", "shaped"))}
    from firmware_sim.scenarios import step_count

    steps = step_count(duration_s, design.sampling.control_period_s)
    return MonteCarloResult(samples, metrics, seed, duration_s, design.simulation.amplitude, workers, wall,
                            2 * n * steps, q.amplitude_key, BATCHED if batched else SCALAR)
