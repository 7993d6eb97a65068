"""Linear plane-stress elasticity on a cracked mesh (P2 triangles), with rigid inserts.

A rigid insert is a boundary loop whose nodes move as one rigid body, u = u_0 + theta e_z x (x - x_0):
three master coordinates (u_0x, u_0y, theta) that may be loaded, held by springs or fixed.  The
posts of a carrier plate and its hub are rigid inserts.

References
----------
Gustafsson T, McBain GD. scikit-fem: a Python package for finite element assembly.
J Open Source Softw 2020;5(52):2369.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from epicycle.carrier.contact import ContactState, crack_face_pairs, solve_with_contact

__all__ = ["RigidInsert", "EdgeTraction", "PlaneStressSolution", "solve_plane_stress", "plane_stress_lame"]


def plane_stress_lame(E, nu):
    """Lame constants (lambda*, mu) of plane stress [Pa]: lambda* = E nu / (1 - nu^2), mu = E / (2 (1 + nu))."""
    return E * nu / (1.0 - nu * nu), E / (2.0 * (1.0 + nu))


@dataclass(frozen=True)
class RigidInsert:
    """A boundary loop (``marker``) moving rigidly about ``center`` [m].

    ``load``: (F_x [N], F_y [N], M_z [N m]) on the insert; ``spring``: (k_x, k_y [N/m], k_theta
    [N m/rad]) to ground; ``fixed``: which of (u_x, u_y, theta) are held at zero.
    """

    marker: int
    center: tuple
    load: tuple = (0.0, 0.0, 0.0)
    spring: tuple = (0.0, 0.0, 0.0)
    fixed: tuple = (False, False, False)


@dataclass(frozen=True)
class EdgeTraction:
    """A uniform traction (t_x, t_y) [Pa] on the boundary edges with ``marker``."""

    marker: int
    traction: tuple


@dataclass
class PlaneStressSolution:
    """Displacements of a plane-stress solve: ``u`` (all P2 DOFs, [m]), ``insert_motion`` (k, 3),
    ``contact`` the crack faces' state (None without contact)."""

    mesh: object
    basis: object
    u: np.ndarray
    insert_motion: np.ndarray
    E_elem: np.ndarray
    nu: float
    thickness: float
    contact: ContactState | None = None

    def nodal_displacement(self) -> np.ndarray:
        """(n_nodes, 2) displacement at the mesh vertices [m]."""
        return self.u[self.basis.nodal_dofs].T

    def stress_at_quadrature(self):
        """(sxx, syy, sxy) at every quadrature point [Pa], shape (3, n_elem, n_qp)."""
        g = self.basis.interpolate(self.u).grad
        exx, eyy, exy = g[0, 0], g[1, 1], 0.5 * (g[0, 1] + g[1, 0])
        lam, mu = plane_stress_lame(self.E_elem[:, None], self.nu)
        tr = exx + eyy
        return np.stack([lam * tr + 2 * mu * exx, lam * tr + 2 * mu * eyy, 2 * mu * exy])

    def element_stress(self):
        """(n_elem, 3) element-mean (sxx, syy, sxy) [Pa] and (n_elem,) von Mises stress [Pa]."""
        s = self.stress_at_quadrature()
        w = self.basis.dx
        mean = (s * w[None]).sum(axis=2) / w.sum(axis=1)[None]
        sxx, syy, sxy = mean
        vm = np.sqrt(sxx ** 2 - sxx * syy + syy ** 2 + 3 * sxy ** 2)
        return mean.T, vm


def solve_plane_stress(mesh, E, nu, thickness, inserts=(), tractions=(), point_fixes=(), region_E=None,
                       region_loads=(), contact=False):
    """Solve K u = f for a plane-stress plate.

    Parameters
    ----------
    mesh : CrackedMesh
    E : float
        Young's modulus [Pa] (of region 0).
    nu : float
        Poisson's ratio.
    thickness : float
        Plate thickness [m].
    inserts : sequence of RigidInsert
    tractions : sequence of EdgeTraction
    point_fixes : sequence of (node, component)
        Single DOFs held at zero (to remove rigid-body motion).
    region_E : dict, optional
        Young's modulus of other regions {attribute: E}.
    region_loads : sequence of (attribute, (F_x, F_y))
        A total force [N] spread uniformly over a region's area (an elastic insert's load).
    contact : bool
        Frictionless contact between the crack faces (:mod:`epicycle.carrier.contact`): the faces
        may close but not overlap.  False: a linear solve in which the faces may pass through
        each other.

    Returns
    -------
    PlaneStressSolution
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve
    from skfem import Basis, BilinearForm, ElementTriP2, ElementVector, FacetBasis, LinearForm, asm

    m = mesh.skfem()
    element = ElementVector(ElementTriP2())
    basis = Basis(m, element, intorder=4)
    E_elem = np.full(m.nelements, float(E))
    for attr, Ei in (region_E or {}).items():
        E_elem[mesh.region == attr] = Ei

    @BilinearForm
    def stiffness(u, v, w):
        lam, mu = w.lam, w.mu
        eu = 0.5 * (u.grad + u.grad.transpose((1, 0, 2, 3)))
        ev = 0.5 * (v.grad + v.grad.transpose((1, 0, 2, 3)))
        tr_u = eu[0, 0] + eu[1, 1]
        tr_v = ev[0, 0] + ev[1, 1]
        return lam * tr_u * tr_v + 2 * mu * (eu * ev).sum(axis=(0, 1))

    lam, mu = plane_stress_lame(E_elem, nu)
    nq = basis.dx.shape[1]
    K = thickness * asm(stiffness, basis, lam=np.repeat(lam[:, None], nq, 1), mu=np.repeat(mu[:, None], nq, 1))
    f = np.zeros(basis.N)
    facet_of = _facet_lookup(m)
    for tr in tractions:
        facets = np.array([facet_of[tuple(sorted(e))] for e in mesh.edges_with_marker(tr.marker)])
        fb = FacetBasis(m, element, facets=facets, intorder=4)
        tx, ty = tr.traction

        @LinearForm
        def load(v, w):
            return tx * v[0] + ty * v[1]

        f += thickness * asm(load, fb)
    for attr, (Fx, Fy) in region_loads:
        elems = np.flatnonzero(mesh.region == attr)
        rb = Basis(m, element, elements=elems, intorder=4)
        area = float(rb.dx.sum())

        @LinearForm
        def body(v, w):
            return (Fx * v[0] + Fy * v[1]) / area

        f += asm(body, rb)

    # u = P z: free DOFs keep their value, the DOFs of a rigid insert follow its three masters
    n = basis.N
    slave = np.zeros(n, dtype=bool)
    rows, cols, vals = [], [], []
    n_master = 3 * len(inserts)
    master0 = n                          # master columns after the DOFs
    for k, ins in enumerate(inserts):
        facets = np.array([facet_of[tuple(sorted(e))] for e in mesh.edges_with_marker(ins.marker)])
        dofs = basis.get_dofs(facets=facets)
        cx, cy = ins.center
        for comp, name in ((0, "u^1"), (1, "u^2")):
            d = dofs.all(name)
            x, y = basis.doflocs[0, d], basis.doflocs[1, d]
            slave[d] = True
            rows += [d, d]
            cols += [np.full(len(d), master0 + 3 * k + comp), np.full(len(d), master0 + 3 * k + 2)]
            vals += [np.ones(len(d)), (-(y - cy)) if comp == 0 else (x - cx)]
    free = np.flatnonzero(~slave)
    rows.append(free)
    cols.append(free)
    vals.append(np.ones(len(free)))
    P = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n + n_master))
    Kz, fz, keep = reduced_system(K, f, P, slave, inserts, 3)
    for node, comp in point_fixes:
        keep[basis.nodal_dofs[comp, node]] = False
    idx = np.flatnonzero(keep)
    z = np.zeros(n + n_master)
    state = None
    pairs = crack_face_pairs(mesh, basis) if contact else None
    if pairs is not None and len(pairs):
        C = (pairs.matrix(n) @ P).tocsr()[:, idx]
        z[idx], mu, closed, iterations = solve_with_contact(Kz[idx][:, idx].tocsr(), fz[idx], C)
        state = ContactState(pairs, C @ z[idx], mu, closed, iterations)
    else:
        z[idx] = spsolve(Kz[idx][:, idx].tocsc(), fz[idx])
    u = P @ z
    motion = z[master0:].reshape(-1, 3) if inserts else np.zeros((0, 3))
    return PlaneStressSolution(mesh, basis, u, motion, E_elem, float(nu), float(thickness), state)


def reduced_system(K, f, P, slave, inserts, width):
    """The system in the coordinates z of u = P z: (K_z, f_z, kept coordinates).

    K_z = P^T K P plus each insert's springs on its ``width`` master coordinates (which follow the
    DOFs), f_z = P^T f plus the inserts' loads; the slave DOFs' own (empty) coordinates and the
    fixed masters are not kept.
    """
    import scipy.sparse as sp
    n = len(slave)
    Kz = (P.T @ K @ P).tocsr()
    fz = P.T @ f
    springs = np.zeros(len(fz))
    keep = np.concatenate([~slave, np.ones(len(fz) - n, dtype=bool)])
    for k, ins in enumerate(inserts):
        for c in range(width):
            j = n + width * k + c
            fz[j] += ins.load[c]
            springs[j] = ins.spring[c]
            keep[j] = not ins.fixed[c]
    return Kz + sp.diags(springs), fz, keep


def _facet_lookup(m):
    return {tuple(sorted(map(int, f))): i for i, f in enumerate(m.facets.T)}
