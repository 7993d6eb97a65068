"""The plate as a 3-D solid: the cracked plane mesh extruded through the thickness (P2 tetrahedra).

Each triangle of the (cut) plane mesh becomes a column of prisms, each split into three tetrahedra
with the diagonal of every side face running from its lower-numbered bottom node to its
higher-numbered top node, so that neighbouring prisms share conforming faces; the crack, cut in
the plane mesh, runs through the whole thickness.  Rigid inserts (posts, hub) tie every DOF on
their wall to six master coordinates u = u_0 + omega x (x - x_0), which carry the post's force at
its load height (a force and a moment about the mid-plane), or the hub's torsional spring.

This is the option for what plane stress leaves out: the moment of a post load above the
mid-plane, which tilts the post with the plate's out-of-plane bending.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["extrude", "RigidInsert3D", "SolidSolution", "solve_solid"]


def extrude(mesh, thickness, layers):
    """(p (n, 3), t (m, 4), base node of each 3-D node): the plane mesh extruded over [-t/2, t/2]."""
    p2, t2 = mesh.p, np.sort(mesh.t, axis=1)
    n2 = len(p2)
    z = np.linspace(-thickness / 2, thickness / 2, layers + 1)
    p = np.vstack([np.column_stack([p2, np.full(n2, zj)]) for zj in z])
    a, b, c = t2[:, 0], t2[:, 1], t2[:, 2]
    tets = []
    for j in range(layers):
        lo, hi = j * n2, (j + 1) * n2
        tets += [np.stack([a + lo, b + lo, c + lo, c + hi], axis=1),
                 np.stack([a + lo, b + lo, b + hi, c + hi], axis=1),
                 np.stack([a + lo, a + hi, b + hi, c + hi], axis=1)]
    return p, np.vstack(tets), np.tile(np.arange(n2), layers + 1)


@dataclass(frozen=True)
class RigidInsert3D:
    """A wall (the extruded boundary loop ``marker``) moving rigidly about ``center`` (x, y, z) [m].

    ``load``: (F_x, F_y, F_z [N], M_x, M_y, M_z [N m]) about the center; ``spring``: six stiffnesses
    to ground; ``fixed``: which of (u_x, u_y, u_z, omega_x, omega_y, omega_z) are held at zero.
    """

    marker: int
    center: tuple
    load: tuple = (0.0,) * 6
    spring: tuple = (0.0,) * 6
    fixed: tuple = (False,) * 6


@dataclass
class SolidSolution:
    """Displacements of a solid solve: ``u`` (all DOFs [m]), ``insert_motion`` (k, 6), ``n_dofs``."""

    u: np.ndarray
    insert_motion: np.ndarray
    n_dofs: int
    basis: object = None

    def point_motion(self, k, point):
        """Displacement [m] of a point rigidly attached to insert ``k``."""
        m = self.insert_motion[k]
        c = np.asarray(point, float)
        return m[:3] + np.cross(m[3:], c - self._centers[k])


def _wall_dofs(basis, mesh2d, marker, tol):
    """DOFs whose position lies on the extruded boundary segments with ``marker``."""
    edges = mesh2d.edges_with_marker(marker)
    A, B = mesh2d.p[edges[:, 0]], mesh2d.p[edges[:, 1]]
    x = basis.doflocs[:2].T
    lo, hi = np.minimum(A, B).min(axis=0) - tol, np.maximum(A, B).max(axis=0) + tol
    cand = np.flatnonzero(np.all((x >= lo) & (x <= hi), axis=1))
    xc = x[cand]
    best = np.full(len(cand), np.inf)
    for a, b in zip(A, B):
        d = b - a
        s = np.clip(((xc - a) @ d) / (d @ d), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(xc - a - s[:, None] * d).T))
    return cand[best < tol]


def solve_solid(mesh2d, thickness, layers, E, nu, inserts):
    """Solve the extruded plate with rigid inserts (P2 tetrahedra); returns :class:`SolidSolution`."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve
    from skfem import Basis, ElementTetP2, ElementVector, MeshTet, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    p, t, _ = extrude(mesh2d, thickness, layers)
    m = MeshTet(p.T.copy(), t.T.copy())
    basis = Basis(m, ElementVector(ElementTetP2()), intorder=2)
    K = asm(linear_elasticity(*lame_parameters(E, nu)), basis)
    n = basis.N
    comp = np.empty(n, dtype=int)
    for c in range(3):
        comp[basis.nodal_dofs[c]] = c
        if basis.edge_dofs.size:
            comp[basis.edge_dofs[c]] = c
    tol = 1e-9 * float(np.ptp(mesh2d.p, axis=0).max())
    slave = np.zeros(n, dtype=bool)
    rows, cols, vals = [], [], []
    master0 = n
    for k, ins in enumerate(inserts):
        d = _wall_dofs(basis, mesh2d, ins.marker, tol)
        slave[d] = True
        r = basis.doflocs[:, d] - np.asarray(ins.center, float)[:, None]
        cd = comp[d]
        base = master0 + 6 * k
        rows.append(d)
        cols.append(base + cd)
        vals.append(np.ones(len(d)))
        # omega x r: x-row: omega_y r_z - omega_z r_y; y-row: omega_z r_x - omega_x r_z; z-row: omega_x r_y - omega_y r_x
        lever = {0: ((4, r[2]), (5, -r[1])), 1: ((5, r[0]), (3, -r[2])), 2: ((3, r[1]), (4, -r[0]))}
        for c in range(3):
            sel = cd == c
            for w, arm in lever[c]:
                rows.append(d[sel])
                cols.append(np.full(int(sel.sum()), base + w))
                vals.append(arm[sel])
    free = np.flatnonzero(~slave)
    rows.append(free)
    cols.append(free)
    vals.append(np.ones(len(free)))
    P = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n + 6 * len(inserts)))
    Kz = (P.T @ K @ P).tocsr()
    fz = np.zeros(n + 6 * len(inserts))
    springs = np.zeros_like(fz)
    keep = ~np.concatenate([slave, np.zeros(6 * len(inserts), dtype=bool)])
    for k, ins in enumerate(inserts):
        for c in range(6):
            j = master0 + 6 * k + c
            fz[j] += ins.load[c]
            springs[j] = ins.spring[c]
            if ins.fixed[c]:
                keep[j] = False
    Kz = Kz + sp.diags(springs)
    idx = np.flatnonzero(keep)
    z = np.zeros_like(fz)
    z[idx] = spsolve(Kz[idx][:, idx].tocsc(), fz[idx])
    sol = SolidSolution(P @ z, z[master0:].reshape(-1, 6), int(n), basis)
    sol._centers = np.array([ins.center for ins in inserts], float)
    return sol
