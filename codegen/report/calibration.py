"""The calibration graph of ``codegen identify --plot``: for each measured output, its spectrum, the fitted
model's, and the predicted spectrum of the response under a shaper designed from the identified modes, with
the modes marked (the graph Klipper draws after its resonance test, for any plant)."""

from __future__ import annotations

from codegen.design import Design
from codegen.sysid import Identification, Trace

__all__ = ["calibration_shaper", "plot_calibration"]


def calibration_shaper(design: Design, ident: Identification, min_energy: float):
    """The continuous impulse sequence ``(amplitudes, times)`` designed from the identified modes that carry at
    least ``min_energy`` of the vibration (-), of the design's shaper type(s) (ZVD without a ``[shaper]`` table),
    or None when no mode does; with the type(s) used."""
    from codegen.shaper.design import design_from_modes
    from codegen.shaper.family import ShaperOptions
    from codegen.shaper.modes import ShaperMode

    modes = [ShaperMode(m.wn_rad_s, m.zeta, "explicit") for m in ident.modes if m.energy >= min_energy]
    if not modes:
        return None, ()
    spec = design.shaper
    if spec is None:
        types, options = ("zvd",) * len(modes), ShaperOptions()
    else:   # the file's list of types fits its own modes: for another count, its first type on every mode
        types, options = spec.types_for(len(modes)) or (spec.types[0],) * len(modes), spec.options
    sd = design_from_modes(modes, types, options, control_period_s=design.sampling.control_period_s)
    return (sd.amplitudes, sd.times), tuple(types)


def plot_calibration(design: Design, trace: Trace, ident: Identification, path, *, min_energy: float) -> None:
    """Write the calibration graph of ``ident`` fitted to ``trace`` as a PNG (atomically, reproducibly); the shaped
    prediction is designed for the modes carrying at least ``min_energy`` of the vibration (-)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from codegen.sysid.spectrum import calibration_spectra
    from firmware_sim.plots import save_figure

    shaper, types = calibration_shaper(design, ident, min_energy)
    n = len(trace.output_names)
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 2.8 + 2.2 * n), squeeze=False)
    top = float(ident.fit["max_frequency_rad_s"])
    for i, ax in enumerate(axes[:, 0]):
        sp = calibration_spectra(trace, ident, output=i, shaper=shaper)
        band = (sp.w_rad_s > 0) & (sp.w_rad_s <= 1.2 * top)
        w = sp.w_rad_s[band]
        unit = trace.units.get(sp.output, "")
        ax.semilogy(w, sp.measured[band], color="0.45", lw=1.0, label="measured")
        ax.semilogy(w, sp.model[band], color="tab:blue", lw=1.2,
                    label=f"fitted model (explains {100 * sp.fit_share:.2f} % of the output's energy)")
        if sp.shaped is not None:
            ax.semilogy(w, sp.shaped[band], color="tab:green", lw=1.2,
                        label=f"predicted, shaped ({' + '.join(t.upper() for t in types)} on the modes)")
        for m in ident.modes:
            ax.axvline(m.wn_rad_s, color="tab:red", ls="--", lw=0.8)
            ax.annotate(f"{m.wn_rad_s:.3g} rad/s\nζ {m.zeta:.3g}, {100 * m.energy:.0f} %", (m.wn_rad_s, 1.0),
                        xycoords=("data", "axes fraction"), xytext=(3, -3), textcoords="offset points",
                        fontsize=7, va="top", color="tab:red")
        floor = np.nanmax(sp.measured[band]) * 1e-4 if band.any() else 1e-12
        ax.set_ylim(bottom=max(floor, np.nanmin(sp.measured[band][sp.measured[band] > 0], initial=floor)))
        ax.set_xlim(0.0, 1.2 * top)
        ax.set_ylabel(f"{sp.output}" + (f" ({unit}/√(rad/s))" if unit else " (/√(rad/s))"), fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axes[-1, 0].set_xlabel("frequency (rad/s)")
    fig.suptitle(f"{design.name}: modes identified from {ident.fit['input']} -> {', '.join(trace.output_names)}",
                 fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
