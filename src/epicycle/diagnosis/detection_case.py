"""One case of a detection study: a record of one gearbox, simulated, re-timed, scaled, given
another tone and the noise floor, then every detector computed from the record and its tach alone
(:class:`DetectionCase`), with the record's level and mesh line (:func:`record_features`) and the
run's physical regime (:func:`regime`).  The spec that draws the cases is
:mod:`epicycle.diagnosis.detection_spec`; the store and the case runner's loop, :mod:`epicycle.diagnosis.detection_study`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DetectionCase", "record_features", "fault_lines", "regime", "DETECTORS", "EXTRAS", "FAULT_LINES"]

#: detectors computed for every case, on the summed sensor channel (a measurable signal)
DETECTORS = ("nfc", "fc", "rms", "crest_factor", "kurtosis", "fm0", "fm4", "m6a", "m8a", "energy_ratio", "na4",
             "nb4", "energy_operator", "sideband_level_factor", "sideband_index", "sideband_ratio_h1",
             "sideband_ratio_h2", "sideband_ratio_h3", "planet_rms_max_over_median")
#: detectors of a study with a tooth-fault population (:func:`fault_lines`; docs/model.md section 14,
#: "Tooth faults"): the summed channel's amplitude at a sun and a planet tooth's meeting rates, and
#: the root-sum-square of the sidebands those rates put around the first three mesh harmonics; a ring
#: tooth meets the planets at N f_c, read by ``nfc``
FAULT_LINES = ("fault_line_sun", "fault_line_planet", "fault_sidebands_sun", "fault_sidebands_planet")
#: mesh harmonics and sideband orders of the ``fault_sidebands_*`` detectors
FAULT_SIDEBAND_HARMONICS, FAULT_SIDEBAND_ORDERS = (1, 2, 3), (1, 2)
#: per-case quantities that are not detectors: the record's level and mesh line (the domain a
#: diagnosis is calibrated for) and the physical regime (dynamic load factor, contact loss)
EXTRAS = ("record_rms", "mesh_line", "mesh_line_db", "dynamic_load_factor", "contact_loss_fraction")


@dataclass(frozen=True)
class DetectionCase:
    """One drawn case for the case runner: configuration ``changes`` on the base, the record's
    ``revolutions`` at ``fs``, the sensor's ``noise`` (``rms`` floor, or ``snr_relative_db``, and
    its ``seed``), the gearbox's sensor ``gain``, another ``tone`` (Hz, amplitude, phase), the
    speed fluctuation (relative ``fluctuation`` at ``fluctuation_hz`` and ``phase``) and its labels
    (condition, population, length, post, gearbox, split)."""

    config_data: dict
    config_source: str
    changes: dict
    revolutions: int
    fs: float
    noise: dict
    gain: float
    tone: tuple
    fluctuation: float
    fluctuation_hz: float
    phase: float
    condition: int
    crack_model: str
    length_mm: float
    post: int
    gearbox: int
    split: int
    user_detectors: tuple = ()
    fault_lines: bool = False

    def config(self):
        """The case's configuration (built once per case object: a tooth fault's tables take a second)."""
        cfg = self.__dict__.get("_config")
        if cfg is None:
            from epicycle.config import Config
            cfg = Config(self.config_data, self.config_source).replace(self.changes)
            self.__dict__["_config"] = cfg
        return cfg

    def signal(self):
        """(the measured record as a :class:`epicycle.signals.files.Signal`, the simulation)."""
        from epicycle.analysis.solve import simulate
        from epicycle.diagnosis.features import feature_options
        from epicycle.model.system import System
        from epicycle.signals.files import Signal
        from epicycle.signals.sensor import Sensor, sensor_unit, speed_fluctuation
        cfg = self.config()
        sim = simulate(System.from_config(cfg, warn=False), feature_options(cfg, self.revolutions + 1, self.fs))
        if not sim.status.ok or sim.arrays.sizes["time"] < 2:
            return None, sim
        # the configuration's sensor without its own noise (the study's noise is added below)
        sensor = Sensor(angle=cfg.sensor.angle, kind=cfg.sensor.kind, path_mass=cfg.sensor.path_mass,
                        terms=cfg.sensor.terms, path=cfg.sensor.path)
        from epicycle.signals.sensor import sensor_arrays
        sig = sensor_arrays(sim, sensor)
        x, t0, tach = sig.values("total"), float(sig.values("time")[0]), np.asarray(sig.attrs["tach_times_s"])
        if self.fluctuation > 0:
            x, tach = speed_fluctuation(x, self.fs, t0, tach, self.fluctuation, self.fluctuation_hz, self.phase)
        x = x * self.gain
        f_tone, a_tone, ph_tone = self.tone
        if a_tone > 0:
            x = x + a_tone * np.sin(2 * np.pi * f_tone * (t0 + np.arange(x.size) / self.fs) + ph_tone)
        rng = np.random.default_rng(self.noise["seed"])
        if self.noise.get("snr_relative_db") is not None:          # knows the record: for comparison only
            x = x + rng.normal(0.0, math.sqrt(np.var(x) / 10 ** (self.noise["snr_relative_db"] / 10)), x.size)
        elif self.noise["rms"] > 0:
            x = x + rng.normal(0.0, self.noise["rms"], x.size)
        return Signal(x, self.fs, t0, tach, "detection case", "total", units=sensor_unit(sensor)), sim

    def run(self) -> dict:
        """The detectors' values (:data:`DETECTORS`), the :data:`EXTRAS`, ``status``, ``periodicity``."""
        from epicycle.signals.indicators import indicator_table
        sig, sim = self.signal()
        if sig is None:
            return {"status": sim.status.message, "periodicity": "unknown"}
        cfg = self.config()
        tr = cfg.train
        out = {"status": "success", "periodicity": sim.periodicity.verdict}
        table = indicator_table(sig, tr.teeth_sun, tr.teeth_planet, tr.teeth_ring, tr.n_planets,
                                sensor_angle=cfg.sensor.angle, phasing=cfg.phasing)
        out.update({k: float(table[k]) for k in DETECTORS if k in table})
        out.update(record_features(sig, tr.n_planets, tr.teeth_ring))
        out.update(regime(sim.arrays))
        if self.fault_lines:
            out.update(fault_lines(sig, cfg))
        for name, fn in self.user_detectors:
            out[name] = float(fn(sig, cfg))
        return out


def record_features(sig, n_planets, teeth_ring) -> dict:
    """``nfc``, ``fc`` (the amplitudes at N f_c and 1 f_c over whole revolutions from the tach), and
    the record's domain: ``record_rms``, ``mesh_line`` (the largest amplitude of the mesh group,
    the carrier orders z_r - N ... z_r + N: with mesh phasing the line itself may cancel and its
    planet-pass sidebands carry the mesh) and ``mesh_line_db`` (that line over the rms of its
    off-order neighbours, dB)."""
    from epicycle.signals.spectrum import neighbour_amplitudes, order_amplitudes
    f_c = 1.0 / float(np.mean(np.diff(sig.tach_times)))
    start = max(0, int(round((sig.tach_times[0] - sig.t0) * sig.fs)))
    x = np.asarray(sig.x[start:], dtype=float)
    t0 = float(sig.tach_times[0])
    group = [teeth_ring + k for k in range(-n_planets, n_planets + 1)]
    a, K = order_amplitudes(x, sig.fs, f_c, [n_planets, 1], t0=t0)
    # the mesh group apart: evenly spaced orders take order_amplitudes' product recurrence (one
    # complex exponential for the group instead of a sine and a cosine per order)
    g, _ = order_amplitudes(x, sig.fs, f_c, group, t0=t0)
    a = np.concatenate([a, g])
    j = int(np.argmax(a[2:]))
    line = float(a[2 + j])
    nb = neighbour_amplitudes(x, sig.fs, f_c, group[j])[0] if K > 1 else np.array([np.nan])
    floor = float(np.sqrt(np.mean(nb ** 2)))
    return {"nfc": float(a[0]), "fc": float(a[1]), "mesh_line": line,
            "mesh_line_db": float(20 * np.log10(line / floor)) if floor > 0 and line > 0 else math.nan,
            "record_rms": float(np.std(x))}


def fault_lines(sig, config) -> dict:
    """The tooth faults' lines, in carrier orders (:func:`epicycle.model.tooth_faults.tooth_fault_frequencies`
    over f_c from the tach, so that the speed's fluctuation is followed): ``fault_line_sun`` at a sun
    tooth's meeting rate N (f_s - f_c), ``fault_line_planet`` the root-sum-square at a planet
    tooth's f_p and 2 f_p (relative to the carrier), and ``fault_sidebands_sun`` /
    ``fault_sidebands_planet`` the root-sum-square of the sidebands h f_m +/- j f_fault for the mesh
    harmonics h of :data:`FAULT_SIDEBAND_HARMONICS` and the orders j of :data:`FAULT_SIDEBAND_ORDERS`
    (a tooth's stiffness change, one mesh cycle per meeting, modulates the mesh: its signature sits
    around the mesh harmonics more than at the meeting rate itself).  None of these is a whole
    carrier order, so the record's carrier-order lines would leak into them through a rectangular
    window (a line 3.7 bins away by 9 % of its amplitude); a Hann window over the record's whole
    revolutions cuts that to its sidelobes' 1/distance^3 (amplitude 2 |sum w x e^(-i phi)| / sum w, the
    mean removed).  A ring tooth's rate, N f_c, is the ``nfc`` detector's (where a carrier crack
    shows too)."""
    from epicycle.model.tooth_faults import tooth_fault_frequencies
    from epicycle.model.train import characteristic_frequencies
    tr = config.train
    fr = characteristic_frequencies(tr, config.operating.sun_speed_rpm)
    rates = tooth_fault_frequencies(tr.n_planets, fr)
    o_sun, o_planet = rates["sun"] / fr.f_c, rates["planet"][0] / fr.f_c
    mesh = float(tr.teeth_ring)                                   # f_m in carrier orders
    bands = {name: [h * mesh + sign * j * o for h in FAULT_SIDEBAND_HARMONICS for j in FAULT_SIDEBAND_ORDERS
                    for sign in (-1, 1)] for name, o in (("sun", o_sun), ("planet", o_planet))}
    orders = [o_sun, o_planet, 2 * o_planet] + bands["sun"] + bands["planet"]
    a = _hann_order_amplitudes(sig, orders)
    nb = len(bands["sun"])
    return {"fault_line_sun": float(a[0]), "fault_line_planet": float(math.hypot(a[1], a[2])),
            "fault_sidebands_sun": float(np.sqrt(np.sum(a[3:3 + nb] ** 2))),
            "fault_sidebands_planet": float(np.sqrt(np.sum(a[3 + nb:] ** 2)))}


def _hann_order_amplitudes(sig, orders) -> np.ndarray:
    """Amplitudes at carrier ``orders`` over the record's whole revolutions from its tach, through a
    Hann window (:func:`fault_lines`)."""
    f_c = 1.0 / float(np.mean(np.diff(sig.tach_times)))
    start = max(0, int(round((sig.tach_times[0] - sig.t0) * sig.fs)))
    x = np.asarray(sig.x[start:], dtype=float)
    K = int(np.floor(x.size * f_c / sig.fs + 1e-9))
    M = min(x.size, int(round(K * sig.fs / f_c))) if K >= 1 else x.size
    x = x[:M] - np.mean(x[:M])
    wx = np.hanning(M) * x
    phase = 2 * np.pi * f_c * (float(sig.tach_times[0]) + np.arange(M) / sig.fs)
    norm = 2.0 / np.sum(np.hanning(M))
    return np.array([norm * abs(np.sum(wx * np.exp(-1j * o * phase))) for o in orders])


def regime(arrays) -> dict:
    """The physical regime of a run (:func:`epicycle.result.load_regime`): ``dynamic_load_factor``
    (the spread of the ring-planet mesh forces over their mean, pooled over planets) and
    ``contact_loss_fraction`` (the share of samples and meshes not on the drive flank)."""
    from epicycle.result import load_regime
    r = load_regime(arrays)
    return {k: r[k] for k in ("dynamic_load_factor", "contact_loss_fraction")}
