"""Parametric-instability maps: the largest Floquet multiplier over a grid of sun speed x a parameter.

Two kinds of map (issue 16):

* ``kind="linear"``: the linear time-periodic (LTP) system of the train: every mesh in contact (no
  backlash), the time-varying stiffness of Eq. (9), the damping of Eq. (13), no forcing.  Its
  monodromy over one mesh period (the compiled variational kernel,
  :class:`~epicycle.solvers.methods.RK4Variational`) does not depend on any orbit, and |mu|max > 1 marks the
  instability tongues near h f_m = f_i + f_j (Lin & Parker 2002).
* ``kind="orbit"``: the Floquet multipliers of the nonlinear period-1 orbit of the configured train
  (:func:`epicycle.analysis.periodic.find_periodic_orbit`), NaN where no orbit is found.

Each grid row (one sun speed, every parameter value) is one case of the case runner.

References
----------
Lin J, Parker RG. Planetary gear parametric instability caused by mesh stiffness variation.
J Sound Vib 2002;249(1):129-45.
Nayfeh AH, Mook DT. Nonlinear Oscillations. Wiley 1979, ch. 5 (Mathieu equation, Floquet theory).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from epicycle.errors import ConfigError, check_int

__all__ = ["ltp_system", "ltp_max_multiplier", "StabilityCase", "StabilityMap", "stability_map", "KINDS",
           "combination_speeds"]

KINDS = ("linear", "orbit")
LTP_CHANGES = {"mesh.half_backlash_sun_planet_um": 0.0, "mesh.half_backlash_ring_planet_um": 0.0,
               "mesh.error_amplitude_sun_planet_um": 0.0, "mesh.error_amplitude_ring_planet_um": 0.0,
               "crack.length_mm": 0.0}


def ltp_system(config):
    """The linear time-periodic system of a configuration (no backlash, no forcing)."""
    from epicycle.model.system import System
    return System.from_config(config.replace(LTP_CHANGES), warn=False)


def ltp_max_multiplier(system, steps_per_period=None):
    """Largest |Floquet multiplier| of ``system`` about y = 0 over one mesh period (the rigid-body
    pair removed).  Meaningful for a system without backlash (every mesh always in contact)."""
    from epicycle.analysis.periodic import floquet_multipliers, rigid_mode, steps_for
    from epicycle.solvers.methods import RK4Variational
    steps = steps_per_period or steps_for(system, 1)
    _, Phi = RK4Variational(steps).integrate(system, np.zeros(2 * system.n_dof), 1)
    return float(np.max(np.abs(floquet_multipliers(Phi, rigid_mode(system.G)))))


@dataclass(frozen=True)
class StabilityCase:
    """One row of a stability map: the configuration (data and source), a sun ``speed_rpm``, the
    configuration path ``parameter`` and its ``values``, the map ``kind``."""

    config_data: dict
    config_source: str
    speed_rpm: float
    parameter: str
    values: tuple
    kind: str = "linear"
    cache: bool = True

    def run(self) -> list:
        from epicycle.analysis.periodic import find_periodic_orbit
        from epicycle.config import Config
        from epicycle.model.system import System
        base = Config(self.config_data, self.config_source).replace({"operating.sun_speed_rpm": self.speed_rpm})
        out = []
        for v in self.values:
            cfg = base.replace({self.parameter: float(v)})
            path = _cache_path(cfg, self.kind) if self.cache else None
            if path is not None and path.is_file():
                out.append(float(path.read_text()))       # "nan" for a point without an orbit
                continue
            if self.kind == "linear":
                mu = ltp_max_multiplier(ltp_system(cfg))
            else:
                orbit = find_periodic_orbit(System.from_config(cfg, warn=False))
                mu = orbit.max_multiplier if orbit.converged else math.nan
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(repr(float(mu)))
                os.replace(tmp, path)                      # atomic: a reader sees a whole value or none
            out.append(mu)
        return out


def _cache_path(config, kind):
    """One file per grid point under the cache directory, keyed by the point's full configuration,
    the map kind and the epicycle version (``$EPICYCLE_CACHE``/stability/<sha256>)."""
    import hashlib

    from epicycle._version import __version__
    from epicycle.cache import cache_dir
    key = hashlib.sha256(f"{kind}\n{__version__}\n{config.to_toml()}".encode()).hexdigest()
    return cache_dir() / "stability" / key


def combination_speeds(config, harmonics=(1, 2), max_speed=None):
    """Sun speeds [r/min] at which h f_m = f_i + f_j (sum combinations and f_i = f_j: the principal
    tongues) for the natural frequencies of the mean linear system: list of (speed, h, f_i, f_j)."""
    from epicycle.analysis.modal import modes
    f = sorted({round(m.frequency, 6) for m in modes(config).modes if m.kind != "rigid-body" and m.frequency > 0})
    tr = config.train
    out = []
    for h in harmonics:
        for a in range(len(f)):
            for b in range(a, len(f)):
                fm = (f[a] + f[b]) / h
                rpm = 60 * tr.ratio_sun_carrier * fm / tr.teeth_ring
                if max_speed is None or rpm <= max_speed:
                    out.append((rpm, h, f[a], f[b]))
    return sorted(out)


class StabilityMap:
    """``dataset``: ``max_multiplier`` on (speed_rpm, <parameter>); ``combinations``: (speed, h,
    f_i, f_j) of :func:`combination_speeds`; ``.unstable`` the cells with |mu| > 1 + 1e-6;
    ``.plot(ax=None)``."""

    def __init__(self, dataset, combinations, kind, parameter):
        self.dataset = dataset
        self.combinations = combinations
        self.kind = kind
        self.parameter = parameter

    @property
    def unstable(self):
        return self.dataset.max_multiplier > 1 + 1e-6

    def plot(self, ax=None):
        """Heat map of |mu|max with the tongue boundaries (|mu| = 1) and the combination resonances."""
        from epicycle.plotting import plot_stability_map
        return plot_stability_map(self, ax=ax)


def stability_map(config, speeds_rpm, parameter="mesh.stiffness_amplitude_ratio", values=(0.0, 0.1, 0.2, 0.3),
                  kind="linear", workers=None, progress=True, scheduler=None, cache=True) -> StabilityMap:
    """The largest Floquet multiplier over ``speeds_rpm`` x ``values`` of the configuration path
    ``parameter`` (e.g. ``mesh.stiffness_amplitude_ratio``, ``operating.input_torque_percent``,
    ``mesh.damping_ratio``); every row on the case runner.  With ``cache`` each grid point's value is
    kept in the cache directory (``$EPICYCLE_CACHE`` or ``~/.cache/epicycle``), keyed by the point's
    full configuration, the kind and the version, so a refined or extended grid recomputes only new
    points."""
    import xarray as xr

    from epicycle.analysis.solve import warm_kernels
    from epicycle.studies.runner import run_cases
    speeds = np.asarray(speeds_rpm, dtype=float)
    vals = np.asarray(values, dtype=float)
    if kind not in KINDS:
        raise ConfigError(f"stability.kind = {kind!r}: not known (accepted: {', '.join(map(repr, KINDS))})")
    check_int("stability.speeds", speeds.size, 1, 10 ** 5)
    check_int("stability.values", vals.size, 1, 10 ** 5)
    if np.any(~np.isfinite(speeds)) or np.any(speeds <= 0):
        raise ConfigError("stability.speeds_rpm: accepted finite speeds > 0 r/min")
    for v in vals:
        config.replace({parameter: float(v)})          # the path and every value checked before any work
    if config.formulation != "lagrange":
        raise ConfigError("stability maps need model.formulation = 'lagrange' (the printed equations diverge)")
    cases = [StabilityCase(config.data, config.source, float(s), parameter, tuple(map(float, vals)), kind, cache)
             for s in speeds]
    outcomes = run_cases(cases, workers=workers, scheduler=scheduler, progress=progress, desc="stability map", warm=warm_kernels)
    grid = np.full((speeds.size, vals.size), np.nan)
    failed = []
    for o in outcomes:
        if o.ok:
            grid[o.index] = o.value
        else:
            failed.append(f"{speeds[o.index]:g} r/min: {o.error}")
    from epicycle._version import __version__
    ds = xr.Dataset({"max_multiplier": (("speed_rpm", "value"), grid,
                                        {"long_name": "largest |Floquet multiplier| over one mesh period"})},
                    coords={"speed_rpm": speeds, "value": vals},
                    attrs={"kind": kind, "parameter": parameter, "config_toml": config.to_toml(),
                           "epicycle_version": __version__, "failed_rows": "\n".join(failed)})
    return StabilityMap(ds, combination_speeds(config, max_speed=float(speeds.max())), kind, parameter)
