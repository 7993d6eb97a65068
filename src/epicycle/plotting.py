"""Figures.  The only module that imports matplotlib (with the non-interactive Agg backend unless a
backend was already chosen); computation modules never import it."""

from __future__ import annotations

import matplotlib

if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .spectrum import amplitude_spectrum  # noqa: E402

__all__ = ["plot_mesh_forces"]


def plot_mesh_forces(sim, planet=1, mesh_periods=10, f_max=None):
    """Mesh forces of one planet over the last ``mesh_periods`` mesh periods, and their spectra.

    Returns the matplotlib Figure.  Lines mark f_c multiples (dotted) and f_m harmonics (dashed).
    """
    ds = sim.dataset
    fr = sim.frequencies
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), constrained_layout=True)
    t = ds.time.values
    if t.size < 2:
        fig.suptitle(f"no samples: {sim.status.message}")
        return fig
    fs = 1.0 / (t[1] - t[0])
    keep = t >= t[-1] - mesh_periods / fr["f_m"]
    f_max = f_max or min(fs / 2, 4 * fr["f_m"])
    for col, (var, label) in enumerate((("F_sp", "sun-planet"), ("F_rp", "ring-planet"))):
        y = ds[var].sel(planet=planet).values
        ax = axes[0, col]
        ax.plot(t[keep], y[keep] * 1e-3, lw=0.6)
        ax.set(xlabel="time [s]", ylabel="force [kN]",
               title=f"{label} mesh force, planet {planet} (last {mesh_periods} mesh periods)")
        f, A = amplitude_spectrum(y, fs)
        ax = axes[1, col]
        sel = f <= f_max
        ax.semilogy(f[sel], np.maximum(A[sel], 1e-12), lw=0.6)
        for h in range(1, int(f_max / fr["f_m"]) + 1):
            ax.axvline(h * fr["f_m"], color="C3", ls="--", lw=0.6)
        ax.set(xlabel="frequency [Hz]", ylabel="amplitude [N]", title=f"spectrum ({label}); dashed: f_m harmonics")
    a = ds.attrs
    fig.suptitle(f"{a.get('title', '')} | crack {a['crack_length_mm']:g} mm on post {a['crack_post']} "
                 f"({a['crack_severity']}) | T_D {a['input_torque_Nm']:.1f} N m | {a['formulation']} | "
                 f"{a['periodicity']}", fontsize=9)
    return fig
