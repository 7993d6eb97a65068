"""Fatigue crack growth: mixed-mode equivalent ranges, growth laws, and life by integration.

Each law is a pure function of arrays (``rate(delta_k, r)`` [m/cycle], delta_k [Pa m^0.5]); the
life from a0 to a_crit under a spectrum of cycle classes (linear summation, no load-interaction
retardation) is

    t(a) = int_a0^a da' / sum_i n_i rate(delta_K_eq,i(a'), R_i)       [flight hours],

by adaptive Gauss-Kronrod quadrature (:func:`scipy.integrate.quad`, relative error 1e-9) between
output lengths, after the ends are found: where K_max first reaches K_IC, or where the rate first
falls to 0 (the crack arrests below the threshold), each located on a grid and refined by bisection.

References
----------
Paris P, Erdogan F. A critical analysis of crack propagation laws. J Basic Eng 1963;85:528-534.
Forman RG, Mettu SR. Behavior of surface and corner cracks subjected to tensile and bending loads
in Ti-6Al-4V alloy. ASTM STP 1131, 1992 (the NASGRO equation).
Newman JC. A crack opening stress equation for fatigue crack growth. Int J Fract 1984;24:R131-R135.
Erdogan F, Sih GC. On the crack extension in plates under plane loading and transverse shear.
J Basic Eng 1963;85:519-527 (maximum tangential stress).
Tanaka K. Fatigue crack propagation from a crack inclined to the cyclic tensile axis. Eng Fract
Mech 1974;6:493-507.
Barsom JM, Rolfe ST. Fracture and Fatigue Control in Structures, 3rd ed. ASTM 1999, ch. 9
(martensitic steels: da/dN = 1.36e-10 delta_K^2.25, m/cycle with MPa m^0.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from epicycle.carrier.fracture import MIXED_MODE, equivalent_k, mts_angle
from epicycle.errors import ConfigError, check_range

__all__ = ["ParisLaw", "NasgroLaw", "mts_angle", "equivalent_k", "GrowthResult", "grow_crack", "MIXED_MODE"]

MPA = 1e6


@dataclass(frozen=True)
class ParisLaw:
    """da/dN = C delta_K^m, with delta_K in MPa m^0.5 and da/dN in m/cycle; 0 below ``threshold``.

    ``C`` and ``m``: the defaults are Barsom & Rolfe's martensitic-steel line (1.36e-10, 2.25)."""

    C: float = 1.36e-10
    m: float = 2.25
    threshold: float = 0.0            # delta_K_th [MPa m^0.5]
    source: str = "Barsom & Rolfe 1999, martensitic steels"

    def __post_init__(self):
        check_range("growth.C", self.C, 0.0, None, lo_open=True)
        check_range("growth.m", self.m, 0.0, 10.0, lo_open=True, hi_open=True)
        check_range("growth.threshold_MPa_sqrt_m", self.threshold, 0.0, 100.0, hi_open=True)

    def rate(self, delta_k, r=0.0):
        dk = np.asarray(delta_k, float) / MPA
        return np.where(dk > self.threshold, self.C * np.maximum(dk, 0.0) ** self.m, 0.0)

    def describe(self) -> str:
        return (f"Paris: da/dN = {self.C:.4g} dK^{self.m:g} m/cycle (dK in MPa m^0.5), threshold "
                f"{self.threshold:g} MPa m^0.5 ({self.source})")


@dataclass(frozen=True)
class NasgroLaw:
    """The NASGRO equation

        da/dN = C [(1 - f) / (1 - R) delta_K]^n (1 - dK_th / delta_K)^p / (1 - K_max / K_c)^q,

    with Newman's crack-opening function f(R; alpha, S_max/sigma_0); delta_K, dK_th, K_c in MPa m^0.5,
    da/dN in m/cycle."""

    C: float
    n: float
    p: float = 0.5
    q: float = 0.5
    threshold: float = 3.0
    K_c: float = 100.0
    alpha: float = 2.5
    smax_over_flow: float = 0.3
    source: str = "ASSUMED"

    def __post_init__(self):
        check_range("growth.C", self.C, 0.0, None, lo_open=True)
        check_range("growth.n", self.n, 0.0, 10.0, lo_open=True, hi_open=True)
        check_range("growth.p", self.p, 0.0, 10.0, hi_open=True)
        check_range("growth.q", self.q, 0.0, 10.0, hi_open=True)
        check_range("growth.threshold_MPa_sqrt_m", self.threshold, 0.0, 100.0, hi_open=True)
        check_range("growth.K_c_MPa_sqrt_m", self.K_c, 0.0, 1e4, lo_open=True, hi_open=True)
        check_range("growth.alpha", self.alpha, 1.0, 3.0)
        check_range("growth.smax_over_flow", self.smax_over_flow, 0.0, 1.0, lo_open=True, hi_open=True)

    def opening(self, r):
        """Newman's f = K_op / K_max."""
        a, s = self.alpha, self.smax_over_flow
        A0 = (0.825 - 0.34 * a + 0.05 * a * a) * math.cos(math.pi * s / 2) ** (1 / a)
        A1 = (0.415 - 0.071 * a) * s
        A3 = 2 * A0 + A1 - 1
        A2 = 1 - A0 - A1 - A3
        r = np.asarray(r, float)
        pos = np.maximum(r, A0 + A1 * r + A2 * r * r + A3 * r ** 3)
        return np.where(r >= 0, pos, A0 + A1 * np.maximum(r, -2.0))

    def rate(self, delta_k, r=0.0):
        dk = np.maximum(np.asarray(delta_k, float) / MPA, 0.0)
        r = np.minimum(np.asarray(r, float), 0.99)
        kmax = dk / (1 - r)
        f = self.opening(r)
        with np.errstate(divide="ignore", invalid="ignore"):
            eff = (1 - f) / (1 - r) * dk
            thr = np.clip(1 - self.threshold / dk, 0.0, None) ** self.p
            crit = np.clip(1 - kmax / self.K_c, 1e-300, None) ** self.q
            out = self.C * eff ** self.n * thr / crit
        return np.where((dk > self.threshold) & (kmax < self.K_c), out, np.where(kmax >= self.K_c, np.inf, 0.0))

    def describe(self) -> str:
        return (f"NASGRO: C = {self.C:.4g}, n = {self.n:g}, p = {self.p:g}, q = {self.q:g}, dK_th = {self.threshold:g}, "
                f"K_c = {self.K_c:g} MPa m^0.5, Newman f with alpha = {self.alpha:g}, S_max/sigma_0 = "
                f"{self.smax_over_flow:g} ({self.source})")


def _integral(f, lo, hi, rtol, depth=0):
    """int_lo^hi f by adaptive Gauss-Kronrod; an interval whose error estimate misses ``rtol`` (the
    rate jumps where a cycle class crosses the threshold) is halved, up to 10 times."""
    from scipy.integrate import quad
    ret = quad(f, lo, hi, epsabs=0.0, epsrel=rtol, limit=100, full_output=1)    # a 4th item: quad's complaint
    v, err = ret[0], ret[1]
    if len(ret) == 3 and err <= max(rtol * abs(v), 1e-300):
        return v
    if depth >= 10:
        if err > 1e-6 * abs(v):
            raise RuntimeError(f"crack growth: the life integral between {lo * 1e3:.6g} and {hi * 1e3:.6g} mm "
                               f"does not converge (error estimate {err / max(abs(v), 1e-300):.2g} of its value)")
        return v
    mid = 0.5 * (lo + hi)
    return _integral(f, lo, mid, rtol, depth + 1) + _integral(f, mid, hi, rtol, depth + 1)


@dataclass(frozen=True)
class GrowthResult:
    """Crack length ``length`` [m] against ``hours`` [flight hours] from a0 to the end, and why it
    ended (``stop``: "K_max reached the fracture toughness", "the path's end", "no growth: below the
    threshold"); ``critical_length`` [m] and ``life_hours`` (inf without growth)."""

    length: np.ndarray
    hours: np.ndarray
    stop: str
    critical_length: float
    life_hours: float
    notes: tuple = field(default_factory=tuple)

    def length_at(self, hours):
        """Crack length [m] at ``hours`` (NaN past the life)."""
        h = np.asarray(hours, float)
        out = np.interp(h, self.hours, self.length)
        return np.where(h <= self.life_hours, out, np.nan)


def grow_crack(k_of_length, classes, law, a0, a_end, k_ic, criterion="mts", rtol=1e-9, n_scan=2000,
               n_out=200) -> GrowthResult:
    """Integrate the crack length over flight hours.

    Parameters
    ----------
    k_of_length : callable
        a [m] -> (K_I, K_II) [Pa m^0.5] per newton of the cycle's force (arrays over the tips: the
        crack follows its fastest tip).
    classes : (F_max [N], F_min [N], per_hour) arrays
        The load cycles of one flight hour.
    law : ParisLaw or NasgroLaw
    a0, a_end : float
        Initial flaw and the path's end [m].
    k_ic : float
        Fracture toughness [Pa m^0.5]: the crack is critical when K_eq at the largest force reaches it.
    """
    fmax, fmin, per_hour = (np.asarray(v, float) for v in classes)
    if not 0 < a0 < a_end:
        raise ConfigError(f"growth.initial_flaw_mm = {a0 * 1e3:g}: out of range (accepted: > 0 and < the path's "
                          f"{a_end * 1e3:.4g} mm)")
    peak = float(np.max(fmax)) if len(fmax) else 0.0
    r = np.where(fmax > 0, np.clip(fmin, 0.0, None) / np.where(fmax > 0, fmax, 1.0), 0.0)

    def k_eq_unit(a):
        k1, k2 = (np.atleast_1d(np.asarray(v, float)) for v in k_of_length(a))
        return equivalent_k(k1, k2, criterion)                     # per newton, each tip

    def rate(a):                                                    # m per flight hour
        ku = k_eq_unit(a)
        dk = np.outer(ku, fmax - np.clip(fmin, 0.0, None))          # (tips, classes), compressive part closed
        per = np.asarray(law.rate(dk, r[None, :]), float)
        return float(np.max(per @ per_hour))

    def k_margin(a):
        return float(np.max(k_eq_unit(a)) * peak - k_ic)

    notes = ["linear summation of the cycle classes (no load-interaction retardation)",
             "the compressive part of a cycle (F < 0) closes the crack and does not count",
             "the crack length follows its fastest tip (conservative for the other)"]
    if k_margin(a0) >= 0:
        return GrowthResult(np.array([a0]), np.array([0.0]), "K_max reached the fracture toughness", a0, 0.0, tuple(notes))
    if rate(a0) <= 0:
        return GrowthResult(np.array([a0, a_end]), np.array([0.0, math.inf]), "no growth: below the threshold",
                            math.nan, math.inf, tuple(notes))

    # t(a) = int_a0^a da / rate(a): a quadrature.  The ends come first: the first length on a fine grid
    # where K_max reaches K_IC or the rate falls to 0, each refined by bisection.
    grid = np.linspace(a0, a_end, n_scan)
    margin = np.array([k_margin(x) for x in grid])
    rates = np.array([rate(x) for x in grid])

    def first(bad, f):
        i = int(np.argmax(bad))
        if not bad[i]:
            return None
        lo, hi = grid[i - 1], grid[i]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if f(mid) else (mid, hi)
        return hi

    a_crit = first(margin >= 0, lambda x: k_margin(x) >= 0)
    a_arr = first(rates <= 0, lambda x: rate(x) <= 0)
    if a_arr is not None and (a_crit is None or a_arr < a_crit):
        a_s, stop, end_crit = a_arr, f"arrested: below the threshold at {a_arr * 1e3:.4g} mm", False
    elif a_crit is not None:
        a_s, stop, end_crit = a_crit, "K_max reached the fracture toughness", True
    else:
        a_s, stop, end_crit = float(a_end), "the path's end", True
    a = np.linspace(a0, a_s, n_out)
    if not end_crit:
        a = a[:-1]                         # the arrest length itself is never reached
    steps = [_integral(lambda x: 1.0 / rate(x), lo, hi, rtol) for lo, hi in zip(a[:-1], a[1:])]
    t = np.concatenate([[0.0], np.cumsum(steps)])
    if not end_crit:
        return GrowthResult(np.append(a, a_s), np.append(t, math.inf), stop, math.nan, math.inf, tuple(notes))
    a_c = float(a_s)
    return GrowthResult(a, t, stop, a_c, float(t[-1]), tuple(notes))
