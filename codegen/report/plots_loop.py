"""Plots of the closed-loop section: Figures 10, 11, 14-16 and the paper's shaper on this model."""

from __future__ import annotations

import numpy as np

from codegen.report.common import fmt
from codegen.report.plotting import envelope, new_figure, save, shade_intervals

__all__ = ["plot_square", "plot_square_force", "plot_operator", "plot_paper_shaper"]


def _settle_text(result) -> str:
    m = result.metrics
    return (f"3 % settling {fmt(m['settling_time_s'], 3, 's', 'not settled')}, overshoot "
            f"{m['overshoot_pct']:.1f} %, max |u| {m['max_abs_u']:.2f} N")


def plot_square(cl, path) -> None:
    """Payload position (m) and reference against time (s): unshaped above, shaped below (Figure 10)."""
    fig, axes = new_figure(2, 1, width=9.5, height=3.0, sharex=True)
    for ax, key, tag in ((axes[0, 0], "unshaped", "(a) without shaping"), (axes[1, 0], "shaped", "(b) with shaping")):
        r = cl.square[key]
        ax.plot(*envelope(r.t, r.reference_m), "k--", lw=1.0, label="reference r")
        if key == "shaped":
            ax.plot(*envelope(r.t, cl.shaped_reference), color="C1", lw=0.9, ls=":", label="shaped reference")
        ax.plot(*envelope(r.t, r.payload_m), "C0", lw=1.3, label="payload")
        ax.set_ylabel("position (m)")
        ax.set_title(f"{tag}: {_settle_text(r)}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[1, 0].set_xlabel("time (s)")
    save(fig, path)


def plot_square_force(cl, path) -> None:
    """Force on the slider (N) against time (s), unshaped and shaped, same scale (Figure 11)."""
    fig, axes = new_figure(2, 1, width=9.5, height=2.6, sharex=True)
    lim = max(float(np.max(np.abs(cl.square[k].force_n))) for k in ("unshaped", "shaped")) * 1.1
    for ax, key, tag in ((axes[0, 0], "unshaped", "(a) without shaping"), (axes[1, 0], "shaped", "(b) with shaping")):
        r = cl.square[key]
        ax.plot(*envelope(r.t, r.force_n), "C3", lw=0.9)
        ax.set_ylim(-lim, lim)
        ax.set_ylabel("force u (N)")
        ax.set_title(f"{tag}: max |u| {r.metrics['max_abs_u']:.3f} N", fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[1, 0].set_xlabel("time (s)")
    save(fig, path)


def plot_operator(cl, path) -> None:
    """Operator trace (Figures 14-16): position (m), payload acceleration (m/s^2), force (N) against time (s)."""
    r = cl.operator
    fig, axes = new_figure(3, 1, width=9.5, height=2.5, sharex=True)
    a, b, c = axes[0, 0], axes[1, 0], axes[2, 0]
    for ax in (a, b, c):
        shade_intervals(ax, r.t, r.shaper_on, label="shaper on")
        ax.grid(True, alpha=0.3)
    a.plot(*envelope(r.t, r.reference_m), "k--", lw=1.0, label="desired (knob)")
    a.plot(*envelope(r.t, r.payload_m), "C0", lw=1.2, label="payload")
    a.set_ylabel("position (m)")
    a.legend(fontsize=8, loc="upper right")
    a.set_title("Operator knob, shaper switched off and on (Figure 14)", fontsize=10)
    b.plot(*envelope(r.t, r.payload_accel), "C4", lw=0.7)
    b.set_ylabel("payload accel. (m/s^2)")
    b.set_title("Payload acceleration (Figure 15)", fontsize=10)
    c.plot(*envelope(r.t, r.force_n), "C3", lw=0.7)
    c.set_ylabel("force u (N)")
    c.set_xlabel("time (s)")
    c.set_title("Force on the slider (Figure 16)", fontsize=10)
    save(fig, path)


def plot_paper_shaper(cl, path) -> None:
    """First square-wave move (m against s): unshaped, this shaper, the paper's shaper, with the 3 % band."""
    fig, axes = new_figure(width=9.5, height=4.0)
    ax = axes[0, 0]
    first = cl.square["shaped"].scenario.moves[0]
    runs = (("unshaped", cl.square["unshaped"], "C7"),
            ("this design's shaper (computed modes)", cl.square["shaped"], "C0"),
            ("paper's shaper (ZVD at published modes)", cl.paper_shaper, "C3"))
    for label, r, color in runs:
        keep = r.t < first.until_s
        st = r.metrics["moves"][0]["settling_time_s"]
        ax.plot(*envelope(r.t[keep], r.payload_m[keep]), color=color, lw=1.2,
                label=f"{label}: settles {fmt(st, 3, 's', 'never')}")
    band = 0.03 * abs(first.size_m)
    ax.axhspan(first.after_m - band, first.after_m + band, color="C2", alpha=0.15, lw=0, label="3 % band")
    unshaped_st = cl.square["unshaped"].metrics["moves"][0]["settling_time_s"]
    ax.set_xlim(0.0, min(first.until_s - first.start_s, 1.3 * unshaped_st) if unshaped_st else None)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("payload position (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("The paper's shaper on this model")
    save(fig, path)
