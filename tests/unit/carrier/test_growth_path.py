"""The crack path grown by maximum tangential stress (Erdogan & Sih 1963), re-meshed at every step.

An inclined centre crack (30 deg to the x axis) in a strip under tension along y: the first kink is
the MTS angle of the infinite plate's K_II/K_I = tan(30 deg), -43.2 deg (each tip turns towards
the plane normal to the load), and the path then runs normal to the load; the two tips stay point-
symmetric about the centre, as the problem is."""

import math

import numpy as np
import pytest

from epicycle.carrier.elasticity import EdgeTraction, solve_plane_stress
from epicycle.carrier.fracture import mts_angle, tip_stress_intensities
from epicycle.carrier.growth_path import grow_path
from epicycle.carrier.meshing import CrackLine, SizeField, mesh_domain, polygon_loop

B, H = 0.1, 0.2


def _solve(pts):
    size = SizeField(0.006, 0.0005, pts[[0, -1]])
    outer = polygon_loop([[-B, -H], [B, -H], [B, H], [-B, H]], size, [1, 2, 3, 4])
    mesh = mesh_domain(outer, cracks=[CrackLine(pts)], size=size)
    bottom = mesh.nodes_with_marker(1)
    n0 = bottom[np.argmin(np.abs(mesh.p[bottom, 0]))]
    n1 = bottom[np.argmax(mesh.p[bottom, 0])]
    sol = solve_plane_stress(mesh, 200e9, 0.3, 0.01, tractions=[EdgeTraction(3, (0.0, 1e6)), EdgeTraction(1, (0.0, -1e6))],
                             point_fixes=[(n0, 0), (n0, 1), (n1, 1)], contact=True)
    K, _ = tip_stress_intensities(sol, mesh, pts, 0.0005)
    out = np.zeros((2, 2))
    for (tip, _), k in zip(mesh.tips, K):
        out[0 if np.allclose(tip, pts[0]) else 1] = k
    return out, None


def test_an_inclined_crack_kinks_by_the_mts_angle_then_runs_normal_to_the_load():
    a, beta = 0.02, math.radians(30.0)
    pts = np.array([[-a * math.cos(beta), -a * math.sin(beta)], [a * math.cos(beta), a * math.sin(beta)]])
    g = grow_path(_solve, pts, 0.004, 0.2, lambda x: min(B - abs(x[0]), H - abs(x[1])) - 0.01, max_steps=4)
    theta0 = math.degrees(float(mts_angle(1.0, math.tan(beta))))
    assert theta0 == pytest.approx(-43.2, abs=0.1)
    np.testing.assert_allclose(g.kink_deg[0], theta0, atol=1.5)          # finite strip: K ratio within 2 %
    P = g.points
    for seg in (P[-1] - P[-2], P[1] - P[0]):
        assert abs(math.degrees(math.atan2(seg[1], seg[0]))) < 4.0        # normal to the load (y)
    np.testing.assert_allclose(P, -P[::-1], atol=2e-4)                   # point symmetry about the centre
    assert g.stop == "4 steps" and len(g.lengths) == 4 and np.all(np.diff(g.lengths) > 0)
