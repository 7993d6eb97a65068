"""The virtual sensor: a transducer fixed on the ring that sees each planet through a window.

In the torsional model nothing depends on the carrier angle: with in-phase planets the response
is periodic with the mesh period and no raw mesh deflection carries a line at N f_c.  The paper's
observations (Fig. 11: five peaks per carrier revolution, "sharp changes when Planet gear 1 passes
by the virtual sensor"; the N f_c feature of Figs. 13-15) appear only through the measurement:
each planet's mesh forces reach a transducer fixed on the ring through a transmission path whose
weight depends on the planet's angular distance from it (McFadden & Smith 1985; Inalpolat &
Kahraman 2009).  The sensor is therefore part of the model.

Conventions: angles are measured in the direction of carrier rotation from planet 1's position at
t = 0 (the start of the integration); planet i sits 2 pi (i - 1) / N *behind* planet 1, so the
planets pass a fixed sensor in the order 1, 2, ..., N.  The channels are force-proportional
[N]: sun-side  s_sun(t) = sum_i w(phi_i(t) - psi) F_spi(t), ring-side  s_ring(t) = sum_i w(...)
F_rpi(t), and their sum.  The transmission path is the window only; housing dynamics are not
modelled.

References
----------
McFadden PD, Smith JD. An explanation for the asymmetry of the modulation sidebands about the
tooth meshing frequency in epicyclic gear vibration. Proc IMechE C 1985;199(1):65-70.
Inalpolat M, Kahraman A. A theoretical and experimental investigation of modulation sidebands of
planetary gear sets. J Sound Vib 2009;323:677-696.
Fan et al. 2016, assumption (1) of section 2.1 and Fig. 11.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable

import numpy as np

from epicycle.errors import ConfigError, check_range

__all__ = ["Sensor", "SensorSignals", "sensor_unit", "accelerometer_channels", "SENSOR_KINDS", "planet_angles", "hann_weight", "sensor_signals", "tach_pulse_times",
           "speed_fluctuation"]


SENSOR_KINDS = ("mesh-force", "accelerometer")
ACCELEROMETER_TERMS = ("motion", "path")


def hann_weight(delta, width):
    """Hann window of total angular width ``width`` [rad] centred on the sensor.

    w(delta) = cos^2(pi delta / width) for |delta| < width / 2, else 0; ``delta`` is the planet's
    angular distance from the sensor [rad], wrapped to [-pi, pi).
    """
    d = np.asarray(delta, dtype=float)
    out = np.zeros(d.shape)
    inside = np.abs(d) < width / 2
    out[inside] = np.cos(np.pi * d[inside] / width) ** 2       # the cosine only where the window is open
    return out


@dataclass(frozen=True)
class Sensor:
    """A transducer fixed on the ring.

    Parameters
    ----------
    angle : float
        Position on the ring [rad] (see the module docstring for the origin).
    width : float or None
        Total width of the Hann window [rad]; ``None`` = one planet spacing 2 pi / N.
    weight : callable or None
        A user transmission-path weight ``w(delta_rad) -> array`` replacing the Hann window.
    noise_snr_db : float or None
        Add white Gaussian noise at this signal-to-noise ratio [dB] (AC power of each channel).
    seed : int
        Seed of the noise generator.
    fs : float or None
        The sensor's own sampling rate [Hz]; ``None`` keeps the simulation's.
    kind : str
        ``"mesh-force"`` (default: the window sum of mesh forces [N], the torsional model's sensor)
        or ``"accelerometer"`` (lateral model only: the housing acceleration [m/s^2] on the radial
        axis at ``angle``, :func:`accelerometer_channels`).
    path_mass : float or None
        Accelerometer with the mass-scale path: effective mass m_path [kg] of the path term;
        ``None``: the ring mass of the lateral model.
    terms : tuple of str
        Accelerometer: the terms summed into the ``total`` channel, of ``("motion", "path")``
        (the torsional model has no housing motion: ``("path",)`` only).
    path : object or None
        Accelerometer: the transmission path from the ring-mesh forces to the sensor
        (:mod:`epicycle.signals.paths`: :class:`~epicycle.signals.paths.MassScalePath`,
        :class:`~epicycle.signals.paths.FrequencyResponsePath`,
        :class:`~epicycle.signals.paths.ModalHousingPath`); ``None``: the mass scale with
        ``path_mass``.
    """

    angle: float = 0.0
    width: float | None = None
    weight: Callable | None = None
    noise_snr_db: float | None = None
    seed: int = 0
    fs: float | None = None
    kind: str = "mesh-force"
    path_mass: float | None = None
    terms: tuple = ("motion", "path")
    path: object = None

    def __post_init__(self):
        check_range("sensor.angle_deg", math.degrees(self.angle), -3600, 3600, unit="deg")
        if self.width is not None:
            check_range("sensor.width_deg", math.degrees(self.width), 0, 360, lo_open=True, unit="deg")
        if self.noise_snr_db is not None:
            check_range("sensor.noise_snr_db", self.noise_snr_db, -40, 200, unit="dB")
        if self.fs is not None:
            check_range("sensor.fs_hz", self.fs, 1, 1e8, unit="Hz")
        if self.weight is not None and not callable(self.weight):
            raise ConfigError("sensor.weight: expected a function of the angular distance [rad]")
        if self.kind not in SENSOR_KINDS:
            raise ConfigError(f"sensor.kind = {self.kind!r}: not known (accepted: {', '.join(map(repr, SENSOR_KINDS))})")
        if self.path_mass is not None:
            check_range("sensor.path_mass_kg", self.path_mass, 0, 1e6, lo_open=True, unit="kg")
        if self.path is not None and not hasattr(self.path, "acceleration"):
            raise ConfigError("sensor.path: expected a transmission path (epicycle.signals.paths)")
        if not self.terms or any(t not in ACCELEROMETER_TERMS for t in self.terms) or len(set(self.terms)) != len(self.terms):
            raise ConfigError(f"sensor.terms = {list(self.terms)!r}: expected distinct terms of "
                              f"{list(ACCELEROMETER_TERMS)!r}")

    @property
    def transmission_path(self):
        """The accelerometer's path object (``path``, or the mass scale of ``path_mass``)."""
        from epicycle.signals.paths import MassScalePath
        return self.path if self.path is not None else MassScalePath(self.path_mass)

    def weights(self, delta, n_planets):
        if self.weight is not None:
            return np.asarray(self.weight(delta), dtype=float)
        return hann_weight(delta, self.width if self.width is not None else 2 * math.pi / n_planets)


def planet_angles(t, f_c, n_planets):
    """Nominal angular position of each planet [rad], shape (len(t), N): 2 pi f_c t - 2 pi (i-1)/N."""
    t = np.asarray(t, dtype=float)[:, None]
    return 2 * np.pi * f_c * t - 2 * np.pi * np.arange(n_planets)[None, :] / n_planets


def sensor_unit(sensor) -> str:
    """The unit of a sensor's channels: "m/s^2" for the accelerometer, "N" for the mesh-force sensor."""
    return "m/s^2" if sensor.kind == "accelerometer" else "N"


def path_mass(config, sensor):
    """m_path [kg] of the mass-scale path: ``sensor.path_mass``, else the lateral model's ring mass
    (None for the torsional model)."""
    if sensor.path_mass is not None:
        return float(sensor.path_mass)
    return float(config.lateral.ring_mass) if config.lateral is not None else None


def accelerometer_channels(sim, sensor: Sensor, w, delta, t) -> dict:
    """The housing accelerometer's terms [m/s^2] for a :class:`Simulation`.

    * ``motion`` (lateral model only): the ring's (housing's) fixed-frame acceleration projected on
      the sensor's radial axis at the fixed angle psi: a_X cos psi + a_Y sin psi (``a_ring`` of the
      result, exact kinematics of the carrier-frame coordinates,
      :func:`epicycle.model.lateral.ring_acceleration`);
    * ``path``: each planet's ring-mesh force F_rn(t) reaching the sensor through the sensor's
      transmission path (:mod:`epicycle.signals.paths`), which depends on the planet's angular
      distance delta_n(t) from the sensor: the mass scale sum_n w(delta_n) F_rn / m_path (default;
      m_path = ``sensor.path_mass_kg`` or the ring mass), a frequency response H(f, delta), or a
      modal housing.  ``path_planet`` (T, N) holds each planet's share (the path is linear).

    ``w`` (T, N): the window weights, ``delta`` (T, N): the angular distances [rad], ``t`` (T,) [s].
    """
    arrays = sim.arrays
    out = {}
    if "motion" in sensor.terms:
        if "a_ring" not in arrays:
            raise ConfigError("sensor.terms = ['motion', ...]: the result has no ring acceleration (needs model.type = "
                              "'lateral'; the torsional model's accelerometer has terms = ['path'])")
        a = arrays.values("a_ring")
        out["motion"] = a[:, 0] * math.cos(sensor.angle) + a[:, 1] * math.sin(sensor.angle)
    path = sensor.transmission_path
    F = arrays.values("F_rp")
    m = path_mass(sim.config, sensor)
    each = np.column_stack([path.acceleration(t, delta[:, [i]], F[:, [i]], w[:, [i]], mass=m)
                            for i in range(F.shape[1])])
    out["path"] = each.sum(axis=1)
    return out, each


def tach_pulse_times(t0, t1, f_c):
    """Once-per-carrier-revolution pulse times in [t0, t1): planet 1 at angle 0 (t = k / f_c)."""
    k = np.arange(math.ceil(t0 * f_c - 1e-9), math.floor(t1 * f_c - 1e-9) + 1)
    return k / f_c


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def sensor_signals(sim, sensor: Sensor = Sensor()) -> "SensorSignals":
    """The sensor's channels for a :class:`~epicycle.result.Simulation`.

    Returns
    -------
    xarray.Dataset
        ``sun``, ``ring``, ``total`` [N] on ``time``, the per-planet ``weight`` and the
        attribute ``tach_times_s`` (once-per-revolution reference); attributes record the
        sensor settings and the characteristic frequencies (``f_c_hz``, ``f_m_hz``, ...).
    """
    from epicycle.result_arrays import arrays_to_dataset
    return SensorSignals(arrays_to_dataset(sensor_arrays(sim, sensor)))


def sensor_arrays(sim, sensor: Sensor = Sensor()):
    """The channels of :func:`sensor_signals` as :class:`~epicycle.result_arrays.ResultArrays`
    (numpy only: what a netCDF result stores, without xarray)."""
    from epicycle.result_arrays import ResultArrays, normalised
    arrays = sim.arrays
    fr = sim.frequencies.to_dict()
    planet = arrays.values("planet")
    N = planet.size
    t = arrays.values("time")
    if t.size < 2:
        raise ConfigError("sensor: the simulation has fewer than 2 samples")
    delta = _wrap(planet_angles(t, fr["f_c"], N) - sensor.angle)
    w = sensor.weights(delta, N)
    each = None
    if sensor.kind == "accelerometer":
        (parts, each), unit = accelerometer_channels(sim, sensor, w, delta, t), "m/s^2"
        names = tuple(parts)
    else:
        parts, unit = {"sun": np.sum(w * arrays.values("F_sp"), axis=1), "ring": np.sum(w * arrays.values("F_rp"), axis=1)}, "N"
        names = ("sun", "ring")
    fs = 1.0 / (t[1] - t[0])
    if sensor.fs is not None and not math.isclose(sensor.fs, fs, rel_tol=1e-9):
        import scipy.signal                  # only to resample (~10 MB and 0.1 s to import)
        ratio = Fraction(sensor.fs / fs).limit_denominator(1000)
        f_mesh = fr["f_c"] * sim.config.train.teeth_ring if "f_c" in fr else 0.0
        if ratio.numerator == 0 or fs * ratio.numerator / ratio.denominator < 2.5 * f_mesh:
            from epicycle.errors import ConfigError
            raise ConfigError(f"sensor.fs_hz = {sensor.fs:g}: below 2.5 f_m = {2.5 * f_mesh:.1f} Hz (accepted: a rate "
                              "that resolves the mesh frequency, or unset for the solver's)")
        parts = {k: scipy.signal.resample_poly(v, ratio.numerator, ratio.denominator) for k, v in parts.items()}
        if each is not None:
            each = scipy.signal.resample_poly(each, ratio.numerator, ratio.denominator, axis=0)
        fs = fs * ratio.numerator / ratio.denominator
        t = t[0] + np.arange(parts[names[0]].size) / fs
        w = sensor.weights(_wrap(planet_angles(t, fr["f_c"], N) - sensor.angle), N)
    summed = names if sensor.kind != "accelerometer" else tuple(n for n in names if n in sensor.terms)
    channels = dict(parts, total=sum(parts[k] for k in summed))
    if sensor.noise_snr_db is not None:
        rng = np.random.default_rng(sensor.seed)
        for name in (*names, "total"):
            x = channels[name]
            sigma = math.sqrt(np.var(x) / 10 ** (sensor.noise_snr_db / 10))
            channels[name] = x + rng.normal(0.0, sigma, x.size)
    attrs = {
        "sensor_angle_rad": sensor.angle,
        "sensor_window": "user function" if sensor.weight is not None else "hann",
        "sensor_width_rad": sensor.width if sensor.width is not None else 2 * math.pi / N,
        "noise_snr_db": sensor.noise_snr_db if sensor.noise_snr_db is not None else "none",
        "noise_seed": sensor.seed,
        "fs_hz": fs,
        "tach_times_s": tach_pulse_times(t[0], t[-1] + 1 / fs, fr["f_c"]),
        **{f"{k}_hz" if k.startswith("f_") else k: float(v) for k, v in fr.items()},
        "n_planets": N,
        "crack_post": int(sim.config.crack.post) if sim.config.crack.length_mm > 0 else 0,
        "sensor_kind": sensor.kind, "units": unit, "side_channels": list(names),
    }
    if sensor.kind == "accelerometer":
        attrs["accelerometer_terms"] = list(sensor.terms)
        attrs.update(sensor.transmission_path.describe(path_mass(sim.config, sensor)))
    long = {"sun": "sun-side sensor channel", "ring": "ring-side sensor channel",
            "motion": "housing (ring) acceleration on the sensor axis", "path": "transmission-path term",
            "total": " + ".join(summed)}
    data = {k: ("time", v, {"units": unit, "long_name": long[k]}) for k, v in channels.items()}
    data["weight"] = (("time", "planet"), w, {"long_name": "transmission-path weight"})
    if each is not None:
        data["path_planet"] = (("time", "planet"), each, {"units": unit, "long_name": "each planet's path term"})
    return ResultArrays(normalised(data), normalised({"time": ("time", t, {"units": "s"}), "planet": planet}), attrs)


class SensorSignals:
    """The virtual sensor's channels: ``.dataset`` (xarray: ``sun``, ``ring``, ``total`` [N] on
    ``time``, per-planet ``weight``; attributes: sensor settings, ``fs_hz``, ``tach_times_s``,
    characteristic frequencies ``f_c_hz``, ...).  Reading it like the dataset (``sig.total``,
    ``sig["ring"]``, ``sig.attrs``) reads the dataset; ``.plot()`` draws Fig. 11's view."""

    def __init__(self, dataset: xr.Dataset):
        self.dataset = dataset

    def __getattr__(self, name):
        if name == "dataset":
            raise AttributeError(name)
        return getattr(self.dataset, name)

    def __getitem__(self, key):
        return self.dataset[key]

    def __repr__(self):
        return f"<SensorSignals {self.dataset.sizes.get('time', 0)} samples at {self.dataset.attrs.get('fs_hz', 0):g} Hz>"

    def plot(self, revolutions=2.0, ax=None):
        """Channels over ``revolutions`` carrier revolutions with the planet passes marked; returns the
        figure (:func:`epicycle.plotting.plot_sensor`)."""
        from epicycle.plotting import plot_sensor
        return plot_sensor(self, revolutions=revolutions, ax=ax)


def speed_fluctuation(x, fs, t0, tach_times, amplitude, frequency, phase=0.0):
    """A record taken at constant speed, re-timed as if the speed fluctuated within it.

    The speed is r(t) = 1 + a sin(2 pi f_p (t - t0) + phi) times the nominal, so the shaft angle the
    nominal record shows at time tau is reached at the time t with
    tau(t) = t + a / (2 pi f_p) (cos phi - cos(2 pi f_p (t - t0) + phi)).  The new record samples
    x(tau(t_n)) on the same grid t_n = t0 + n / fs (cubic interpolation) for every t_n whose tau
    lies inside the nominal record, and the tach follows: pulse k moves to tau^-1(p_k).  This is a
    kinematic model of the fluctuation: the dynamics are those of the nominal speed (valid while
    the fluctuation is slow against the mesh and resonance frequencies).

    Parameters
    ----------
    x : ndarray
        Nominal record [any unit], sampled at ``fs`` [Hz] from ``t0`` [s].
    tach_times : ndarray
        Nominal once-per-revolution pulse times [s].
    amplitude : float
        a, the relative speed amplitude (0.02 = +/- 2 %); |a| < 0.5.
    frequency : float
        f_p [Hz], the fluctuation's frequency (> 0).
    phase : float
        phi [rad].

    Returns
    -------
    (x_new, tach_new)
    """
    from scipy.interpolate import CubicSpline

    from epicycle.errors import SignalError
    if not (0 <= amplitude < 0.5 and frequency > 0):
        raise SignalError(f"speed fluctuation: amplitude {amplitude!r} (accepted: [0, 0.5)) and frequency "
                          f"{frequency!r} Hz (accepted: > 0)")
    x = np.asarray(x, dtype=float)
    t = t0 + np.arange(x.size) / fs
    w = 2 * np.pi * frequency

    def tau(tt):
        return tt + amplitude / w * (math.cos(phase) - np.cos(w * (tt - t0) + phase))
    tn = tau(t)
    keep = tn <= t[-1]
    x_new = CubicSpline(t, x)(tn[keep])
    p = np.asarray(tach_times, dtype=float)
    p_new = np.interp(p, tn, t)                 # tau is increasing and smooth: invert on the sample grid
    t_end = t[0] + (np.count_nonzero(keep) - 1) / fs
    return x_new, p_new[(p >= tau(t[0])) & (p_new <= t_end)]
