"""The paper's inverse problem: a crack length read off the model's noise-free feature curve.

This is the procedure of Fan et al. (2016) §4.2 and the Conclusions (one model run per length, the
measured feature located on that curve), kept to reproduce the paper (``epicycle reproduce``'s
round trip).  Its interval holds only the record's own noise, not the fleet's scatter nor the crack
model's uncertainty, and it answers every record with a length: it is not a diagnosis.  The
diagnosis, a decision at a stated false-alarm rate before any estimate, calibrated on scattered
populations, is :mod:`epicycle.diagnosis.diagnose`.

1. The feature of the measured signal: the amplitude of one carrier order over whole carrier
   revolutions (:func:`epicycle.signals.spectrum.order_amplitudes`).  ``feature="fc"`` (default) uses
   order 1, ``feature="nfc"`` the paper's order N.  Why the default is not the paper's: with
   equally spaced planets the N-th carrier order of the windowed sum adds all planets in phase,
   so its mean-force part is (sum of the planets' mean forces) x (window coefficient), and the
   sum is fixed by the torque balance N r_bs <F_sp> = T_D whatever the load sharing.  A crack
   redistributes load among planets; that shows at the other orders (docs/results.md).
2. Its uncertainty: the RMS amplitude at the off-order points o +/- j/K (K revolutions) next to
   the feature order, the noise floor of that estimate.
3. A calibration curve feature(l) computed by the model for this train and operating point over
   0-145 mm, cached on disk keyed by a hash of everything that enters it.
4. Inversion: every crack length whose calibrated feature lies within +/- 2 sigma (plus the
   calibration's interpolation error) of the measured one.
5. With a tach (once per carrier revolution, planet 1 at angle 0): the time-synchronous average
   over revolutions, split into the N planet passes of the sensor; the pass whose mean departs
   most from the others' median is the cracked post.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from epicycle.cache import cache_dir
from epicycle.errors import SignalError
from epicycle.model.crack import severity
from epicycle.model.train import characteristic_frequencies
from epicycle.signals.files import Signal
from epicycle.signals.spectrum import neighbour_amplitudes, order_amplitudes
from epicycle.strict_json import dumps

__all__ = ["FEATURES", "Calibration", "calibration", "Inversion", "invert"]

FEATURES = {"fc": "amplitude at 1 x f_c of the sensor channel",
            "nfc": "amplitude at N x f_c of the sensor channel (the paper's feature)"}


@dataclass(frozen=True)
class Calibration:
    """Model feature values [the sensor's unit: N or m/s^2] at crack lengths [mm] for one train and operating point."""

    lengths_mm: tuple
    values: tuple
    feature: str
    key: str
    config_toml: str = ""

    def as_arrays(self):
        return np.asarray(self.lengths_mm), np.asarray(self.values)


def _order(feature, n_planets):
    if feature not in FEATURES:
        raise SignalError(f"diagnose.feature = {feature!r}: not known (accepted: {', '.join(FEATURES)})")
    return 1 if feature == "fc" else n_planets


def calibration(config, feature="fc", lengths=None, sensor=None, revolutions=10, workers=None,
                progress=True, use_cache=True) -> Calibration:
    """The calibration curve of ``feature`` for ``config`` (its train, torque, speed, crack post).

    Cached as JSON under :func:`cache_dir`, keyed by a SHA-256 of the configuration TOML, the
    feature, the lengths, the sensor and the epicycle version.
    """
    from epicycle._version import __version__
    from epicycle.diagnosis.features import feature_curves

    lengths = np.linspace(0.0, 145.0, 30) if lengths is None else np.asarray(lengths, dtype=float)
    sensor = sensor or config.sensor
    sensor_key = (sensor.angle, sensor.width, sensor.kind, list(sensor.terms), sensor.path_mass,
                  sensor.transmission_path.fingerprint())
    blob = dumps([config.to_toml(), feature, list(map(float, lengths)), sensor_key, revolutions, __version__])
    key = hashlib.sha256(blob.encode()).hexdigest()[:20]
    path = cache_dir() / f"calibration-{key}.json"
    if use_cache and path.is_file():
        cached = _read_entry(path, key, feature, lengths)
        if cached is not None:
            return cached
    # the calibration is noise-free: the model's own feature
    from dataclasses import replace
    fc = feature_curves(config, lengths=lengths, torques_percent=None, sensor=replace(sensor, noise_snr_db=None),
                        revolutions=revolutions, workers=workers, progress=progress)
    var = "A_fc" if feature == "fc" else "A_channel"
    values = fc.dataset[var].values[0]
    if not np.all(np.isfinite(values)):
        bad = [s for s in fc.dataset.status.values[0] if s != "success"]
        raise SignalError(f"calibration: {len(bad)} model runs failed ({bad[0]})")
    cal = Calibration(tuple(map(float, lengths)), tuple(map(float, values)), feature, key, config.to_toml())
    if use_cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(dumps({"key": key, "lengths_mm": cal.lengths_mm, "values": cal.values, "feature": feature,
                              "config_toml": cal.config_toml}))
        os.replace(tmp, path)                         # atomic: a reader never sees half an entry
    return cal


def _read_entry(path, key, feature, lengths):
    """A cached calibration if it is whole and this one's (its key, feature and lengths, finite
    values); None otherwise (the caller recomputes it and replaces the entry)."""
    try:
        d = json.loads(path.read_bytes().decode("utf-8"))
        L = tuple(float(v) for v in d["lengths_mm"])
        V = tuple(float(v) for v in d["values"])
        ok = (d.get("key") == key and d.get("feature") == feature and len(L) == len(V) == len(lengths)
              and np.allclose(L, lengths, rtol=0, atol=1e-12) and all(map(math.isfinite, V)))
        return Calibration(L, V, feature, key, str(d.get("config_toml", ""))) if ok else None
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError, AttributeError):
        return None


@dataclass(frozen=True)
class Inversion:
    """Result of :func:`invert`."""

    length_mm: float
    interval_mm: tuple
    severity: str
    post: int | None
    post_confidence: float | None
    feature: str
    value: float
    sigma: float
    revolutions: int
    candidates: tuple = ()
    messages: tuple = ()
    calibration_key: str = ""
    tach: bool = False                  # the record had a tach (a post can only be located with one)
    extra: dict = field(default_factory=dict)
    calibration: Calibration | None = None
    unit: str = "N"

    def plot(self, ax=None):
        """The calibration curve, the measured feature and the estimate; returns the figure
        (delegates to :func:`epicycle.plotting.plot_inversion`)."""
        from epicycle.plotting import plot_inversion
        return plot_inversion(self, ax=ax)

    def to_dict(self):
        d = dict(self.__dict__)
        cal = d.pop("calibration")
        if cal is not None:
            d["calibration"] = {"lengths_mm": list(cal.lengths_mm), "values": list(cal.values), "key": cal.key}
        d["interval_mm"] = list(self.interval_mm)
        d["candidates"] = [list(c) for c in self.candidates]
        d["messages"] = list(self.messages)
        return d

    def text(self):
        lo, hi = self.interval_mm
        lines = [f"crack length: {self.length_mm:.1f} mm (interval {lo:.1f} - {hi:.1f} mm), severity: {self.severity}"]
        lines.append(f"cracked post: {self.post}" + (f" (numbered from the tach; anomaly {self.post_confidence:.1f}x "
                                                    "the next planet's)" if self.post_confidence else "") if self.post else
                     "cracked post: unknown (" + ("no crack detected" if self.tach else "no tach channel") + ")")
        lines.append(f"feature {self.feature} ({FEATURES[self.feature]}): {self.value:.4g} +/- {self.sigma:.2g} {self.unit} over "
                     f"{self.revolutions} carrier revolutions")
        lines += list(self.messages)
        return "\n".join(lines)


def _check_signal(sig: Signal, f_c, f_m):
    if sig.duration < 1 / f_c:
        raise SignalError(f"signal: {sig.duration:.9g} s is shorter than one carrier revolution ({1 / f_c:.9g} s)")
    if sig.fs < 2.5 * f_m:
        raise SignalError(f"signal: sampled at {sig.fs:g} Hz, below 2.5 f_m = {2.5 * f_m:.1f} Hz (accepted: >= 2.5 f_m)")


def invert(sig: Signal, config, feature="fc", calib: Calibration | None = None, sensor_angle=None,
           workers=None, progress=True) -> Inversion:
    """The paper's inversion: the crack length whose noise-free model feature matches the measured
    one, for the train and operating point of ``config`` (not a detection decision: see
    :func:`epicycle.diagnosis.diagnose.diagnose`).

    The signal must be in the model sensor's unit (N for the mesh-force sensor, m/s^2 for the
    accelerometer, :func:`epicycle.signals.sensor.sensor_unit`): a WAV file's samples need a ``scale``
    (:func:`epicycle.signals.files.read_signal`), else this refuses with one line.
    """
    from epicycle.signals.sensor import sensor_unit
    unit = sensor_unit(config.sensor)
    if str(sig.units) != unit and not str(sig.units).startswith("scaled"):
        raise SignalError(f"signal {sig.source!r}: its samples are in {sig.units}, the model's features in {unit} "
                          f"(sensor.kind = {config.sensor.kind!r}); give the scale ({unit} per unit of the file: "
                          "--scale on the command line) or the matching sensor")
    fr = characteristic_frequencies(config.train, config.operating.sun_speed_rpm)
    f_c = fr.f_c
    msgs = []
    if sig.tach_times is not None and len(sig.tach_times) >= 2:
        f_tach = 1.0 / float(np.mean(np.diff(sig.tach_times)))
        if abs(f_tach - f_c) > 0.01 * f_c:
            msgs.append(f"warning: the tach gives f_c = {f_tach:.4f} Hz, the configuration {f_c:.4f} Hz; using the tach")
            f_c = f_tach
    _check_signal(sig, f_c, fr.f_m * f_c / fr.f_c)
    N = config.train.n_planets
    order = _order(feature, N)
    t0 = float(sig.tach_times[0]) if sig.tach_times is not None and len(sig.tach_times) else sig.t0
    start = max(0, int(round((t0 - sig.t0) * sig.fs)))
    x = sig.x[start:]
    if x.size < sig.fs / f_c:
        x, t0 = sig.x, sig.t0
    vals, K = order_amplitudes(x, sig.fs, f_c, [order], t0=t0)
    value = float(vals[0])
    noise = neighbour_amplitudes(x, sig.fs, f_c, order)[0] if K > 1 else np.array([0.0])
    sigma = float(np.sqrt(np.mean(noise ** 2)))
    calib = calib or calibration(config, feature, workers=workers, progress=progress)
    L, V = calib.as_arrays()
    # interpolation error of the calibration: half the largest jump between neighbouring points' midpoints
    interp_err = 0.0 if L.size < 3 else float(np.max(np.abs(V[1:-1] - (V[:-2] + V[2:]) / 2)) / 2)
    tol = 2 * sigma + interp_err
    fine = np.linspace(L.min(), L.max(), 2901)
    vf = np.interp(fine, L, V)
    inside = np.abs(vf - value) <= tol
    candidates = []
    if inside.any():
        edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            seg = fine[a:b]
            best = seg[np.argmin(np.abs(vf[a:b] - value))]
            candidates.append((float(best), float(seg[0]), float(seg[-1])))
    if not candidates:
        j = int(np.argmin(np.abs(vf - value)))
        candidates.append((float(fine[j]), float(fine[j]), float(fine[j])))
        msgs.append(f"warning: the feature {value:.4g} {unit} lies outside the calibrated range "
                    f"[{vf.min():.4g}, {vf.max():.4g}] {unit}; the nearest length is reported")
    if len(candidates) > 1:
        msgs.append("warning: the calibration curve is not monotonic here; candidate lengths: " +
                    ", ".join(f"{c[0]:.1f} mm [{c[1]:.1f}, {c[2]:.1f}]" for c in candidates))
    best = min(candidates, key=lambda c: abs(np.interp(c[0], L, V) - value))
    post, conf = None, None
    if sig.tach_times is not None:
        angle = config.sensor.angle if sensor_angle is None else sensor_angle
        from epicycle.diagnosis.diagnose import locate_post
        post, conf = locate_post(Signal(x, sig.fs, t0, sig.tach_times), N, angle)
        if best[0] <= 0.5 * (L[1] - L[0]):
            msgs.append("no crack detected: the post estimate is not meaningful")
            post, conf = None, None
    sev = severity(max(best[0], 0.0)) if best[0] > 0.5 * (L[1] - L[0]) else "crack-free"
    return Inversion(best[0], (best[1], best[2]), sev, post, conf, feature, value, sigma, K,
                     tuple(candidates), tuple(msgs), calib.key, tach=sig.tach_times is not None, calibration=calib,
                     unit=unit)
