"""One task of a study: a chunk of sampled points run in closed loop for one shaper case.

The same function runs in this process, in a forked local process or on a Dask worker,
so the rows do not depend on where it ran: each run is a column of the batched float64
reference (elementwise, equal to a scalar run bit for bit) or, where the batch does not
model the design's sensor or actuator, one closed loop of the float64 generated C
(bit for bit the float64 reference). Neither depends on which other points share the chunk.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from codegen.design import Design
    from firmware_sim.scenarios import Scenario

__all__ = ["Case", "StudyContext", "run_chunk", "batchable", "METRICS"]

METRICS = ("settling_time_s", "overshoot_pct", "max_abs_u", "rms_vibration_accel")
"""The metrics of every run, in column order (definitions of :mod:`firmware_sim.metrics`, on the vibration
output): 3 % settling time (s; NaN when the run did not settle), overshoot (%), peak |plant input| (the
input's unit), RMS second derivative of the vibration output (its unit per s^2)."""


@dataclass(frozen=True)
class Case:
    """One shaper case of a study.

    Attributes
    ----------
    name : str
        ``"none"`` (the reference unshaped), ``"design"`` (the design's own shaper) or a shaper type.
    design : Design
        The design the case runs (a relabelled variant for another shaper type).
    shaped : bool
    batched : bool
        Whether the batched reference runs it (a position encoder and an output code without a direction
        bit), else one generated-C loop per point.
    """

    name: str
    design: Design
    shaped: bool
    batched: bool


@dataclass(frozen=True)
class StudyContext:
    """What every task of a study shares (sent to each worker once).

    Attributes
    ----------
    cases : tuple of Case
    model : PlantModel
        Maps a point's axis values to the simulator's parameters (:meth:`PlantModel.study_point`).
    axes : tuple of str
        The axis names, in the column order of a task's values.
    scenario : Scenario
        The reference every run follows (a step of the design's amplitude).
    """

    cases: tuple
    model: Any
    axes: tuple
    scenario: Scenario


def batchable(design, tables=None) -> bool:
    """Whether :func:`firmware_sim.batch.simulate_batch` runs ``design``'s loop as the scalar loop does: the
    pendulum, or a plant read by a position encoder and driven through an output code without a direction bit
    (``tables``: the design's controller tables, when already computed)."""
    if design.plant is not None:
        return True
    if tables is None:
        from codegen.tables import controller_tables

        tables = controller_tables(design)
    return tables.sensor_kind == "encoder" and not tables.sign_bit


_FACTORIES: dict = {}    # design sha256 -> compiled float64 controller factory, per process


def _scalar(case: Case, params, scenario) -> np.ndarray:
    from codegen.proof.controllers import c_controller_factory
    from firmware_sim.harness import simulate

    key = case.design.sha256
    if key not in _FACTORIES:
        _FACTORIES[key] = c_controller_factory(case.design, "float64")
    out = np.empty((len(params), len(METRICS)))
    for i, p in enumerate(params):
        m = simulate(case.design, _FACTORIES[key](), scenario, shaper=case.shaped, params=p).metrics
        out[i] = [np.nan if m[k] is None else m[k] for k in METRICS]
    return out


def run_chunk(context: StudyContext, case_index: int, values: np.ndarray) -> np.ndarray:
    """The metrics (rows x :data:`METRICS`) of the points ``values`` (rows x axes) for case ``case_index``."""
    from firmware_sim.batch import simulate_batch

    case = context.cases[case_index]
    params = [context.model.study_point(dict(zip(context.axes, (float(v) for v in row)))) for row in values]
    if not case.batched:
        return _scalar(case, params, context.scenario)
    r = simulate_batch(case.design, params, context.scenario, shaper=case.shaped, workers=1)
    return np.column_stack([r.settling_time_s, r.overshoot_pct, r.max_abs_u, r.rms_vibration_accel]).astype(float)
