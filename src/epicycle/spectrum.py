"""Amplitude spectra of sampled signals.

Scaling: a sinusoid A sin(2 pi f t) whose frequency falls on a bin reads A.  A Hann window is
applied and corrected by its coherent gain (mean of the window, 0.5), so the peak bin of a tone
reads its amplitude within the Hann scalloping loss (at most -1.42 dB, 15 %, half-way between bins);
record an integer number of periods to avoid it.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from .errors import SignalError

__all__ = ["amplitude_spectrum"]


def amplitude_spectrum(x, fs, window="hann", axis=-1):
    """Single-sided amplitude spectrum.

    Parameters
    ----------
    x : array_like
        Signal (any unit U), sampled along ``axis``.
    fs : float
        Sampling rate [Hz].
    window : str
        A window name understood by :func:`scipy.signal.get_window` (``"boxcar"`` for none).

    Returns
    -------
    f : ndarray
        Frequencies [Hz].
    A : ndarray
        Amplitude [U], corrected by the window's coherent gain.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[axis]
    if n < 2:
        raise SignalError(f"signal: {n} samples, a spectrum needs at least 2")
    if not np.all(np.isfinite(x)):
        raise SignalError("signal: contains NaN or infinite values")
    w = scipy.signal.get_window(window, n, fftbins=True)
    shape = [1] * x.ndim
    shape[axis] = n
    X = np.fft.rfft((x - x.mean(axis=axis, keepdims=True)) * w.reshape(shape), axis=axis)
    A = 2 * np.abs(X) / w.sum()
    return np.fft.rfftfreq(n, 1 / fs), A
