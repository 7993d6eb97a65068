"""Harmonic balance of the gear pair with backlash: the closed-form response curve and its jump
frequencies (an independent check of the time march; docs/model.md section 16).

The pair in its mesh deflection x (:mod:`epicycle.model.gear_pair`), made dimensionless by the half
backlash B (x' = x / B, tau = omega_n t, Omega = omega_m / omega_n), with constant stiffness:

    x'' + 2 zeta x' + f(x) = F_m + F_a Omega^2 sin(Omega tau),   f the dead zone of Eq. (12) (B = 1),

F_m = F_m / (k_m B) the static load and F_a = E / B the error.  One harmonic and the mean,
x = x_m + A cos(Omega tau - psi), with the dead zone's describing function (the mean N_0 and the
first-harmonic gain N_1 of f(x_m + A cos theta), each a closed form in the angles at which the
motion crosses the flanks) give

    N_0(x_m, A) = F_m,     A^2 [(N_1 - Omega^2)^2 + (2 zeta Omega)^2] = (F_a Omega^2)^2,

which, for a given A, is a quadratic in Omega^2 (x_m from the first equation).  The response curve
is traced in A; its turning points in Omega are the jumps: a local maximum of Omega is where an
upward sweep leaves its branch, a local minimum where a downward one does (Comparin & Singh 1989
take the same route for the time-invariant oscillator; the derivation here is the project's own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epicycle.errors import ConfigError

__all__ = ["describing_function", "HarmonicBalanceCurve", "harmonic_balance", "pair_parameters"]


def describing_function(x_mean, amplitude):
    """(N_0, N_1) of the unit dead zone f(x) = x - 1 (x > 1), 0 (|x| <= 1), x + 1 (x < -1) for
    x = x_mean + amplitude cos(theta): the mean of f and its first-harmonic coefficient over
    ``amplitude`` (1 in full contact on either flank, 0 inside the gap)."""
    xm = np.asarray(x_mean, dtype=float)
    A = np.asarray(amplitude, dtype=float)
    th1 = np.arccos(np.clip((1.0 - xm) / A, -1.0, 1.0))             # drive flank while |theta| < th1
    ph2 = np.pi - np.arccos(np.clip((-1.0 - xm) / A, -1.0, 1.0))    # back flank while |theta - pi| < ph2
    s1, s2 = np.sin(th1), np.sin(ph2)
    n0 = ((xm - 1.0) * th1 + A * s1 + (xm + 1.0) * ph2 - A * s2) / np.pi
    a1 = (2.0 * (xm - 1.0) * s1 + A * (th1 + s1 * np.cos(th1)) - 2.0 * (xm + 1.0) * s2
          + A * (ph2 + s2 * np.cos(ph2))) / np.pi
    return n0, a1 / A


def pair_parameters(pair) -> tuple:
    """(F_m, F_a, zeta): the dimensionless load, error and damping of a :class:`GearPair`."""
    if pair.b <= 0:
        raise ConfigError("pair.half_backlash_um = 0: the harmonic balance of the backlash needs a gap "
                          "(accepted: > 0 um; without one the pair is linear)")
    if pair.k_ratio > 0 or pair.stiffness_shape:
        raise ConfigError(f"pair.stiffness_variation_ratio = {pair.k_ratio:g}{' (and a stiffness shape)' if pair.stiffness_shape else ''}: "
                          "the harmonic balance here is the time-invariant oscillator's (accepted: 0, no shape)")
    if pair.T1 <= 0:
        raise ConfigError("pair.input_torque_Nm = 0: the harmonic balance needs a mean load (accepted: > 0 N m)")
    return pair.static_deflection / pair.b, pair.e_amp / pair.b, pair.zeta


@dataclass(frozen=True)
class HarmonicBalanceCurve:
    """The response curve: ``amplitude`` A (first harmonic of x / B) against ``ratio`` Omega, traced
    as one path (the lower-Omega root for increasing A, then the other back), ``mean`` x_m / B,
    and the jumps: ``jump_up_sweep`` (the local maxima of Omega along the path, where an upward
    sweep leaves its branch) and ``jump_down_sweep`` (the local minima); each a tuple of
    (Omega, A) pairs."""

    ratio: np.ndarray
    amplitude: np.ndarray
    mean: np.ndarray
    jump_up_sweep: tuple
    jump_down_sweep: tuple
    parameters: dict

    def amplitudes_at(self, ratio) -> np.ndarray:
        """Every amplitude of the curve at frequency ratio ``ratio`` (sorted; 1 or 3 on a fold's
        range), by linear interpolation along the path."""
        r, a = self.ratio, self.amplitude
        out = []
        for i in range(r.size - 1):
            lo, hi = r[i], r[i + 1]
            if (lo - ratio) * (hi - ratio) <= 0 and lo != hi:
                out.append(a[i] + (a[i + 1] - a[i]) * (ratio - lo) / (hi - lo))
        return np.unique(np.round(out, 12))


def _mean(F_m, A):
    from scipy.optimize import brentq
    return brentq(lambda v: float(describing_function(v, A)[0]) - F_m, -1.0 - A, 1.0 + A + F_m, xtol=1e-15,
                  rtol=4 * np.finfo(float).eps)


def _roots(F_m, F_a, zeta, A):
    """The positive roots Omega of the amplitude equation at amplitude A (ascending) and x_m."""
    xm = _mean(F_m, A)
    n1 = float(describing_function(xm, A)[1])
    a, b, c = A * A - F_a * F_a, A * A * (4 * zeta * zeta - 2 * n1), A * A * n1 * n1
    if abs(a) < 1e-300:
        s = [-c / b] if b != 0 else []
    else:
        disc = b * b - 4 * a * c
        s = [] if disc < 0 else [(-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)]
    return sorted(math.sqrt(v) for v in s if v > 0), xm


def harmonic_balance(pair, amplitudes=None, points: int = 4000) -> HarmonicBalanceCurve:
    """The harmonic-balance response curve of ``pair`` (a :class:`~epicycle.model.gear_pair.GearPair`
    with backlash, a mean load and constant stiffness).

    Parameters
    ----------
    pair : GearPair
    amplitudes : array_like, optional
        The amplitudes A (of x / B) to trace; default ``points`` values geometric from F_a / 20 to
        20 (F_m + F_a + 1).

    Returns
    -------
    HarmonicBalanceCurve
        The turning points are refined to 1e-10 in A by a bounded scalar search.
    """
    F_m, F_a, zeta = pair_parameters(pair)
    A = np.geomspace(max(F_a, 1e-6) / 20, 20 * (F_m + F_a + 1), points) if amplitudes is None \
        else np.asarray(amplitudes, dtype=float)
    roots = [_roots(F_m, F_a, zeta, a) for a in A]
    means = np.array([xm for _, xm in roots])
    low = np.array([r[0] if r else np.nan for r, _ in roots])
    high = np.array([r[1] if len(r) == 2 else np.nan for r, _ in roots])
    # the path: the lower root for increasing A, then the upper one back
    keep_lo, keep_hi = np.isfinite(low), np.isfinite(high)
    ratio = np.concatenate([low[keep_lo], high[keep_hi][::-1]])
    amp = np.concatenate([A[keep_lo], A[keep_hi][::-1]])
    mean = np.concatenate([means[keep_lo], means[keep_hi][::-1]])
    ups, downs = [], []
    for which, branch in ((0, low), (1, high)):
        for i in range(1, A.size - 1):
            w = branch[i - 1:i + 2]
            if not np.all(np.isfinite(w)):
                continue
            if w[1] > w[0] and w[1] >= w[2]:
                ups.append(_refine(F_m, F_a, zeta, A[i - 1], A[i + 1], True, which))
            elif w[1] < w[0] and w[1] <= w[2]:
                downs.append(_refine(F_m, F_a, zeta, A[i - 1], A[i + 1], False, which))
    # where the two roots meet (A*), the lower one rises to it as Omega* - c sqrt(A* - A) and the path
    # goes on up the upper one: a lower root still falling at its last sample has its minimum between
    # that sample and A*, the fold that a downward sweep leaves by
    for i in range(1, A.size - 1):
        if np.isfinite(high[i]) and not np.isfinite(low[i + 1]) and low[i] < low[i - 1]:
            top = _merge(F_m, F_a, zeta, A[i], A[i + 1])
            downs.append(_refine(F_m, F_a, zeta, A[i - 1], top, False, 0))
    ups.sort()
    downs.sort()
    return HarmonicBalanceCurve(ratio, amp, mean, tuple(ups), tuple(downs),
                                {"F_m": F_m, "F_a": F_a, "zeta": zeta})


def _merge(F_m, F_a, zeta, a_two, a_none):
    """The amplitude in (a_two, a_none] at which the two roots meet (bisection to 1e-13)."""
    for _ in range(200):
        mid = 0.5 * (a_two + a_none)
        if len(_roots(F_m, F_a, zeta, mid)[0]) == 2:
            a_two = mid
        else:
            a_none = mid
        if a_none - a_two < 1e-13 * a_none:
            break
    return a_two


def _refine(F_m, F_a, zeta, a_lo, a_hi, maximum, root):
    """The turning point (Omega, A) of the curve between amplitudes a_lo and a_hi."""
    from scipy.optimize import minimize_scalar
    lo, hi = min(a_lo, a_hi), max(a_lo, a_hi)

    def omega(a):
        r = _roots(F_m, F_a, zeta, a)[0]
        return r[root] if len(r) > root else math.nan

    sign = -1.0 if maximum else 1.0
    res = minimize_scalar(lambda a: sign * omega(a) if np.isfinite(omega(a)) else math.inf, bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-10 * max(hi, 1e-12)})
    return float(omega(res.x)), float(res.x)
