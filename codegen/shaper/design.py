"""The designed shaper of a design: stages per mode, the convolved sequence, the discrete forms.

:func:`design_shaper` reads a :class:`~codegen.design.Design` with a ``[shaper]``
table and returns a :class:`ShaperDesign`, an immutable value holding

* the modes (with where they came from) and the type chosen for each,
* one continuous stage per mode and their convolution (coincident impulses merged),
* the discrete stages at the shaper period (the cascade) and their discrete
  convolution (the sparse form), by the design's grid method.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from codegen.errors import DesignError, Problem
from codegen.shaper.family import SHAPERS, ShaperOptions, shaper
from codegen.shaper.grid import GRID_METHODS, DiscreteShaper, GridError, convolve_discrete, discretize
from codegen.shaper.modes import ShaperMode, design_modes
from codegen.shaper.multimode import convolve
from codegen.shaper.sequence import ImpulseSequence
from codegen.shaper.vibration import SensitivityCurve, frequency_sensitivity

__all__ = ["ShaperDesign", "design_shaper", "design_from_modes", "discretize_stages", "buffer_samples"]


def discretize_stages(stages: Sequence[ImpulseSequence], modes: Sequence[ShaperMode], types: Sequence[str],
                      options: ShaperOptions, *, period_s: float, decimation: int, method: str):
    """Discretize each stage at its mode and convolve: ``(sparse, stages)``.

    Parameters
    ----------
    stages, modes, types
        One continuous stage (amplitudes -, times s), its mode (wn rad/s, zeta -) and type per mode.
    options : ShaperOptions
        Gives the derivatives the exact method keeps for each type.
    period_s : float
        Shaper period (s).
    decimation : int
        Shaper period / control period (-).
    method : str
        Grid method, one of :data:`codegen.shaper.grid.GRID_METHODS`.
    """
    discrete = tuple(
        discretize(st, period_s, method, decimation=decimation, mode=(m.wn, m.zeta),
                   derivatives=SHAPERS[t].derivatives(options))
        for st, m, t in zip(stages, modes, types))
    return convolve_discrete(discrete), discrete


def buffer_samples(sparse: DiscreteShaper, stages: Sequence[DiscreteShaper], structure: str) -> int:
    """Delay-line memory (samples) of a structure: one line for ``"sparse"``, one per stage for ``"cascade"``."""
    if structure == "sparse":
        return sparse.buffer_samples
    return sum(s.buffer_samples for s in stages)


@dataclass(frozen=True)
class ShaperDesign:
    """A designed multi-mode shaper.

    Attributes
    ----------
    modes : tuple of ShaperMode
        Design modes (wn rad/s, zeta -, source ``"computed"``/``"explicit"``), sorted as given.
    types : tuple of str
        Shaper type of each mode.
    options : ShaperOptions
    stages : tuple of ImpulseSequence
        Continuous stage of each mode (amplitudes -, times s).
    amplitudes : tuple of float
        Convolved continuous sequence (-), coincident impulses merged, summing to 1.
    times : tuple of float
        Its impulse times (s), from 0.
    duration_s : float
        Time of its last impulse (s): the sum of the stages' durations.
    discrete : DiscreteShaper
        The sparse discrete shaper: the discrete convolution of ``discrete_stages``.
    discrete_stages : tuple of DiscreteShaper
        One discrete shaper per mode (the cascade).
    grid_method : str
    structure : str
        ``"sparse"`` or ``"cascade"``: the form the code generator emits.
    control_period_s : float
        Control period (s); the shaper period is ``discrete.decimation`` times it.
    """

    modes: tuple[ShaperMode, ...]
    types: tuple[str, ...]
    options: ShaperOptions
    stages: tuple[ImpulseSequence, ...]
    amplitudes: tuple[float, ...]
    times: tuple[float, ...]
    duration_s: float
    discrete: DiscreteShaper
    discrete_stages: tuple[DiscreteShaper, ...]
    grid_method: str
    structure: str
    control_period_s: float

    # ------------------------------------------------------------ accessors
    @property
    def sequence(self) -> ImpulseSequence:
        """The convolved continuous sequence as one value."""
        return ImpulseSequence(self.amplitudes, self.times)

    @property
    def period_s(self) -> float:
        """Shaper sample period (s)."""
        return self.discrete.period_s

    @property
    def decimation(self) -> int:
        """Shaper period / control period (-)."""
        return self.discrete.decimation

    @property
    def centroid_s(self) -> float:
        """Mean delay of the convolved sequence (s)."""
        return self.sequence.centroid_s

    def buffer_samples(self, structure: str | None = None) -> int:
        """Delay-line memory (samples) of ``structure`` (default: the design's)."""
        return buffer_samples(self.discrete, self.discrete_stages, structure or self.structure)

    @property
    def c_stages(self) -> tuple[DiscreteShaper, ...]:
        """The discrete stages the generated C runs: the cascade's, or the sparse form as one stage."""
        return self.discrete_stages if self.structure == "cascade" else (self.discrete,)

    @property
    def filter_form(self):
        """What the code generator and the simulator run: ``discrete`` (sparse) or ``discrete_stages`` (cascade)."""
        return self.discrete if self.structure == "sparse" else self.discrete_stages

    def streaming(self):
        """A :class:`~codegen.shaper.filtering.StreamingShaper` of :attr:`filter_form` (float64, per control step)."""
        from codegen.shaper.filtering import StreamingShaper

        return StreamingShaper(self.filter_form)

    def shape(self, reference, *, initial: float = 0.0):
        """Shape a reference sampled at the control period (m) with :attr:`filter_form`; returns m.

        Same timing contract as :func:`codegen.shaper.filtering.apply_at_control_rate`.
        """
        from codegen.shaper.filtering import apply_at_control_rate

        return apply_at_control_rate(self.filter_form, reference, initial=initial)

    # ------------------------------------------------------------ analysis
    def residual_vibration(self) -> list[dict]:
        """V (-) at each design mode: continuous, discrete sparse and discrete cascade (product of stages)."""
        rows = []
        for m in self.modes:
            cascade = float(np.prod([s.residual_vibration(m.wn, m.zeta) for s in self.discrete_stages]))
            rows.append({**m.to_dict(), "continuous": self.sequence.residual_vibration(m.wn, m.zeta),
                         "discrete": self.discrete.residual_vibration(m.wn, m.zeta), "discrete_cascade": cascade})
        return rows

    def discretized(self, method: str, period_s: float | None = None):
        """The shaper on another grid: ``(sparse, stages)`` for ``method`` at ``period_s`` (s).

        ``period_s`` defaults to the design's shaper period and must be a whole
        multiple of the control period.
        """
        period = self.period_s if period_s is None else float(period_s)
        dec = round(period / self.control_period_s)
        if dec < 1 or abs(period / self.control_period_s - dec) > 1e-9 * dec:
            raise ValueError(f"period {period:g} s is not a whole multiple of the control period "
                             f"{self.control_period_s:g} s")
        return discretize_stages(self.stages, self.modes, self.types, self.options, period_s=period,
                                 decimation=int(dec), method=method)

    def discretization_table(self, periods_s: Sequence[float] | None = None) -> list[dict]:
        """Each grid method at each period (s): tap counts and V (-) at every design mode.

        Rows: ``{period_s, method, taps_sparse, taps_cascade, span_samples,
        residual_vibration: [{wn, zeta, discrete, discrete_cascade}]}``, or
        ``{period_s, method, error}`` for a method that cannot realize the grid
        (``exact`` finds no positive taps on a coarse grid): the table compares
        every method, the design's own among them, so one that fails is a row
        that says why rather than an exception that hides the others.
        """
        rows = []
        for period in (periods_s or [self.period_s]):
            for method in GRID_METHODS:
                try:
                    sparse, stages = self.discretized(method, period)
                except GridError as exc:
                    rows.append({"period_s": float(period), "method": method, "error": str(exc)})
                    continue
                vib = []
                for m in self.modes:
                    casc = float(np.prod([s.residual_vibration(m.wn, m.zeta) for s in stages]))
                    vib.append({"wn": m.wn, "zeta": m.zeta, "discrete": sparse.residual_vibration(m.wn, m.zeta),
                                "discrete_cascade": casc})
                rows.append({"period_s": sparse.period_s, "method": method, "taps_sparse": len(sparse.taps),
                             "taps_cascade": sum(len(s.taps) for s in stages), "span_samples": sparse.span_samples,
                             "residual_vibration": vib})
        return rows

    def frequency_sensitivity(self, frequencies_rad_s=None, *, tolerance: float | None = 0.05) -> SensitivityCurve:
        """V (-) of the convolved continuous sequence over frequency (rad/s), one curve per design damping.

        Default frequencies: 0.2 to 2 times the highest design mode, log-spaced.
        """
        if frequencies_rad_s is None:
            lo = 0.3 * min(m.wn for m in self.modes)
            hi = 1.6 * max(m.wn for m in self.modes)
            frequencies_rad_s = np.geomspace(lo, hi, 1500)
        return frequency_sensitivity(self.sequence, frequencies_rad_s, sorted({m.zeta for m in self.modes}),
                                     marks=tuple((m.wn, m.zeta) for m in self.modes), tolerance=tolerance,
                                     title="Residual vibration of the convolved shaper")

    def plot(self, path) -> None:
        """PNG of the impulse sequence: continuous (stems) and on the grid (sparse taps)."""
        from codegen.shaper.plots import plot_impulses

        plot_impulses(self, path)


def design_from_modes(modes: Sequence[ShaperMode], types: Sequence[str], options: ShaperOptions | None = None, *,
                      control_period_s: float, decimation: int = 1, grid_method: str = "exact",
                      structure: str = "cascade", max_buffer_samples: int | None = None,
                      layout: str = "compact") -> ShaperDesign:
    """Design a multi-mode shaper from modes and types (pure; no design file).

    Parameters
    ----------
    modes : sequence of ShaperMode (or Mode)
        Design modes (wn rad/s, zeta -).
    types : sequence of str
        One shaper type per mode (see :data:`codegen.shaper.family.SHAPERS`).
    options : ShaperOptions
    control_period_s : float
        Control period (s).
    decimation : int
        Shaper period / control period (-).
    grid_method, structure : str
    max_buffer_samples : int, optional
        Raise when the structure needs more delay-line memory (samples).
    layout : str
        ``"compact"`` or ``"mirrored"`` (:data:`codegen.design.shaper_section.LAYOUTS`): the C's
        storage of the delay lines, which the ``max_buffer_samples`` check counts (the mirrored
        layout stores each sample twice); the designed shaper does not depend on it.

    Raises
    ------
    DesignError
        ``shaper.max_buffer_samples`` too small for the shaper, or ``shaper.grid_method``
        ``"exact"`` impossible on this grid.
    """
    options = options or ShaperOptions()
    modes = tuple(m if isinstance(m, ShaperMode) else ShaperMode(m.wn, m.zeta, "explicit") for m in modes)
    types = tuple(types)
    if len(types) != len(modes):
        raise ValueError(f"need one shaper type per mode; got {len(types)} types for {len(modes)} modes")
    stages = tuple(shaper(t, m.wn, m.zeta, options) for t, m in zip(types, modes))
    seq = convolve(stages)
    period = control_period_s * decimation
    try:
        sparse, dstages = discretize_stages(stages, modes, types, options, period_s=period, decimation=decimation,
                                            method=grid_method)
    except GridError as exc:
        raise DesignError.single("shaper.grid_method", grid_method, f"'linear' or 'nearest' ({exc})") from None
    if max_buffer_samples is not None:
        copies = 2 if layout == "mirrored" else 1
        need = copies * buffer_samples(sparse, dstages, structure)
        if need > max_buffer_samples:
            stored = (" stored twice (shaper.layout = 'mirrored'; 'compact' needs half)" if copies == 2 else "")
            raise DesignError.single(
                "shaper.max_buffer_samples", max_buffer_samples,
                f"at least {need} samples: the {structure} shaper{stored} spans {sparse.span_samples} periods of "
                f"{period:g} s ({sparse.span_samples * period:g} s); raise the limit, lengthen shaper.period_s "
                f"or choose shorter types")
    return ShaperDesign(modes=modes, types=types, options=options, stages=stages, amplitudes=seq.amplitudes,
                        times=seq.times, duration_s=seq.times[-1], discrete=sparse, discrete_stages=dstages,
                        grid_method=grid_method, structure=structure, control_period_s=control_period_s)


def design_shaper(design) -> ShaperDesign:
    """Design the shaper a design file asks for.

    Parameters
    ----------
    design : codegen.design.Design
        With ``design.shaper`` set (a :class:`~codegen.design.shaper_section.ShaperSpec`).

    Raises
    ------
    DesignError
        No ``[shaper]`` table, a ``type`` list whose length is not the number of
        modes, a shaper longer than ``shaper.max_buffer_samples``, or modes that
        cannot be computed.
    """
    spec = design.shaper
    if spec is None:
        raise DesignError.single("shaper", Problem.MISSING, "a [shaper] table to design a shaper from")
    modes = design_modes(design, spec)
    types = spec.types_for(len(modes))
    if types is None:
        raise DesignError.single("shaper.type", list(spec.types),
                                 f"one type, or a list of {len(modes)} types (one per {spec.mode_source} mode)")
    return design_from_modes(modes, types, spec.options, control_period_s=design.sampling.control_period_s,
                             decimation=spec.decimation, grid_method=spec.grid_method, structure=spec.structure,
                             max_buffer_samples=spec.max_buffer_samples, layout=spec.layout)
