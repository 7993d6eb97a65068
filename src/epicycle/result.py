"""Results: the typed :class:`Simulation` around an xarray Dataset, its status, netCDF I/O.

Plotting is delegated to :mod:`epicycle.plotting`, imported only when ``.plot()`` is called.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from .errors import SignalError

__all__ = ["SolverStatus", "Periodicity", "Simulation", "load_result", "build_dataset"]

CONTACT_MEANING = "0 = drive-side contact, 1 = separated (inside the backlash), 2 = back-side contact"


@dataclass(frozen=True)
class SolverStatus:
    """``ok``; ``code`` (success / diverged / non-finite state / too many steps / step size
    underflow); a human ``message`` saying when, where and why; solver statistics ``info``."""

    ok: bool
    code: str
    message: str
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Periodicity:
    """Verdict of the Poincare-section check: ``verdict`` ("period-n", "not periodic",
    "unknown"), ``period`` in mesh periods (0 if none), ``mismatch`` (relative), ``message``."""

    verdict: str
    period: int
    mismatch: float
    message: str


def _version():
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("epicycle")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def build_dataset(system, config, t, Y, status, per, freqs, lead, notes):
    """Assemble the result Dataset from sampled states (see :class:`Simulation`)."""
    from ._kernels import element_response

    n = system.n_dof
    N = system.train.n_planets
    q, qdot = Y[:, :n], Y[:, n:]
    p = system.params
    x, f_el, f_d = element_response(np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(Y), p.gidx, p.P,
                                    p.PG, p.nharm, p.omega)
    r = {"x": x, "F_elastic": f_el, "F_damping": f_d, "F": f_el + f_d}
    nr = 2 + N                                    # rotational DOFs
    planets = np.arange(1, N + 1)
    dims = ("time", "planet")

    def contact(x, b):
        return np.where(x > b, 0, np.where(x < -b, 2, 1)).astype(np.int8)

    data = {
        "theta": (("time", "dof"), q[:, :nr], {"units": "rad", "long_name": "deviation from nominal rotation"}),
        "omega": (("time", "dof"), qdot[:, :nr], {"units": "rad/s", "long_name": "deviation of angular velocity"}),
    }
    if system.compliant:
        data["u_post"] = (dims, q[:, nr:], {"units": "m", "long_name": "tangential displacement of the planet centre on its post"})
        data["F_post"] = (dims, r["F"][:, 2 * N:], {"units": "N", "long_name": "post spring force (elastic + damping)"})
    for name, sl in (("sp", slice(0, N)), ("rp", slice(N, 2 * N))):
        label = "sun-planet" if name == "sp" else "ring-planet"
        data[f"x_{name}"] = (dims, r["x"][:, sl], {"units": "m", "long_name": f"{label} mesh deflection"})
        data[f"F_{name}"] = (dims, r["F"][:, sl], {"units": "N", "long_name": f"{label} mesh force (elastic + damping)"})
        data[f"F_{name}_elastic"] = (dims, r["F_elastic"][:, sl], {"units": "N"})
        data[f"F_{name}_damping"] = (dims, r["F_damping"][:, sl], {"units": "N"})
        data[f"contact_{name}"] = (dims, contact(r["x"][:, sl], system.arrays.blash[sl]),
                                   {"long_name": f"{label} contact state", "flag_meanings": CONTACT_MEANING})
    attrs = {
        "title": f"epicycle simulation of {config.name}",
        "epicycle_version": _version(),
        "config_toml": config.to_toml(),
        "formulation": system.formulation,
        "solver_ok": int(status.ok),
        "solver_status": status.code,
        "solver_message": status.message,
        "solver_info": json.dumps(status.info),
        "periodicity": per.verdict,
        "periodicity_period": per.period,
        "periodicity_mismatch": per.mismatch,
        "periodicity_message": per.message,
        "lead_time_s": lead,
        "crack_length_mm": system.crack.length_mm,
        "crack_post": system.crack.post,
        "crack_model": system.crack.model,
        "crack_severity": system.crack.severity,
        "crack_amplitude_rad": system.crack.amplitude,
        "input_torque_Nm": system.operating.input_torque,
        "load_torque_Nm": system.operating.load_torque,
        "sun_speed_rpm": system.operating.sun_speed_rpm,
        "frequencies_json": json.dumps(freqs.to_dict()),
        "warnings": "\n".join(notes),
    }
    return xr.Dataset(data, coords={"time": ("time", t, {"units": "s"}), "planet": planets,
                                    "dof": system.dof_names[:nr]}, attrs=attrs)


class Simulation:
    """The result of :func:`epicycle.simulate`.

    ``.dataset`` (xarray) has coordinates ``time`` [s], ``planet`` (1..N), ``dof``
    (sun, carrier, planet1..N) and variables ``theta`` [rad], ``omega`` [rad/s] (deviations from
    nominal rotation; planets relative to the carrier), ``x_sp``, ``x_rp`` [m] mesh deflections,
    ``F_sp``, ``F_rp`` [N] mesh forces with their ``_elastic`` and ``_damping`` parts, and
    ``contact_sp``, ``contact_rp`` flags.  Its attributes carry the configuration as TOML text,
    the package version, the formulation, the solver status and statistics and the periodicity.
    """

    def __init__(self, dataset: xr.Dataset):
        self.dataset = dataset

    def __repr__(self):
        a = self.dataset.attrs
        return (f"<Simulation {a.get('title', '')}: {a['solver_message']}; {a['periodicity']}; "
                f"{self.dataset.sizes.get('time', 0)} samples>")

    @property
    def status(self) -> SolverStatus:
        a = self.dataset.attrs
        return SolverStatus(bool(a["solver_ok"]), a["solver_status"], a["solver_message"], json.loads(a["solver_info"]))

    @property
    def periodicity(self) -> Periodicity:
        a = self.dataset.attrs
        return Periodicity(a["periodicity"], int(a["periodicity_period"]), float(a["periodicity_mismatch"]),
                           a["periodicity_message"])

    @property
    def frequencies(self) -> dict:
        return json.loads(self.dataset.attrs["frequencies_json"])

    @property
    def warnings(self) -> list[str]:
        w = self.dataset.attrs.get("warnings", "")
        return w.split("\n") if w else []

    @property
    def config_toml(self) -> str:
        return self.dataset.attrs["config_toml"]

    def summary(self) -> dict:
        """Key numbers of the run (mean and peak-to-peak mesh forces per planet, status)."""
        ds = self.dataset
        out = {"status": self.status.code, "message": self.status.message, "periodicity": self.periodicity.verdict,
               "samples": int(ds.sizes.get("time", 0)), "warnings": self.warnings}
        if ds.sizes.get("time", 0):
            for v in ("F_sp", "F_rp"):
                out[f"{v}_mean_N"] = [float(a) for a in ds[v].mean("time").values]
                out[f"{v}_p2p_N"] = [float(a) for a in (ds[v].max("time") - ds[v].min("time")).values]
            out["contact_loss_fraction_sp"] = [float(a) for a in (ds.contact_sp != 0).mean("time").values]
            out["contact_loss_fraction_rp"] = [float(a) for a in (ds.contact_rp != 0).mean("time").values]
        return out

    def plot(self, planet: int = 1, ax=None, **kwargs):
        """Mesh forces of ``planet`` over a few carrier revolutions and their spectrum.

        Delegates to :func:`epicycle.plotting.plot_mesh_forces`; returns the figure.
        """
        from .plotting import plot_mesh_forces
        return plot_mesh_forces(self, planet=planet, **kwargs)

    def sensor(self, sensor=None):
        """The virtual ring sensor's channels (:func:`epicycle.sensor.sensor_signals`)."""
        from .sensor import Sensor, sensor_signals
        return sensor_signals(self.dataset, sensor or Sensor())

    def to_netcdf(self, path, sensor=None) -> Path:
        """Write the dataset to a netCDF file; returns the path.

        With a :class:`~epicycle.sensor.Sensor` its channels are added as ``sensor_sun``,
        ``sensor_ring``, ``sensor_total`` (same time axis) with ``sensor_*`` attributes, so that
        ``epicycle diagnose`` can read the file.
        """
        path = Path(path)
        ds = self.dataset
        if sensor is not None:
            sig = self.sensor(sensor)
            if sig.sizes["time"] != ds.sizes["time"]:
                raise ValueError("sensor.fs_hz differs from the simulation's; write the sensor signal separately")
            ds = ds.copy()
            for name in ("sun", "ring", "total"):
                ds[f"sensor_{name}"] = ("time", sig[name].values, sig[name].attrs)
            for k, v in sig.attrs.items():
                if k not in ("frequencies_json",):
                    ds.attrs[f"sensor_{k}"] = v
        ds.to_netcdf(path)
        return path


def load_result(path) -> Simulation:
    """Read a :class:`Simulation` written by :meth:`Simulation.to_netcdf`."""
    p = Path(path)
    if not p.is_file():
        raise SignalError(f"result {str(path)!r}: no such file")
    try:
        ds = xr.load_dataset(p)
    except Exception as exc:  # noqa: BLE001 - any reader failure means "not a result file"
        raise SignalError(f"result {str(path)!r}: not a readable netCDF file ({type(exc).__name__})") from None
    if "solver_message" not in ds.attrs or "F_sp" not in ds:
        raise SignalError(f"result {str(path)!r}: not an epicycle simulation (no solver status or F_sp)")
    return Simulation(ds)
