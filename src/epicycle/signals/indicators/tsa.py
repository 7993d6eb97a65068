"""Time-synchronous averaging and the regular, residual and difference signals.

Semantics compared with MATLAB's Predictive Maintenance Toolbox (documented in docs/indicators.md):

* :func:`tsa` resamples every revolution (between consecutive tach pulses, or of a constant speed)
  onto ``n_points`` equally spaced angles by linear interpolation and averages them; MATLAB's
  ``tsa`` interpolates in the frequency domain ('fft' method) or linearly ('linear'): ours equals the
  'linear' method.
* :func:`regular_signal` keeps the shaft order and its first ``n_shaft_harmonics`` harmonics (default
  1: for a carrier average the higher carrier orders include the planet-pass orders, which carry the
  crack) and the mesh orders with ``n_mesh_harmonics`` harmonics (as ``tsaregular``);
  :func:`residual_signal` removes exactly those and the mean (as ``tsaresidual``);
  :func:`difference_signal` also removes ``n_sidebands`` sidebands on each side of every mesh
  harmonic (as ``tsadifference``, default first-order).  MATLAB takes one order list and one
  harmonic count for all of them; ours counts shaft and mesh harmonics separately.  Orders are exact
  DFT bins of the one-revolution average.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from epicycle.errors import SignalError
from epicycle.signals.spectrum import check_signal

__all__ = ["TSA", "tsa", "regular_signal", "residual_signal", "difference_signal", "order_mask"]


@dataclass(frozen=True)
class TSA:
    """One-revolution average ``signal`` (``n_points`` samples per revolution) of ``n_revolutions``
    revolutions; ``revolutions`` is the matrix it was averaged from (n_revolutions x n_points) when
    :func:`tsa` was asked to keep it (``keep_revolutions=True``), else None."""

    signal: np.ndarray
    n_revolutions: int
    revolutions: np.ndarray | None = None

    @property
    def n_points(self) -> int:
        return self.signal.size

    def plot(self, ax=None, mesh_orders=(), unit="N"):
        """The average and its residual (:func:`residual_signal` with ``mesh_orders``; without them
        the average minus its mean); returns the figure (:func:`epicycle.plotting.plot_tsa`)."""
        from epicycle.plotting import plot_tsa
        res = residual_signal(self.signal, list(mesh_orders)) if len(mesh_orders) else self.signal - self.signal.mean()
        return plot_tsa(self.signal, res, ax=ax, unit=unit)


def revolution_average(x, fs, t0, starts, ends, n_points, keep=False):
    """(mean over revolutions, matrix or None) of ``x`` resampled at ``n_points`` equally spaced
    angles of each revolution [starts_k, ends_k) by linear interpolation.

    Each revolution is interpolated from its own samples only, and the average is accumulated, so
    the working memory is one revolution (plus the matrix when ``keep``), whatever the record's
    length; the result equals interpolating on the whole record's time axis."""
    acc = np.zeros(n_points)
    revs = np.empty((len(starts), n_points)) if keep else None
    frac = np.arange(n_points) / n_points
    for k, (a, b) in enumerate(zip(starts, ends)):
        tq = a + (b - a) * frac
        i0 = max(int(np.floor((tq[0] - t0) * fs)) - 1, 0)
        i1 = min(int(np.ceil((tq[-1] - t0) * fs)) + 2, x.size)
        r = np.interp(tq, t0 + np.arange(i0, i1) / fs, x[i0:i1])
        acc += r
        if keep:
            revs[k] = r
    return acc / len(starts), revs


def tsa(x, fs, pulse_times=None, rpm=None, n_points=None, t0=0.0, keep_revolutions=False):
    """Time-synchronous average over whole revolutions.

    Parameters
    ----------
    x : array_like
        Signal [U].
    fs : float
        Sampling rate [Hz].
    pulse_times : array_like, optional
        Once-per-revolution times [s] (a tach); revolution k spans [pulse_k, pulse_k+1).
    rpm : float, optional
        Constant shaft speed [r/min], used when there is no tach (revolutions start at ``t0``).
    n_points : int, optional
        Points per revolution (default: the next power of two above the samples per revolution).
    keep_revolutions : bool
        Also return the matrix of resampled revolutions (memory proportional to the record).
    """
    x = check_signal(x, fs)
    t = (t0, t0 + (x.size - 1) / fs)             # first and last sample times
    if pulse_times is not None:
        p = np.asarray(pulse_times, dtype=float)
        p = p[(p >= t[0]) & (p <= t[-1])]
        if p.size < 2:
            raise SignalError("tach: fewer than 2 pulses inside the signal (need a whole revolution)")
        starts, ends = p[:-1], p[1:]
    elif rpm is not None:
        if not rpm > 0:
            raise SignalError(f"tsa.rpm = {rpm!r}: out of range (accepted: > 0 r/min)")
        period = 60.0 / rpm
        M = int(np.floor((t[-1] - t[0] + 1 / fs) / period + 1e-9))
        if M < 1:
            raise SignalError(f"signal: {x.size / fs:.9g} s is shorter than one revolution ({period:.9g} s)")
        starts = t[0] + period * np.arange(M)
        ends = starts + period
    else:
        raise SignalError("tsa: give a tach (pulse times) or a speed (rpm)")
    per_rev = float(np.mean(ends - starts)) * fs
    P = int(n_points or 2 ** int(np.ceil(np.log2(max(per_rev, 8)))))
    mean, revs = revolution_average(x, fs, t0, starts, ends, P, keep=keep_revolutions)
    return TSA(mean, int(starts.size), revs)


def order_mask(n_points, shaft_orders=(1,), n_shaft_harmonics=1, mesh_orders=(), n_mesh_harmonics=3,
               n_sidebands=0):
    """Boolean masks over the rfft bins (bin k = order k) of a one-revolution average.

    Returns (shaft, mesh, sidebands): shaft orders times 1..``n_shaft_harmonics`` (``None``: all up to
    Nyquist), mesh orders times 1..``n_mesh_harmonics``, and +/- 1..``n_sidebands``
    around every mesh harmonic (excluding bins already in the other two).
    """
    nb = n_points // 2 + 1
    shaft = np.zeros(nb, bool)
    mesh = np.zeros(nb, bool)
    side = np.zeros(nb, bool)
    for so in shaft_orders:
        so = int(so)
        top = nb - 1 if n_shaft_harmonics is None else min(nb - 1, so * n_shaft_harmonics)
        shaft[so:top + 1:so] = True
    for mo in mesh_orders:
        for h in range(1, n_mesh_harmonics + 1):
            k = int(round(h * mo))
            if k < nb:
                mesh[k] = True
                for j in range(1, n_sidebands + 1):
                    for kk in (k - j, k + j):
                        if 0 < kk < nb:
                            side[kk] = True
    side &= ~(mesh | shaft)
    return shaft & ~mesh, mesh, side


def _filter(signal, keep):
    X = np.fft.rfft(signal)
    X[~keep] = 0
    return np.fft.irfft(X, n=signal.size)


def regular_signal(signal, mesh_orders, shaft_orders=(1,), n_shaft_harmonics=1, n_mesh_harmonics=3):
    """Shaft harmonics plus mesh harmonics of a one-revolution average (MATLAB ``tsaregular``)."""
    s, m, _ = order_mask(signal.size, shaft_orders, n_shaft_harmonics, mesh_orders, n_mesh_harmonics)
    return _filter(np.asarray(signal, float), s | m)


def residual_signal(signal, mesh_orders, shaft_orders=(1,), n_shaft_harmonics=1, n_mesh_harmonics=3):
    """The average minus its shaft and mesh harmonics (MATLAB ``tsaresidual``)."""
    sig = np.asarray(signal, float)
    s, m, _ = order_mask(sig.size, shaft_orders, n_shaft_harmonics, mesh_orders, n_mesh_harmonics)
    keep = ~(s | m)
    keep[0] = False                                  # the mean goes too
    return _filter(sig, keep)


def difference_signal(signal, mesh_orders, shaft_orders=(1,), n_shaft_harmonics=1, n_mesh_harmonics=3,
                      n_sidebands=1):
    """The residual minus ``n_sidebands`` sidebands of every mesh harmonic (MATLAB ``tsadifference``)."""
    sig = np.asarray(signal, float)
    s, m, sb = order_mask(sig.size, shaft_orders, n_shaft_harmonics, mesh_orders, n_mesh_harmonics, n_sidebands)
    keep = ~(s | m | sb)
    keep[0] = False
    return _filter(sig, keep)
