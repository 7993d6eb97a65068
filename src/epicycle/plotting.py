"""Figures.  The only module that imports matplotlib (with the non-interactive Agg backend unless a
backend was already chosen); computation modules never import it."""

from __future__ import annotations

import matplotlib

if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .spectrum import amplitude_spectrum  # noqa: E402

__all__ = ["plot_mesh_forces", "plot_sensor", "plot_spectrum", "plot_feature_curves"]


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


def plot_sensor(signals, revolutions=2.0):
    """Sensor channels over ``revolutions`` carrier revolutions with planet passes marked (Fig. 11)."""
    import json
    fr = json.loads(signals.attrs["frequencies_json"])
    N = int(signals.attrs["n_planets"])
    t = signals.time.values
    keep = t <= t[0] + revolutions / fr["f_c"]
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True)
    psi = float(signals.attrs["sensor_angle_rad"])
    for ax, name, label in ((axes[0], "sun", "(a) sun gear / planet pairs"), (axes[1], "ring", "(b) ring gear / planet pairs")):
        ax.plot(t[keep], signals[name].values[keep] * 1e-3, lw=0.5)
        ax.set(ylabel="sensor signal [kN]", title=label)
        k0 = np.ceil((t[0] * fr["f_c"] - psi / (2 * np.pi)) * N)
        for k in np.arange(k0, k0 + revolutions * N + 1):
            tp = (k / N + psi / (2 * np.pi)) / fr["f_c"]
            if t[0] <= tp <= t[keep][-1]:
                planet = int(k % N) + 1
                ax.axvline(tp, color="C3" if planet == 1 else "0.6", lw=0.8 if planet == 1 else 0.5, ls="--")
                ax.text(tp, ax.get_ylim()[1], f"P{planet}", fontsize=7, ha="center", va="bottom")
    axes[1].set_xlabel("time [s]")
    return fig


def plot_spectrum(spec, ax=None, f_max=None, label_lines=True, log=True):
    """A :class:`~epicycle.spectrum.Spectrum` with its characteristic lines labelled."""
    fig, ax = (plt.subplots(figsize=(11, 4), constrained_layout=True) if ax is None else (ax.figure, ax))
    sel = np.ones_like(spec.x, dtype=bool) if f_max is None else spec.x <= f_max
    (ax.semilogy if log else ax.plot)(spec.x[sel], np.maximum(spec.amplitude[sel], 1e-12), lw=0.6)
    if label_lines:
        top = float(np.max(spec.amplitude[sel])) if sel.any() else 1.0
        for pos, lab in spec.lines:
            if f_max is None or pos <= f_max:
                major = "+" not in lab and "-" not in lab
                ax.axvline(pos, color="C3" if major else "C2", lw=0.5, ls="--" if major else ":")
                if major:
                    ax.text(pos, top, lab, fontsize=7, rotation=90, va="top", ha="right")
    ax.set(xlabel="carrier order" if spec.kind == "order" else "frequency [Hz]", ylabel=f"amplitude [{spec.unit}]",
           title=spec.meta.get("title", ""))
    return fig


def plot_feature_curves(curves, others=()):
    """Figures in the manner of Fan et al. 2016 Figs. 13, 14 and 15; returns [fig13, fig14, fig15].

    ``others``: further :class:`~epicycle.features.FeatureCurves` (another crack model) drawn on the
    same axes with hollow markers and dotted lines.
    """
    figs = _feature_figures(curves)
    for other in others:
        _feature_figures(other, figs, style=":", mfc="none")
    return figs


def _fit_panel(ax, x, series, style, mfc, tag, title, xlabel):
    """Points and their linear fit, one colour per (values, fit, label) in ``series``."""
    for k, (y, f, label) in enumerate(series):
        p = ax.plot(x, y, "o", ms=3, mfc=mfc, color=f"C{k}")[0]
        ax.plot(x, f["slope"] * np.asarray(x) + f["intercept"], style, color=p.get_color(), lw=0.8,
                label=f"{label}{tag}: R^2 = {f['r2']:.3f}")
    ax.set(title=title, xlabel=xlabel, ylabel="amplitude at N f_c [N]")
    ax.legend(fontsize=7)


def _feature_figures(curves, figs=None, style="-", mfc=None):
    ds = curves.dataset
    model = ds.attrs.get("crack_model", "")
    tag = f" [{model}]" if figs is not None or model else ""
    L = ds.length_mm.values
    torques = ds.torque_percent.values
    post = ds.attrs.get("crack_post", 1)
    n = len(torques)
    if figs is None:
        fig13, axes13 = plt.subplots(2, n, figsize=(3.2 * n, 6), squeeze=False, constrained_layout=True)
        fig14, axes14 = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
        fig15, axes15 = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    else:
        fig13, fig14, fig15 = figs
        axes13 = np.array(fig13.axes).reshape(2, n)
        axes14, axes15 = fig14.axes, fig15.axes
    for j, tq in enumerate(torques):
        for i, (var, pvar, label) in enumerate((("A_sun", "A_sun_planet", "sun"), ("A_ring", "A_ring_planet", "ring"))):
            ax = axes13[i, j]
            ax.plot(L, ds[var].sel(torque_percent=tq), "o" + style, ms=3, mfc=mfc, label=f"sensor channel{tag}")
            ax.plot(L, ds[pvar].sel(torque_percent=tq), "s" + (style if figs is not None else "--"), ms=3, mfc=mfc,
                    label=f"planet {post} alone{tag}")
            ax.set(title=f"{label} side, {tq:g} % torque", xlabel="crack length [mm]", ylabel="amplitude at N f_c [N]")
            ax.set_yscale("log")
    axes13[0, 0].legend(fontsize=6)
    fig13.suptitle("Fig. 13 analogue: amplitude at N f_c against crack length", fontsize=10)
    for ax, var, title in zip(axes14, ("A_sun", "A_ring", "A_fc"),
                              ("sun side at N f_c", "ring side at N f_c", "summed channel at 1 x f_c")):
        for k, tq in enumerate(torques):
            ax.plot(L, ds[var].sel(torque_percent=tq), "o" + style, ms=3, mfc=mfc, color=f"C{k}", label=f"{tq:g} %{tag}")
        ax.set(title=title, xlabel="crack length [mm]", ylabel="amplitude [N]", yscale="log" if var == "A_fc" else "linear")
    axes14[0].legend(fontsize=6)
    fig14.suptitle("Fig. 14 analogue: feature curves for all torques", fontsize=10)
    fits = curves.fits
    by_torque = [(ds.A_total.sel(torque_percent=tq), fits["against_length"][f"{tq:g}"], f"{tq:g} %") for tq in torques]
    _fit_panel(axes15[0], L, by_torque, style, mfc, tag, "A_sun + A_ring against crack length", "crack length [mm]")
    by_length = [(ds.A_total.sel(length_mm=l), fits["against_torque"][f"{l:g}"], f"{l:g} mm")
                 for l in L[:: max(1, len(L) // 5)]]
    _fit_panel(axes15[1], torques, by_length, style, mfc, tag, "A_sun + A_ring against torque", "torque [%]")
    fig15.suptitle("Fig. 15 analogue: total response with linear fits", fontsize=10)
    return [fig13, fig14, fig15]


def plot_speed_sweep(sweep):
    """RMS dimensionless mesh forces against sun speed, up (line) and down (markers); hollow markers
    are unstable orbits; dashed lines mark resonances h f_m = f_n."""
    ds = sweep.dataset
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    for ax, var, title in ((axes[0], "rms_sp", "sun-planet: RMS of sum F_sp / (k_sp b_0)"),
                           (axes[1], "rms_rp", "ring-planet: RMS of sum F_rp / (k_rp b_0)")):
        for k, d in enumerate(ds.direction.values):
            y = ds[var].sel(direction=d).values
            st = ds.stable.sel(direction=d).values.astype(bool)
            sp = ds.speed_rpm.values
            ls = "-" if d == "up" else "--"
            ax.plot(sp, y, ls, color=f"C{k}", lw=0.8, label=f"sweep {d}")
            ax.plot(sp[~st], y[~st], "o", mfc="none", ms=3, color=f"C{k}")
        top = np.nanmax(ds[var].values) if np.isfinite(ds[var].values).any() else 1.0
        for speed, h, f, kind in sweep.resonances:
            if ds.speed_rpm.values[0] <= speed <= ds.speed_rpm.values[-1]:
                ax.axvline(speed, color="0.7", lw=0.6, ls=":")
                ax.text(speed, top, f"{h}f_m={f:.0f}Hz", rotation=90, fontsize=6, va="top", ha="right", color="0.4")
        ax.set(title=title, ylabel="RMS [-]")
        ax.legend(fontsize=7)
    axes[1].set_xlabel("sun speed [r/min]")
    fig.suptitle("Fig. 10 analogue: hollow markers = unstable orbits (Floquet)", fontsize=9)
    return fig


def plot_shift_law(lengths, shifts_deg, published, refit):
    """Fig. 8 analogue: Table 4's post shifts, the Eq. (14) curve of post 1 and a least-squares refit."""
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for k in range(shifts_deg.shape[1]):
        ax.plot(lengths, shifts_deg[:, k], "o-" if k == 0 else "o:", ms=3, lw=0.8, label=f"Table 4, post {k + 1}")
    L = np.linspace(0, lengths.max(), 200)
    base = shifts_deg[0, 0]
    ax.plot(L, base + published.amplitude_deg(L), "k--", lw=1.2, label="0.17 deg + Eq. (14)")
    ax.plot(L, base + refit.amplitude_deg(L), "C3-", lw=1.0, label="0.17 deg + least-squares cubic")
    ax.set(xlabel="crack length [mm]", ylabel="shift angle [deg]", title="Fig. 8 analogue: post shifts and fits")
    ax.legend(fontsize=7)
    return fig


def plot_tsa(average, residual):
    """A one-revolution time-synchronous average and its residual signal."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True, constrained_layout=True)
    ang = np.arange(average.size) / average.size * 360
    axes[0].plot(ang, average, lw=0.6)
    axes[0].set(title="time-synchronous average (one carrier revolution)", ylabel="signal")
    axes[1].plot(ang, residual, lw=0.6, color="C1")
    axes[1].set(title="residual (shaft and mesh harmonics removed)", xlabel="carrier angle [deg]", ylabel="signal")
    return fig
