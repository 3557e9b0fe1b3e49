"""PNG plots of shaper results (matplotlib, Agg backend). Called by the results' ``plot`` methods."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_impulses", "plot_sensitivity", "plot_robustness", "plot_schedule_vibration"]


def _figure(rows: int = 1, height: float = 3.2):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, 1, figsize=(8, height * rows), squeeze=False)
    return plt, fig, axes[:, 0]


def _save(plt, fig, path) -> None:
    fig.tight_layout()
    fig.savefig(path, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)


def plot_impulses(design, path) -> None:
    """The convolved continuous sequence (s, -) above the sparse discrete shaper on its grid."""
    plt, fig, (ax1, ax2) = _figure(2)
    ax1.stem(design.times, design.amplitudes, basefmt=" ")
    ax1.set_title(f"Continuous shaper: {len(design.amplitudes)} impulses, {design.duration_s:.4g} s "
                  f"({' + '.join(design.types)})")
    ax1.set_ylabel("amplitude (-)")
    d = design.discrete
    ax2.stem(np.asarray(d.delays) * d.period_s, d.amplitudes, basefmt=" ", markerfmt="C1o", linefmt="C1-")
    ax2.set_title(f"On the grid: {len(d.taps)} taps, period {d.period_s:g} s, method {d.method}")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("amplitude (-)")
    _save(plt, fig, path)


def plot_sensitivity(curve, path) -> None:
    """V against frequency (rad/s) or damping (-), design modes marked, tolerance drawn."""
    plt, fig, (ax,) = _figure(1, 4.0)
    for p, v in zip(curve.parameters, curve.vibration):
        label = f"zeta = {p:.3g}" if curve.variable == "frequency" else f"wn = {p:.3g} rad/s"
        ax.plot(curve.x, v, label=label)
    for wn, zeta in curve.marks:
        x = wn if curve.variable == "frequency" else zeta
        ax.axvline(x, color="k", ls=":", lw=0.8)
    if curve.tolerance is not None:
        ax.axhline(curve.tolerance, color="r", ls="--", lw=0.8, label=f"tolerance {curve.tolerance:g}")
    if curve.variable == "frequency":
        ax.set_xscale("log")
        ax.set_xlabel("frequency (rad/s)")
    else:
        ax.set_xlabel("damping ratio (-)")
    ax.set_ylabel("residual vibration V (-)")
    ax.set_title(curve.title or "Shaper sensitivity")
    ax.legend(fontsize=8)
    _save(plt, fig, path)


def plot_robustness(table, path) -> None:
    """Closed-loop wn (rad/s) against payload mass (kg), and each candidate's worst V (-) against mass."""
    plt, fig, (ax1, ax2) = _figure(2, 3.6)
    m = table.masses_kg
    for k in range(table.wn_rad_s.shape[1]):
        ax1.plot(m, table.wn_rad_s[:, k], label=f"mode {k + 1}")
    for dm in table.design_modes:
        ax1.axhline(dm.wn, color="k", ls=":", lw=0.8)
    ax1.axvline(table.nominal_mass_kg, color="grey", lw=0.8)
    ax1.set_yscale("log")
    ax1.set_ylabel("closed-loop wn (rad/s)")
    ax1.set_title("Closed-loop modes against payload mass (dotted: design modes)")
    ax1.legend(fontsize=8)
    for c in table.candidates:
        ax2.plot(m, c.vibration.max(axis=1), label=f"{c.name} ({c.duration_s:.3g} s)")
    ax2.plot(m, table.designed_discrete_vibration.max(axis=1), "k--", lw=1.2, label="designed, discrete")
    ax2.axhline(table.tolerance, color="r", ls="--", lw=0.8, label=f"tolerance {table.tolerance:g}")
    ax2.set_yscale("log")
    ax2.set_xlabel("payload mass (kg)")
    ax2.set_ylabel("worst V over the modes (-)")
    title = "Residual vibration against payload mass"
    if table.recommendation:
        title += f"; recommended: {table.recommendation.candidate.name}"
    ax2.set_title(title)
    ax2.legend(fontsize=7, ncol=2)
    _save(plt, fig, path)


def plot_schedule_vibration(sv, path) -> None:
    """Each shaper's worst V (-) over the modes against the scheduled parameter: the scheduled shaper
    (grid points marked) beside the fixed ones designed at the nominal modes."""
    plt, fig, (ax,) = _figure(1, 4.0)
    styles = {"scheduled": dict(color="C0", lw=2.0)}
    for k, (name, v) in enumerate(sv.curves.items()):
        ax.plot(sv.values, np.maximum(v, 1e-6), label=f"{name} ({sv.durations_s[name]:.3g} s)",
                **styles.get(name, dict(color=f"C{k + 1}", lw=1.2)))
    for p in sv.points:
        ax.axvline(p, color="C0", ls=":", lw=0.7)
    ax.axvline(sv.nominal, color="grey", lw=0.8)
    ax.axhline(sv.tolerance, color="r", ls="--", lw=0.8, label=f"tolerance {sv.tolerance:g}")
    ax.set_yscale("log")
    ax.set_xlabel(f"{sv.parameter} ({sv.unit})")
    ax.set_ylabel("worst V over the modes (-)")
    ax.set_title(f"Residual vibration against {sv.parameter}: the scheduled shaper (its grid dotted) and fixed ones")
    ax.legend(fontsize=8)
    _save(plt, fig, path)
