"""Modified designs the report compares against, and a cache of compiled controllers.

A variant is the design with some fields replaced (:func:`dataclasses.replace`),
never a rewritten file: the paper's own shaper (ZVD at the published modes,
``mode_source = "explicit"``), another shaper type, the other model variant.
Its ``sha256`` is derived from the design's and the variant's label so that
generated code and build caches never mistake it for the design itself. The
variants lift the ``shaper.max_buffer_samples`` guard to at least
:data:`VARIANT_MAX_BUFFER_SAMPLES` samples: they are analysed, not flashed.
"""

from __future__ import annotations

from dataclasses import replace

from codegen.design.relabel import VARIANT_MAX_BUFFER_SAMPLES, relabel as _relabel, with_shaper
from codegen.report.paper import PUBLISHED_MODES

__all__ = ["with_shaper", "paper_shaper_design", "with_variant", "ControllerCache", "VARIANT_MAX_BUFFER_SAMPLES"]


def paper_shaper_design(design):
    """The paper's own shaper on this design: one ZVD per published mode (explicit modes), convolved."""
    from codegen.shaper.modes import ShaperMode

    modes = tuple(ShaperMode(wn, z, "explicit") for wn, z in PUBLISHED_MODES)
    return with_shaper(design, "paper's shaper: ZVD at the published modes", mode_source="explicit",
                       explicit_modes=modes, types=("zvd",), types_is_list=False)


def with_variant(design, variant: str):
    """The design on another plant model variant (its shaper then uses that variant's computed modes)."""
    return _relabel(design, f"variant {variant}", plant=replace(design.plant, variant=variant))


class ControllerCache:
    """Compile each design's generated C once per target; hand out fresh controllers.

    Parameters
    ----------
    target : str
        ``"float32"`` or ``"float64"``.
    """

    def __init__(self, target: str):
        self.target = target
        self._factories: dict[str, object] = {}

    def factory(self, design):
        """A function returning fresh compiled controllers of ``design``."""
        from codegen.proof.controllers import c_controller_factory

        key = design.sha256
        if key not in self._factories:
            self._factories[key] = c_controller_factory(design, self.target)
        return self._factories[key]

    def fresh(self, design):
        """A new controller (the generated C of ``design``, compiled with cffi)."""
        return self.factory(design)()
