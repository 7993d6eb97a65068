"""Figures of a damage-tolerance result: the crack over flight hours with the POD as shading, and
the probability of a detection before the crack is critical against the check interval."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["plot_growth", "plot_intervals"]


def _one_axes(ax):
    from epicycle.plotting import _axes
    fig, axes = _axes(ax, (1, 1), (6.4, 4.2))
    return fig, axes[0, 0]


def plot_growth(result, ax=None):
    """Crack length [mm] against flight hours; the background shades POD(a) of the monitor."""
    fig, ax = _one_axes(ax)
    g = result.growth
    a_mm = g.length * 1e3
    finite = np.isfinite(g.hours)
    top = float(np.nanmax(a_mm)) * 1.05
    y = np.linspace(0.0, top, 200)
    pod = np.clip(np.asarray(result.spec.pod.pod(np.maximum(y, 1e-9) * 1e-3), float), 0, 1)
    t_max = float(g.hours[finite].max()) if finite.any() and g.hours[finite].max() > 0 else 1.0
    im = ax.imshow(np.repeat(pod[:, None], 2, axis=1), extent=(0, t_max, 0, top), origin="lower", aspect="auto",
                   cmap="Greens", vmin=0, vmax=1, alpha=0.6)
    fig.colorbar(im, ax=ax, label="POD(a) of the monitor")
    ax.plot(g.hours[finite], a_mm[finite], color="k", lw=2, label="crack length")
    if math.isfinite(g.critical_length):
        ax.axhline(g.critical_length * 1e3, color="C3", ls="--", label=f"critical ({g.stop})")
    ax.set_xlabel("flight hours")
    ax.set_ylabel("crack length [mm]")
    ax.set_title("crack growth and detectability")
    ax.legend(loc="upper left", fontsize=8)
    return fig


def plot_intervals(result, ax=None):
    """P(detected at least once before critical) against the check interval [h]."""
    fig, ax = _one_axes(ax)
    iv = result.interval
    ax.semilogx(iv.intervals, iv.probability, color="C0", label="P(detect before critical)")
    ax.axhline(iv.target, color="C3", ls="--", label=f"target {iv.target:g}")
    if math.isfinite(iv.longest):
        ax.axvline(iv.longest, color="C2", ls=":", label=f"longest interval {iv.longest:.3g} h")
    ax.set_xlabel("check interval [flight hours]")
    ax.set_ylabel("probability")
    ax.set_ylim(0, 1.02)
    ax.legend(loc="lower left", fontsize=8)
    return fig
