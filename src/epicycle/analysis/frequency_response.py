"""Frequency response: sun-speed sweeps up and down by continuation of periodic orbits (paper §4.1,
Fig. 10), with dimensionless mesh forces, contact loss, Floquet stability and resonances.

Dimensionless mesh forces (Eq. 25 with Eq. 20's scales): F_sp_bar(t) = sum_i F_spi(t) / (k_sp b_0),
F_rp_bar(t) = sum_i F_rpi(t) / (k_rp b_0), b_0 the half backlash.  Per speed the RMS and the
peak-to-peak over the orbit are reported.  Each speed starts Newton from the previous speed's orbit
(continuation), so the up and down sweeps follow different branches where the response is
multivalued: jumps and hysteresis show up as the two sweeps separating.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from epicycle.analysis.periodic import find_periodic_orbit
from epicycle.errors import ConfigError

__all__ = ["SpeedSweep", "SpeedSweepCase", "sweep_speed", "resonance_speeds", "dimensionless_mesh_forces", "FIG10_SPEEDS"]

FIG10_SPEEDS = (100.0, 15000.0)


def resonance_speeds(config, harmonics=(1, 2, 3)):
    """Sun speeds [r/min] at which h f_m meets a natural frequency of the mean linear system:
    (speed, h, natural frequency [Hz], mode kind, multiplicity), a repeated natural frequency (the
    N - 1 degenerate planet modes of equally spaced planets) listed once with its multiplicity."""
    from epicycle.analysis.modal import modes
    i = config.train.ratio_sun_carrier
    groups = []                                          # [frequency, kind, multiplicity]
    for m in modes(config).modes:
        if m.kind == "rigid-body" or m.frequency <= 0:
            continue
        for g in groups:
            if abs(g[0] - m.frequency) <= 1e-6 * m.frequency and g[1] == m.kind:
                g[2] += 1
                break
        else:
            groups.append([m.frequency, m.kind, 1])
    res = [(60 * i * f / (h * config.train.teeth_ring), h, f, kind, mult)
           for f, kind, mult in groups for h in harmonics]
    return sorted(res)


@dataclass(frozen=True)
class SpeedSweepCase:
    """One direction of a speed sweep for the case runner: the configuration (data and source), the
    sun ``speeds`` [r/min] in sweep order, and the RK4 steps per period of the fastest mode
    (``steps_factor``).  Continuation runs along the speeds, so one direction is one case."""

    config_data: dict
    config_source: str
    speeds: tuple
    steps_factor: int = 40

    def run(self) -> list:
        """One row per speed: ``speed_rpm``, ``converged``, ``message`` and, for a found orbit, the RMS
        and peak-to-peak dimensionless mesh forces, contact loss, stability and Newton iterations."""
        from epicycle.config import Config
        from epicycle.model.equations import mesh_response
        from epicycle.model.system import System
        from dataclasses import replace
        cfg0 = Config(self.config_data, self.config_source)
        opts = replace(cfg0.periodic, steps_per_fastest_period=self.steps_factor)
        out = []
        y = None
        for rpm in self.speeds:
            cfg = cfg0.replace({"operating.sun_speed_rpm": float(rpm)})
            s = System.from_config(cfg, warn=False)
            orbit = find_periodic_orbit(s, y_guess=y, n=1, options=opts)
            row = {"speed_rpm": float(rpm), "converged": orbit.converged, "message": orbit.message}
            if orbit.converged:
                y = orbit.y0
                traj = orbit.trajectory[:-1]
                n = s.n_dof
                t = np.arange(traj.shape[0]) * orbit.period / traj.shape[0]
                r = mesh_response(s, t, traj[:, :n], traj[:, n:])
                N = cfg.train.n_planets
                Fsp, Frp = dimensionless_mesh_forces(r["F"], N, cfg.mesh.k_sp, cfg.mesh.k_rp, cfg.mesh.B_nominal)
                contact = np.abs(r["x"][:, :2 * N]) <= s.arrays.blash[None, :2 * N]
                row.update(rms_sp=float(np.sqrt(np.mean(Fsp ** 2))), p2p_sp=float(np.ptp(Fsp)),
                           rms_rp=float(np.sqrt(np.mean(Frp ** 2))), p2p_rp=float(np.ptp(Frp)),
                           contact_loss=float(contact.mean()), stable=orbit.stable,
                           max_multiplier=orbit.max_multiplier, iterations=orbit.iterations)
            else:
                y = None
            out.append(row)
        return out


def dimensionless_mesh_forces(F, n_planets, k_sp, k_rp, half_backlash):
    """Dimensionless total mesh forces of Eq. (25) with Eq. (20)'s scales.

    F_sp_bar = sum_i F_spi / (k_sp b_0), F_rp_bar = sum_i F_rpi / (k_rp b_0), b_0 the half backlash
    (1 um when the backlash is zero).

    Parameters
    ----------
    F : ndarray, shape (T, >= 2N)
        Element forces [N]: sun meshes 1..N, then ring meshes 1..N.
    n_planets : int
    k_sp, k_rp : float
        Mean mesh stiffnesses [N/m] (Eq. 10).
    half_backlash : float
        b_0 [m].

    Returns
    -------
    (F_sp_bar, F_rp_bar) : ndarrays of shape (T,)

    References
    ----------
    Fan et al. 2016, Eq. (20), (25).
    """
    N = n_planets
    b0 = half_backlash if half_backlash > 0 else 1e-6
    return F[:, :N].sum(1) / (k_sp * b0), F[:, N:2 * N].sum(1) / (k_rp * b0)


@dataclass
class SpeedSweep:
    """``dataset``: dims (direction, speed_rpm) with rms_sp, p2p_sp, rms_rp, p2p_rp, contact_loss,
    stable, max_multiplier, converged; ``resonances``: (speed, harmonic, natural frequency, kind)."""

    dataset: xr.Dataset
    resonances: list
    references: tuple = ()

    def plot(self, ax=None):
        """Fig. 10's view (:func:`epicycle.plotting.plot_speed_sweep`); ``ax``: two axes."""
        from epicycle.plotting import plot_speed_sweep
        return plot_speed_sweep(self, ax=ax)

    def hysteresis(self, var="rms_sp"):
        """Where the up and down sweeps disagree: ``gap`` (largest |down - up|), the speed range
        [r/min] in which they differ by more than 20 % of it, and ``softening`` (the down sweep rides
        the upper branch there, i.e. the resonance leans towards lower speeds)."""
        ds = self.dataset
        if set(ds.direction.values) != {"up", "down"}:
            return {"gap": math.nan, "from_rpm": math.nan, "to_rpm": math.nan, "softening": None,
                    "reason": "hysteresis needs both sweep directions (up and down)"}
        sep = ds[var].sel(direction="down").values - ds[var].sel(direction="up").values
        gap = float(np.nanmax(np.abs(sep))) if np.isfinite(sep).any() else math.nan
        region = np.flatnonzero(np.abs(np.nan_to_num(sep)) > 0.2 * gap) if np.isfinite(gap) else np.array([], int)
        sp = ds.speed_rpm.values
        if not region.size:
            return {"gap": gap, "from_rpm": math.nan, "to_rpm": math.nan, "softening": None,
                    "reason": "no speed range: the sweeps do not separate (or no orbit was found in both)"}
        return {"gap": gap, "from_rpm": float(sp[region[0]]), "to_rpm": float(sp[region[-1]]),
                "softening": bool(np.nanmean(sep[region]) > 0)}


def sweep_speed(config, speeds_rpm, directions=("up", "down"), steps_factor=40, workers=None, progress=True,
                scheduler=None):
    """Sweep the sun speed up and/or down with continuation; each direction is one case of the case
    runner (:func:`epicycle.studies.runner.run_cases`: a local Dask cluster by default, in this process with
    ``workers=1``, or ``scheduler``)."""
    from epicycle.analysis.solve import warm_kernels
    from epicycle.studies.runner import run_cases

    speeds = np.asarray(speeds_rpm, dtype=float)
    if speeds.size < 2 or np.any(speeds <= 0) or np.any(np.diff(speeds) <= 0):
        raise ConfigError("sweep_speed speeds_rpm: need at least 2 increasing speeds > 0 r/min")
    for d in directions:
        if d not in ("up", "down"):
            raise ConfigError(f"sweep_speed directions: {d!r} not known (accepted: 'up', 'down')")
    if config.formulation != "lagrange":
        raise ConfigError("sweep-speed: needs model.formulation = 'lagrange' (the printed equations diverge)")
    cases = [SpeedSweepCase(config.data, config.source, tuple(float(v) for v in (speeds if d == "up" else speeds[::-1])),
                            steps_factor) for d in directions]
    outcomes = run_cases(cases, workers=workers, scheduler=scheduler, progress=progress, desc="speed sweep", warm=warm_kernels)
    for o in outcomes:
        if not o.ok:
            raise RuntimeError(f"sweep_speed: the {directions[o.index]!r} sweep failed: {o.error}")
    results = [o.value for o in outcomes]
    vars_ = ("rms_sp", "p2p_sp", "rms_rp", "p2p_rp", "contact_loss", "max_multiplier")
    data = {v: (("direction", "speed_rpm"), np.full((len(directions), speeds.size), np.nan)) for v in vars_}
    data["stable"] = (("direction", "speed_rpm"), np.zeros((len(directions), speeds.size), dtype=np.int8))
    data["converged"] = (("direction", "speed_rpm"), np.zeros((len(directions), speeds.size), dtype=np.int8))
    for k, (d, rows) in enumerate(zip(directions, results)):
        for row in rows:
            j = int(np.searchsorted(speeds, row["speed_rpm"]))
            data["converged"][1][k, j] = int(row["converged"])
            if row["converged"]:
                data["stable"][1][k, j] = int(row["stable"])
                for v in vars_:
                    data[v][1][k, j] = row[v]
    ds = xr.Dataset(data, coords={"direction": list(directions), "speed_rpm": speeds},
                    attrs={"config_toml": config.to_toml(), "force_scale": "sum_i F_i / (k b_0), b_0 = half backlash",
                           "n_not_converged": int(sum(not r["converged"] for rows in results for r in rows))})
    from epicycle.references import references_of_config
    refs = references_of_config(config, periodic=True)
    ds.attrs["references"] = "\n".join(r.line() for r in refs)
    return SpeedSweep(ds, resonance_speeds(config), refs)
