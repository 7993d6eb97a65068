"""Readable pure-Python twins of the compiled steppers in :mod:`epicycle.kernels`.

They take any right-hand side ``f(t, y) -> dy`` and implement the same algorithms (Dormand-Prince
5(4) with Hairer's dense output and PI step control; classical RK4), step by step, so that the
tests can hold the compiled loop to them.  They are slow: use them on short spans.
"""

from __future__ import annotations

import numpy as np

from epicycle import kernels as K
from epicycle.model.mesh import contact_state

__all__ = ["dopri5_step", "dense", "first_exit", "bracketed_root", "dopri5", "rk4"]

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


def first_exit(g0, d0, g1, d1, th_min=1e-6, grid=None):
    """First th in (th_min, 1] at which the cubic Hermite interpolant of (g0, d0, g1, d1) turns
    negative (None if it does not): the readable twin of the kernel's ``_first_exit``, by the
    same rule (a start below 0 counts as 0; roots at or below th_min are not events), found by
    bracketing on the cubic's turning points and :func:`bracketed_root`."""
    g0 = max(g0, 0.0)
    c3, c2 = 2 * g0 + d0 - 2 * g1 + d1, -3 * g0 - 2 * d0 + 3 * g1 - d1
    g = np.polynomial.Polynomial([g0, d0, c2, c3])
    turning = sorted(r.real for r in g.deriv().roots() if abs(r.imag) < 1e-300 and 0 < r.real < 1)
    ends = [0.0, *turning, 1.0]
    for lo, hi in zip(ends[:-1], ends[1:]):
        if g(lo) >= 0 > g(hi):
            hi = bracketed_root(g, g.deriv(), lo, hi)
            return hi if hi > th_min else None
    return None


def bracketed_root(g, dg, lo, hi):
    """A point past the root of g in [lo, hi] by at most 1e-12 (g(lo) >= 0 > g(hi), g monotone):
    Newton steps shrink the bracket (a bisection step when one leaves it; at the root a probe
    5e-13 beyond the estimate), until it is narrower than 1e-12; then lo + 1e-12."""
    x = 0.5 * (lo + hi)
    for _ in range(100):
        gx = g(x)
        lo, hi = (x, hi) if gx >= 0 else (lo, x)
        if hi - lo < 1e-12:
            break
        slope = dg(x)
        xn = x - gx / slope if slope != 0 else 0.5 * (lo + hi)
        if abs(xn - x) < 5e-13:
            xn = xn + 5e-13 if gx >= 0 else xn - 5e-13
        if not lo < xn < hi:
            xn = 0.5 * (lo + hi)
        x = xn
    return lo + 1e-12


def _branch_exits(state, x0, v0, x1, v1, b, h):
    """For every mesh: (th of its first branch exit in the step or None, the branch it enters)."""
    out = []
    for e in range(len(state)):
        d0, d1 = h * v0[e], h * v1[e]
        if b[e] == 0:                           # no backlash, no kink
            out.append((None, state[e]))
        elif state[e] == 1:
            out.append((first_exit(x0[e] - b[e], d0, x1[e] - b[e], d1), 0))
        elif state[e] == -1:
            out.append((first_exit(-x0[e] - b[e], -d0, -x1[e] - b[e], -d1), 0))
        else:
            up = first_exit(b[e] - x0[e], -d0, b[e] - x1[e], -d1)
            down = first_exit(x0[e] + b[e], d0, x1[e] + b[e], d1)
            if down is not None and (up is None or down < up):
                out.append((down, -1))
            else:
                out.append((up, 1))
    return out


def dopri5(f, t0, t_end, y0, t_out, rtol=1e-6, atol=1e-12, h0=1e-6, h_max=1e-3, events=None):
    """Adaptive DOPRI5 from t0 to t_end; returns (states at t_out, accepted, rejected).

    ``events = (deflections, B)`` turns on the kernel's contact-change location: then ``f`` is
    called as ``f(t, y, state)``, ``deflections(t, y)`` returns the element deflections and rates
    (x, v) and ``B`` the half backlashes; every step keeps each element on the branch it started
    on and is cut at the first branch exit (the kernel's algorithm, step by step).
    """
    t, y, h = t0, np.asarray(y0, float).copy(), min(h0, t_end - t0)
    out = np.full((len(t_out), y.size), np.nan)
    j = 0
    while j < len(t_out) and t_out[j] <= t0:
        out[j] = y
        j += 1
    if events is None:
        rhs = lambda t, y, state: f(t, y)      # noqa: E731
        deflections, state = None, None
    else:
        rhs = f
        deflections, B = events
        # with B = 0 the drive-flank branch x - 0 is Eq. (12) for every x: it never changes
        state = np.where(B == 0, 1, contact_state(deflections(t, y)[0], B))
    k1 = rhs(t, y, state)
    facold, rejected_last, accepted, rejected = 1e-4, False, 0, 0
    while t < t_end:
        h = min(h, t_end - t)
        y_new, err, k = dopri5_step(lambda tt, yy: rhs(tt, yy, state), t, y, h, k1)
        scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
        en = float(np.sqrt(np.mean((err / scale) ** 2)))
        fac11 = en ** 0.17
        fac = max(0.1, min(5.0, fac11 / facold ** 0.04 / 0.9))
        if en <= 1.0:
            accepted += 1
            cut = None
            if events is not None:
                exits = _branch_exits(state, *deflections(t, y), *deflections(t + h, y_new), B, h)
                found = [th for th, _ in exits if th is not None]
                cut = min(found) if found else None
            t_stop = t + h if cut is None else t + cut * h
            while j < len(t_out) and t_out[j] <= t_stop:
                out[j] = dense(y, y_new, k, h, (t_out[j] - t) / h)
                j += 1
            if cut is not None:                 # restart at the contact change, on the new branch
                y = dense(y, y_new, k, h, cut)
                state = state.copy()
                for e, (th, new) in enumerate(exits):
                    if th is not None and th <= cut + 1e-6:
                        state[e] = new
                t = t_stop
                k1 = rhs(t, y, state)
            else:
                t, y, k1 = t_stop, y_new, k[6]
                if events is not None:          # a grazing exit (within th_min): fix the branch
                    now = np.where(B == 0, state, contact_state(deflections(t, y)[0], B))
                    if np.any(now != state):
                        state = now
                        k1 = rhs(t, y, state)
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
