"""The translational-rotational (lateral) model: 3(N + 3) DOFs in the carrier frame.

A planar lumped-parameter model after Lin & Parker (1999), with the nonlinear mesh of the torsional
model (time-varying stiffness, backlash, transmission error; Ambarisha & Parker 2007).  The
derivation, in the project's own notation, is ``docs/model.md`` section 12.

Coordinates (deviations from the nominal motion; the frame rotates with the nominal carrier,
angle Omega_c t, x-axis through planet 1's nominal centre):

    q = (theta_s, theta_c, theta_p1..theta_pN, theta_r,          rotations [rad]
         x_s, y_s, x_r, y_r, x_c, y_c,                           central-member translations [m]
         zeta_1, eta_1, ..., zeta_N, eta_N)                      planet radial / tangential [m]

The first 2 + N entries are the torsional model's (sun and carrier absolute, planets relative to
the carrier in the sense the sun drives them), so results read alike.  Planet n sits at the
carrier-frame angle psi_n = -2 pi (n - 1) / N (planets trail planet 1, as for the sensor).

Mesh deflections (positive = compression; alpha_s, alpha_r the operating pressure angles of the
sun and ring meshes, cos alpha_s = (r_bs + r_bp) / r_c, cos alpha_r = (r_br - r_bp) / r_c):

    x_sn = r_bs th_s + r_bp (th_c - th_pn) - x_s sin(psi_n - a_s) + y_s cos(psi_n - a_s)
           - zeta_n sin a_s - eta_n cos a_s
    x_rn = r_br th_r - r_bp (th_c - th_pn) - x_r sin(psi_n + a_r) + y_r cos(psi_n + a_r)
           + zeta_n sin a_r - eta_n cos a_r

Supports: planet bearings (radial zeta_n - (x_c cos psi_n + y_c sin psi_n), tangential eta_n -
(-x_c sin psi_n + y_c cos psi_n) - r_c th_c), isotropic translational bearings of sun, ring and
carrier, the ring's torsional support, optional torsional shafts of sun and carrier.  Every
element enters the one kernel (:mod:`epicycle.kernels`) as a row of G with H = G^T; the optional
carrier-speed terms (Coriolis 2 m Omega, centripetal m Omega^2, the rotating view of housing-fixed
dampers) enter as elements with H != G^T.

References
----------
Lin J, Parker RG. Analytical characterization of the unique properties of planetary gear free
vibration. J Vib Acoust 1999;121(3):316-321.
Ambarisha VK, Parker RG. Nonlinear dynamics of planetary gears using analytical and finite element
models. J Sound Vib 2007;302:577-595.
Fan et al. 2016, Eq. (8)-(17) (mesh and crack models).

The assembled model (crack, mesh arrays, the kernels' dense form) is
:mod:`epicycle.model.lateral_system`; this module is numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epicycle.errors import ConfigError, check_range

__all__ = ["LateralParameters", "lateral_dof_names", "lateral_elements", "pressure_angles", "planet_positions",
           "ring_acceleration"]

#: the central members, in the order of their translations in q
CENTRAL = ("sun", "ring", "carrier")


@dataclass(frozen=True)
class LateralParameters:
    """Everything the lateral model adds to the torsional one (SI units; [lateral] section).

    The defaults are the ``fan2016_lateral`` preset's values, all ASSUMED (the paper has no lateral
    model; the preset says where each comes from).

    Parameters
    ----------
    ring_mass : float
        m_r [kg] (the ring with the part of the housing that moves with it).
    ring_inertia : float or None
        I_r [kg m^2]; ``None``: m_r r_br^2.
    k_sun, k_ring, k_carrier : float
        Isotropic translational bearing stiffness of sun, ring and carrier [N/m].
    k_ring_torsion : float
        Torsional support of the ring [N m/rad] (the ring is held by it, not fixed).
    k_planet_radial, k_planet_tangential : float
        Planet bearing stiffness, radial and tangential [N/m].
    k_sun_shaft, k_carrier_shaft : float
        Torsional stiffness of the input and output shafts to ground [N m/rad] (0: free, the
        torques alone act).
    support_damping_ratio : float
        zeta of every support, c = 2 zeta sqrt(k m) with the supported member's mass (inertia).
    carrier_speed_terms : bool
        Include the Coriolis, centripetal and rotating-damper terms of the carrier frame.
    post_compliance_radial : bool
        Compliant-post crack model: the post's compliance also in series with the radial bearing.
    """

    ring_mass: float = 6.0
    ring_inertia: float | None = None
    k_sun: float = 1e8
    k_ring: float = 1e9
    k_carrier: float = 1e9
    k_ring_torsion: float = 3e7
    k_planet_radial: float = 1e8
    k_planet_tangential: float = 1e8
    k_sun_shaft: float = 0.0
    k_carrier_shaft: float = 0.0
    support_damping_ratio: float = 0.02
    carrier_speed_terms: bool = False
    post_compliance_radial: bool = False

    def __post_init__(self):
        check_range("lateral.ring_kg", self.ring_mass, 0, 1e6, lo_open=True, unit="kg")
        if self.ring_inertia is not None:
            check_range("lateral.ring_inertia_kgm2", self.ring_inertia, 0, 1e6, lo_open=True, unit="kg m^2")
        for key, v in (("sun_bearing_N_per_m", self.k_sun), ("ring_bearing_N_per_m", self.k_ring),
                       ("carrier_bearing_N_per_m", self.k_carrier),
                       ("ring_torsional_N_m_per_rad", self.k_ring_torsion),
                       ("planet_bearing_radial_N_per_m", self.k_planet_radial),
                       ("planet_bearing_tangential_N_per_m", self.k_planet_tangential)):
            check_range(f"lateral.{key}", v, 0, 1e14, lo_open=True, unit="N/m" if "rad" not in key else "N m/rad")
        for key, v in (("sun_shaft_N_m_per_rad", self.k_sun_shaft), ("carrier_shaft_N_m_per_rad", self.k_carrier_shaft)):
            check_range(f"lateral.{key}", v, 0, 1e14, unit="N m/rad")
        check_range("lateral.support_damping_ratio", self.support_damping_ratio, 0, 1)


def lateral_dof_names(n_planets: int) -> list[str]:
    """Names of the 3(N + 3) coordinates, in the order of q (module docstring)."""
    N = n_planets
    names = ["sun", "carrier"] + [f"planet{i + 1}" for i in range(N)] + ["ring"]
    names += [f"{m}_{a}" for m in CENTRAL for a in "xy"]
    return names + [f"planet{i + 1}_{a}" for i in range(N) for a in ("r", "t")]


def planet_positions(n_planets: int) -> np.ndarray:
    """psi_n [rad]: nominal carrier-frame angle of planet n (planet 1 at 0, the others trailing)."""
    return -2 * np.pi * np.arange(n_planets) / n_planets


def pressure_angles(train) -> tuple[float, float]:
    """Operating pressure angles (alpha_s, alpha_r) [rad] of the sun and ring meshes from the base
    radii and the carrier radius: cos alpha_s = (r_bs + r_bp)/r_c, cos alpha_r = (r_br - r_bp)/r_c.

    With these the rigid rotation of the whole train deflects no mesh (docs/model.md section 12);
    a train whose radii give no such angle is impossible and refused."""
    cs = (train.r_bs + train.r_bp) / train.r_c
    cr = (train.r_br - train.r_bp) / train.r_c
    for key, c in (("sun", cs), ("ring", cr)):
        if not 0.0 < c < 1.0:
            raise ConfigError(f"gears: the base radii and the carrier radius give cos(alpha) = {c:.4g} at the {key}-planet "
                              "mesh (accepted: between 0 and 1; check base_radius_*_mm and carrier_radius_mm)")
    return math.acos(cs), math.acos(cr)


def _index(N):
    """Index of every coordinate of q by name."""
    return {name: i for i, name in enumerate(lateral_dof_names(N))}


def lateral_elements(train, lat: LateralParameters, omega_c: float, post_stiffness=None, radial_post=None):
    """Mass matrix, element rows and support parameters of the lateral model.

    Parameters
    ----------
    train : GearTrain
    lat : LateralParameters
    omega_c : float
        Nominal carrier speed Omega_c [rad/s] (used only with ``lat.carrier_speed_terms``).
    post_stiffness : ndarray (N,), optional
        Tangential stiffness of each post [N/m] in series with the tangential planet bearing (the
        compliant-post crack model); None: rigid posts.
    radial_post : ndarray (N,), optional
        The same for the radial bearing (``post_compliance_radial``).

    Returns
    -------
    dict with ``M`` (n, n), ``G`` (m, n) and ``H`` (n, m) (meshes first: sun 1..N, ring 1..N), the
    supports' ``k`` and ``c`` (m - 2N,), ``names`` of all elements, ``force`` (n,) the constant
    centripetal load of the planets, ``tangential`` (N,) the rows of the tangential planet bearings.
    """
    N = train.n_planets
    ix = _index(N)
    n = len(ix)
    a_s, a_r = pressure_angles(train)
    psi = planet_positions(N)
    rbs, rbp, rbr, rc = train.r_bs, train.r_bp, train.r_br, train.r_c
    m_p, m_s, m_c, m_r = train.mass_planet, train.mass_sun, train.mass_carrier, lat.ring_mass
    I_r = lat.ring_inertia if lat.ring_inertia is not None else m_r * rbr ** 2
    M = np.zeros((n, n))
    M[0, 0] = train.I_s
    M[1, 1] = train.I_c + N * train.I_p                   # planet orbit mass enters through eta_n
    for i in range(N):
        M[2 + i, 2 + i] = train.I_p
        M[1, 2 + i] = M[2 + i, 1] = -train.I_p            # absolute planet rate th_c' - th_p'
        M[ix[f"planet{i + 1}_r"], ix[f"planet{i + 1}_r"]] = M[ix[f"planet{i + 1}_t"], ix[f"planet{i + 1}_t"]] = m_p
    M[ix["ring"], ix["ring"]] = I_r
    mass_of = {"sun": m_s, "ring": m_r, "carrier": m_c}
    for m in CENTRAL:
        for a in "xy":
            M[ix[f"{m}_{a}"], ix[f"{m}_{a}"]] = mass_of[m]

    rows, H_rows, k, c, names = [], [], [], [], []

    def add(g, name, kk=0.0, cc=0.0, h=None):
        rows.append(g)
        H_rows.append(g if h is None else h)
        k.append(kk)
        c.append(cc)
        names.append(name)

    def row(**entries):
        g = np.zeros(n)
        for key, v in entries.items():
            g[ix[key]] += v
        return g

    for i in range(N):                                     # sun meshes
        g = np.zeros(n)
        g[0], g[1], g[2 + i] = rbs, rbp, -rbp
        g[ix["sun_x"]], g[ix["sun_y"]] = -math.sin(psi[i] - a_s), math.cos(psi[i] - a_s)
        g[ix[f"planet{i + 1}_r"]], g[ix[f"planet{i + 1}_t"]] = -math.sin(a_s), -math.cos(a_s)
        add(g, f"sun-planet{i + 1}")
    for i in range(N):                                     # ring meshes
        g = np.zeros(n)
        g[ix["ring"]], g[1], g[2 + i] = rbr, -rbp, rbp
        g[ix["ring_x"]], g[ix["ring_y"]] = -math.sin(psi[i] + a_r), math.cos(psi[i] + a_r)
        g[ix[f"planet{i + 1}_r"]], g[ix[f"planet{i + 1}_t"]] = math.sin(a_r), -math.cos(a_r)
        add(g, f"ring-planet{i + 1}")
    zeta = lat.support_damping_ratio

    def series(kb, kp):
        return kb if kp is None else kb * kp / (kb + kp)
    tangential = []
    for i in range(N):                                     # planet bearings (on the carrier)
        cp, sp = math.cos(psi[i]), math.sin(psi[i])
        kr = series(lat.k_planet_radial, None if radial_post is None else radial_post[i])
        kt = series(lat.k_planet_tangential, None if post_stiffness is None else post_stiffness[i])
        g = np.zeros(n)
        g[ix[f"planet{i + 1}_r"]], g[ix["carrier_x"]], g[ix["carrier_y"]] = 1.0, -cp, -sp
        add(g, f"planet{i + 1}-bearing-radial", kr, 2 * zeta * math.sqrt(kr * m_p))
        g = np.zeros(n)
        g[ix[f"planet{i + 1}_t"]], g[ix["carrier_x"]], g[ix["carrier_y"]], g[1] = 1.0, sp, -cp, -rc
        tangential.append(len(rows))
        add(g, f"planet{i + 1}-bearing-tangential", kt, 2 * zeta * math.sqrt(kt * m_p))
    kb = {"sun": lat.k_sun, "ring": lat.k_ring, "carrier": lat.k_carrier}
    for m in CENTRAL:                                       # central bearings (in the housing)
        for a in "xy":
            add(row(**{f"{m}_{a}": 1.0}), f"{m}-bearing-{a}", kb[m], 2 * zeta * math.sqrt(kb[m] * mass_of[m]))
    add(row(ring=1.0), "ring-torsional-support", lat.k_ring_torsion, 2 * zeta * math.sqrt(lat.k_ring_torsion * I_r))
    if lat.k_sun_shaft > 0:
        add(row(sun=1.0), "sun-shaft", lat.k_sun_shaft, 2 * zeta * math.sqrt(lat.k_sun_shaft * train.I_s))
    if lat.k_carrier_shaft > 0:
        add(row(carrier=1.0), "carrier-shaft", lat.k_carrier_shaft,
            2 * zeta * math.sqrt(lat.k_carrier_shaft * M[1, 1]))
    force = np.zeros(n)
    if lat.carrier_speed_terms and omega_c != 0.0:
        W = omega_c
        pairs = [(f"{m}_x", f"{m}_y", mass_of[m], 2 * zeta * math.sqrt(kb[m] * mass_of[m]), True) for m in CENTRAL]
        pairs += [(f"planet{i + 1}_r", f"planet{i + 1}_t", m_p, 0.0, False) for i in range(N)]
        for xa, ya, mass, cb, housing in pairs:
            # m x'' = F + 2 m W y' + m W^2 x ;  m y'' = F - 2 m W x' + m W^2 y   (rotating frame)
            add(row(**{ya: 1.0}), f"coriolis-{xa}", 0.0, -2 * mass * W, h=row(**{xa: 1.0}))
            add(row(**{xa: 1.0}), f"coriolis-{ya}", 0.0, 2 * mass * W, h=row(**{ya: 1.0}))
            add(row(**{xa: 1.0}), f"centripetal-{xa}", -mass * W ** 2)
            add(row(**{ya: 1.0}), f"centripetal-{ya}", -mass * W ** 2)
            if housing and cb > 0:      # a damper fixed in the housing seen from the carrier frame
                add(row(**{ya: 1.0}), f"rotating-damper-{xa}", -cb * W, h=row(**{xa: 1.0}))
                add(row(**{xa: 1.0}), f"rotating-damper-{ya}", cb * W, h=row(**{ya: 1.0}))
        for i in range(N):
            force[ix[f"planet{i + 1}_r"]] = m_p * W ** 2 * rc        # steady centrifugal load on the bearings
    G = np.array(rows)
    H = np.array(H_rows).T.copy()
    return {"M": M, "G": G, "H": H, "k": np.array(k[2 * N:]), "c": np.array(c[2 * N:]), "names": tuple(names),
            "force": force, "tangential": np.array(tangential), "alpha": (a_s, a_r)}


def ring_acceleration_carrier_axes(qdd, qdot, q, n_planets, omega_c):
    """The ring centre's inertial acceleration in carrier-frame components [m/s^2], (a_x, a_y):
    r'' + 2 Omega_c J r' - Omega_c^2 r of the carrier-frame coordinates r = (x_r, y_r), J the
    rotation by +90 deg (exact kinematics, whether or not the carrier-speed terms are in the dynamics)."""
    ix = _index(n_planets)
    i, j = ix["ring_x"], ix["ring_y"]
    W = omega_c
    ax = qdd[:, i] - 2 * W * qdot[:, j] - W ** 2 * q[:, i]
    ay = qdd[:, j] + 2 * W * qdot[:, i] - W ** 2 * q[:, j]
    return ax, ay


def ring_acceleration(t, qdd, qdot, q, n_planets, omega_c):
    """Acceleration of the ring centre in the fixed frame [m/s^2], shape (T, 2): the components of
    :func:`ring_acceleration_carrier_axes` rotated by the carrier angle Omega_c t."""
    ax, ay = ring_acceleration_carrier_axes(qdd, qdot, q, n_planets, omega_c)
    ct, st = np.cos(omega_c * t), np.sin(omega_c * t)
    return np.stack([ct * ax - st * ay, st * ax + ct * ay], axis=1)
