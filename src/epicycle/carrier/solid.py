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
    """Displacements of a solid solve: ``u`` (all DOFs [m]), ``insert_motion`` (k, 6), ``n_dofs``,
    ``centers`` (k, 3) the inserts' reference points [m]."""

    u: np.ndarray
    insert_motion: np.ndarray
    n_dofs: int
    basis: object
    centers: np.ndarray

    def midplane_displacement(self, n_nodes2d, layers):
        """(n, 2) in-plane displacement [m] of the plane mesh's nodes on the mid-plane (odd layers:
        the mean of the two faces next to it)."""
        u = self.u[self.basis.nodal_dofs[:2]].T                  # vertex DOFs, layer-major
        lo, hi = (layers // 2) * n_nodes2d, ((layers + 1) // 2) * n_nodes2d
        return 0.5 * (u[lo:lo + n_nodes2d] + u[hi:hi + n_nodes2d])

    def column_von_mises(self, E, nu, n_tri, layers):
        """(n_tri,) the largest element-mean von Mises stress [Pa] in each triangle's column."""
        g = np.asarray(self.basis.interpolate(self.u).grad)        # (3, 3, ne, nq)
        eps = 0.5 * (g + g.transpose(1, 0, 2, 3))
        lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
        tr = eps[0, 0] + eps[1, 1] + eps[2, 2]
        sig = 2 * mu * eps
        for i in range(3):
            sig[i, i] += lam * tr
        w = self.basis.dx
        s = (sig * w).sum(axis=3) / w.sum(axis=1)                   # (3, 3, ne)
        dev = s - np.eye(3)[:, :, None] * (s[0, 0] + s[1, 1] + s[2, 2]) / 3
        vm = np.sqrt(1.5 * (dev ** 2).sum(axis=(0, 1)))
        return vm.reshape(layers * 3, n_tri).max(axis=0)

    def point_motion(self, k, point):
        """Displacement [m] of a point rigidly attached to insert ``k``."""
        m = self.insert_motion[k]
        c = np.asarray(point, float)
        return m[:3] + np.cross(m[3:], c - self.centers[k])


def _wall_dofs(basis, mesh2d, base, marker):
    """DOFs on the wall that the boundary edges with ``marker`` sweep through the thickness.

    Chosen by topology (the boundary triangles whose base nodes are the two ends of a marked edge),
    not position: where a crack meets the wall, the face whose copy of the node is not on the
    plane mesh's loop stays free, as in plane stress.
    """
    m = basis.mesh
    edges = {tuple(sorted(map(int, e))) for e in mesh2d.edges_with_marker(marker)}
    bf = m.boundary_facets()
    tri = np.sort(base[m.facets[:, bf]], axis=0)                     # (3, nbf) base nodes, sorted
    two = (tri[0] == tri[1]) ^ (tri[1] == tri[2])                   # exactly two distinct base nodes
    # (a, a, b) and (a, b, b) both name the edge (tri[0], tri[2])
    on = np.array([bool(t) and (int(x), int(y)) in edges for t, x, y in zip(two, tri[0], tri[2])])
    return basis.get_dofs(facets=bf[on]).all()


def solve_solid(mesh2d, thickness, layers, E, nu, inserts, solver="amg", rtol=1e-10):
    """Solve the extruded plate with rigid inserts (P2 tetrahedra); returns :class:`SolidSolution`.

    ``solver``: ``"amg"`` (conjugate gradients preconditioned by smoothed-aggregation multigrid with
    the rigid-body modes as near-null space, to a relative residual ``rtol``) or ``"direct"``.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve
    from skfem import Basis, ElementTetP2, ElementVector, MeshTet, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    from epicycle.carrier.elasticity import reduced_system

    p, t, base_node = extrude(mesh2d, thickness, layers)
    m = MeshTet(p.T.copy(), t.T.copy())
    basis = Basis(m, ElementVector(ElementTetP2()), intorder=2)
    K = asm(linear_elasticity(*lame_parameters(E, nu)), basis)
    n = basis.N
    comp = np.empty(n, dtype=int)
    for c in range(3):
        comp[basis.nodal_dofs[c]] = c
        if basis.edge_dofs.size:
            comp[basis.edge_dofs[c]] = c
    slave = np.zeros(n, dtype=bool)
    rows, cols, vals = [], [], []
    master0 = n
    for k, ins in enumerate(inserts):
        d = _wall_dofs(basis, mesh2d, base_node, ins.marker)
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
    Kz, fz, keep = reduced_system(K, np.zeros(n), P, slave, inserts, 6)
    idx = np.flatnonzero(keep)
    z = np.zeros_like(fz)
    A = Kz[idx][:, idx].tocsr()
    if solver == "direct":
        z[idx] = spsolve(A.tocsc(), fz[idx])
    else:
        z[idx] = _amg_cg(A, fz[idx], _rigid_modes(basis, comp, inserts, n)[idx], rtol)
    return SolidSolution(P @ z, z[master0:].reshape(-1, 6), int(n), basis,
                         np.array([ins.center for ins in inserts], float))


def _rigid_modes(basis, comp, inserts, n):
    """The six rigid-body motions in the reduced coordinates (free DOFs, then 6 masters per insert)."""
    x = basis.doflocs
    B = np.zeros((n + 6 * len(inserts), 6))
    for c in range(3):
        B[:n, c] = comp == c
    # omega = e_a: u = e_a x x
    for a in range(3):
        e = np.zeros(3)
        e[a] = 1.0
        u = np.cross(e, x.T)                                   # (n, 3)
        B[:n, 3 + a] = u[np.arange(n), comp]
    for k, ins in enumerate(inserts):
        c0 = np.asarray(ins.center, float)
        base = n + 6 * k
        for c in range(3):
            B[base + c, c] = 1.0
        for a in range(3):
            e = np.zeros(3)
            e[a] = 1.0
            B[base:base + 3, 3 + a] = np.cross(e, c0)
            B[base + 3 + a, 3 + a] = 1.0
    return B


def _amg_cg(A, b, B, rtol):
    import pyamg
    from scipy.sparse.linalg import cg
    ml = pyamg.smoothed_aggregation_solver(A, B=B, symmetry="symmetric", strength="symmetric", max_coarse=500)
    x, code = cg(A, b, rtol=rtol, maxiter=2000, M=ml.aspreconditioner(cycle="V"))
    if code != 0:
        raise RuntimeError(f"the solid model's conjugate gradients did not converge to {rtol:g} in 2000 iterations")
    return x
