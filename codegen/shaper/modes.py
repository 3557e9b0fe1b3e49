"""The modes a shaper is designed for, and where they come from.

``"computed"`` modes are the underdamped closed-loop pole pairs of the
linearized plant closed on its measured output with the design's controller G:
the pendulum's variant on the slider (:func:`codegen.models.closed_loop_modes`),
any other plant kind's linearization on ``signals.measured``
(:func:`codegen.models.closed_loop.linear_closed_loop_modes`); the prefilter F
only adds a real pole and does not enter. ``"explicit"`` modes are typed in the design file
(for instance the paper's published ones, which its own data do not
reproduce: ``shared/PAPER_NOTES.md`` item 3).
"""

from __future__ import annotations

from dataclasses import dataclass

from codegen.errors import DesignError
from codegen.models.closed_loop import Mode, closed_loop_modes, linear_closed_loop_modes, linear_closed_loop_poles
from codegen.models.linear import linear_model

__all__ = ["ShaperMode", "MODE_SOURCES", "computed_modes", "kind_modes", "design_modes", "pendulum_loop"]

MODE_SOURCES = ("computed", "explicit", "identified")


@dataclass(frozen=True)
class ShaperMode(Mode):
    """A mode the shaper is designed for.

    Attributes
    ----------
    wn : float
        Natural frequency (rad/s).
    zeta : float
        Damping ratio (-).
    source : str
        ``"computed"`` (closed-loop modes of the linearized plant with G) or ``"explicit"`` (design file).
    """

    source: str = "computed"

    def to_dict(self) -> dict:
        return {"wn": self.wn, "zeta": self.zeta, "source": self.source}


def computed_modes(params, variant: str, controller) -> list[ShaperMode]:
    """Closed-loop modes of the linearized plant (``params``, ``variant``) with ``controller``, sorted by wn."""
    return [ShaperMode(m.wn, m.zeta, "computed") for m in closed_loop_modes(linear_model(params, variant), controller)]


def kind_modes(plant_model, controller, output: str, values: dict[str, float] | None = None) -> list[ShaperMode]:
    """Closed-loop modes of ``plant_model`` linearized at ``values`` (missing: nominal), closed on ``output``."""
    return [ShaperMode(m.wn, m.zeta, "computed")
            for m in linear_closed_loop_modes(plant_model.linearize(values), controller, output)]


def pendulum_loop(design) -> bool:
    """Whether the design's loop is the pendulum's own (a pendulum2 plant closed on the slider): its modes
    come from :func:`computed_modes`, exactly as before plant kinds; else from :func:`kind_modes`."""
    signals = getattr(design, "signals", None)
    return design.plant is not None and (signals is None or signals.measured.name == "slider")


def design_modes(design, spec) -> list[ShaperMode]:
    """The modes the design's shaper is designed for (explicit ones, or computed from plant and G).

    Raises
    ------
    DesignError
        ``shaper.mode_source`` is ``"computed"`` but the design has no plant or
        no controller, the closed loop is unstable, or it has no underdamped mode.
    """
    if spec.mode_source in ("explicit", "identified"):      # typed in the file, or written by codegen identify
        return list(spec.explicit_modes)
    model = getattr(design, "plant_model", None)
    if (design.plant is None and model is None) or design.controller is None:
        raise DesignError.single("shaper.mode_source", spec.mode_source,
                                 "'explicit' (with shaper.explicit_modes): this design has no [plant] and "
                                 "[controller] to compute closed-loop modes from")
    from codegen.models import closed_loop_poles

    if pendulum_loop(design):
        poles = closed_loop_poles(linear_model(design.plant.parameters, design.plant.variant), design.controller)
    else:
        assert model is not None            # no pendulum loop: the design has a plant of another kind
        poles = linear_closed_loop_poles(model.linearize(), design.controller, design.signals.measured.name)
    worst = max(poles, key=lambda p: p.real)
    if worst.real >= 0.0:
        raise DesignError.single("controller", design.controller.to_dict(),
                                 f"a controller that stabilizes the linearized plant (closed-loop pole at "
                                 f"{worst.real:.4g}{worst.imag:+.4g}j rad/s): the shaper is designed from "
                                 f"the closed loop's modes")
    if pendulum_loop(design):
        modes = computed_modes(design.plant.parameters, design.plant.variant, design.controller)
    else:
        modes = kind_modes(model, design.controller, design.signals.measured.name)
    if not modes:
        raise DesignError.single("shaper.mode_source", spec.mode_source,
                                 "'explicit': the closed loop has no underdamped mode to shape")
    return modes
