"""Triangular meshes of plane domains with cracks, graded towards the crack tips.

A domain is an outer boundary loop, hole loops, and crack polylines.  The mesh is made by Triangle
(constrained Delaunay with a minimum angle), refined until every triangle is no larger than the
size field asks; the crack is a line of mesh edges whose nodes are then duplicated (all but the
crack tips), so that the two faces move apart: a geometric cut.

References
----------
Shewchuk JR. Triangle: engineering a 2D quality mesh generator and Delaunay triangulator.
Applied Computational Geometry, LNCS 1148, 1996.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Loop", "CrackLine", "SizeField", "CrackedMesh", "circle_loop", "polygon_loop", "mesh_domain"]

_SQRT3_4 = math.sqrt(3.0) / 4.0


@dataclass(frozen=True)
class SizeField:
    """Target edge length h(x) = min(h_max, h_tip + grading * distance to the nearest tip) [m]."""

    h_max: float
    h_tip: float
    tips: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    grading: float = 0.25

    def __call__(self, x):
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if len(self.tips) == 0:
            return np.full(len(x), self.h_max)
        d = np.min(np.hypot(x[:, None, 0] - self.tips[None, :, 0], x[:, None, 1] - self.tips[None, :, 1]), axis=1)
        return np.minimum(self.h_max, self.h_tip + self.grading * d)


@dataclass(frozen=True)
class Loop:
    """A closed boundary polygon with a marker (or one per edge); ``inside`` marks a hole."""

    points: np.ndarray
    marker: object
    inside: np.ndarray | None = None


@dataclass(frozen=True)
class CrackLine:
    """A crack along a polyline; ``free_start``/``free_end``: the end is a tip inside the material."""

    points: np.ndarray
    free_start: bool = True
    free_end: bool = True

    @property
    def tips(self) -> list:
        out = []
        if self.free_start:
            out.append((self.points[0], self.points[0] - self.points[1]))
        if self.free_end:
            out.append((self.points[-1], self.points[-1] - self.points[-2]))
        return [(np.asarray(p, float), np.asarray(d, float) / np.hypot(*d)) for p, d in out]


def _march(length, size_at):
    """Stations 0..length along a curve with steps of the local size (rescaled to end exactly)."""
    s = [0.0]
    while s[-1] < length:
        s.append(s[-1] + float(size_at(s[-1])))
    n = max(len(s) - 1, 1)
    s = np.asarray(s[:n + 1])
    return s * (length / s[-1]) if s[-1] > 0 else s


def circle_loop(center, radius, size: SizeField, marker, hole=False, start_angle=0.0, min_points=12,
                regular=False):
    """A circle as a polygon with vertex spacing from ``size`` (a vertex at ``start_angle``).

    ``regular``: equal spacing, the finest the size field asks for on the circle (a regular polygon,
    whose centroid is the circle's centre).
    """
    c = np.asarray(center, dtype=float)

    def at(s):
        a = start_angle + s / radius
        return size(c + radius * np.array([math.cos(a), math.sin(a)]))[0]

    s = _march(2 * math.pi * radius, at)
    if regular:
        a = start_angle + np.linspace(0.0, 2 * math.pi, 721)[:-1]
        h = float(np.min(size(c + radius * np.stack([np.cos(a), np.sin(a)], axis=1))))
        s = np.linspace(0.0, 2 * math.pi * radius, max(min_points, math.ceil(2 * math.pi * radius / h)) + 1)
    if len(s) - 1 < min_points:
        s = np.linspace(0.0, 2 * math.pi * radius, min_points + 1)
    a = start_angle + s[:-1] / radius
    pts = c + radius * np.stack([np.cos(a), np.sin(a)], axis=1)
    return Loop(pts, marker, c.copy() if hole else None)


def _polyline_points(vertices, size: SizeField):
    vertices = np.asarray(vertices, dtype=float)
    out = [vertices[0]]
    for a, b in zip(vertices[:-1], vertices[1:]):
        L = float(np.hypot(*(b - a)))
        s = _march(L, lambda si: size(a + (b - a) * (si / L))[0])
        out.extend(a + (b - a)[None, :] * (s[1:, None] / L))
    return np.asarray(out)


def polygon_loop(vertices, size: SizeField, marker, inside=None):
    """A polygon (corners given) with its edges subdivided by ``size``.

    ``marker``: one marker for the loop, or one per corner-to-corner edge.
    """
    v = np.asarray(vertices, dtype=float)
    edge_markers = np.broadcast_to(np.asarray(marker, dtype=int), (len(v),))
    pts, marks = [], []
    for i in range(len(v)):
        seg = _polyline_points(np.stack([v[i], v[(i + 1) % len(v)]]), size)[:-1]
        pts.append(seg)
        marks.append(np.full(len(seg), edge_markers[i]))
    return Loop(np.vstack(pts), np.concatenate(marks), None if inside is None else np.asarray(inside, float))


@dataclass(frozen=True)
class CrackedMesh:
    """A triangle mesh with its cracks cut open.

    ``p`` (n, 2) node coordinates [m]; ``t`` (m, 3) triangles; ``region`` (m,) a region number per
    triangle (0 from :func:`mesh_domain`; callers label inserts); ``boundary_edges`` (k, 2) with
    ``boundary_markers`` (k,): the boundary segments and the marker of their loop (cracks have
    marker ``CRACK_MARKER + i``); ``tips``: (point, unit direction) of each free crack tip.
    """

    p: np.ndarray
    t: np.ndarray
    region: np.ndarray
    boundary_edges: np.ndarray
    boundary_markers: np.ndarray
    tips: tuple

    def nodes_with_marker(self, marker) -> np.ndarray:
        return np.unique(self.boundary_edges[self.boundary_markers == marker])

    def edges_with_marker(self, marker) -> np.ndarray:
        return self.boundary_edges[self.boundary_markers == marker]

    def skfem(self):
        """The mesh as a :class:`skfem.MeshTri`."""
        from skfem import MeshTri
        return MeshTri(self.p.T.copy(), self.t.T.copy())


CRACK_MARKER = 1000


def mesh_domain(outer: Loop, holes=(), cracks=(), size: SizeField | None = None, min_angle=28.0,
                max_passes=12) -> CrackedMesh:
    """Mesh a domain with Triangle, grade it by ``size`` and cut its cracks open.

    Parameters
    ----------
    outer : Loop
        Outer boundary.
    holes : sequence of Loop
        Inner boundaries; a loop with ``inside`` is a hole, one without is an interface inside the
        material (e.g. an elastic insert's edge; tell the regions apart by the triangles' centroids).
    cracks : sequence of CrackLine
        Cracks (their points must lie inside the material or on a loop's vertex).
    size : SizeField
    """
    import triangle

    cracks = tuple(cracks)
    verts, segs, marks = [], [], []

    def add_chain(points, marker, closed):
        base = len(verts)
        verts.extend(points)
        n = len(points)
        m = np.broadcast_to(np.asarray(marker, dtype=int), (n,))
        for i in range(n if closed else n - 1):
            segs.append((base + i, base + (i + 1) % n))
            marks.append(int(m[i]))

    add_chain(outer.points, outer.marker, True)
    for loop in holes:
        add_chain(loop.points, loop.marker, True)
    for i, c in enumerate(cracks):
        add_chain(_polyline_points(c.points, size), CRACK_MARKER + i, False)
    V = np.asarray(verts)
    # merge coincident vertices (a crack that starts on a loop's vertex)
    scale = float(np.ptp(V, axis=0).max())
    key = np.round(V / (scale * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    S = inverse[np.asarray(segs)]
    keep = S[:, 0] != S[:, 1]
    data = dict(vertices=V[first], segments=S[keep], segment_markers=np.asarray(marks, np.int32)[keep][:, None])
    hole_pts = [h.inside for h in holes if h.inside is not None]
    if hole_pts:
        data["holes"] = np.asarray(hole_pts)
    opts = f"pq{min_angle:g}"
    tri = triangle.triangulate(data, opts + f"a{_SQRT3_4 * size.h_max ** 2:.6e}")
    for _ in range(max_passes):
        P, T = tri["vertices"], tri["triangles"]
        target = _SQRT3_4 * size(P[T].mean(axis=1)) ** 2
        area = _areas(P, T)
        if np.all(area <= 1.3 * target):
            break
        tri["triangle_max_area"] = np.minimum(area, target)
        tri = triangle.triangulate(tri, "r" + opts + "a")
    P = np.asarray(tri["vertices"], dtype=float)
    T = np.asarray(tri["triangles"], dtype=np.int64)
    region = np.zeros(len(T), dtype=int)
    E = np.asarray(tri["segments"], dtype=np.int64)
    EM = np.asarray(tri["segment_markers"]).ravel().astype(int)
    tips = tuple(tip for c in cracks for tip in c.tips)
    P, T, E, EM = _cut_cracks(P, T, E, EM, cracks)
    return CrackedMesh(P, T, region, E, EM, tips)


def _areas(P, T):
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    return 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _arc_position(points, polyline):
    """Arc-length coordinate of ``points`` projected on ``polyline``."""
    best = np.full(len(points), np.inf)
    s_out = np.zeros(len(points))
    s0 = 0.0
    for a, b in zip(polyline[:-1], polyline[1:]):
        d = b - a
        L = float(np.hypot(*d))
        u = np.clip(((points - a) @ d) / (L * L), 0.0, 1.0)
        dist = np.hypot(*(points - (a + u[:, None] * d)).T)
        better = dist < best
        best[better] = dist[better]
        s_out[better] = s0 + u[better] * L
        s0 += L
    return s_out


def _cut_cracks(P, T, E, EM, cracks):
    """Duplicate each crack's nodes but its tips: the triangles right of the crack get the copies.

    "Right" is seen walking along the crack polyline from its first point to its last, so both
    faces are consistent along the whole crack, kinks included.
    """
    P = np.asarray(P, dtype=float)
    T, E = T.copy(), E.copy()
    extra_E, extra_M = [], []
    for ci, crack in enumerate(cracks):
        CE = E[EM == CRACK_MARKER + ci]
        if len(CE) == 0:
            continue
        nodes = np.unique(CE)
        s = dict(zip(nodes.tolist(), _arc_position(P[nodes], np.asarray(crack.points, float)).tolist()))
        total = float(np.sum(np.hypot(*np.diff(np.asarray(crack.points, float), axis=0).T)))
        tol = 1e-9 * total
        tips = set()
        for v, sv in s.items():
            if (crack.free_start and sv < tol) or (crack.free_end and sv > total - tol):
                tips.add(v)
        prev, nxt = {}, {}
        for a, b in CE:
            a, b = int(a), int(b)
            if s[a] > s[b]:
                a, b = b, a
            nxt[a], prev[b] = b, a
        node_tris: dict[int, list[int]] = {}
        for k, tri in enumerate(T):
            for v in tri:
                if int(v) in s:
                    node_tris.setdefault(int(v), []).append(k)
        new_points, twin = [], {}
        centroid = P[T].mean(axis=1)                # of the uncut mesh (T is rewritten below)
        for v in s:
            if v in tips:
                continue
            x = P[v]
            a_out = math.atan2(*(P[nxt[v]] - x)[::-1]) if v in nxt else None
            a_in = math.atan2(*(P[prev[v]] - x)[::-1]) if v in prev else None
            if a_out is None:
                a_out = a_in + math.pi
            if a_in is None:
                a_in = a_out + math.pi
            span = (a_in - a_out) % (2 * math.pi)
            right = [k for k in node_tris.get(v, ())
                     if (math.atan2(*(centroid[k] - x)[::-1]) - a_out) % (2 * math.pi) > span]
            if right:
                new = len(P) + len(new_points)
                new_points.append(x.copy())
                twin[v] = new
                for k in right:
                    T[k][T[k] == v] = new
        if new_points:
            P = np.vstack([P, np.asarray(new_points)])
        for a, b in CE:
            extra_E.append((twin.get(int(a), int(a)), twin.get(int(b), int(b))))
            extra_M.append(CRACK_MARKER + ci)
        _follow_twins(T, E, EM, twin)
    if extra_E:
        E = np.vstack([E, np.asarray(extra_E, dtype=np.int64)])
        EM = np.concatenate([EM, np.asarray(extra_M, dtype=int)])
    return P, T, E, EM


def _follow_twins(T, E, EM, twin):
    """Re-point the other segments (loops, region interfaces) at a crack node's copy where its face has it."""
    if not twin:
        return
    edges = {tuple(sorted(e)) for tri in T for e in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0]))}
    for i in np.flatnonzero(EM < CRACK_MARKER):
        a, b = int(E[i, 0]), int(E[i, 1])
        if (a in twin or b in twin) and tuple(sorted((a, b))) not in edges:
            for ca, cb in ((twin.get(a, a), b), (a, twin.get(b, b)), (twin.get(a, a), twin.get(b, b))):
                if tuple(sorted((ca, cb))) in edges:
                    E[i] = (ca, cb)
                    break
