"""Figures.  The only module that imports matplotlib; computation modules never import it.

Figures are built as :class:`matplotlib.figure.Figure` objects without pyplot, so importing this
module or drawing a figure never changes the user's backend or pyplot state.  Every function takes
``ax=None`` (draw into the given axes, which must match the figure's layout) and returns the figure.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure


__all__ = ["plot_mesh_forces", "plot_sensor", "plot_spectrum", "plot_feature_curves", "plot_speed_sweep",
           "plot_shift_law", "plot_tsa", "plot_floquet", "plot_modes", "plot_inversion", "plot_diagnosis", "plot_stability_map",
           "plot_roc", "plot_pod", "plot_pair_time", "plot_pair_response"]


def _axes(ax, shape, figsize, **kw):
    """(figure, axes of ``shape``): a new constrained-layout Figure, or the figure of the given axes."""
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.subplots(*shape, squeeze=False, **kw)
    axes = np.asarray(ax, dtype=object).reshape(-1)
    need = shape[0] * shape[1]
    if axes.size != need:
        raise ValueError(f"ax: this figure draws {need} axes in a {shape[0]} x {shape[1]} layout, got {axes.size}")
    return axes[0].figure, axes.reshape(shape)


def plot_mesh_forces(sim, spectrum, planet=1, mesh_periods=10, f_max=None, ax=None):
    """Mesh forces of one planet over the last ``mesh_periods`` mesh periods, and their spectra
    (``spectrum(y, fs) -> (f, A)``: :func:`epicycle.signals.spectrum.amplitude_spectrum`).

    ``ax``: four axes (2 x 2: time and spectrum of the sun and ring meshes), or one axes for the two
    time traces only.  Returns the matplotlib Figure.  Dashed lines mark f_m harmonics.
    """
    ds = sim.dataset
    fr = sim.frequencies
    t = ds.time.values
    if ax is not None and np.asarray(ax, dtype=object).size == 1:
        one = np.asarray(ax, dtype=object).reshape(-1)[0]
        if t.size >= 2:
            keep = t >= t[-1] - mesh_periods / fr.f_m
            for var, label in (("F_sp", "sun-planet"), ("F_rp", "ring-planet")):
                one.plot(t[keep], ds[var].sel(planet=planet).values[keep] * 1e-3, lw=0.6, label=label)
            one.legend(fontsize=7)
        one.set(xlabel="time [s]", ylabel="force [kN]", title=f"mesh forces, planet {planet}")
        return one.figure
    fig, axes = _axes(ax, (2, 2), (11, 6.5))
    if t.size < 2:
        fig.suptitle(f"no samples: {sim.status.message}")
        return fig
    fs = 1.0 / (t[1] - t[0])
    keep = t >= t[-1] - mesh_periods / fr.f_m
    f_max = f_max or min(fs / 2, 4 * fr.f_m)
    for col, (var, label) in enumerate((("F_sp", "sun-planet"), ("F_rp", "ring-planet"))):
        y = ds[var].sel(planet=planet).values
        ax = axes[0, col]
        ax.plot(t[keep], y[keep] * 1e-3, lw=0.6)
        ax.set(xlabel="time [s]", ylabel="force [kN]",
               title=f"{label} mesh force, planet {planet} (last {mesh_periods} mesh periods)")
        f, A = spectrum(y, fs)
        ax = axes[1, col]
        sel = f <= f_max
        ax.semilogy(f[sel], np.maximum(A[sel], 1e-12), lw=0.6)
        for h in range(1, int(f_max / fr.f_m) + 1):
            ax.axvline(h * fr.f_m, color="C3", ls="--", lw=0.6)
        ax.set(xlabel="frequency [Hz]", ylabel="amplitude [N]", title=f"spectrum ({label}); dashed: f_m harmonics")
    cr, op = sim.config.crack, sim.config.operating
    fig.suptitle(f"{ds.attrs.get('title', '')} | crack {cr.length_mm:g} mm on post {cr.post} "
                 f"({cr.severity}) | T_D {op.input_torque:.1f} N m | {sim.config.formulation} | "
                 f"{sim.periodicity.verdict}", fontsize=9)
    return fig


def plot_sensor(signals, revolutions=2.0, ax=None):
    """Sensor channels over ``revolutions`` carrier revolutions with planet passes marked (Fig. 11),
    the cracked post's planet in red; ``ax``: two axes (sun side, ring side)."""
    f_c = float(signals.attrs["f_c_hz"])
    cracked = int(signals.attrs.get("crack_post", 0))
    N = int(signals.attrs["n_planets"])
    t = signals.time.values
    keep = t <= t[0] + revolutions / f_c
    fig, axes = _axes(ax, (2, 1), (11, 6), sharex=ax is None)
    axes = axes[:, 0]
    psi = float(signals.attrs["sensor_angle_rad"])
    if signals.attrs.get("sensor_kind", "mesh-force") == "accelerometer":
        panels = (("motion", "(a) housing (ring) acceleration on the sensor axis"),
                  ("path", "(b) transmission-path term of the ring-planet forces"))
        scale, ylabel = 1.0, "acceleration [m/s^2]"
    else:
        panels = (("sun", "(a) sun gear / planet pairs"), ("ring", "(b) ring gear / planet pairs"))
        scale, ylabel = 1e-3, "sensor signal [kN]"
    for ax, (name, label) in zip(axes, panels):
        ax.plot(t[keep], signals[name].values[keep] * scale, lw=0.5)
        ax.set(ylabel=ylabel, title=label)
        k0 = np.ceil((t[0] * f_c - psi / (2 * np.pi)) * N)
        for k in np.arange(k0, k0 + revolutions * N + 1):
            tp = (k / N + psi / (2 * np.pi)) / f_c
            if t[0] <= tp <= t[keep][-1]:
                planet = int(k % N) + 1
                ax.axvline(tp, color="C3" if planet == cracked else "0.6", lw=0.8 if planet == cracked else 0.5, ls="--")
                ax.text(tp, 0.97, f"P{planet}", fontsize=7, ha="center", va="top", transform=ax.get_xaxis_transform(),
                        bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.7})
    axes[1].set_xlabel("time [s]")
    return fig


def plot_spectrum(spec, ax=None, f_max=None, label_lines=True, log=True):
    """A :class:`~epicycle.signals.spectrum.Spectrum` with its characteristic lines labelled."""
    fig, axs = _axes(ax, (1, 1), (11, 4))
    ax = axs[0, 0]
    sel = np.ones_like(spec.x, dtype=bool) if f_max is None else spec.x <= f_max
    (ax.semilogy if log else ax.plot)(spec.x[sel], np.maximum(spec.amplitude[sel], 1e-12), lw=0.6)
    if label_lines and spec.lines:
        span = float(spec.x[sel][-1] - spec.x[sel][0]) if sel.sum() > 1 else 1.0
        last = -np.inf
        seen = set()
        for pos, lab in spec.lines:
            if f_max is None or pos <= f_max:
                major = "+" not in lab and "-" not in lab
                kind = "major" if major else "sideband"
                ax.axvline(pos, color="C3" if major else "C2", lw=0.5, ls="--" if major else ":",
                           label=None if kind in seen else ("characteristic frequency (f_c multiples, f_pp, m f_m)"
                                                            if major else "sideband m f_m +/- k f_c"))
                seen.add(kind)
                if major and pos - last >= 0.02 * span:           # labels that would overlap are left out
                    ax.text(pos, 0.98, lab, fontsize=7, rotation=90, va="top", ha="right",
                            transform=ax.get_xaxis_transform())
                    last = pos
        ax.legend(fontsize=7, loc="lower right")
    ax.set(xlabel="carrier order" if spec.kind == "order" else "frequency [Hz]", ylabel=f"amplitude [{spec.unit}]",
           title=spec.meta.get("title", ""))
    return fig


def plot_feature_curves(curves, others=()):
    """Figures in the manner of Fan et al. 2016 Figs. 13, 14 and 15; returns [fig13, fig14, fig15].

    ``others``: further :class:`~epicycle.diagnosis.features.FeatureCurves` (another crack model) drawn on the
    same axes with hollow markers and dotted lines.
    """
    figs = _feature_figures(curves)
    for other in others:
        _feature_figures(other, figs, style=":", mfc="none")
    return figs


def _r2_text(r2) -> str:
    """R^2 as a label that tells fits apart: 3 decimals, or 1 - R^2 when they would all read 1.000."""
    if r2 is None or not np.isfinite(r2):
        return "R^2 undefined"
    return f"R^2 = {r2:.3f}" if r2 < 0.9995 else f"1 - R^2 = {max(1 - r2, 0.0):.1e}"


def _fit_panel(ax, x, series, style, mfc, tag, title, xlabel, unit="N"):
    """Points and their linear fit, one colour per (values, fit, label) in ``series``."""
    for k, (y, f, label) in enumerate(series):
        p = ax.plot(x, y, "o", ms=3, mfc=mfc, color=f"C{k}")[0]
        ax.plot(x, f["slope"] * np.asarray(x) + f["intercept"], style, color=p.get_color(), lw=0.8,
                label=f"{label}{tag}: {_r2_text(f['r2'])}")
    ax.set(title=title, xlabel=xlabel, ylabel=f"amplitude at N f_c [{unit}]")
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2)


def _figure_legend(fig, ax):
    """One legend for the figure, below the panels (replacing an earlier one: a second crack model
    adds its lines to the same figures)."""
    for old in list(fig.legends):
        old.remove()
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=7)


def _feature_figures(curves, figs=None, style="-", mfc=None):
    ds = curves.dataset
    model = ds.attrs.get("crack_model", "")
    tag = f" [{model}]" if figs is not None or model else ""
    L = ds.length_mm.values
    torques = ds.torque_percent.values
    post = ds.attrs.get("crack_post", 1)
    unit = ds.attrs.get("units", "N")
    sides = (("housing motion", "transmission path") if ds.attrs.get("sensor_kind") == "accelerometer"
             else ("sun side", "ring side"))
    n = len(torques)
    if figs is None:
        fig13, axes13 = _axes(None, (2, n), (3.2 * n, 6))
        fig14, axes14 = _axes(None, (1, 3), (13, 4))
        fig15, axes15 = _axes(None, (1, 2), (11, 4))
        axes14, axes15 = axes14[0], axes15[0]
    else:
        fig13, fig14, fig15 = figs
        axes13 = np.array(fig13.axes).reshape(2, n)
        axes14, axes15 = fig14.axes, fig15.axes
    for j, tq in enumerate(torques):
        for i, (var, pvar, label) in enumerate(zip(("A_sun", "A_ring"), ("A_sun_planet", "A_ring_planet"), sides)):
            ax = axes13[i, j]
            second = figs is not None            # a second crack model: other colours and markers
            ax.plot(L, ds[var].sel(torque_percent=tq), ("^" if second else "o") + style, ms=4 if second else 3,
                    mfc=mfc, color="C2" if second else "C0", label=f"sensor channel{tag}")
            ax.plot(L, ds[pvar].sel(torque_percent=tq), ("v" if second else "s") + (style if second else "--"),
                    ms=4 if second else 3, mfc=mfc, color="C3" if second else "C1", label=f"planet {post} alone{tag}")
            ax.set(title=f"{label}, {tq:g} % torque", xlabel="crack length [mm]", ylabel=f"amplitude at N f_c [{unit}]")
            ax.set_yscale("log")
    _figure_legend(fig13, axes13[0, 0])
    fig13.suptitle("Fig. 13 analogue: amplitude at N f_c against crack length", fontsize=10)
    for ax, var, title in zip(axes14, ("A_sun", "A_ring", "A_fc"),
                              (f"{sides[0]} at N f_c", f"{sides[1]} at N f_c", "summed channel at 1 x f_c")):
        for k, tq in enumerate(torques):
            ax.plot(L, ds[var].sel(torque_percent=tq), "o" + style, ms=3, mfc=mfc, color=f"C{k}", label=f"{tq:g} %{tag}")
        ax.set(title=title, xlabel="crack length [mm]", ylabel=f"amplitude [{unit}]", yscale="log" if var == "A_fc" else "linear")
    _figure_legend(fig14, axes14[0])
    fig14.suptitle("Fig. 14 analogue: feature curves for all torques", fontsize=10)
    fits = curves.fits
    by_torque = [(ds.A_total.sel(torque_percent=tq), fits["against_length"][f"{tq:g}"], f"{tq:g} %") for tq in torques]
    _fit_panel(axes15[0], L, by_torque, style, mfc, tag, "A_sun + A_ring against crack length", "crack length [mm]", unit)
    by_length = [(ds.A_total.sel(length_mm=l), fits["against_torque"][f"{l:g}"], f"{l:g} mm")
                 for l in L[:: max(1, len(L) // 5)]]
    _fit_panel(axes15[1], torques, by_length, style, mfc, tag, "A_sun + A_ring against torque", "torque [%]", unit)
    fig15.suptitle("Fig. 15 analogue: total response with linear fits", fontsize=10)
    return [fig13, fig14, fig15]


def plot_speed_sweep(sweep, ax=None):
    """RMS dimensionless mesh forces against sun speed, up (line) and down (markers); hollow markers
    are unstable orbits; dashed lines mark resonances h f_m = f_n.  ``ax``: two axes."""
    ds = sweep.dataset
    fig, axes = _axes(ax, (2, 1), (10, 7), sharex=ax is None)
    axes = axes[:, 0]
    for ax, var, title in ((axes[0], "rms_sp", "sun-planet: RMS of sum F_sp / (k_sp b_0)"),
                           (axes[1], "rms_rp", "ring-planet: RMS of sum F_rp / (k_rp b_0)")):
        for k, d in enumerate(ds.direction.values):
            y = ds[var].sel(direction=d).values
            st = ds.stable.sel(direction=d).values.astype(bool)
            sp = ds.speed_rpm.values
            ls = "-" if d == "up" else "--"
            ax.plot(sp, y, ls, color=f"C{k}", lw=0.8, label=f"sweep {d}")
            ax.plot(sp[~st], y[~st], "o", mfc="none", ms=3, color=f"C{k}")
        first = True
        span = float(ds.speed_rpm.values[-1] - ds.speed_rpm.values[0])
        last_label = -math.inf
        for speed, h, f, kind, mult in sorted(sweep.resonances):
            if ds.speed_rpm.values[0] <= speed <= ds.speed_rpm.values[-1]:
                ax.axvline(speed, color="0.7", lw=0.6, ls=":", label="h f_m = f_n (resonance)" if first else None)
                if speed - last_label >= 0.02 * span:        # labels closer than 2 % of the axis would pile up
                    ax.text(speed, 0.98, f"{h} f_m = {f:.0f} Hz" + (f" (x{mult})" if mult > 1 else ""), rotation=90,
                            fontsize=6, va="top", ha="right", color="0.4", transform=ax.get_xaxis_transform())
                    last_label = speed
                first = False
        for k, d in enumerate(ds.direction.values):        # speeds without a converged orbit: marked, not blank
            missing = ds.converged.sel(direction=d).values == 0 if "converged" in ds else np.zeros(0, bool)
            if missing.any():
                ax.plot(ds.speed_rpm.values[missing], np.zeros(int(missing.sum())), "x", ms=3, color=f"C{k}",
                        label=f"no converged orbit ({d}: {int(missing.sum())} of {missing.size})")
        ax.set(title=title, ylabel="RMS [-]")
        ax.legend(fontsize=7)
    axes[1].set_xlabel("sun speed [r/min]")
    fig.suptitle("Fig. 10 analogue: hollow markers = unstable orbits (Floquet); x on the axis: no converged orbit;\n"
                 "dotted lines: sun speeds at which the h-th mesh harmonic h f_m meets a natural frequency f_n of the "
                 "mean linear system (x m: m equal modes)", fontsize=8)
    return fig


def plot_shift_law(lengths, shifts_deg, published, refit, ax=None):
    """Fig. 8 analogue: Table 4's post shifts, the Eq. (14) curve of post 1 and a least-squares refit."""
    fig, axs = _axes(ax, (1, 1), (8, 4.5))
    ax = axs[0, 0]
    for k in range(shifts_deg.shape[1]):
        ax.plot(lengths, shifts_deg[:, k], "o-" if k == 0 else "o:", ms=3, lw=0.8, label=f"Table 4, post {k + 1}")
    L = np.linspace(0, lengths.max(), 200)
    base = shifts_deg[0, 0]
    ax.plot(L, base + published.amplitude_deg(L), "k--", lw=1.2, label="0.17 deg + Eq. (14)")
    ax.plot(L, base + refit.amplitude_deg(L), "C3-", lw=1.0, label="0.17 deg + least-squares cubic")
    ax.set(xlabel="crack length [mm]", ylabel="shift angle [deg]", title="Fig. 8 analogue: post shifts and fits")
    ax.legend(fontsize=7)
    return fig


def plot_tsa(average, residual, ax=None, unit="N"):
    """A one-revolution time-synchronous average and its residual signal [``unit``]; ``ax``: two axes."""
    fig, axes = _axes(ax, (2, 1), (10, 5), sharex=ax is None)
    axes = axes[:, 0]
    ang = np.arange(average.size) / average.size * 360
    axes[0].plot(ang, average, lw=0.6)
    axes[0].set(title="time-synchronous average (one carrier revolution)", ylabel=f"signal [{unit}]")
    axes[1].plot(ang, residual, lw=0.6, color="C1")
    axes[1].set(title="residual (shaft and mesh harmonics removed)", xlabel="carrier angle [deg]",
                ylabel=f"signal [{unit}]")
    return fig


def plot_floquet(orbit, ax=None):
    """Floquet multipliers of a :class:`~epicycle.analysis.periodic.PeriodicOrbit` and the unit circle."""
    fig, axs = _axes(ax, (1, 1), (5, 5))
    ax = axs[0, 0]
    phi = np.linspace(0, 2 * math.pi, 361)
    ax.plot(np.cos(phi), np.sin(phi), color="0.6", lw=0.8, label="|mu| = 1")
    mu = np.asarray(orbit.multipliers)
    if mu.size:
        bad = np.abs(mu) > 1 + 1e-6
        ax.plot(mu.real[~bad], mu.imag[~bad], "o", ms=4, color="C0", label="stable")
        if bad.any():
            ax.plot(mu.real[bad], mu.imag[bad], "x", ms=6, color="C3", label="unstable")
    ax.set(aspect="equal", xlabel="Re mu", ylabel="Im mu",
           title=f"Floquet multipliers, period-{orbit.n} orbit (largest |mu| = {orbit.max_multiplier:.4f})")
    ax.legend(fontsize=7)
    return fig


def plot_modes(result, ax=None, include_rigid=False):
    """Mode shapes of a :class:`~epicycle.analysis.modal.ModalResult`: one bar group per DOF, one bar per mode."""
    fig, axs = _axes(ax, (1, 1), (10, 4))
    ax = axs[0, 0]
    modes = [m for m in result.modes if include_rigid or m.kind != "rigid-body"]
    n_dof = len(result.dof_names)
    width = 0.8 / max(len(modes), 1)
    x = np.arange(n_dof)
    for k, m in enumerate(modes):
        ax.bar(x + (k - (len(modes) - 1) / 2) * width, m.shape, width, label=f"{m.frequency:.0f} Hz ({m.kind})")
    ax.set_xticks(x, result.dof_names, rotation=30, fontsize=7)
    ax.set(ylabel="shape (largest entry 1) [-]", title=f"modes of the mean linear system ({result.formulation})")
    ax.legend(fontsize=6, ncol=2)
    return fig


def plot_inversion(diagnosis, ax=None):
    """The noise-free calibration curve of a :class:`~epicycle.diagnosis.feature_inversion.Inversion`, the
    measured feature with its 2 sigma band, and the length read off the curve with its interval."""
    fig, axs = _axes(ax, (1, 1), (8, 4.5))
    ax = axs[0, 0]
    cal = diagnosis.calibration
    if cal is not None:
        L, V = cal.as_arrays()
        ax.plot(L, V, "o-", ms=3, lw=0.8, label="model calibration")
    v, s = diagnosis.value, diagnosis.sigma
    ax.axhspan(v - 2 * s, v + 2 * s, color="C1", alpha=0.2, label="measured feature +/- 2 sigma")
    ax.axhline(v, color="C1", lw=0.8)
    lo, hi = diagnosis.interval_mm
    ax.axvspan(lo, hi, color="C2", alpha=0.15, label="length interval")
    ax.axvline(diagnosis.length_mm, color="C2", lw=1.0, label=f"estimate {diagnosis.length_mm:.1f} mm")
    ax.set(xlabel="crack length [mm]", ylabel=f"feature amplitude [{diagnosis.unit}]",
           title=f"diagnosis: {diagnosis.severity}, feature {diagnosis.feature}")
    ax.legend(fontsize=7)
    return fig


def plot_diagnosis(diagnosis, ax=None):
    """A :class:`~epicycle.diagnosis.diagnose.Diagnosis`: per crack model the central 95 % band and median of
    the detector over the calibration's cracked populations against length (log axis), the healthy
    fleet's threshold, and the measured value."""
    fig, axs = _axes(ax, (1, 1), (8, 4.5))
    ax = axs[0, 0]
    d = diagnosis
    cal = d.calibration
    if cal is not None:
        for m, rows in cal.bands(d.detector).items():
            if rows:
                L, lo, med, hi = (np.array(c) for c in zip(*rows))
                line, = ax.plot(L, med, "o-", ms=3, lw=0.8, label=f"{m}: median of the scattered population")
                ax.fill_between(L, lo, hi, color=line.get_color(), alpha=0.15, lw=0, label=f"{m}: central 95 %")
        ax.set_xscale("log")
    top = d.healthy_median + d.threshold_score * d.healthy_scale
    ax.axhline(top, color="0.3", ls="--", lw=1, label=f"healthy threshold at false-alarm rate {d.far:g}")
    ax.axhline(d.value, color="C3", lw=1.2, label=f"measured {d.value:.4g} {d.unit}")
    if d.interval_mm is not None:
        ax.axvspan(*d.interval_mm, color="C3", alpha=0.1, label="length interval")
    ax.set(xlabel="crack length [mm]", ylabel=f"{d.detector} [{d.unit}]",
           title=("crack detected" if d.detected else "no crack detected") + f" (detector {d.detector})")
    ax.legend(fontsize=7)
    return fig


#: axis labels of the configuration keys a stability map is commonly drawn over
_PARAMETER_LABELS = {"mesh.stiffness_amplitude_ratio": "stiffness variation k_a / k_m [-]",
                     "operating.input_torque_percent": "input torque [% of rated]",
                     "operating.input_torque_Nm": "input torque [N m]", "mesh.damping_ratio": "mesh damping ratio [-]",
                     "crack.length_mm": "crack length [mm]"}


def plot_stability_map(smap, ax=None):
    """|mu|max over sun speed x parameter (colour, log scale), the tongue boundaries |mu| = 1 (black),
    and the speeds of the combination resonances h f_m = f_i + f_j (dotted)."""
    from matplotlib.colors import LogNorm
    fig, axs = _axes(ax, (1, 1), (10, 5))
    ax = axs[0, 0]
    ds = smap.dataset
    mu = ds.max_multiplier.values.T
    sp, v = ds.speed_rpm.values, ds.value.values
    finite = mu[np.isfinite(mu)]
    if finite.size:
        lo, hi = max(float(finite.min()), 1e-3), max(float(finite.max()), 1.0 + 1e-6)
        from matplotlib.colors import Normalize
        # a log colour scale only where the multipliers span a decade or more (else two ticks)
        norm = LogNorm(vmin=lo, vmax=hi) if hi / lo >= 10 else Normalize(vmin=lo, vmax=hi)
        if sp.size > 1 or v.size > 1:
            m = ax.pcolormesh(sp, v, np.clip(mu, lo, None), shading="nearest", cmap="viridis", norm=norm)
        else:                                  # a 1 x 1 map: one cell, drawn as a point with its value
            m = ax.scatter(sp, v, c=np.clip(mu.ravel(), lo, None), cmap="viridis", norm=norm, s=200, marker="s")
            ax.annotate(f"|mu|max = {float(mu.ravel()[0]):.4g}", (sp[0], v[0]), textcoords="offset points",
                        xytext=(12, 0), fontsize=8, va="center")
        fig.colorbar(m, ax=ax, label="largest |Floquet multiplier|" + (" (log scale)" if hi / lo >= 10 else ""))
        if sp.size > 1 and v.size > 1 and np.nanmax(mu) > 1 + 1e-6:
            ax.contour(sp, v, mu, levels=[1 + 1e-6], colors="k", linewidths=0.8)
    first = True
    for speed, h, fi, fj in smap.combinations:
        if sp.min() <= speed <= sp.max():
            ax.axvline(speed, color="w", lw=0.6, ls=":", label="h f_m = f_i + f_j" if first else None)
            ax.text(speed, 0.98, f"{h}f_m={fi:.0f}+{fj:.0f}", rotation=90, fontsize=6, va="top", ha="right",
                    color="w", transform=ax.get_xaxis_transform())
            first = False
    ax.set(xlabel="sun speed [r/min]", ylabel=_PARAMETER_LABELS.get(smap.parameter, smap.parameter),
           title=f"stability map ({smap.kind}): black = tongue boundary |mu| = 1; dotted: h f_m = f_i + f_j [Hz]")
    return fig


def _top_detectors(ds, condition, crack_model, n):
    """The ``n`` detectors with the largest AUC at (condition, crack model)."""
    a = ds.auc.sel(condition=condition, crack_model=crack_model).values
    order = np.argsort(np.where(np.isfinite(a), -a, np.inf))
    return [str(ds.detector.values[i]) for i in order[:n]]


def plot_roc(result, condition=None, crack_model=None, detectors=4, ax=None):
    """ROC curves (false-alarm rate on a log axis) of the best ``detectors`` by AUC, with their
    bootstrap 95 % bands, for one operating condition and crack model (default: the first)."""
    ds = result.dataset
    c = ds.condition.values[0] if condition is None else condition
    m = ds.crack_model.values[0] if crack_model is None else crack_model
    fig, axs = _axes(ax, (1, 1), (6.4, 4.6))
    ax = axs[0, 0]
    f = ds.far_grid.values[1:]
    for det in _top_detectors(ds, c, m, detectors):
        sub = ds.sel(detector=det, condition=c, crack_model=m)
        line, = ax.plot(f, sub.roc_tpr.values[1:], label=f"{det} (AUC {float(sub.auc):.3f})")
        ax.fill_between(f, sub.roc_lo.values[1:], sub.roc_hi.values[1:], color=line.get_color(), alpha=0.15, lw=0)
    ax.plot(f, f, ":", color="0.5", label="chance")
    ax.set_xscale("log")
    ax.set_xlabel("false-alarm rate")
    ax.set_ylabel("probability of detection (all studied lengths)")
    ax.set_title(f"ROC, {c:g} % torque, {m} (bands: bootstrap 95 %)")
    ax.legend(fontsize=8, loc="lower right")
    return fig


def plot_pod(result, far=None, detectors=4, size_label="crack length [mm]"):
    """POD against crack length (log axis) at false-alarm rate ``far`` (default: the first), a
    panel per (condition, crack model): the detector chosen on the training part and the next
    best by test AUC, the test part's hit fractions with Clopper-Pearson 95 % intervals, the
    MIL-HDBK-1823A hit/miss fit with its lower 95 % bound where there is one, and the 0.9 level."""
    ds = result.dataset
    f = float(ds.far.values[0]) if far is None else float(far)
    panels = [(c, m) for c in ds.condition.values for m in ds.crack_model.values]
    fig = Figure(figsize=(5.2 * len(panels), 4.2), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    L = ds.length_mm.values
    grid = np.geomspace(L.min(), L.max(), 200)
    for ax, (c, m) in zip(axes, panels):
        chosen = str(ds.chosen_detector.sel(condition=c, crack_model=m, far=f).values)
        dets = [chosen] + [d for d in _top_detectors(ds, c, m, detectors) if d != chosen][:max(detectors - 1, 0)]
        for det in dets:
            sub = ds.sel(detector=det, condition=c, crack_model=m, far=f)
            p = sub.pod.values
            err = np.vstack([p - sub.pod_lo.values, sub.pod_hi.values - p])
            text = result.a90_text(str(sub.hm_status.values), float(sub.hm_a90), float(sub.hm_a90_95),
                                   float(sub.hm_bracket_lo), float(sub.hm_bracket_hi))
            mark = " (chosen)" if det == chosen else ""
            bars = ax.errorbar(L, p, yerr=err, marker="o", capsize=3, ls="none", label=f"{det}{mark}: a90 {text}")
            if str(sub.hm_status.values) == "fitted" and np.isfinite(float(sub.hm_a90)):
                fit = result.hit_miss_fit(sub)
                ax.plot(grid, fit.pod(grid), color=bars[0].get_color(), lw=1.2)
                ax.plot(grid, fit.pod_lower(grid), color=bars[0].get_color(), lw=0.8, ls=":")
        ax.axhline(0.9, ls="--", color="0.4", lw=1)
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(size_label)
        ax.set_ylabel(f"POD at false-alarm rate {f:g} (test part)")
        ax.set_title(f"{c:g} % torque, {m}", fontsize=10)
        ax.legend(fontsize=7, loc="upper left")
    return fig


def plot_pair_time(sim, periods=5, ax=None):
    """A gear pair's mesh deflection over the half backlash (x / B; the flanks at +/-1) against mesh
    cycles, the last ``periods`` periods of a :class:`~epicycle.analysis.gear_pair.PairSimulation`."""
    fig, axes = _axes(ax, (1, 1), (6.4, 3.2))
    a = axes[0, 0]
    p = sim.pair
    cycles = sim.time * p.mesh_frequency
    keep = cycles >= cycles[-1] - periods
    scale, label = (p.b, "x / B") if p.b > 0 else (1e-6, "x [um]")
    a.plot(cycles[keep], sim.deflection[keep] / scale, lw=1.0)
    if p.b > 0:
        for level in (1.0, -1.0):
            a.axhline(level, color="0.5", lw=0.8, ls="--")
    a.set_xlabel("mesh cycles")
    a.set_ylabel(label)
    a.set_title(f"gear pair at omega_m / omega_n = {p.omega_m / p.natural_frequency:.3f}")
    return fig


def plot_pair_response(response, ax=None, harmonic_balance=None):
    """First-harmonic amplitude of a gear pair's mesh deflection against omega_m / omega_n, upward
    and downward sweeps (:class:`~epicycle.analysis.gear_pair.PairFrequencyResponse`), with the
    harmonic-balance curve and its jumps if given."""
    fig, axes = _axes(ax, (1, 1), (6.4, 4.0))
    a = axes[0, 0]
    if harmonic_balance is not None:
        hb = harmonic_balance
        a.plot(hb.ratio, hb.amplitude, color="0.6", lw=1.0, label="harmonic balance")
        for r, amp in hb.jump_up_sweep + hb.jump_down_sweep:
            a.plot(r, amp, "o", mfc="none", color="0.4", ms=6)
    styles = {"up": ("C0", "^", "sweep up", None), "down": ("C3", "v", "sweep down", "none")}
    for d, r in response.ratio.items():
        color, marker, label, face = styles[d]
        a.plot(r, response.amplitude[d], marker, color=color, mfc=face, ms=4, ls="none", label=label)
    lo = min(float(r.min()) for r in response.ratio.values())
    hi = max(float(r.max()) for r in response.ratio.values())
    a.set_xlim(lo, hi)
    a.set_xlabel("omega_m / omega_n")
    a.set_ylabel("first-harmonic amplitude of x / B" if response.pair.b > 0 else "amplitude of x (scaled)")
    a.legend(frameon=False)
    return fig
