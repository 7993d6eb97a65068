"""The crack's path grown by the maximum tangential stress criterion, re-meshed at every step.

From a starting polyline with a free tip at each end, every step solves the cracked plate, takes
(K_I, K_II) at each tip, turns each tip by the kink angle of maximum tangential stress
(tan(theta/2) = (K_I - sqrt(K_I^2 + 8 K_II^2)) / (4 K_II), Erdogan & Sih 1963) and extends it by
``step`` (x (K_eq / K_eq,max)^m at the slower tip, so that both ends grow as a Paris law with
exponent m would grow them), then re-meshes the new polyline.  It stops at ``max_length``, when a
tip would come within the minimum ligament of a boundary, or when no tip is open (K_eq = 0).

References
----------
Erdogan F, Sih GC. On the crack extension in plates under plane loading and transverse shear.
J Basic Eng 1963;85:519-527.
Bittencourt TN, Wawrzynek PA, Ingraffea AR, Sousa JL. Quasi-automatic simulation of crack
propagation for 2D LEFM problems. Eng Fract Mech 1996;55:321-334 (the incremental re-meshing scheme).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["GrownPath", "grow_path", "carrier_mts_path"]


@dataclass(frozen=True)
class GrownPath:
    """The steps of a grown path: ``lengths`` (S,) total crack length [m]; ``sif`` (S, 2, 2) (K_I, K_II)
    at the (start, end) tips of each step's crack [Pa m^0.5 at the solve's load]; ``kink_deg`` (S, 2)
    the MTS kink taken from each; ``points`` the final polyline [m]; ``paths`` every step's polyline;
    ``shift_deg`` (S, N) each step's post shifts (carrier plates), ``stop`` why it ended."""

    lengths: np.ndarray
    sif: np.ndarray
    kink_deg: np.ndarray
    points: np.ndarray
    paths: tuple
    shift_deg: np.ndarray
    stop: str


def _length(points) -> float:
    return float(np.sum(np.hypot(*np.diff(np.asarray(points, float), axis=0).T)))


def grow_path(solve, points, step, max_length, clearance, m=2.25, max_steps=200, progress=None,
              min_share=0.25) -> GrownPath:
    """Grow a two-tip crack polyline by MTS steps.

    Parameters
    ----------
    solve : callable
        polyline (k, 2) [m] -> ((K_start, K_end) each (K_I, K_II) [Pa m^0.5], post shifts or None).
    points : (k, 2) array
        The starting crack, its first and last points the free tips.
    step : float
        Extension of the faster tip per step [m].
    max_length : float
        Stop when the crack would exceed it [m].
    clearance : callable
        x (2,) -> the margin [m] of a point to the nearest other boundary, less the minimum ligament:
        the growth stops before a step whose new tip has no margin left.
    m : float
        Paris exponent that shares the growth between the tips; a tip whose share is under
        ``min_share`` waits (a shorter segment would shrink the integration domain of its K).
    """
    from epicycle.carrier.fracture import equivalent_k, mts_angle
    pts = np.asarray(points, float).copy()
    lengths, sifs, kinks, paths, shifts = [], [], [], [], []
    stop = f"{max_steps} steps"
    for it in range(max_steps):
        K, shift = solve(pts)
        K = np.asarray(K, float).reshape(2, 2)
        theta = mts_angle(K[:, 0], K[:, 1])
        keq = equivalent_k(K[:, 0], K[:, 1])
        lengths.append(_length(pts))
        sifs.append(K)
        kinks.append(np.degrees(theta))
        paths.append(pts.copy())
        shifts.append(np.zeros(0) if shift is None else np.asarray(shift, float))
        if progress is not None:
            progress(it, lengths[-1])
        if not np.any(keq > 0):
            stop = "no tip open (K_eq = 0 at both)"
            break
        share = (np.maximum(keq, 0.0) / keq.max()) ** m
        share = np.where(share >= min_share, share, 0.0)
        ends = []
        for j, (tip, prev) in enumerate(((pts[0], pts[1]), (pts[-1], pts[-2]))):
            d = (tip - prev) / np.hypot(*(tip - prev))
            # theta is measured in the tip frame (x1 ahead, x2 to its left): rotate d by theta
            c, s = math.cos(theta[j]), math.sin(theta[j])
            dn = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
            ends.append(tip + step * share[j] * dn)
        if lengths[-1] + step * share.sum() > max_length * (1 + 1e-12):
            stop = "the maximum length"
            break
        tips_now = (pts[0], pts[-1])
        if min(clearance(tips_now[j] + f * (e - tips_now[j])) for j, (e, g) in enumerate(zip(ends, share)) if g > 0
               for f in np.linspace(0.1, 1.0, 10)) <= 0:
            stop = "a tip would come within the minimum ligament of a boundary, or turn back into its own post"
            break
        grown = [share[0] > 0, share[1] > 0]
        pts = np.vstack(([ends[0]] if grown[0] else []) + [pts] + ([ends[1]] if grown[1] else []))
    n = len(lengths)
    shift_arr = np.array(shifts) if all(len(s) == len(shifts[0]) for s in shifts) else np.zeros((n, 0))
    return GrownPath(np.array(lengths), np.array(sifs), np.array(kinks), pts, tuple(paths), shift_arr, stop)


def carrier_mts_path(plate, start_length, step, max_length=None, m=2.25, progress=None) -> GrownPath:
    """Grow the carrier plate's crack from its tangent path of ``start_length`` [m] by MTS steps."""
    from epicycle.carrier.analysis import _sif_by_end, analyse_plate
    from epicycle.errors import ConfigError
    if plate.crack_polyline is not None:
        raise ConfigError("carrier.crack_polyline_mm: the MTS path grows from the tangent path (give no polyline)")
    start = plate.crack_path(start_length)
    if start is None or not (start.free_start and start.free_end):
        raise ConfigError("growth.initial_flaw_mm: the MTS path needs a crack with a free tip at each end "
                          "(a tangent path with 0 < crack_inward_fraction < 1)")
    l_max = plate.max_crack_length() if max_length is None else max_length

    def solve(pts):
        p = plate.replace(crack_polyline=tuple(map(tuple, pts)))
        sol = analyse_plate(p, _length(pts))
        if not np.all(np.isfinite(sol.shift_deg)):
            raise ConfigError(f"growth.path = 'mts': at {_length(pts) * 1e3:.4g} mm the grown crack cuts part of the "
                              "plate free (a singular system); try a shorter growth.path_step_mm")
        return _sif_by_end(sol), sol.shift_deg

    own = plate.post_centers()[plate.crack_post - 1]

    def clearance(x):                     # every boundary by the ligament; the cracked post: not re-entered
        return min(plate.clearance(x) - plate.min_ligament, np.hypot(*(x - own)) - plate.post_radius - plate.tip_size)

    return grow_path(solve, start.points, step, l_max, clearance, m=m, progress=progress)
