"""Condition indicators, each a pure function with its formula and source.

Notation: x the signal (N samples), x_bar its mean, m_k = sum (x - x_bar)^k.  "TSA" is a
one-revolution time-synchronous average, r its residual and d its difference signal
(:mod:`epicycle.signals.indicators.tsa`).

References
----------
Stewart RM. Some useful data analysis techniques for gearbox diagnostics. Report MHM/R/10/77,
ISVR, University of Southampton, 1977 (FM0, FM4).
Zakrajsek JJ, Townsend DP, Decker HJ. An analysis of gear fault detection methods as applied to
pitting fatigue failure data. NASA TM-105950, 1993 (NA4, M6A, M8A, energy ratio).
Decker HJ, Handschuh RF, Zakrajsek JJ. An enhancement to the NA4 gear vibration diagnostic
parameter. NASA TM-106553, 1994 (NA4*).
Zakrajsek JJ, Handschuh RF, Decker HJ. Application of fault detection techniques to spiral bevel
gear fatigue data. NASA TM-106467, 1994 (NB4).
Lebold M, McClintic K, Campbell R, Byington C, Maynard K. Review of vibration analysis methods for
gearbox diagnostics and prognostics. Proc. 54th MFPT, 2000 (energy operator, sideband level
factor, sideband index; a review of all of the above).
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from epicycle.errors import SignalError

__all__ = ["rms", "crest_factor", "kurtosis", "fm0", "fm4", "m6a", "m8a", "energy_ratio", "na4", "na4_star",
           "nb4", "energy_operator", "sideband_level_factor", "sideband_index"]


def _arr(x):
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 4 or not np.all(np.isfinite(x)):
        raise SignalError("indicator: expected a finite 1-D signal of at least 4 samples")
    return x


def _moment_ratio(x, k):
    """N^(k/2 - 1) m_k / m_2^(k/2)."""
    d = _arr(x) - np.mean(x)
    m2 = np.sum(d ** 2)
    if m2 == 0:
        raise SignalError("indicator: the signal is constant")
    return x.size ** (k / 2 - 1) * np.sum(d ** k) / m2 ** (k / 2)


def rms(x):
    """Root mean square: sqrt(mean(x^2))."""
    return float(np.sqrt(np.mean(_arr(x) ** 2)))


def crest_factor(x):
    """Crest factor: max |x| / RMS(x) (sqrt(2) for a sinusoid).  Lebold et al. 2000."""
    x = _arr(x)
    return float(np.max(np.abs(x)) / rms(x))


def kurtosis(x):
    """Pearson kurtosis N m_4 / m_2^2 (3 for Gaussian noise, 1.5 for a sinusoid)."""
    return float(_moment_ratio(x, 4))


def fm0(tsa_signal, mesh_amplitudes):
    """FM0 = peak-to-peak of the TSA / sum of the amplitudes at the mesh harmonics.  Stewart 1977."""
    s = float(np.sum(mesh_amplitudes))
    if s <= 0:
        raise SignalError("FM0: the mesh harmonics have no amplitude")
    return float(np.ptp(_arr(tsa_signal)) / s)


def fm4(difference):
    """FM4 = kurtosis of the difference signal (3 when it is Gaussian).  Stewart 1977."""
    return kurtosis(difference)


def m6a(difference):
    """M6A = N^2 m_6 / m_2^3 of the difference signal.  Zakrajsek et al. 1993."""
    return float(_moment_ratio(difference, 6))


def m8a(difference):
    """M8A = N^3 m_8 / m_2^4 of the difference signal.  Zakrajsek et al. 1993."""
    return float(_moment_ratio(difference, 8))


def energy_ratio(difference, regular):
    """ER = RMS(difference) / RMS(regular).  Zakrajsek et al. 1993."""
    return float(rms(difference) / rms(regular))


def na4(residuals):
    """NA4 of the LAST record of a run: its residual's fourth moment normalised by the squared
    mean variance of ALL residuals so far (records in time order; record order matters):

        NA4 = N sum_i (r_Mi - r_M_bar)^4 / [ (1/M) sum_j sum_i (r_ji - r_j_bar)^2 ]^2

    evaluated per sample, m_4(r_M) / [mean_j m_2(r_j)]^2 (m_k the k-th central moment), which is the
    same number when every record has the same length N and stays right when the averages differ
    in length (another sampling rate or speed).  ``residuals``: residual signals, oldest first.
    Zakrajsek et al. 1993."""
    rs = [_arr(r) for r in residuals]
    if not rs:
        raise SignalError("NA4: no records")
    last = rs[-1]
    m2 = float(np.mean([np.mean((r - r.mean()) ** 2) for r in rs]))
    if not m2 > 0:
        raise SignalError("NA4: the residuals have no variance (constant records)")
    return float(np.mean((last - last.mean()) ** 4) / m2 ** 2)


def na4_star(residual, baseline_residual):
    """NA4* = m_4(r) / m_2(b)^2, m_k the k-th central moment per sample: NA4 normalised by a fixed
    healthy baseline residual b instead of the running mean (the per-sample form does not depend on
    the two averages having the same length).  Decker et al. 1994."""
    r, b = _arr(residual), _arr(baseline_residual)
    m2b = float(np.mean((b - b.mean()) ** 2))
    if not m2b > 0:
        raise SignalError("NA4*: the baseline residual has no variance (a constant baseline)")
    return float(np.mean((r - r.mean()) ** 4) / m2b ** 2)


def _envelope(x, n_points, band_orders):
    """Envelope (|analytic signal|) of x band-passed to the orders ``band_orders`` = (lo, hi)."""
    X = np.fft.rfft(x)
    k = np.arange(X.size)
    X[(k < band_orders[0]) | (k > band_orders[1])] = 0
    return np.abs(scipy.signal.hilbert(np.fft.irfft(X, n=n_points)))


def nb4(signals, band_orders):
    """NB4 of the last record: NA4's normalisation applied to the envelope of the signal band-passed
    around a mesh harmonic (``band_orders`` = (lowest, highest) order kept):

        NB4 = N sum_i (E_Mi - E_M_bar)^4 / [ (1/M) sum_j sum_i (E_ji - E_j_bar)^2 ]^2

    ``signals``: TSA signals oldest first.  Zakrajsek, Handschuh & Decker 1994."""
    env = [_envelope(_arr(s), len(s), band_orders) for s in signals]
    return na4(env)


def energy_operator(x):
    """Kurtosis of the Teager energy operator y_i = x_i^2 - x_(i-1) x_(i+1) (Lebold et al. 2000)."""
    x = _arr(x)
    return kurtosis(x[1:-1] ** 2 - x[:-2] * x[2:])


def _sidebands(tsa_signal, mesh_order):
    A = 2 * np.abs(np.fft.rfft(_arr(tsa_signal))) / len(tsa_signal)
    k = int(round(mesh_order))
    if k + 1 >= A.size:
        raise SignalError(f"sidebands: mesh order {mesh_order} is beyond the average's Nyquist order {A.size - 1}")
    return A[k - 1], A[k + 1]


def sideband_level_factor(tsa_signal, mesh_order):
    """SLF = (A(m - 1) + A(m + 1)) / RMS of the TSA (std), the first-order sidebands of the mesh
    order m of the shaft that the TSA follows.  Lebold et al. 2000."""
    lo, hi = _sidebands(tsa_signal, mesh_order)
    return float((lo + hi) / np.std(tsa_signal))


def sideband_index(tsa_signal, mesh_order):
    """SI = (A(m - 1) + A(m + 1)) / 2, the mean first-order sideband amplitude.  Lebold et al. 2000."""
    lo, hi = _sidebands(tsa_signal, mesh_order)
    return float((lo + hi) / 2)
