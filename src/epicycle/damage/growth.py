"""Fatigue crack growth: mixed-mode equivalent ranges, growth laws, and life by integration.

Each law is a pure function of arrays (``rate(delta_k, r)`` [m/cycle], delta_k [Pa m^0.5]); the
life from a0 to a_crit under a spectrum of cycle classes (linear summation, no load-interaction
retardation) is

    dt/da = 1 / sum_i n_i rate(delta_K_eq,i(a), R_i)       [hours per metre],

integrated by :func:`scipy.integrate.solve_ivp` (RK45 with error control on t(a)).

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

from epicycle.errors import ConfigError

__all__ = ["ParisLaw", "NasgroLaw", "mts_angle", "equivalent_k", "GrowthResult", "grow_crack", "MIXED_MODE"]

MIXED_MODE = ("mts", "tanaka")
MPA = 1e6


def mts_angle(k1, k2):
    """Kink angle [rad] of maximum tangential stress: tan(theta/2) = (K_I - sqrt(K_I^2 + 8 K_II^2)) / (4 K_II)."""
    k1, k2 = np.broadcast_arrays(np.asarray(k1, float), np.asarray(k2, float))
    out = np.zeros(k1.shape)
    nz = k2 != 0
    out[nz] = 2.0 * np.arctan((k1[nz] - np.sqrt(k1[nz] ** 2 + 8.0 * k2[nz] ** 2)) / (4.0 * k2[nz]))
    return out


def equivalent_k(k1, k2, criterion="mts"):
    """Mode-I equivalent of (K_I, K_II) [Pa m^0.5]; K_I < 0 (closed faces) counts as 0.

    ``mts``: K_eq = cos(theta/2) [K_I cos^2(theta/2) - 3/2 K_II sin theta] at the MTS angle (Erdogan &
    Sih); ``tanaka``: K_eq = (K_I^4 + 8 K_II^4)^(1/4).
    """
    k1 = np.maximum(np.asarray(k1, float), 0.0)
    k2 = np.asarray(k2, float)
    if criterion == "tanaka":
        return (k1 ** 4 + 8.0 * k2 ** 4) ** 0.25
    if criterion != "mts":
        raise ConfigError(f"growth.mixed_mode = {criterion!r}: not known (accepted: {', '.join(MIXED_MODE)})")
    th = mts_angle(k1, k2)
    c = np.cos(th / 2)
    return c * (k1 * c * c - 1.5 * k2 * np.sin(th))


def _positive(name, v, lo=0.0, hi=math.inf, open_lo=True):
    ok = (v > lo if open_lo else v >= lo) and v < hi and math.isfinite(v)
    if not ok:
        rng = f"{'>' if open_lo else '>='} {lo:g}" + (f" and < {hi:g}" if math.isfinite(hi) else "")
        raise ConfigError(f"growth.{name} = {v!r}: out of range (accepted: {rng})")


@dataclass(frozen=True)
class ParisLaw:
    """da/dN = C delta_K^m, with delta_K in MPa m^0.5 and da/dN in m/cycle; 0 below ``threshold``.

    ``C`` and ``m``: the defaults are Barsom & Rolfe's martensitic-steel line (1.36e-10, 2.25)."""

    C: float = 1.36e-10
    m: float = 2.25
    threshold: float = 0.0            # delta_K_th [MPa m^0.5]
    source: str = "Barsom & Rolfe 1999, martensitic steels"

    def __post_init__(self):
        _positive("C", self.C)
        _positive("m", self.m, 0.0, 10.0)
        _positive("threshold_MPa_sqrt_m", self.threshold, 0.0, 100.0, open_lo=False)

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
        _positive("C", self.C)
        _positive("n", self.n, 0.0, 10.0)
        _positive("p", self.p, 0.0, 10.0, open_lo=False)
        _positive("q", self.q, 0.0, 10.0, open_lo=False)
        _positive("threshold_MPa_sqrt_m", self.threshold, 0.0, 100.0, open_lo=False)
        _positive("K_c_MPa_sqrt_m", self.K_c, 0.0, 1e4)
        _positive("alpha", self.alpha, 1.0 - 1e-12, 3.0 + 1e-12)
        _positive("smax_over_flow", self.smax_over_flow, 0.0, 1.0)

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


def grow_crack(k_of_length, classes, law, a0, a_end, k_ic, criterion="mts", rtol=1e-8) -> GrowthResult:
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
    from scipy.integrate import solve_ivp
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

    def dtda(a, t):
        v = rate(a)
        return [1.0 / v if v > 0 else 1e300]

    def critical(a, t):
        return k_margin(a)

    critical.terminal = True
    sol = solve_ivp(dtda, (a0, a_end), [0.0], rtol=rtol, atol=1e-12, events=critical, dense_output=True,
                    max_step=(a_end - a0) / 50)
    if not sol.success:
        raise RuntimeError(f"crack growth: the integration failed at a = {sol.t[-1] * 1e3:.4g} mm: {sol.message}")
    if sol.t_events[0].size:
        a_c, stop = float(sol.t_events[0][0]), "K_max reached the fracture toughness"
    else:
        a_c, stop = float(a_end), "the path's end"
    a = np.linspace(a0, a_c, 200)
    t = sol.sol(a)[0]
    if not np.all(np.isfinite(t)) or t[-1] > 1e299:
        return GrowthResult(np.array([a0, a_end]), np.array([0.0, math.inf]), "no growth: below the threshold",
                            math.nan, math.inf, tuple(notes))
    return GrowthResult(a, t, stop, a_c, float(t[-1]), tuple(notes))
