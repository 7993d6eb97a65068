"""Spectra of sampled signals: amplitude spectra, order spectra, characteristic lines.

Scaling: a sinusoid A sin(2 pi f t) reads A.

* :func:`amplitude_spectrum` applies a flat-top window (default) and divides by its coherent gain,
  so that a tone between two bins reads its amplitude within 0.2 % (scipy's flat-top window
  scallops by at most 0.012 dB, 0.13 %); ``window="hann"`` trades that for resolution (up to 15 % low half-way
  between bins).
* :func:`order_spectrum` uses the largest whole number K of carrier revolutions in the record and
  evaluates the DFT exactly at carrier orders o f_c (no window): for a signal periodic in the
  carrier revolution each order reads its amplitude; the only error is the record's mismatch with
  K revolutions, under one sample (relative error below 1 / samples per revolution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from .errors import SignalError

__all__ = ["check_signal", "amplitude_spectrum", "order_amplitudes", "order_spectrum", "characteristic_lines", "Spectrum",
           "sensor_spectrum"]


def check_signal(x, fs, source="signal", channel=None):
    """``x`` as a 1-D float array, or a one-line :class:`SignalError` (shape, length, NaN, fs)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise SignalError(f"{source}: expected one channel (1-D), got shape {x.shape}")
    if x.size < 2:
        raise SignalError(f"{source}: {x.size} samples, at least 2 needed")
    if not np.all(np.isfinite(x)):
        what = f"channel {channel!r}" if channel else "the signal"
        raise SignalError(f"{source}: {what} contains NaN or infinite values")
    if fs is None:
        raise SignalError(f"{source}: no sampling rate (give fs [Hz] or a time column)")
    if not (fs > 0 and math.isfinite(fs)):
        raise SignalError(f"{source}: sampling rate {fs!r} Hz (accepted: > 0)")
    return x




@dataclass(frozen=True)
class Spectrum:
    """A single-sided amplitude spectrum: ``x`` [Hz, or carrier orders when ``kind == "order"``],
    ``amplitude`` [signal unit], ``lines``: (position, label) of characteristic frequencies."""

    x: np.ndarray
    amplitude: np.ndarray
    kind: str = "frequency"
    unit: str = "N"
    lines: tuple = ()
    meta: dict = field(default_factory=dict)

    def plot(self, ax=None, **kwargs):
        """Delegates to :func:`epicycle.plotting.plot_spectrum`; returns the figure."""
        from .plotting import plot_spectrum
        return plot_spectrum(self, ax=ax, **kwargs)


def amplitude_spectrum(x, fs, window="flattop"):
    """Single-sided amplitude spectrum of a real signal.

    Parameters
    ----------
    x : array_like, 1-D
        Signal [U].
    fs : float
        Sampling rate [Hz].
    window : str
        Window for :func:`scipy.signal.get_window`; the result is divided by its coherent gain.

    Returns
    -------
    f : ndarray [Hz]
    A : ndarray [U]
    """
    x = check_signal(x, fs)
    w = scipy.signal.get_window(window, x.size, fftbins=True)
    X = np.fft.rfft((x - x.mean()) * w)
    A = 2 * np.abs(X) / w.sum()
    return np.fft.rfftfreq(x.size, 1 / fs), A


def _whole_revolutions(x, fs, f_c, t0):
    n_per_rev = fs / f_c
    K = int(math.floor(x.size / n_per_rev + 1e-9))
    if K < 1:
        raise SignalError(f"signal: {x.size / fs:.4g} s is shorter than one carrier revolution "
                          f"({1 / f_c:.4g} s)")
    M = int(round(K * n_per_rev))
    M = min(M, x.size)
    return x[:M], K, M


def order_amplitudes(x, fs, f_c, orders, t0=0.0):
    """Amplitudes at carrier orders ``orders`` (any real numbers) over whole carrier revolutions.

    A(o) = 2 |sum_n x_n exp(-2 pi i o f_c (t0 + n/fs))| / M over the first M samples spanning the
    largest whole number K of revolutions; the record's mean is removed first.  The sums are numpy's
    own (pairwise) reductions, not a BLAS dot product: a multi-threaded BLAS splits a long dot product
    differently when it is called from several threads at once, so the last bits of the result would
    depend on what else runs in the process (seen as 1e-15 differences between sweep runs).

    Returns
    -------
    amplitudes : ndarray
    K : int
        Number of revolutions used.
    """
    x = check_signal(x, fs)
    xr_, K, M = _whole_revolutions(x, fs, f_c, t0)
    xr_ = xr_ - xr_.mean()
    t = t0 + np.arange(M) / fs
    orders = np.atleast_1d(np.asarray(orders, dtype=float))
    out = np.empty(orders.size)
    for i, o in enumerate(orders):
        phase = 2 * np.pi * o * f_c * t
        out[i] = 2 * math.hypot(float(np.sum(xr_ * np.cos(phase))), float(np.sum(xr_ * np.sin(phase)))) / M
    return out, K


def order_spectrum(x, fs, f_c, max_order=None, resolution=1, t0=0.0):
    """Order spectrum: amplitudes at o = 0, 1/r, 2/r, ... carrier orders (r = ``resolution``).

    With ``resolution`` > 1 the in-between points (fractional orders) show the noise floor and any
    non-synchronous content.  Uses :func:`scipy.signal.zoom_fft` (a chirp-z transform).
    """
    x = check_signal(x, fs)
    xr_, K, M = _whole_revolutions(x, fs, f_c, t0)
    max_order = max_order or int(fs / 2 / f_c)
    n = int(max_order * resolution) + 1
    X = scipy.signal.zoom_fft(xr_ - xr_.mean(), [0.0, max_order * f_c], m=n, fs=fs, endpoint=True)
    phase = np.exp(-2j * np.pi * np.linspace(0, max_order, n) * f_c * t0)
    orders = np.linspace(0, max_order, n)
    return orders, 2 * np.abs(X * phase) / M, K


def characteristic_lines(frequencies, f_max: float, n_sidebands: int | None = None, n_planets: int = 5):
    """(frequency [Hz], label) of f_c multiples up to N f_c, planet-pass harmonics, mesh
    harmonics m f_m and their sidebands m f_m +/- k f_c (k = 1..n_sidebands, default N).

    ``frequencies``: a :class:`~epicycle.train.Frequencies` (Table 1, Eq. 3)."""
    f_c, f_m, f_pp = frequencies.f_c, frequencies.f_m, frequencies.f_pp
    k_sb = n_planets if n_sidebands is None else n_sidebands
    lines = [(k * f_c, "f_c" if k == 1 else f"{k}f_c") for k in range(1, n_planets)]
    lines += [(j * f_pp, "f_pp=Nf_c" if j == 1 else f"{j}f_pp") for j in range(1, int(f_max / f_pp) + 1)
              if j <= 3]
    for m in range(1, int(f_max / f_m) + 1):
        lines.append((m * f_m, "f_m" if m == 1 else f"{m}f_m"))
        for k in range(1, k_sb + 1):
            for sgn in (-1, 1):
                lines.append((m * f_m + sgn * k * f_c, f"{'' if m == 1 else m}f_m{'+' if sgn > 0 else '-'}{k}f_c"))
    return tuple(sorted((f, lab) for f, lab in lines if 0 < f <= f_max))


def sensor_spectrum(sim, sensor=None, channel="total", f_max=None) -> Spectrum:
    """Amplitude spectrum (flat-top) of a sensor channel of a :class:`~epicycle.result.Simulation`,
    with the characteristic lines of :func:`characteristic_lines` up to ``f_max`` [Hz] (default
    2.2 f_m): the Fig. 12 view."""
    sig = sim.sensor(sensor)
    fr = sim.frequencies
    f_max = 2.2 * fr.f_m if f_max is None else f_max
    f, A = amplitude_spectrum(sig[channel].values, float(sig.attrs["fs_hz"]))
    label = "sun + ring" if channel == "total" else f"{channel} side"
    return Spectrum(f, A, lines=characteristic_lines(fr, f_max, n_planets=sim.config.train.n_planets),
                    meta={"title": f"sensor channel ({label}), flat-top window", "f_max": f_max})
