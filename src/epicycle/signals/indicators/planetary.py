"""Planetary-gear methods: planet separation, planetary sideband ratios, the indicator table.

References
----------
McFadden PD. A technique for calculating the time domain averages of the vibration of the
individual planet gears and the sun gear in an epicyclic gearbox. J Sound Vib 1991;144(1):163-172.
McFadden PD. Window functions for the calculation of the time domain averages of the vibration of
the individual planet gears and sun gear in an epicyclic gearbox. J Vib Acoust 1994;116:179-187.
Blunt DM, Keller JA. Detection of a fatigue crack in a UH-60A planet gear carrier using vibration
analysis. Mech Syst Signal Process 2006;20:2095-2111.
"""

from __future__ import annotations

import math

import numpy as np

from epicycle.errors import SignalError
from epicycle.signals.indicators import metrics
from epicycle.signals.indicators.tsa import difference_signal, regular_signal, residual_signal, tsa
from epicycle.signals.sensor import hann_weight
from epicycle.signals.spectrum import order_amplitudes

__all__ = ["carrier_angle", "planet_separation", "planetary_sideband_ratio", "indicator_table"]


def carrier_angle(t, tach_times):
    """Carrier angle [rad] at times t from once-per-revolution pulses (2 pi k at pulse k; linear in
    between, extrapolated with the neighbouring revolution's speed)."""
    p = np.asarray(tach_times, dtype=float)
    if p.size < 2:
        raise SignalError("tach: fewer than 2 pulses")
    k = np.arange(p.size) * 2 * np.pi
    ang = np.interp(t, p, k)
    lo, hi = t < p[0], t > p[-1]
    ang[lo] = (t[lo] - p[0]) / (p[1] - p[0]) * 2 * np.pi
    ang[hi] = k[-1] + (t[hi] - p[-1]) / (p[-1] - p[-2]) * 2 * np.pi
    return ang


_CHUNK = 1 << 18        # samples per chunk of the planet separation


def planet_separation(sig, teeth_sun, teeth_planet, teeth_ring, n_planets, sensor_angle=0.0, width=None,
                      n_points=None):
    """McFadden's windowed averages: one per planet (in the planet's own rotation) and one for the sun.

    Each sample is weighted by a Hann window on planet k's angular distance from the sensor (width
    ``width``, default 2 pi / N) and accumulated at planet k's rotation angle relative to the carrier
    (theta_c z_r / z_p) for the planet averages, and at the sun's body angle facing planet k
    (beta_k - theta_c z_r / z_s) for the sun average.  Needs a carrier tach (planet 1 at angle 0).

    Returns
    -------
    dict with ``planets`` (N x n_points array), ``sun`` (n_points,) and ``coverage`` (fraction of
    angular bins that received samples, per planet and for the sun).
    """
    if sig.tach_times is None:
        raise SignalError("planet separation: needs a once-per-carrier-revolution tach")
    width = 2 * np.pi / n_planets if width is None else width
    P = int(n_points or 64 * teeth_planet)
    Ps = int(n_points or 64 * teeth_sun)
    num, den = np.zeros((n_planets, P)), np.zeros((n_planets, P))
    sun_num, sun_den = np.zeros(Ps), np.zeros(Ps)
    for a in range(0, sig.x.size, _CHUNK):               # in chunks of samples: memory bounded by the chunk
        x = sig.x[a:a + _CHUNK]
        th = carrier_angle(sig.t0 + np.arange(a, a + x.size) / sig.fs, sig.tach_times)
        # planet k's bin is the same angle for every k; each planet's samples are those its window
        # holds (the others weigh 0 and would add exact zeros to the sums)
        b_planet = np.floor(np.mod(th * teeth_ring / teeth_planet, 2 * np.pi) / (2 * np.pi) * P).astype(int) % P
        for k in range(n_planets):
            beta = -2 * np.pi * k / n_planets
            w = hann_weight((th + beta - sensor_angle + np.pi) % (2 * np.pi) - np.pi, width)
            on = w > 0
            wk, xk, thk = w[on], x[on], th[on]
            wx = wk * xk
            b = b_planet[on]
            num[k] += np.bincount(b, wx, P)
            den[k] += np.bincount(b, wk, P)
            b = np.floor(np.mod(beta - thk * teeth_ring / teeth_sun, 2 * np.pi) / (2 * np.pi) * Ps).astype(int) % Ps
            sun_num += np.bincount(b, wx, Ps)
            sun_den += np.bincount(b, wk, Ps)
    with np.errstate(invalid="ignore", divide="ignore"):
        planets = [np.where(den[k] > 0, num[k] / den[k], np.nan) for k in range(n_planets)]
    cover = [float(np.mean(den[k] > 0)) for k in range(n_planets)]
    with np.errstate(invalid="ignore", divide="ignore"):
        sun = np.where(sun_den > 0, sun_num / sun_den, np.nan)
    return {"planets": np.array(planets), "sun": sun, "coverage": cover + [float(np.mean(sun_den > 0))]}


def planetary_sideband_ratio(x, fs, f_c, n_planets, teeth_ring, harmonics=(1, 2, 3), band=None,
                             phasing="in-phase", t0=0.0):
    """Non-dominant to dominant sideband ratio around mesh harmonics (Blunt & Keller 2006).

    For harmonic m the band holds the carrier orders m z_r - band .. m z_r + band (default band =
    2N).  Dominant orders are where a healthy train concentrates its energy: m z_r + j N for in-phase
    planets (McFadden & Smith 1985), multiples of N for Parker-Lin phased planets.  Returns
    {m: sqrt(sum A_nondominant^2) / sqrt(sum A_dominant^2)}; a carrier crack raises it.
    """
    band = 2 * n_planets if band is None else band
    out = {}
    for m in harmonics:
        c = m * teeth_ring
        orders = np.arange(c - band, c + band + 1)
        orders = orders[orders > 0]
        A, _ = order_amplitudes(x, fs, f_c, orders, t0=t0)
        dom = ((orders - c) % n_planets == 0) if phasing == "in-phase" else (orders % n_planets == 0)
        num, den = np.sqrt(np.sum(A[~dom] ** 2)), np.sqrt(np.sum(A[dom] ** 2))
        out[int(m)] = float(num / den) if den > 0 else math.nan
    return out


def indicator_table(sig, teeth_sun, teeth_planet, teeth_ring, n_planets, carrier_rpm=None, records=1,
                    baseline=None, sensor_angle=0.0, n_mesh_harmonics=3, phasing="in-phase"):
    """Every indicator of a carrier-synchronous average of ``sig``, and the planetary methods.

    The TSA follows the carrier (tach pulses, or ``carrier_rpm``); the mesh order is z_r.  ``records``
    splits the signal into that many consecutive records (oldest first) for NA4 and NB4, which are
    evaluated for the last one; ``baseline`` (a healthy :class:`~epicycle.signals.files.Signal`) gives NA4*.
    Returns an ordered dict name -> value.
    """
    from epicycle.signals.files import Signal
    records = int(records)
    if records < 1:
        raise SignalError(f"indicators.records = {records}: out of range (accepted: >= 1)")
    n = sig.x.size // records
    segs = [Signal(sig.x[i * n:(i + 1) * n], sig.fs, sig.t0 + i * n / sig.fs, sig.tach_times) for i in range(records)]

    def avg(s):
        return tsa(s.x, s.fs, pulse_times=s.tach_times, rpm=None if s.tach_times is not None else carrier_rpm,
                   t0=s.t0)
    averages = [avg(s) for s in segs]
    A = averages[-1]
    z = [teeth_ring]
    reg = regular_signal(A.signal, z, n_mesh_harmonics=n_mesh_harmonics)
    res = residual_signal(A.signal, z, n_mesh_harmonics=n_mesh_harmonics)
    dif = difference_signal(A.signal, z, n_mesh_harmonics=n_mesh_harmonics)
    spec = 2 * np.abs(np.fft.rfft(A.signal)) / A.n_points
    mesh_amp = [spec[h * teeth_ring] for h in range(1, n_mesh_harmonics + 1) if h * teeth_ring < spec.size]
    table = {
        "revolutions_averaged": A.n_revolutions,
        "rms": metrics.rms(A.signal),
        "crest_factor": metrics.crest_factor(A.signal),
        "kurtosis": metrics.kurtosis(A.signal),
        "fm0": metrics.fm0(A.signal, mesh_amp),
        "fm4": metrics.fm4(dif),
        "m6a": metrics.m6a(dif),
        "m8a": metrics.m8a(dif),
        "energy_ratio": metrics.energy_ratio(dif, reg),
        "na4": metrics.na4([residual_signal(a.signal, z, n_mesh_harmonics=n_mesh_harmonics) for a in averages]),
        "nb4": metrics.nb4([a.signal for a in averages], (teeth_ring - n_planets, teeth_ring + n_planets)),
        "energy_operator": metrics.energy_operator(A.signal),
        "sideband_level_factor": metrics.sideband_level_factor(A.signal, teeth_ring),
        "sideband_index": metrics.sideband_index(A.signal, teeth_ring),
    }
    if baseline is not None:
        B = avg(baseline)
        table["na4_star"] = metrics.na4_star(res, residual_signal(B.signal, z, n_mesh_harmonics=n_mesh_harmonics))
    f_c = (1.0 / float(np.mean(np.diff(sig.tach_times)))) if sig.tach_times is not None else carrier_rpm / 60
    t0 = float(sig.tach_times[0]) if sig.tach_times is not None else sig.t0
    start = max(0, int(round((t0 - sig.t0) * sig.fs)))
    for m, v in planetary_sideband_ratio(sig.x[start:], sig.fs, f_c, n_planets, teeth_ring, phasing=phasing,
                                         t0=t0).items():
        table[f"sideband_ratio_h{m}"] = v
    if sig.tach_times is not None:
        sep = planet_separation(sig, teeth_sun, teeth_planet, teeth_ring, n_planets, sensor_angle)
        rms_p = [float(np.sqrt(np.nanmean(p ** 2))) for p in sep["planets"]]
        for k, v in enumerate(rms_p):
            table[f"planet{k + 1}_rms"] = v
        table["planet_rms_max_over_median"] = float(max(rms_p) / np.median(rms_p))
    return table
