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
import warnings
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .errors import ConfigError, EpicycleWarning
from .periodic import find_periodic_orbit, steps_for

__all__ = ["SpeedSweep", "sweep_speed", "resonance_speeds", "FIG10_SPEEDS"]

FIG10_SPEEDS = (100.0, 15000.0)


def resonance_speeds(config, harmonics=(1, 2, 3)):
    """Sun speeds [r/min] at which h f_m meets a natural frequency of the mean linear system."""
    from .modal import modes
    res = []
    i = config.train.ratio_sun_carrier
    for m in modes(config).modes:
        if m.kind == "rigid-body" or m.frequency <= 0:
            continue
        for h in harmonics:
            res.append((60 * i * m.frequency / (h * config.train.teeth_ring), h, m.frequency, m.kind))
    return sorted(res)


def _one_direction(task):
    data, source, speeds, steps_factor = task
    from .config import Config
    from .equations import build_system, mesh_response
    cfg0 = Config(data, source)
    out = []
    y = None
    for rpm in speeds:
        cfg = cfg0.replace({"operating.sun_speed_rpm": float(rpm)})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", EpicycleWarning)
            s = build_system(cfg.train, cfg.mesh, cfg.operating, cfg.crack, cfg.formulation)
        steps = steps_for(s, 1, per_fastest_period=steps_factor)
        orbit = find_periodic_orbit(s, y_guess=y, n=1, steps_per_period=steps, march_periods=60)
        row = {"speed_rpm": float(rpm), "converged": orbit.converged, "message": orbit.message}
        if orbit.converged:
            y = orbit.y0
            traj = orbit.trajectory[:-1]
            n = s.n_dof
            t = np.arange(traj.shape[0]) * orbit.period / traj.shape[0]
            r = mesh_response(s, t, traj[:, :n], traj[:, n:])
            N = cfg.train.n_planets
            b0 = cfg.mesh.B_sp if cfg.mesh.B_sp > 0 else 1e-6
            Fsp = r["F"][:, :N].sum(1) / (cfg.mesh.k_sp * b0)
            Frp = r["F"][:, N:2 * N].sum(1) / (cfg.mesh.k_rp * b0)
            contact = np.abs(r["x"][:, :2 * N]) <= s.arrays.blash[None, :2 * N]
            row.update(rms_sp=float(np.sqrt(np.mean(Fsp ** 2))), p2p_sp=float(np.ptp(Fsp)),
                       rms_rp=float(np.sqrt(np.mean(Frp ** 2))), p2p_rp=float(np.ptp(Frp)),
                       contact_loss=float(contact.mean()), stable=orbit.stable,
                       max_multiplier=orbit.max_multiplier, iterations=orbit.iterations)
        else:
            y = None
        out.append(row)
    return out


@dataclass
class SpeedSweep:
    """``dataset``: dims (direction, speed_rpm) with rms_sp, p2p_sp, rms_rp, p2p_rp, contact_loss,
    stable, max_multiplier, converged; ``resonances``: (speed, harmonic, natural frequency, kind)."""

    dataset: xr.Dataset
    resonances: list

    def plot(self):
        from .plotting import plot_speed_sweep
        return plot_speed_sweep(self)

    def hysteresis(self, var="rms_sp"):
        """Where the up and down sweeps disagree: ``gap`` (largest |down - up|), the speed range
        [r/min] in which they differ by more than 20 % of it, and ``softening`` (the down sweep rides
        the upper branch there, i.e. the resonance leans towards lower speeds)."""
        ds = self.dataset
        if set(ds.direction.values) != {"up", "down"}:
            return {"gap": math.nan, "from_rpm": math.nan, "to_rpm": math.nan, "softening": None}
        sep = ds[var].sel(direction="down").values - ds[var].sel(direction="up").values
        gap = float(np.nanmax(np.abs(sep))) if np.isfinite(sep).any() else math.nan
        region = np.flatnonzero(np.abs(np.nan_to_num(sep)) > 0.2 * gap) if np.isfinite(gap) else np.array([], int)
        sp = ds.speed_rpm.values
        if not region.size:
            return {"gap": gap, "from_rpm": math.nan, "to_rpm": math.nan, "softening": None}
        return {"gap": gap, "from_rpm": float(sp[region[0]]), "to_rpm": float(sp[region[-1]]),
                "softening": bool(np.nanmean(sep[region]) > 0)}


def sweep_speed(config, speeds_rpm, directions=("up", "down"), steps_factor=40, workers=None, progress=True):
    """Sweep the sun speed up and/or down with continuation; one process per direction."""
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing
    import os

    speeds = np.asarray(speeds_rpm, dtype=float)
    if speeds.size < 2 or np.any(speeds <= 0) or np.any(np.diff(speeds) <= 0):
        raise ConfigError("sweep-speed: need at least 2 increasing speeds > 0 r/min")
    for d in directions:
        if d not in ("up", "down"):
            raise ConfigError(f"--direction {d!r}: not known (accepted: up, down, both)")
    if config.formulation != "lagrange":
        raise ConfigError("sweep-speed: needs model.formulation = 'lagrange' (the printed equations diverge)")
    tasks = [(config.data, config.source, speeds if d == "up" else speeds[::-1], steps_factor) for d in directions]
    workers = min(len(tasks), os.cpu_count() or 1) if workers is None else workers
    if workers > 1:
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as ex:
            results = list(ex.map(_one_direction, tasks))
    else:
        results = [_one_direction(t) for t in tasks]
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
    return SpeedSweep(ds, resonance_speeds(config))
