"""The lateral model assembled: :class:`LateralSystem` and :func:`assemble_lateral`.

The model's coordinates, elements and parameters are :mod:`epicycle.lateral`; here they become a
:class:`~epicycle.equations.System` (the one interface every analysis takes): the mesh arrays
with the crack and pin errors, and the kernels' dense form (DG, DS, DC) that keeps the linear
supports out of the element loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import _kernels
from .equations import ElementResponse, MeshArrays, System, _offset
from .errors import ConfigError
from .lateral import LateralParameters, lateral_dof_names, lateral_elements

__all__ = ["LateralSystem", "assemble_lateral"]


@dataclass(frozen=True)
class LateralSystem(System):
    """The lateral model assembled (:func:`assemble_lateral`): the torsional :class:`System`'s
    interface over 3(N + 3) coordinates; its elements are the 2N meshes, then the supports
    (``element_names``), then the carrier-speed terms."""

    lateral: LateralParameters = None
    element_names: tuple = ()
    constant_force: np.ndarray = None
    alpha: tuple = (0.0, 0.0)
    stationary_rows: int = 0

    family = "lateral"

    @property
    def torque(self):
        T = np.zeros(self.n_dof)
        T[0], T[1] = self.operating.input_torque, -self.operating.load_torque
        return T + self.constant_force

    @property
    def inertial_forcing(self):
        return np.zeros(self.n_dof)        # the post shift acts through the bearing spring

    @property
    def compliant(self):
        return False                      # no extra post DOFs (the post is in the bearing stiffness)

    @property
    def dof_names(self):
        return lateral_dof_names(self.train.n_planets)

    @property
    def stationary_stiffness_matrix(self):
        """K of the non-rotating system (meshes and supports, no carrier-speed terms): symmetric."""
        r = slice(0, self.stationary_rows)
        return self.H[:, r] @ (self.arrays.kmean[r, None] * self.G[r])

    @cached_property
    def kernel_rows(self):
        """The meshes, and the supports that carry a crack shift or a pin offset (time forcing):
        the other supports are linear and constant, in the kernels' linear part."""
        a = self.arrays
        m = self.n_meshes
        forced = np.flatnonzero((a.crack[m:] != 0) | (_offset(a)[m:] != 0)) + m
        return np.concatenate([np.arange(m), forced])

    @cached_property
    def linear_rows(self):
        return np.setdiff1d(np.arange(self.G.shape[0]), self.kernel_rows)

    def dense_form(self):
        """(DG, DS, DC) of :mod:`epicycle._kernels`: the loop elements' rows of G, [M^-1 H, A] with
        A = -M^-1 [K_s, C_s] of the linear supports, and M^-1 times the constant and cos(omega t)
        forces: q'' = DC[0] + DC[1] cos - M^-1 H F + A y."""
        Minv = np.linalg.inv(self.M)
        r = self.linear_rows
        K = self.H[:, r] @ (self.arrays.kmean[r, None] * self.G[r])
        C = self.H[:, r] @ (self.arrays.damp[r, None] * self.G[r])
        rows = self.kernel_rows
        if rows.size > self.n_dof:
            raise ValueError("dense form: more loop elements than DOFs")
        DS = np.concatenate([Minv @ self.H[:, rows], -Minv @ K, -Minv @ C], axis=1)
        DC = np.stack([Minv @ self.torque, Minv @ self.inertial_forcing])
        DG = self.G[rows]
        return np.ascontiguousarray(DG), np.ascontiguousarray(DS), np.ascontiguousarray(DC)

    def planetary_form(self, PG, group):
        """None: the lateral model has no planetary form (its kernel is the dense form)."""
        return None

    def element_response(self, t, Y):
        """Deflection, elastic and damping force of every element (meshes by the compiled pass,
        the linear supports by their rows of G)."""
        t = np.ascontiguousarray(t, dtype=float)
        Y = np.ascontiguousarray(Y, dtype=float)
        p = self.params
        xk, fek, fdk, sk = _kernels.element_response(t, Y, p.gidx, p.P, p.PG, p.nharm, p.omega)
        n = self.n_dof
        m = self.G.shape[0]
        x, fe, fd = (np.empty((t.size, m)) for _ in range(3))
        contact = np.ones((t.size, m), dtype=np.int8)
        rows, lin = self.kernel_rows, self.linear_rows
        x[:, rows], fe[:, rows], fd[:, rows], contact[:, rows] = xk, fek, fdk, sk
        G = self.G[lin]
        x[:, lin] = Y[:, :n] @ G.T
        fe[:, lin] = x[:, lin] * self.arrays.kmean[lin]
        fd[:, lin] = (Y[:, n:] @ G.T) * self.arrays.damp[lin]
        return ElementResponse(x, fe, fd, contact)

    @property
    def omega_c(self) -> float:
        """The nominal carrier speed Omega_c = omega_m / z_r [rad/s] (f_m = z_r f_c, Eq. (3))."""
        return self.omega_m / self.train.teeth_ring

    def accelerations(self, t, F):
        """q'' [SI] at times ``t`` (T,) from the element forces ``F`` (T, m) (the equations of motion:
        M q'' = T + Q_c cos(omega_m t) - H F)."""
        p = self.params
        c = np.cos(self.omega_m * np.asarray(t))
        return (p.torque[None, :] + c[:, None] * p.fcos[None, :] - F @ self.H.T) @ np.linalg.inv(self.M).T

    @property
    def support_names(self):
        return self.element_names[self.n_meshes:self.stationary_rows]


def assemble_lateral(train, mesh, operating, crack, lat: LateralParameters, config=None, formulation="lagrange"):
    """The lateral model's :class:`System` (meshes as in the torsional model, supports, crack).

    Crack models: ``imposed-shift`` moves the cracked post's anchor of the tangential planet bearing
    by r_c Delta theta_f(t) (Eq. (14)-(16)); with rigid bearings this is the paper's Eq. (17).
    ``compliant-post``: each post's tangential stiffness from Table 4 (:meth:`CarrierCrack.post_stiffnesses`)
    in series with the tangential planet bearing (``post_compliance_radial``: also the radial one).
    """
    from .train import characteristic_frequencies
    if formulation != "lagrange":
        raise ConfigError(f"model.formulation = {formulation!r}: the lateral model is derived from energies "
                          "(accepted with model.type = 'lateral': 'lagrange')")
    crack.validate(train.n_planets)
    if mesh.n_planets != train.n_planets:
        raise ConfigError(f"mesh: built for {mesh.n_planets} planets, the train has {train.n_planets}")
    N = train.n_planets
    freqs = characteristic_frequencies(train, operating.sun_speed_rpm)
    omega_m, omega_c = 2 * math.pi * freqs.f_m, 2 * math.pi * freqs.f_c
    compliant = crack.model == "compliant-post"
    k_post = crack.post_stiffnesses(N, train.r_c) if compliant else None
    el = lateral_elements(train, lat, omega_c, k_post, k_post if (compliant and lat.post_compliance_radial) else None)
    m_el = el["G"].shape[0]
    ns = m_el - 2 * N
    ones = np.ones(N)
    zeros = np.zeros(ns)
    kmean_mesh = np.concatenate([mesh.k_sp * ones, mesh.k_rp * ones])
    kphase = np.concatenate([mesh.phase_sp, mesh.phase_rp, zeros])
    ephase = np.concatenate([mesh.error_phase_sp, mesh.error_phase_rp, zeros])
    crack_d = np.zeros(m_el)
    if crack.length_mm > 0 and not compliant:
        crack_d[el["tangential"][crack.post - 1]] = -train.r_c * crack.amplitude     # anchor moves forward
    offset = np.zeros(m_el)
    offset[el["tangential"]] = -np.asarray(mesh.pin_errors, dtype=float)
    arrays = MeshArrays(
        kmean=np.concatenate([kmean_mesh, el["k"]]),
        kvar=np.concatenate([2 * mesh.amplitude_ratio * kmean_mesh / math.pi, zeros]),
        kcos=np.cos(kphase), ksin=np.sin(kphase),
        blash=np.concatenate([mesh.per_planet("B_sp"), mesh.per_planet("B_rp"), zeros]),
        damp=np.concatenate([mesh.c_sp * ones, mesh.c_rp * ones, el["c"]]),
        eamp=np.concatenate([mesh.per_planet("E_sp"), mesh.per_planet("E_rp"), zeros]),
        ecos=np.cos(ephase), esin=np.sin(ephase), crack=crack_d, offset=offset if np.any(offset) else None)
    stationary = sum(1 for name in el["names"] if not name.startswith(("coriolis", "centripetal", "rotating")))
    return LateralSystem(train, mesh, operating, crack, "lagrange", el["M"], el["G"], el["H"], arrays, omega_m, config,
               lateral=lat, element_names=el["names"], constant_force=el["force"], alpha=el["alpha"],
               stationary_rows=stationary)
