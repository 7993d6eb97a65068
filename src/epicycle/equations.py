"""Equations of motion: gear train + mesh + operating point + crack -> the kernels' flat arrays.

Generalised coordinates (deviations from the nominal rigid rotation, model-notes and
``docs/model.md``): q = (theta_s, theta_c, theta_p1, ..., theta_pN), sun and carrier absolute,
planets relative to the carrier, measured in the sense the sun drives them.  Every formulation is
written as

    x = G q + d(t) - e(t)                      (mesh deflections, 2N of them: sun meshes first)
    F = k(t) f(x, B) + c xdot                  (Eq. (9), (12), (13))
    M qdd = T - H F                            (T: T_D on the sun, -T_L on the carrier)

``formulation="lagrange"`` (default) derives G, M and H = G^T from one kinetic and one potential
energy; ``formulation="paper"`` takes G, H and M from Eq. (7), (17), (18) and (6) as printed.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from . import _kernels
from . import mesh as mesh_models
from .crack import CarrierCrack, breathing_shift, breathing_shift_rate
from .errors import ConfigError, EpicycleWarning
from .mesh import MeshParameters
from .operating import OperatingPoint
from .train import GearTrain, characteristic_frequencies

__all__ = ["FORMULATIONS", "KernelParams", "ElementResponse", "System", "as_system", "rhs_python", "mesh_response", "static_equilibrium",
           "warnings_for", "equation_matrices", "crack_mesh_displacement", "jacobian_python"]

FORMULATIONS = ("lagrange", "paper")


class KernelParams(NamedTuple):
    """The arrays :mod:`epicycle._kernels` takes, in its argument order (see its docstring)."""

    gidx: np.ndarray
    P: np.ndarray
    PG: np.ndarray
    Minv: np.ndarray
    torque: np.ndarray
    fcos: np.ndarray
    nharm: int
    omega: float
    DG: np.ndarray | None
    DS: np.ndarray | None
    DC: np.ndarray | None
    PS: np.ndarray | None

    def generic(self) -> "KernelParams":
        """The same arrays with the planetary form dropped: the kernels then run the generic
        (reference) right-hand side."""
        return self._replace(PS=None)


class ElementResponse(NamedTuple):
    """Every element's response along sampled states, each (T, m): deflection ``x`` [m], forces
    ``f_elastic`` = k f(x, B) and ``f_damping`` = c xdot [N], ``contact`` (int8, the branch of
    Eq. (12): 1 drive flank, 0 apart, -1 back flank; the linear supports of the lateral model: 1)."""

    x: np.ndarray
    f_elastic: np.ndarray
    f_damping: np.ndarray
    contact: np.ndarray


class MeshArrays(NamedTuple):
    """Per-mesh parameters (2N meshes: sun-planet 1..N, then ring-planet 1..N), SI units."""

    kmean: np.ndarray
    kvar: np.ndarray
    kcos: np.ndarray
    ksin: np.ndarray
    blash: np.ndarray
    damp: np.ndarray
    eamp: np.ndarray
    ecos: np.ndarray
    esin: np.ndarray
    crack: np.ndarray
    offset: np.ndarray | None = None     # static displacement [m] of pin position errors (None: none)


@dataclass(frozen=True)
class System:
    """A fully assembled model: matrices, per-mesh parameters, and what they were built from."""

    train: GearTrain
    mesh: MeshParameters
    operating: OperatingPoint
    crack: CarrierCrack
    formulation: str
    M: np.ndarray
    G: np.ndarray
    H: np.ndarray
    arrays: MeshArrays
    omega_m: float
    config: object = None

    family = "torsional"

    @classmethod
    def from_config(cls, config, warn: bool = True) -> "System":
        """The model of a :class:`~epicycle.config.Config`: the one way the package builds a model.

        With ``warn`` (default) the model's warnings (:func:`warnings_for`) are raised once, here, as
        :class:`~epicycle.errors.EpicycleWarning`; analyses that build many models (the case runner)
        pass ``warn=False`` and keep the warnings in their results.
        """
        if getattr(config, "model_type", "torsional") == "lateral":
            from .lateral_system import assemble_lateral
            system = assemble_lateral(config.train, config.mesh, config.operating, config.crack, config.lateral,
                                      config, config.formulation)
            if warn:
                level = _caller_stacklevel()
                for w in system.warnings:
                    warnings.warn(w, EpicycleWarning, stacklevel=level)
            return system
        return cls.assemble(config.train, config.mesh, config.operating, config.crack, config.formulation,
                            warn=warn, config=config)

    @classmethod
    def assemble(cls, train: GearTrain, mesh: MeshParameters, operating: OperatingPoint,
                 crack: CarrierCrack | None = None, formulation: str = "lagrange", warn: bool = True,
                 config=None) -> "System":
        """Assemble the model from its parts (for parts that no configuration describes, e.g. a
        train with edited radii); :meth:`from_config` is the usual entry.

        Warns (:class:`~epicycle.errors.EpicycleWarning`) when the crack's imposed mesh displacement
        exceeds the backlash more than tenfold, when the torques are unbalanced and when explicit radii
        disagree with the teeth.
        """
        system = _assemble(cls, train, mesh, operating, crack, formulation, config)
        if warn:
            level = _caller_stacklevel()
            for w in system.warnings:
                warnings.warn(w, EpicycleWarning, stacklevel=level)
        return system

    @cached_property
    def warnings(self) -> tuple:
        """Plain-text warnings about this model (:func:`warnings_for`)."""
        return tuple(warnings_for(self))

    def element_response(self, t, Y) -> "ElementResponse":
        """Deflection x [m], elastic force and damping force [N] and contact branch (int8) of every
        element at the states ``Y`` (T, 2n) at times ``t`` (T,), by one compiled pass (twin:
        :func:`mesh_response`)."""
        p = self.params
        return ElementResponse(*_kernels.element_response(np.ascontiguousarray(t, dtype=float),
                                                          np.ascontiguousarray(Y, dtype=float),
                                                          p.gidx, p.P, p.PG, p.nharm, p.omega))

    @cached_property
    def params(self) -> KernelParams:
        """The packed arrays for :mod:`epicycle._kernels`."""
        a = self.arrays
        rows = self.kernel_rows
        G, H = self.G[rows], self.H[:, rows]
        width = int(max(np.count_nonzero((G != 0) | (H.T != 0), axis=1).max(), 1))
        gidx, gval, hval = sparse_rows(G, H, width)
        phases = np.stack([a.kcos[rows], a.ksin[rows], a.ecos[rows], a.esin[rows]], axis=1)
        PG, group = np.unique(phases, axis=0, return_inverse=True)
        gidx = np.concatenate([gidx, group.reshape(-1, 1).astype(np.int64)], axis=1)
        P = np.zeros((G.shape[0], _kernels.N_COLUMNS))
        P[:, _kernels.GVAL:_kernels.GVAL + width] = gval
        P[:, _kernels.HVAL:_kernels.HVAL + width] = hval
        for col, v in ((_kernels.KMEAN, a.kmean), (_kernels.KVAR, a.kvar), (_kernels.BLASH, a.blash),
                       (_kernels.DAMP, a.damp), (_kernels.EAMP, a.eamp), (_kernels.CRACK, a.crack),
                       (_kernels.OFFSET, _offset(a))):
            P[:, col] = v[rows]
        return KernelParams(np.ascontiguousarray(gidx), P, np.ascontiguousarray(PG), np.linalg.inv(self.M),
                            self.torque, self.inertial_forcing, int(self.mesh.n_harmonics), self.omega_m,
                            *self.dense_form(), self.planetary_form(PG, group))

    @property
    def kernel_rows(self) -> np.ndarray:
        """The elements the kernels loop over (all of them here; the lateral model keeps its linear
        supports out of the loop, in the constant part of :meth:`kernel_inverse_mass`)."""
        return np.arange(self.G.shape[0])

    def dense_form(self):
        """(DG, DS, DC): the kernels' dense model form; None here (the element rows and M^-1 are
        used, and the kernels are compiled without the dense path), see :mod:`epicycle._kernels`."""
        return None, None, None

    def planetary_form(self, PG, group):
        """The packed array of the specialised right-hand side (:mod:`epicycle._kernels.planetary`),
        or None when this model lacks the structure it relies on (then the generic kernel runs).

        The structure: every planet's sun mesh, ring mesh (and post spring) couple the same
        coordinates with the same coefficients, the ring meshes leave the sun alone, the post
        springs act on their u_i alone, and the mass matrix is an arrowhead with the carrier as hub.
        ``PG`` and ``group`` are the phase groups of :attr:`params`.
        """
        return planetary_form(self.M, self.G, self.H, self.train.n_planets, self.compliant, self.arrays, PG, group,
                              self.torque, self.inertial_forcing, self.omega_m, int(self.mesh.n_harmonics))

    @property
    def inertial_forcing(self) -> np.ndarray:
        """Amplitudes Q_c of the generalised forces Q_c cos(omega_m t) of the cracked post's prescribed
        motion (``crack.post_inertia``; docs/model.md section 5): the planet on a post that moves by
        Delta theta_f = a_f (1 - cos omega_m t) is accelerated by it, Q = -m_i a_f omega_m^2 cos(omega_m t)
        with m_i the cracked planet's share of the carrier column of M (m_p r_c^2 + I_p on the carrier,
        -I_p on the planet).  Zero unless the option is on (imposed-shift model, Lagrangian form)."""
        f = np.zeros(self.n_dof)
        cr = self.crack
        if (cr.post_inertia and cr.length_mm > 0 and not self.compliant and self.formulation == "lagrange"):
            tr = self.train
            i = 2 + cr.post - 1
            acc = cr.amplitude * self.omega_m ** 2
            f[1] = -(tr.mass_planet * tr.r_c ** 2 + tr.I_p) * acc
            f[i] = tr.I_p * acc
        return f

    @property
    def torque(self) -> np.ndarray:
        T = np.zeros(self.n_dof)
        T[0], T[1] = self.operating.input_torque, -self.operating.load_torque
        return T

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def compliant(self) -> bool:
        """True for the compliant-post model (N extra DOFs u_i and N post springs)."""
        return self.crack.model == "compliant-post"

    @property
    def n_meshes(self) -> int:
        return 2 * self.train.n_planets

    @property
    def dof_names(self) -> list[str]:
        N = self.train.n_planets
        names = ["sun", "carrier"] + [f"planet{i + 1}" for i in range(N)]
        return names + ([f"post{i + 1}_u" for i in range(N)] if self.compliant else [])

    @property
    def mean_stiffness_matrix(self) -> np.ndarray:
        """K = H diag(k_mean) G of the linearised, time-averaged system (no backlash)."""
        return self.H @ (self.arrays.kmean[:, None] * self.G)

    @property
    def damping_matrix(self) -> np.ndarray:
        """C = H diag(c) G."""
        return self.H @ (self.arrays.damp[:, None] * self.G)


def equation_matrices(train: GearTrain, formulation: str, compliant: bool = False):
    """Mass matrix M, deflection matrix G and force matrix H of the equations of motion.

    ``formulation="lagrange"``: Eq. (5)-(7) made consistent (one kinetic and one potential energy,
    one deflection convention: H = G^T, the planet-carrier inertia coupling kept, base radii
    m z cos(alpha)/2 and no cos(alpha) in the carrier equation); ``"paper"``: Eq. (6), (7), (18) as
    printed.  See docs/model.md sections 3, 4 and 10.

    With ``compliant`` the planet centres get a tangential DOF u_i each (q = (..., u_1..u_N)) and G
    gets N more rows, the post springs' deflections x_post,i = u_i.
    """
    N = train.n_planets
    n = 2 + N + (N if compliant else 0)
    rbs, rbp, rbr = train.r_bs, train.r_bp, train.r_br
    G = np.zeros((3 * N if compliant else 2 * N, n))
    M = np.zeros((n, n))
    M[0, 0] = train.I_s
    if formulation == "lagrange":
        for i in range(N):
            G[i, 0], G[i, 1], G[i, 2 + i] = rbs, -rbs, -rbp          # x_sp = r_bs (th_s - th_c) - r_bp th_p
            G[N + i, 1], G[N + i, 2 + i] = -rbr, rbp                  # x_rp = r_bp th_p - r_br th_c
            M[2 + i, 2 + i] = train.I_p
            M[1, 2 + i] = M[2 + i, 1] = -train.I_p                    # absolute planet rate = th_c' - th_p'
        M[1, 1] = train.I_c + N * (train.I_p + train.mass_planet * train.r_c ** 2)
        if compliant:
            ca = math.cos(train.pressure_angle)
            for i in range(N):
                u = 2 + N + i
                G[i, u] = G[N + i, u] = -ca          # a planet moving forward relieves both meshes
                G[2 * N + i, u] = 1.0                # post spring
                M[u, u] = train.mass_planet          # planet centre speed r_c th_c' + u'
                M[1, u] = M[u, 1] = train.mass_planet * train.r_c
        H = G.T.copy()
    elif formulation == "paper":
        ca = math.cos(train.pressure_angle)
        H = np.zeros((n, 2 * N))
        for i in range(N):
            G[i, 0], G[i, 1], G[i, 2 + i] = rbs, -rbs, -rbp          # Eq. (7), first line
            G[N + i, 1], G[N + i, 2 + i] = rbr, -rbp                  # Eq. (7), second line
            H[0, i] = rbs                                             # Eq. (18), sun
            H[2 + i, i], H[2 + i, N + i] = -rbp, rbp                  # Eq. (18), planets
            H[1, i], H[1, N + i] = -rbs, -rbr * ca                    # Eq. (18), carrier (with cos alpha)
            M[2 + i, 2 + i] = train.I_p
        M[1, 1] = train.I_c + N * train.I_p + N * train.mass_planet * train.r_c ** 2   # Eq. (6) I_cp
        if compliant:
            raise ConfigError("crack.model = 'compliant-post': needs model.formulation = 'lagrange' "
                              "(the printed equations have no post DOF)")
    else:
        raise ConfigError(f"model.formulation = {formulation!r}: not known (accepted: {', '.join(map(repr, FORMULATIONS))})")
    return M, G, H


def _caller_stacklevel() -> int:
    """The ``stacklevel`` that attributes a warning to the first caller outside the epicycle package."""
    import os
    import sys
    pkg = os.path.dirname(os.path.abspath(__file__))
    level, frame = 1, sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(pkg + os.sep):
        frame = frame.f_back
        level += 1
    return level


def crack_mesh_displacement(G, n_planets, post, amplitude):
    """Amplitudes [m] of the imposed crack displacement of every mesh, Eq. (15)-(17).

    The cracked post's planet sits at theta_c + Delta theta_f (Eq. 15), so its two meshes see the
    post shift as an extra carrier rotation: d_j = G[j, carrier] a_f for the sun and ring meshes of
    planet ``post``, zero elsewhere; the deflection is then x = G q + d (1 - cos omega_m t) - e(t)
    (Eq. 16, :func:`epicycle.crack.breathing_shift`).

    Parameters
    ----------
    G : ndarray, shape (2N, n)
        Deflection matrix (:func:`equation_matrices`); column 1 is the carrier.
    n_planets : int
    post : int
        Cracked post 1..N.
    amplitude : float
        a_f of Eq. (14) [rad].

    References
    ----------
    Fan et al. 2016, Eq. (15)-(17).
    """
    d = np.zeros(2 * n_planets)
    k = post - 1
    for j in (k, n_planets + k):
        d[j] = G[j, 1] * amplitude
    return d


def as_system(model, warn: bool = True) -> System:
    """``model`` itself if it is a :class:`System`, else ``System.from_config(model, warn)``."""
    return model if isinstance(model, System) else System.from_config(model, warn=warn)


def _assemble(cls, train, mesh, operating, crack, formulation, config):
    crack = crack or CarrierCrack()
    crack.validate(train.n_planets)
    if mesh.n_planets != train.n_planets:
        raise ConfigError(f"mesh: built for {mesh.n_planets} planets, the train has {train.n_planets}")
    compliant = crack.model == "compliant-post"
    M, G, H = equation_matrices(train, formulation, compliant)
    N = train.n_planets
    freqs = characteristic_frequencies(train, operating.sun_speed_rpm)
    omega = 2 * math.pi * freqs.f_m
    ones = np.ones(N)
    kmean = np.concatenate([mesh.k_sp * ones, mesh.k_rp * ones])
    kphase = np.concatenate([mesh.phase_sp, mesh.phase_rp])
    ephase = np.concatenate([mesh.error_phase_sp, mesh.error_phase_rp])
    kvar = 2 * mesh.amplitude_ratio * kmean / math.pi
    blash = np.concatenate([mesh.per_planet("B_sp"), mesh.per_planet("B_rp")])
    damp = np.concatenate([mesh.c_sp * ones, mesh.c_rp * ones])
    eamp = np.concatenate([mesh.per_planet("E_sp"), mesh.per_planet("E_rp")])
    d = crack_mesh_displacement(G, N, crack.post, crack.amplitude) if crack.length_mm > 0 and not compliant \
        else np.zeros(2 * N)
    offset = pin_offsets(G, N, np.asarray(mesh.pin_errors) / train.r_c)
    if compliant:                              # N post springs: constant stiffness, no backlash, no error
        k_post = crack.post_stiffnesses(N, train.r_c)
        zeros = np.zeros(N)
        kmean, kvar = np.concatenate([kmean, k_post]), np.concatenate([kvar, zeros])
        kphase, ephase = np.concatenate([kphase, zeros]), np.concatenate([ephase, zeros])
        blash, eamp, d = np.concatenate([blash, zeros]), np.concatenate([eamp, zeros]), np.concatenate([d, zeros])
        offset = np.concatenate([offset, zeros])
        damp = np.concatenate([damp, 2 * crack.post_damping_ratio * np.sqrt(k_post * train.mass_planet)])
    arrays = MeshArrays(kmean=kmean, kvar=kvar, kcos=np.cos(kphase), ksin=np.sin(kphase), blash=blash, damp=damp,
                        eamp=eamp, ecos=np.cos(ephase), esin=np.sin(ephase), crack=d,
                        offset=offset if np.any(offset) else None)
    return cls(train, mesh, operating, crack, formulation, M, G, H, arrays, omega, config)


def planetary_form(M, G, H, n_planets, compliant, arrays, PG, group, torque, fcos, omega, nharm):
    """The packed array ``PS`` of :func:`epicycle._kernels.rhs_planetary` (its layout is that
    module's docstring), or None when M, G, H lack the planetary structure (see
    :meth:`System.planetary_form`)."""
    from ._kernels import planetary as L
    N = n_planets
    n = M.shape[0]
    m = G.shape[0]
    if n != 2 + N * (2 if compliant else 1) or m != N * (3 if compliant else 2) or nharm > L.INV_ODD.size:
        return None
    loc = (lambda i: [0, 1, 2 + i] + ([2 + N + i] if compliant else []))
    for i in range(N):
        cols = loc(i)
        rest = np.setdiff1d(np.arange(n), cols)
        for j, ref in ((i, 0), (N + i, N)):
            if np.any(G[j, rest] != 0) or np.any(H[rest, j] != 0):
                return None
            if not (np.array_equal(G[j, cols], G[ref, loc(0)]) and np.array_equal(H[cols, j], H[loc(0), ref])):
                return None
        if G[N + i, 0] != 0 or H[0, N + i] != 0:
            return None
        if compliant:
            post = np.zeros(n)
            post[2 + N + i] = 1.0
            if not (np.array_equal(G[2 * N + i], post) and np.array_equal(H[:, 2 * N + i], post)):
                return None
    spokes = [k for k in range(n) if k != 1]
    off = M - np.diag(np.diag(M))
    off[1, :] = 0.0
    off[:, 1] = 0.0
    if np.any(off != 0) or M[0, 1] != 0 or not np.array_equal(M, M.T):
        return None
    blocks = [range(2, 2 + N)] + ([range(2 + N, 2 + 2 * N)] if compliant else [])
    for b in blocks:
        if len({M[k, k] for k in b}) != 1 or len({M[1, k] for k in b}) != 1:
            return None
    PS = np.zeros((L.N_ROWS, max(m, n, L.N_SCALARS, PG.shape[0])))
    for row, v in ((L.KM, arrays.kmean), (L.KV, arrays.kvar), (L.BL, arrays.blash), (L.DA, arrays.damp),
                   (L.EA, arrays.eamp), (L.CR, arrays.crack), (L.OF, _offset(arrays)), (L.GR, np.asarray(group, dtype=float))):
        PS[row, :m] = v
    for row, col in ((L.PKC, 0), (L.PKS, 1), (L.PEC, 2), (L.PES, 3)):
        PS[row, :PG.shape[0]] = PG[:, col]
    PS[L.TQ, :n] = torque
    PS[L.FC, :n] = fcos
    co = PS[L.CO]
    u0 = 2 + N
    co[L.CO_G_S], co[L.CO_G_C], co[L.CO_G_P] = G[0, 0], G[0, 1], G[0, 2]
    co[L.CO_H_S], co[L.CO_H_C], co[L.CO_H_P] = H[0, 0], H[1, 0], H[2, 0]
    co[L.CO_RG_C], co[L.CO_RG_P] = G[N, 1], G[N, 2]
    co[L.CO_RH_C], co[L.CO_RH_P] = H[1, N], H[2, N]
    co[L.CO_INV_S] = 1.0 / M[0, 0]
    co[L.CO_INV_P], co[L.CO_W_P] = 1.0 / M[2, 2], M[2, 1] / M[2, 2]
    if compliant:
        co[L.CO_G_U], co[L.CO_H_U], co[L.CO_RG_U], co[L.CO_RH_U] = G[0, u0], H[u0, 0], G[N, u0], H[u0, N]
        co[L.CO_INV_U], co[L.CO_W_U] = 1.0 / M[u0, u0], M[u0, 1] / M[u0, u0]
    co[L.CO_INV_SCHUR] = 1.0 / (M[1, 1] - sum(M[1, k] ** 2 / M[k, k] for k in spokes))
    co[L.CO_OMEGA], co[L.CO_NHARM], co[L.CO_NGROUPS], co[L.CO_N] = omega, nharm, PG.shape[0], N
    co[L.CO_COMPLIANT] = 1.0 if compliant else 0.0
    group = np.asarray(group)
    co[L.CO_UNIFORM] = 1.0 if (np.all(group[:N] == group[0]) and np.all(group[N:2 * N] == group[N])) else 0.0
    return PS


def sparse_rows(G, H, width=3):
    """Row-sparse form of G and H^T for the kernels: (gidx, gval, hval), each (m, width).

    Raises if a mesh couples more than ``width`` DOFs or if H^T's pattern is not inside G's.
    """
    m = G.shape[0]
    gidx = np.zeros((m, width), dtype=np.int64)
    gval = np.zeros((m, width))
    hval = np.zeros((m, width))
    for j in range(m):
        nz = np.flatnonzero((G[j] != 0) | (H[:, j] != 0))
        if nz.size > width:
            raise ValueError(f"mesh {j} couples {nz.size} DOFs; the kernel takes at most {width}")
        gidx[j, :nz.size] = nz
        gval[j, :nz.size] = G[j, nz]
        hval[j, :nz.size] = H[nz, j]
    return gidx, gval, hval


def warnings_for(system: System) -> list[str]:
    """Plain-text warnings about a system (also stored in results)."""
    out = list(system.train.radius_mismatches)
    p = system.arrays
    if np.any(p.crack[:system.n_meshes]):
        peak = 2 * np.max(np.abs(p.crack))
        blash = float(np.min(p.blash[p.crack != 0]))
        factor = peak / blash if blash > 0 else math.inf
        if factor > 10:
            out.append(
                f"crack: the imposed shift moves the cracked planet's meshes by up to {peak * 1e6:.0f} um, "
                f"{factor:.0f}x the half backlash of {blash * 1e6:.1f} um; the cracked planet is "
                f"displacement-driven far outside the elastic tooth regime (docs/model.md, section 5)")
    if np.any(p.crack):
        if system.crack.length_mm > system.crack.law.max_length_mm:
            out.append(f"crack.length_mm = {system.crack.length_mm:g}: beyond the shift law's fitted range "
                       f"(0-{system.crack.law.max_length_mm:g} mm), extrapolated")
    if not system.operating.is_balanced(system.train):
        out.append(
            f"operating: load torque {system.operating.load_torque:g} N m does not balance input "
            f"{system.operating.input_torque:g} N m x i = {system.operating.input_torque * system.train.ratio_sun_carrier:g} N m; "
            "the rigid-body mode will accelerate")
    return out


def mesh_response(system: System, t, q, qdot, state=None):
    """Mesh deflections, stiffness and forces along a trajectory (vectorised, SI units).

    Parameters
    ----------
    t : ndarray, shape (T,)
    q, qdot : ndarray, shape (T, n)
    state : ndarray of int, shape (m,), optional
        Contact branch of each element (:func:`epicycle.mesh.contact_state`) to evaluate Eq. (12)
        on; default: the branch the deflection is on.

    Returns
    -------
    dict of ndarrays of shape (T, m): ``x`` deflection [m], ``xdot`` [m/s], ``k`` stiffness [N/m],
    ``F_elastic`` = k f(x, B) [N], ``F_damping`` = c xdot [N], ``F`` their sum; columns are the
    sun meshes 1..N, the ring meshes 1..N and, for the compliant-post model, the post springs.
    """
    p = system.arrays
    omega = system.omega_m
    t = np.asarray(t)[:, None]
    kphase = np.arctan2(p.ksin, p.kcos)
    ephase = np.arctan2(p.esin, p.ecos)
    ratio = np.divide(p.kvar * np.pi / 2, p.kmean, out=np.zeros_like(p.kmean), where=p.kmean != 0)
    k = mesh_models.mesh_stiffness(t, p.kmean, omega, ratio, system.mesh.n_harmonics, kphase)     # Eq. (9), (11)
    e = mesh_models.transmission_error(t, p.eamp, omega, ephase)                                 # Eq. (8)
    edot = mesh_models.transmission_error_rate(t, p.eamp, omega, ephase)
    crack = breathing_shift(t, p.crack, omega)                                                   # Eq. (16)
    crack_rate = breathing_shift_rate(t, p.crack, omega)
    x = q @ system.G.T + crack - e + _offset(p)                                                  # Eq. (7), (17)
    xdot = qdot @ system.G.T + crack_rate - edot
    if state is None:
        f_el = k * mesh_models.backlash(x, p.blash)
    else:
        f_el = k * mesh_models.backlash_branch(x, p.blash, np.asarray(state))
    f_d = p.damp * xdot
    return {"x": x, "xdot": xdot, "k": k, "F_elastic": f_el, "F_damping": f_d, "F": f_el + f_d}


def _offset(arrays) -> np.ndarray:
    """The static mesh displacements of pin position errors (zeros when there are none)."""
    return arrays.offset if arrays.offset is not None else np.zeros_like(arrays.kmean)


def pin_offsets(G, n_planets, errors):
    """Static mesh displacements [m] of planet-pin position errors.

    A pin displaced by e_i [m] tangentially (positive in the carrier's direction of rotation) puts
    planet i's centre at the carrier angle theta_c + e_i / r_c, so its two meshes see it as a
    constant extra carrier rotation: d_j = G[j, carrier] e_i / r_c, the static counterpart of the
    imposed post shift (:func:`crack_mesh_displacement`).  ``errors`` are e_i / r_c [rad]."""
    d = np.zeros(2 * n_planets)
    for k, e in enumerate(errors):
        for j in (k, n_planets + k):
            d[j] = G[j, 1] * e
    return d


def static_equilibrium(system: System):
    """Static load sharing: mean stiffness, no error, no crack forcing, every mesh in contact.

    Solves H diag(k) G q = tau + H diag(k) B (the backlash offsets x - B of Eq. (12) with x > B) in
    the least-norm sense (the rigid-body mode is free) and returns ``(q, F)``, F the 2N (or 3N)
    element forces [N].  Raises if a mesh would not be in contact.
    """
    a = system.arrays
    K = system.H @ (a.kmean[:, None] * system.G)
    rhs = system.torque + system.H @ (a.kmean * (a.blash - _offset(a)))
    q, *_ = np.linalg.lstsq(K, rhs, rcond=None)
    x = system.G @ q + _offset(a)
    m = system.n_meshes
    if np.any(x[:m] < a.blash[:m]):
        raise ValueError("static_equilibrium: some meshes are not in contact at this load")
    return q, a.kmean * (x - a.blash)


def jacobian_python(system: System, t: float, y: np.ndarray) -> np.ndarray:
    """Readable twin of the compiled variational right-hand side: J = [[0, I], [-M^-1 Kt, -M^-1 C]]
    with the tangent stiffness Kt = H diag(k(t) [in contact]) G (:func:`epicycle.mesh.in_contact`:
    by contact state, so a mesh without backlash always contributes k(t))."""
    n = system.n_dof
    r = mesh_response(system, np.array([t]), y[None, :n], y[None, n:])
    keff = r["k"][0] * mesh_models.in_contact(r["x"][0], system.arrays.blash)
    Kt = system.H @ (keff[:, None] * system.G)
    Minv = np.linalg.inv(system.M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Kt, -Minv @ system.damping_matrix]])


def rhs_python(system: System, t: float, y: np.ndarray, state=None) -> np.ndarray:
    """Readable right-hand side dy/dt, the twin of :func:`epicycle._kernels.rhs`.

    Composes the pure mesh models of :mod:`epicycle.mesh`: deflections from Eq. (7)/(17), forces
    from Eq. (9), (12), (13) and (8), accelerations from M qdd = T - H F.  ``state`` imposes the
    contact branch of every element (see :func:`mesh_response`).
    """
    n = system.n_dof
    q, qdot = y[:n], y[n:]
    r = mesh_response(system, np.array([t]), q[None, :], qdot[None, :], state)
    Q = system.torque + system.inertial_forcing * math.cos(system.omega_m * t)
    qdd = np.linalg.solve(system.M, Q - system.H @ r["F"][0])
    return np.concatenate([qdot, qdd])
