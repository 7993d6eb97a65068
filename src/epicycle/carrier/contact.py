"""Frictionless contact between the two faces of a cut crack, by an active set.

The crack faces of a :class:`~epicycle.carrier.meshing.CrackedMesh` are two coincident lines of
P2 nodes (vertices and edge midpoints; the tips are shared).  Each coincident pair k gives a gap

    g_k = (u_1 - u_2) . n_k >= 0,

with n_k the face normal pointing into face 1's material (an opening moves face 1 along +n).
Minimising the potential energy subject to g >= 0 gives the conditions

    K u - f = C^T mu,   C u >= 0,   mu >= 0,   mu_k (C u)_k = 0,

with mu_k [N] the compressive normal force at pair k.  The active-set iteration solves the
equality-constrained problem for a trial set of closed pairs (on the pairs' flexibility matrix,
from one factorisation of K), opens the pairs with mu_k < 0 (they would pull the faces together),
closes the pairs with g_k < 0, and stops when the set no longer changes.  A closed pair has exactly zero gap at its nodes, so the faces cannot overlap
there.

References
----------
Wriggers P. Computational Contact Mechanics, 2nd ed. Springer 2006, sections 6.3 (Lagrange
multipliers) and 6.4 (active-set strategy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FacePairs", "ContactState", "crack_face_pairs", "solve_with_contact"]


@dataclass(frozen=True)
class FacePairs:
    """Coincident node pairs on the crack faces: ``dofs`` (k, 2, 2) = [pair, face, component] DOF
    numbers, ``normal`` (k, 2) into face 1's material, ``position`` (k, 2) [m], ``crack`` (k,) its
    crack marker, ``length`` (k,) [m] the face length each node carries in a P2 load (L/6 of each
    adjacent edge at a vertex, 4L/6 at a midpoint: a uniform pressure p gives the force p t length).
    """

    dofs: np.ndarray
    normal: np.ndarray
    position: np.ndarray
    crack: np.ndarray
    length: np.ndarray

    def __len__(self):
        return len(self.normal)

    def matrix(self, n_dofs):
        """The gap operator C (k, n_dofs): g = C u."""
        import scipy.sparse as sp
        k = len(self)
        rows = np.repeat(np.arange(k), 4)
        cols = self.dofs.reshape(k, 4)
        vals = np.stack([self.normal[:, 0], self.normal[:, 1], -self.normal[:, 0], -self.normal[:, 1]], axis=1)
        return sp.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(k, n_dofs))


@dataclass(frozen=True)
class ContactState:
    """The faces after the solve: ``gap`` (k,) [m], ``force`` (k,) compressive normal force [N]
    (0 where open), ``closed`` (k,) bool, ``iterations`` of the active set."""

    pairs: FacePairs
    gap: np.ndarray
    force: np.ndarray
    closed: np.ndarray
    iterations: int

    @property
    def closed_fraction(self) -> float:
        return float(self.closed.mean()) if len(self.closed) else 0.0


def crack_face_pairs(mesh, basis) -> FacePairs:
    """The coincident DOF pairs of every crack's two faces (tips excluded: they are one node)."""
    from epicycle.carrier.meshing import CRACK_MARKER
    m = basis.mesh
    lookup = {tuple(sorted(map(int, f))): i for i, f in enumerate(m.facets.T)}
    crack_edges = mesh.boundary_markers >= CRACK_MARKER
    edges, markers = mesh.boundary_edges[crack_edges], mesh.boundary_markers[crack_edges]
    p = np.asarray(mesh.p, float)
    scale = float(np.ptp(p, axis=0).max()) * 1e-9
    by_mid: dict = {}
    for (a, b), mk in zip(edges, markers):
        f = lookup.get(tuple(sorted((int(a), int(b)))))
        if f is None:
            continue
        key = tuple(np.round(0.5 * (p[a] + p[b]) / scale).astype(np.int64))
        by_mid.setdefault((int(mk), key), []).append((int(a), int(b), f))
    node_pairs: dict = {}                     # (node1, node2) -> [normals]
    mid_pairs = []                            # (facet1, facet2, normal, marker, length)
    centroid = p[np.asarray(mesh.t)].mean(axis=1)
    for (mk, _), faces in by_mid.items():
        if len(faces) != 2:
            continue
        (a1, b1, f1), (a2, b2, f2) = faces
        if f1 == f2:
            continue
        e1 = int(m.f2t[0, f1]) if m.f2t[0, f1] >= 0 else int(m.f2t[1, f1])
        t = p[b1] - p[a1]
        n = np.array([-t[1], t[0]]) / np.hypot(*t)
        if n @ (centroid[e1] - p[a1]) < 0:
            n = -n
        mid_pairs.append((f1, f2, n, mk, float(np.hypot(*t))))
        twin = {}
        for v1 in (a1, b1):
            for v2 in (a2, b2):
                if np.allclose(p[v1], p[v2], atol=scale):
                    twin[v1] = v2
        L = float(np.hypot(*t))
        for v1, v2 in twin.items():
            if v1 != v2:
                node_pairs.setdefault((v1, v2, mk), []).append((n, L))
    dofs, normals, pos, crack, length = [], [], [], [], []
    for (v1, v2, mk), ns in node_pairs.items():
        n = np.mean([v for v, _ in ns], axis=0)
        n /= np.hypot(*n)
        dofs.append([basis.nodal_dofs[:, v1], basis.nodal_dofs[:, v2]])
        normals.append(n)
        pos.append(p[v1])
        crack.append(mk)
        length.append(sum(L for _, L in ns) / 6.0)
    for f1, f2, n, mk, L in mid_pairs:
        dofs.append([basis.facet_dofs[:, f1], basis.facet_dofs[:, f2]])
        normals.append(n)
        a, b = m.facets[:, f1]
        pos.append(0.5 * (p[a] + p[b]))
        crack.append(mk)
        length.append(4.0 * L / 6.0)
    return FacePairs(np.asarray(dofs, dtype=np.int64).reshape(-1, 2, 2), np.asarray(normals, float).reshape(-1, 2),
                     np.asarray(pos, float).reshape(-1, 2), np.asarray(crack, dtype=int), np.asarray(length, float))


def solve_with_contact(A, b, C, max_iterations=200, block=64):
    """Minimise 1/2 z'Az - b'z subject to C z >= 0 (A sparse SPD, C sparse (k, n)).

    A is factorised once; the pairs' flexibility G = C A^-1 C^T is built from it, a column for
    each pair once it closes, so each active-set step is a small dense solve: with mu >= 0 the pairs' compressive forces,
    z = A^-1 (b + C^T mu) and the gaps g = g_0 + G mu, g_0 = C A^-1 b.  Closed pairs solve
    G_cc mu_c = -g_0,c; a closed pair with mu < 0 opens, an open pair with g < 0 closes.

    Returns ``(z, mu, closed, iterations)``; raises RuntimeError naming the iteration when the
    active set cycles or does not settle.
    """
    from scipy.sparse.linalg import splu
    try:
        lu = splu(A.tocsc())
    except RuntimeError:                  # singular (a part cut free): judged by the caller, as spsolve's NaN
        k = C.shape[0]
        return np.full(A.shape[0], np.nan), np.zeros(k), np.zeros(k, dtype=bool), 0
    z0 = lu.solve(np.asarray(b, float))
    C = C.tocsr()
    k = C.shape[0]
    g0 = C @ z0
    movable = np.asarray(abs(C).sum(axis=1)).ravel() > 0       # pairs that are not one rigid body
    CT = C.T.tocsc()
    G = np.zeros((k, k))
    have = np.zeros(k, dtype=bool)

    def columns(idx):                         # G's columns of the pairs in idx, computed once
        need = idx[~have[idx]]
        for j in range(0, len(need), block):
            cols = need[j:j + block]
            G[:, cols] = C @ lu.solve(CT[:, cols].toarray())
            have[cols] = True

    tol = 1e-12 * max(float(np.max(np.abs(z0))), 1e-300)
    force_tol = 1e-10 * max(float(np.max(np.abs(b))), 1e-300)
    closed = movable & (g0 < -tol)
    seen = set()
    mu = np.zeros(k)
    for it in range(1, max_iterations + 1):
        seen.add(closed.tobytes())
        mu = np.zeros(k)
        c = np.flatnonzero(closed)
        if len(c):
            columns(c)
            mu[c] = np.linalg.solve(G[np.ix_(c, c)], -g0[c])
        gap = g0 + G @ mu
        new = closed.copy()
        new[c[mu[c] < -force_tol]] = False                         # pulling: open it
        new[movable & ~closed & (gap < -tol)] = True               # overlapping: close it
        if np.array_equal(new, closed):
            z = z0 + lu.solve(CT @ mu) if len(c) else z0
            return z, mu, closed, it
        if new.tobytes() in seen:
            raise RuntimeError(f"crack-face contact: the active set cycles at iteration {it} "
                               f"({int(new.sum())} of {k} pairs closed)")
        closed = new
    raise RuntimeError(f"crack-face contact: no settled active set after {max_iterations} iterations "
                       f"({int(closed.sum())} of {k} pairs closed)")
