"""Crack-tip stress intensity factors by the interaction integral, and handbook references.

The interaction (M-) integral superposes the finite-element field and Williams' near-tip field of a
unit K_I or K_II, and integrates over a ring of elements around the tip with a weight q (1 at the tip,
0 at ``radius``; its nodal values are interpolated linearly on each triangle, so q and its gradient
are polynomials inside every element and the result does not depend on where the domain's edge
cuts an element):

    I = integral_A [ sigma_ij du^aux_i/dx_1 + sigma^aux_ij du_i/dx_1 - sigma^aux_ik eps_ik delta_1j ] dq/dx_j dA

in the tip's frame (x_1 along the crack, ahead of the tip); K = E' I / 2 with E' = E in plane stress.

References
----------
Yau JF, Wang SS, Corten HT. A mixed-mode crack analysis of isotropic solids using conservation
laws of elasticity. J Appl Mech 1980;47:335-341.
Tada H, Paris PC, Irwin GR. The Stress Analysis of Cracks Handbook, 3rd ed. ASME 2000, p. 2.1.
Erdogan F, Sih GC. On the crack extension in plates under plane loading and transverse shear.
J Basic Eng 1963;85:519-527 (maximum tangential stress).
Tanaka K. Fatigue crack propagation from a crack inclined to the cyclic tensile axis. Eng Fract
Mech 1974;6:493-507.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["mts_angle", "equivalent_k", "MIXED_MODE", "williams_field", "stress_intensity", "tip_stress_intensities", "tada_center_crack"]


#: mixed-mode criteria of :func:`equivalent_k`
MIXED_MODE = ("mts", "tanaka")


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
        from epicycle.errors import ConfigError
        raise ConfigError(f"growth.mixed_mode = {criterion!r}: not known (accepted: {', '.join(MIXED_MODE)})")
    th = mts_angle(k1, k2)
    c = np.cos(th / 2)
    return c * (k1 * c * c - 1.5 * k2 * np.sin(th))


def tada_center_crack(sigma, a, b):
    """K_I [Pa m^0.5] of a centre crack 2a in a strip of width 2b under remote tension sigma.

    K_I = sigma sqrt(pi a) (1 - 0.025 l^2 + 0.06 l^4) sqrt(sec(pi l / 2)), l = a / b; accurate to
    0.1 % for any l (Tada, Paris & Irwin, p. 2.1, Feddersen's secant with Tada's correction).
    """
    lam = a / b
    return sigma * math.sqrt(math.pi * a) * (1 - 0.025 * lam ** 2 + 0.06 * lam ** 4) / math.sqrt(math.cos(math.pi * lam / 2))


def williams_field(r, theta, mode, E, nu):
    """Williams' near-tip field of a unit K (plane stress) in the tip frame.

    Returns ``(sigma, du_dx1)``: sigma (3, ...) = (s11, s22, s12) [Pa per Pa m^0.5] and the
    derivative of the displacement along the crack (2, ...) = (du1/dx1, du2/dx1).
    """
    mu = E / (2 * (1 + nu))
    kappa = (3 - nu) / (1 + nu)
    c, s = np.cos(theta / 2), np.sin(theta / 2)
    c3, s3 = np.cos(3 * theta / 2), np.sin(3 * theta / 2)
    ct, st = np.cos(theta), np.sin(theta)
    f = 1.0 / np.sqrt(2 * math.pi * r)
    if mode == 1:
        sig = f * np.stack([c * (1 - s * s3), c * (1 + s * s3), c * s * c3])
        g = np.stack([c * (kappa - ct), s * (kappa - ct)])
        dg = np.stack([-0.5 * s * (kappa - ct) + c * st, 0.5 * c * (kappa - ct) + s * st])
    else:
        sig = f * np.stack([-s * (2 + c * c3), s * c * c3, c * (1 - s * s3)])
        g = np.stack([s * (kappa + 2 + ct), -c * (kappa - 2 + ct)])
        dg = np.stack([0.5 * c * (kappa + 2 + ct) - s * st, 0.5 * s * (kappa - 2 + ct) + c * st])
    # u = sqrt(r / 2 pi) g(theta) / (2 mu): du/dx1 = cos(theta) du/dr - sin(theta)/r du/dtheta
    du = f / (2 * mu) * (0.5 * ct * g - st * dg)
    return sig, du


def stress_intensity(solution, tip, direction, radius):
    """(K_I, K_II) [Pa m^0.5] at a crack tip by the interaction integral.

    Parameters
    ----------
    solution : PlaneStressSolution
    tip : (2,) array
        Tip position [m].
    direction : (2,) array
        Unit vector along the crack, pointing ahead of the tip.
    radius : float
        Radius of the integration domain [m]; it must hold only straight crack faces and no
        other boundary.
    """
    basis = solution.basis
    mesh = basis.mesh
    x = np.asarray(basis.global_coordinates())                  # (2, ne, nq)
    e1 = np.asarray(direction, float) / np.hypot(*direction)
    e2 = np.array([-e1[1], e1[0]])
    Q = np.stack([e1, e2])                                       # rows: local axes
    # the weight q: nodal values 1 - r/radius (0 beyond) interpolated linearly on each triangle, so
    # that q and its (element-wise constant) gradient are polynomials inside every element
    pv = np.asarray(mesh.p, float)                               # (2, n_vertices)
    tv = np.asarray(mesh.t)                                      # (3, ne)
    q_node = np.clip(1.0 - np.hypot(pv[0] - tip[0], pv[1] - tip[1]) / radius, 0.0, None)
    qe = q_node[tv]                                              # (3, ne)
    near = (qe.max(axis=0) > 0) & (qe.min(axis=0) < 1)           # where q varies
    near &= np.ptp(qe, axis=0) > 0
    xa, xb, xc = pv[:, tv[0]], pv[:, tv[1]], pv[:, tv[2]]
    det = (xb[0] - xa[0]) * (xc[1] - xa[1]) - (xc[0] - xa[0]) * (xb[1] - xa[1])
    # gradient of the linear interpolant on each triangle
    gx = ((qe[1] - qe[0]) * (xc[1] - xa[1]) - (qe[2] - qe[0]) * (xb[1] - xa[1])) / det
    gy = ((qe[2] - qe[0]) * (xb[0] - xa[0]) - (qe[1] - qe[0]) * (xc[0] - xa[0])) / det
    dx = x - np.asarray(tip, float)[:, None, None]
    x1 = e1[0] * dx[0] + e1[1] * dx[1]
    x2 = e2[0] * dx[0] + e2[1] * dx[1]
    r = np.hypot(x1, x2)[near]
    theta = np.arctan2(x2, x1)[near]
    w = basis.dx[near]
    nq = w.shape[1]
    dq1 = np.repeat((e1[0] * gx + e1[1] * gy)[near][:, None], nq, 1)
    dq2 = np.repeat((e2[0] * gx + e2[1] * gy)[near][:, None], nq, 1)
    g = basis.interpolate(solution.u).grad[:, :, near]          # global du_i/dx_j
    gl = np.einsum("ai,ijeq,bj->abeq", Q, g, Q)                  # local
    s = solution.stress_at_quadrature()[:, near]
    S = np.array([[s[0], s[2]], [s[2], s[1]]])
    Sl = np.einsum("ai,ijeq,bj->abeq", Q, S, Q)
    s11, s22, s12 = Sl[0, 0], Sl[1, 1], Sl[0, 1]
    e11, e22, e12 = gl[0, 0], gl[1, 1], 0.5 * (gl[0, 1] + gl[1, 0])
    E = solution.E_elem[near][:, None]
    out = []
    for mode in (1, 2):
        sa, dua = williams_field(r, theta, mode, E, solution.nu)
        a11, a22, a12 = sa
        w_int = a11 * e11 + a22 * e22 + 2 * a12 * e12
        # sigma_ij du^aux_i/dx1 q_,j + sigma^aux_ij du_i/dx1 q_,j - W_int q_,1
        t1 = (s11 * dua[0] + s12 * dua[1]) * dq1 + (s12 * dua[0] + s22 * dua[1]) * dq2
        t2 = (a11 * gl[0, 0] + a12 * gl[1, 0]) * dq1 + (a12 * gl[0, 0] + a22 * gl[1, 0]) * dq2
        integral = float(np.sum((t1 + t2 - w_int * dq1) * w)) - _face_term(solution.contact, tip, Q, radius, mode,
                                                                         float(np.median(E)), solution.nu,
                                                                         solution.thickness)
        out.append(0.5 * float(np.median(E)) * integral)
    return tuple(out)


def _face_term(contact, tip, Q, radius, mode, E, nu, thickness, n_gauss=64):
    """The crack faces' tractions' share of the interaction integral (per unit thickness).

    On traction-free faces the domain integral is the whole interaction integral.  Where the faces
    press together with a pressure p(r) (r behind the tip), the integral loses
    integral_0^radius p(r) q(r) [n . du^aux/dx_1]_(face 1) - [n . du^aux/dx_1]_(face 2) dr,
    the auxiliary field taken on each face (theta = +-pi).  p is each pair's force over its carried
    face length and thickness, interpolated linearly between the pairs (constant to the tip, which
    carries no pair); du^aux ~ r^-1/2, so the integral is taken in s = sqrt(r) by Gauss-Legendre.
    """
    if contact is None or not np.any(contact.closed):
        return 0.0
    pairs = contact.pairs
    d = pairs.position - np.asarray(tip, float)
    x1, x2 = d @ Q[0], d @ Q[1]
    r = np.hypot(x1, x2)
    behind = (r < radius) & (x1 < 0) & (r > 0) & (np.abs(x2) < 1e-6 * radius + 1e-3 * r)
    if not np.any(contact.closed[behind]):
        return 0.0
    k = np.flatnonzero(behind)
    order = np.argsort(r[k])
    k = k[order]
    rk = r[k]
    p = contact.force[k] / (thickness * pairs.length[k])
    n = np.mean(pairs.normal[k], axis=0) @ Q.T                   # the faces' normal in the tip frame
    n /= np.hypot(*n)
    theta1 = math.pi if n[1] > 0 else -math.pi                   # face 1's material above the crack: +pi
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    sg = 0.5 * math.sqrt(radius) * (xg + 1.0)
    rg = sg * sg
    _, du1 = williams_field(rg, np.full_like(rg, theta1), mode, E, nu)
    _, du2 = williams_field(rg, np.full_like(rg, -theta1), mode, E, nu)
    jump = n[0] * (du1[0] - du2[0]) + n[1] * (du1[1] - du2[1])
    f = np.interp(rg, rk, p) * (1.0 - rg / radius) * jump * 2.0 * sg
    return float(0.5 * math.sqrt(radius) * np.sum(wg * f))


def tip_stress_intensities(solution, mesh, crack_points, tip_size):
    """(K_I, K_II) at every free tip of ``mesh``, and the domain radius used for each.

    The radius is 6 tip elements, cut to 0.9 x the distance to the nearest other boundary node and
    0.9 x the length of the crack segment that ends at the tip (the domain must hold straight faces
    only).
    """
    from epicycle.carrier.meshing import CRACK_MARKER
    if not mesh.tips:
        return np.zeros((0, 2)), np.zeros(0)
    other = np.unique(mesh.boundary_edges[mesh.boundary_markers < CRACK_MARKER])
    pts = np.asarray(crack_points, float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    sif, radii = [], []
    for tip, direction in mesh.tips:
        clear = float(np.min(np.hypot(*(mesh.p[other] - tip).T))) if len(other) else np.inf
        # the segment that ends at this tip: the disc must hold its straight faces only
        own = float(seg[0]) if np.hypot(*(pts[0] - tip)) <= np.hypot(*(pts[-1] - tip)) else float(seg[-1])
        radius = min(6 * tip_size, 0.9 * clear, 0.9 * own)
        sif.append(stress_intensity(solution, tip, direction, radius))
        radii.append(radius)
    return np.asarray(sif), np.asarray(radii)
