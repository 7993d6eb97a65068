"""Readable pure-Python twins of the compiled steppers in :mod:`epicycle._kernels`.

They take any right-hand side ``f(t, y) -> dy`` and implement the same algorithms (Dormand-Prince
5(4) with Hairer's dense output and PI step control; classical RK4), step by step, so that the
tests can hold the compiled loop to them.  They are slow: use them on short spans.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as K

__all__ = ["dopri5_step", "dopri5", "rk4"]

A = [
    [],
    [K.A21],
    [K.A31, K.A32],
    [K.A41, K.A42, K.A43],
    [K.A51, K.A52, K.A53, K.A54],
    [K.A61, K.A62, K.A63, K.A64, K.A65],
]
C = [0.0, K.C2, K.C3, K.C4, K.C5, 1.0]
B5 = [K.A71, 0.0, K.A73, K.A74, K.A75, K.A76]          # 5th-order weights (= last row of A)
E = [K.E1, 0.0, K.E3, K.E4, K.E5, K.E6, K.E7]          # 5th minus 4th order, on k1..k7
D = [K.D1, 0.0, K.D3, K.D4, K.D5, K.D6, K.D7]          # dense-output weights


def dopri5_step(f, t, y, h, k1=None):
    """One Dormand-Prince step. Returns (y_new, error_estimate, [k1..k7])."""
    k = [f(t, y) if k1 is None else k1]
    for s in range(1, 6):
        k.append(f(t + C[s] * h, y + h * sum(a * kk for a, kk in zip(A[s], k))))
    y_new = y + h * sum(b * kk for b, kk in zip(B5, k))
    k.append(f(t + h, y_new))
    err = h * sum(e * kk for e, kk in zip(E, k))
    return y_new, err, k


def dense(y, y_new, k, h, theta):
    """Hairer's 4th-order continuous extension of a DOPRI5 step at fraction ``theta``."""
    d = y_new - y
    r3 = h * k[0] - d
    r4 = d - h * k[6] - r3
    r5 = h * sum(w * kk for w, kk in zip(D, k))
    return y + theta * (d + (1 - theta) * (r3 + theta * (r4 + (1 - theta) * r5)))


def dopri5(f, t0, t_end, y0, t_out, rtol=1e-6, atol=1e-12, h0=1e-6, h_max=1e-3):
    """Adaptive DOPRI5 from t0 to t_end; returns (states at t_out, accepted, rejected)."""
    t, y, h = t0, np.asarray(y0, float).copy(), min(h0, t_end - t0)
    out = np.full((len(t_out), y.size), np.nan)
    j = 0
    while j < len(t_out) and t_out[j] <= t0:
        out[j] = y
        j += 1
    k1 = f(t, y)
    facold, rejected_last, accepted, rejected = 1e-4, False, 0, 0
    while t < t_end:
        h = min(h, t_end - t)
        y_new, err, k = dopri5_step(f, t, y, h, k1)
        scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
        en = float(np.sqrt(np.mean((err / scale) ** 2)))
        fac11 = en ** 0.17
        fac = max(0.1, min(5.0, fac11 / facold ** 0.04 / 0.9))
        if en <= 1.0:
            accepted += 1
            while j < len(t_out) and t_out[j] <= t + h:
                out[j] = dense(y, y_new, k, h, (t_out[j] - t) / h)
                j += 1
            t, y, k1 = t + h, y_new, k[6]
            h_new = min(h / fac, h_max)
            h = min(h_new, h) if rejected_last else h_new
            facold, rejected_last = max(en, 1e-4), False
        else:
            rejected += 1
            h, rejected_last = h / min(5.0, fac11 / 0.9), True
    return out, accepted, rejected


def rk4(f, t0, y0, h, n_steps):
    """Classical RK4 with fixed step ``h``; returns the states at t0 + i h, i = 0..n_steps."""
    y = np.asarray(y0, float).copy()
    out = [y.copy()]
    t = t0
    for _ in range(n_steps):
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
        out.append(y.copy())
    return np.array(out)
