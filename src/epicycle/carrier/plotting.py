"""Figures of a carrier-plate analysis (matplotlib, without pyplot; like :mod:`epicycle.plotting`)."""

from __future__ import annotations

import numpy as np
from matplotlib.tri import Triangulation

from epicycle.plotting import _axes

__all__ = ["plot_carrier_mesh", "plot_carrier_deformed", "plot_carrier_stress", "plot_shift_curves",
           "carrier_figures"]


def _crack(ax, sol):
    if len(sol.crack_points):
        ax.plot(sol.crack_points[:, 0] * 1e3, sol.crack_points[:, 1] * 1e3, color="red", lw=1.2, label="crack")


def plot_carrier_mesh(sol, ax=None):
    """The mesh of one solve (mm), the crack in red; returns the Figure."""
    fig, axes = _axes(ax, (1, 1), (6.5, 6.5))
    a = axes[0, 0]
    a.triplot(Triangulation(sol.p[:, 0] * 1e3, sol.p[:, 1] * 1e3, sol.t), lw=0.2, color="0.3")
    _crack(a, sol)
    a.set(aspect="equal", xlabel="x [mm]", ylabel="y [mm]",
          title=f"mesh: {len(sol.t)} P2 triangles, {sol.n_dofs} DOFs, crack {sol.length * 1e3:.4g} mm")
    return fig


def plot_carrier_deformed(sol, ax=None, scale=None):
    """The plate's deformation relative to the hub's rigid rotation (magnified ``scale`` times;
    default: the largest displacement drawn as 5 % of the plate)."""
    fig, axes = _axes(ax, (1, 1), (6.5, 6.5))
    a = axes[0, 0]
    th = np.deg2rad(sol.hub_rotation_deg)
    u = sol.u - th * np.stack([-sol.p[:, 1], sol.p[:, 0]], axis=1)
    umax = float(np.max(np.hypot(*u.T))) or 1.0
    scale = scale or 0.05 * float(np.ptp(sol.p[:, 0])) / umax
    a.triplot(Triangulation(sol.p[:, 0] * 1e3, sol.p[:, 1] * 1e3, sol.t), lw=0.15, color="0.75")
    q = sol.p + scale * u
    a.triplot(Triangulation(q[:, 0] * 1e3, q[:, 1] * 1e3, sol.t), lw=0.2, color="C0")
    _crack(a, sol)
    a.set(aspect="equal", xlabel="x [mm]", ylabel="y [mm]",
          title=f"deformation less the hub's rotation, x {scale:.3g} (grey: unloaded), crack {sol.length * 1e3:.4g} mm")
    return fig


def plot_carrier_stress(sol, ax=None):
    """Von Mises stress [MPa] per element."""
    from epicycle.carrier.geometry import STRESS_CLEARANCE
    fig, axes = _axes(ax, (1, 1), (7.2, 6.5))
    a = axes[0, 0]
    tc = a.tripcolor(Triangulation(sol.p[:, 0] * 1e3, sol.p[:, 1] * 1e3, sol.t), facecolors=sol.von_mises / 1e6,
                     cmap="viridis", vmax=float(np.percentile(sol.von_mises, 99.5)) / 1e6)
    fig.colorbar(tc, ax=a, label="von Mises stress [MPa] (clipped at the 99.5th percentile)")
    _crack(a, sol)
    a.set(aspect="equal", xlabel="x [mm]", ylabel="y [mm]", title=f"stress, crack {sol.length * 1e3:.4g} mm "
          f"(max {sol.max_von_mises / 1e6:.4g} MPa beyond {STRESS_CLEARANCE * 1e3:g} mm of the crack's ends)")
    return fig


def plot_shift_curves(result, ax=None, table=None):
    """Shift [deg] of each post against crack length, beside Table 4 (``table``: (lengths, shifts))."""
    from epicycle.model.crack import table4
    lengths4, shifts4 = table4() if table is None else table
    fig, axes = _axes(ax, (1, 2), (11, 4.2))
    l = result.lengths_mm
    for k in range(result.shift_deg.shape[1]):
        axes[0, 0].plot(l, result.shift_deg[:, k], "o-", ms=3, label=f"post {k + 1}")
    fit = result.law.amplitude_deg(l) + result.shift_deg[result._i0, result.plate.crack_post - 1]
    axes[0, 0].plot(l, fit, "k--", lw=1, label=f"cubic fit, post {result.plate.crack_post}")
    for k in range(shifts4.shape[1]):
        axes[0, 1].plot(lengths4, shifts4[:, k], "s-", ms=3, label=f"post {k + 1}")
    axes[0, 0].set(xlabel="crack length [mm]", ylabel="post shift [deg]", title="epicycle carrier-fe (plane stress)")
    axes[0, 1].set(xlabel="crack length [mm]", ylabel="post shift [deg]", title="Fan et al. 2016, Table 4 (ANSYS)")
    for a in axes[0]:
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    return fig


def carrier_figures(result) -> dict:
    """{name: Figure}: mesh, deformed shape and stress of the longest crack; the shift curves."""
    longest = result.solutions[int(np.argmax(result.lengths_mm))]
    return {"mesh": plot_carrier_mesh(longest), "deformed": plot_carrier_deformed(longest),
            "stress": plot_carrier_stress(longest), "shift_curves": plot_shift_curves(result)}
