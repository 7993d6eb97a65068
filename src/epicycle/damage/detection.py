"""The probability that a monitor detects a growing crack at least once before it is critical.

With the crack length a(t) over flight hours (:class:`~epicycle.damage.growth.GrowthResult`), a
POD curve POD(a) and a check every T flight hours at t_k = phi + k T (phi the offset of the first
check after the initial flaw), the checks being independent given the crack length,

    P_detect(T, phi) = 1 - prod_{k: t_k < t_crit} (1 - POD(a(t_k))),

and, as the flaw's start is not synchronised with the checks, phi is uniform on [0, T):
P_detect(T) is its mean (a midpoint rule over ``phases`` offsets).  The longest interval whose
P_detect reaches a target is searched on a grid of intervals and refined by bisection.

Independence is the usual assumption (e.g. Berens AP, NDE reliability data analysis, ASM Handbook
vol. 17, 1989): it is optimistic where the misses of one crack are correlated (a monitor that
misses a crack for a reason that persists), so the result is an upper bound in that case.

References
----------
US DoD, MIL-HDBK-1823A (2009), the POD curve; FAA AC 29-2C, Certification of Transport Category
Rotorcraft, AC 29.571B (damage tolerance and fatigue evaluation of structure: inspection intervals
from crack growth and detectable size).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["StepPOD", "ScaledPOD", "probability_detected", "longest_interval", "IntervalResult"]


@dataclass(frozen=True)
class StepPOD:
    """POD(a) = ``probability`` for a >= ``size`` [m], 0 below."""

    size: float
    probability: float

    def pod(self, a):
        return np.where(np.asarray(a, float) >= self.size, self.probability, 0.0)

    def describe(self) -> str:
        return f"step: POD = {self.probability:g} from {self.size * 1e3:g} mm"


@dataclass(frozen=True)
class ScaledPOD:
    """A fitted :class:`~epicycle.diagnosis.pod.PODFit` whose sizes are in ``unit`` metres (1e-3: mm)."""

    fit: object
    unit: float = 1e-3
    label: str = ""

    def pod(self, a):
        return self.fit.pod(np.asarray(a, float) / self.unit)

    def describe(self) -> str:
        if self.fit.kind == "given":
            return self.label
        return (self.label + ": " if self.label else "") + self.fit.describe()


def probability_detected(growth, pod, interval, phases=64):
    """P(at least one detection before the crack is critical), averaged over the check offset.

    ``interval`` [flight hours] (scalar); ``pod`` has ``.pod(a [m])``.  Without growth (infinite
    life) the crack never becomes critical and the answer is 1 if POD(a0) > 0, else 0.
    """
    T = float(interval)
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"interval = {interval!r}: accepted > 0 flight hours")
    life = growth.life_hours
    if not math.isfinite(life):
        return 1.0 if float(pod.pod(growth.length[0])) > 0 else 0.0
    phi = (np.arange(phases) + 0.5) / phases * T
    out = []
    for p in phi:
        t = np.arange(p, life, T)
        if not len(t):
            out.append(0.0)
            continue
        q = np.clip(np.asarray(pod.pod(np.interp(t, growth.hours, growth.length)), float), 0.0, 1.0)
        out.append(1.0 - float(np.prod(1.0 - q)))
    return float(np.mean(out))


@dataclass(frozen=True)
class IntervalResult:
    """``intervals`` [h] and ``probability`` on the grid; ``longest`` [h] the longest interval whose
    probability (and that of every shorter one on the grid) reaches ``target`` (NaN: none does)."""

    intervals: np.ndarray
    probability: np.ndarray
    target: float
    longest: float


def longest_interval(growth, pod, target, phases=64, n_grid=80, shortest=None):
    """The longest check interval with P_detect >= ``target`` (grid from ``shortest`` to the life, then
    bisection between the last grid point that reaches it and the first that does not)."""
    life = growth.life_hours
    hi = life if math.isfinite(life) else 1e6
    lo = shortest if shortest is not None else hi / 1000
    grid = np.geomspace(lo, hi, n_grid)
    prob = np.array([probability_detected(growth, pod, T, phases) for T in grid])
    ok = prob >= target
    if not ok[0]:
        return IntervalResult(grid, prob, target, math.nan)
    last = int(np.argmin(ok)) - 1 if not ok.all() else len(grid) - 1
    if last == len(grid) - 1:
        return IntervalResult(grid, prob, target, float(grid[-1]))
    a, b = grid[last], grid[last + 1]
    for _ in range(40):
        m = 0.5 * (a + b)
        if probability_detected(growth, pod, m, phases) >= target:
            a = m
        else:
            b = m
    return IntervalResult(grid, prob, target, float(a))
