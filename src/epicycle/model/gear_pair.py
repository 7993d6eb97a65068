"""A single spur gear pair on fixed axes: :class:`GearPair` (its parameters) and :class:`PairSystem`
(the assembled model the compiled kernels integrate).

The pair is the classic nonlinear gear-pair oscillator (Kahraman & Singh 1990): two gears of
inertia I_1, I_2 on base radii r_1, r_2, one mesh with the mean stiffness k_m, the square-wave
variation of Eq. (9) (amplitude k_a, ``n_harmonics`` odd harmonics), the viscous damping c, the
half backlash B of Eq. (12) and the transmission error e(t) = E sin(omega_m t + phi) of Eq. (8),
driven by T_1 on the pinion and braked by T_2 = T_1 r_2 / r_1 on the gear.

**One coordinate.**  With balanced torques the rigid-body rotation r_1 theta_1 = r_2 theta_2 carries
no force and decouples exactly; the model's coordinate is the relative rotation referred to the
pinion, q = theta_1 - (r_2 / r_1) theta_2 [rad] (deviation from the nominal rotation), so that the
dynamic transmission error along the line of action is r_1 q and the mesh deflection
x = r_1 q - e(t).  Its equation of motion

    I_e q'' = T_1 - r_1 [k(t) f(x, B) + c xdot],   I_e = (1 / I_1 + r_1^2 / (r_2^2 I_2))^-1,

is, for x, m_e x'' + c x' + k(t) f(x, B) = F_m - m_e e''(t) with m_e = I_e / r_1^2 and
F_m = T_1 / r_1: Kahraman & Singh's form (their Eq. (4)), the error entering as a base
excitation of amplitude m_e omega_m^2 E.

The element is packed exactly as a mesh of the planetary models (:class:`~epicycle.model.assembled.MeshArrays`,
:attr:`PairSystem.params`), so the generic right-hand side of :mod:`epicycle.kernels`, its
contact-change location and the steppers integrate it unchanged; docs/model.md section 16.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from epicycle import kernels
from epicycle.errors import ConfigError, check_int, check_range

__all__ = ["GearPair", "PairSystem", "PAIR_FIELDS"]

#: the [pair] table's keys: (attribute, factor to SI, low, high, unit); lo/hi open where marked
PAIR_FIELDS = {
    "teeth_pinion": ("teeth_pinion", 1, 5, 1000, ""),
    "teeth_gear": ("teeth_gear", 1, 5, 10000, ""),
    "base_radius_pinion_mm": ("r1", 1e-3, 1e-3, 1e4, "mm"),
    "base_radius_gear_mm": ("r2", 1e-3, 1e-3, 1e5, "mm"),
    "inertia_pinion_kgm2": ("I1", 1.0, 1e-12, 1e6, "kg m^2"),
    "inertia_gear_kgm2": ("I2", 1.0, 1e-12, 1e8, "kg m^2"),
    "mesh_stiffness_N_per_m": ("k_mean", 1.0, 1e3, 1e13, "N/m"),
    "stiffness_variation_ratio": ("k_ratio", 1.0, 0.0, 1.0, ""),
    "n_harmonics": ("n_harmonics", 1, 0, 63, ""),
    "damping_ratio": ("zeta", 1.0, 0.0, 1.0, ""),
    "half_backlash_um": ("b", 1e-6, 0.0, 1e4, "um"),
    "error_amplitude_um": ("e_amp", 1e-6, 0.0, 1e4, "um"),
    "error_phase_deg": ("e_phase", math.pi / 180, -3600.0, 3600.0, "deg"),
    "input_torque_Nm": ("T1", 1.0, 0.0, 1e8, "N m"),
    "pinion_speed_rpm": ("speed_rpm", 1.0, 1e-3, 1e6, "r/min"),
}
#: with ``stiffness_model = "potential-energy"`` the teeth instead of the base radii and the stiffness:
#: (factor to SI, low, high, unit), the ToothGeometry keyword it sets
TOOTH_FIELDS = {
    "module_mm": (1e-3, 0.05, 100.0, "mm", "module"),
    "pressure_angle_deg": (math.pi / 180, 10.0, 35.0, "deg", "pressure_angle"),
    "face_width_mm": (1e-3, 0.1, 5000.0, "mm", "face_width"),
    "addendum_coefficient": (1.0, 0.5, 1.5, "", "addendum"),
    "dedendum_coefficient": (1.0, 0.8, 2.0, "", "dedendum"),
    "youngs_modulus_GPa": (1e9, 1.0, 1000.0, "GPa", "youngs_modulus"),
    "poisson_ratio": (1.0, 0.0, 0.499, "", "poisson_ratio"),
    "bore_radius_pinion_mm": (1e-3, 0.0, 1e4, "mm", None),
    "bore_radius_gear_mm": (1e-3, 0.0, 1e5, "mm", None),
}
_DERIVED = ("base_radius_pinion_mm", "base_radius_gear_mm", "mesh_stiffness_N_per_m", "stiffness_variation_ratio",
            "n_harmonics")
_INTS = ("teeth_pinion", "teeth_gear", "n_harmonics")
_REQUIRED = ("teeth_pinion", "teeth_gear", "base_radius_pinion_mm", "base_radius_gear_mm", "inertia_pinion_kgm2",
             "inertia_gear_kgm2", "mesh_stiffness_N_per_m", "pinion_speed_rpm")


@dataclass(frozen=True)
class GearPair:
    """The parameters of a spur gear pair, SI units (build from a TOML table with :meth:`from_table`).

    Parameters
    ----------
    teeth_pinion, teeth_gear : int
        Tooth numbers z_1, z_2 (the mesh frequency is f_m = z_1 n_1 / 60).
    r1, r2 : float
        Base radii [m].
    I1, I2 : float
        Polar inertias [kg m^2].
    k_mean : float
        Mean mesh stiffness k_m [N/m].
    k_ratio : float
        Variation k_a / k_m of Eq. (9)'s square wave (0: constant stiffness).
    n_harmonics : int
        Odd harmonics of Eq. (9) (0: constant stiffness).
    zeta : float
        Mesh damping ratio: c = 2 zeta sqrt(k_m m_e).
    b : float
        Half backlash B [m] (0: always in contact, the linear pair).
    e_amp, e_phase : float
        Transmission error amplitude E [m] and phase [rad] of Eq. (8).
    T1 : float
        Input torque on the pinion [N m] (the gear carries T_1 r_2 / r_1).
    speed_rpm : float
        Pinion speed n_1 [r/min].
    stiffness_shape : tuple of float
        A tabulated stiffness instead of Eq. (9): k(t) = k_m (1 + shape(u)) at the positions
        u = i / T of one mesh cycle (linear between them, periodic), e.g. the potential-energy curve
        of :meth:`from_teeth`; () for Eq. (9).
    """

    teeth_pinion: int
    teeth_gear: int
    r1: float
    r2: float
    I1: float
    I2: float
    k_mean: float
    speed_rpm: float
    k_ratio: float = 0.0
    n_harmonics: int = 0
    zeta: float = 0.05
    b: float = 0.0
    e_amp: float = 0.0
    e_phase: float = 0.0
    T1: float = 0.0
    stiffness_shape: tuple = ()

    def __post_init__(self):
        for key, (attr, scale, lo, hi, unit) in PAIR_FIELDS.items():
            value = getattr(self, attr)
            if key in _INTS:
                check_int(f"pair.{key}", value, lo, hi)
            else:
                check_range(f"pair.{key}", value / scale, lo, hi, unit=unit)
        if self.stiffness_shape:
            shape = np.asarray(self.stiffness_shape, dtype=float)
            if shape.ndim != 1 or shape.size < 4 or not np.all(np.isfinite(shape)) or np.any(1.0 + shape <= 0):
                raise ConfigError("stiffness_shape: expected at least 4 finite values of k / k_m - 1 over one mesh "
                                  "cycle, each above -1 (a positive stiffness)")
            if self.k_ratio > 0:
                raise ConfigError("pair.stiffness_variation_ratio: Eq. (9)'s variation or a tabulated stiffness "
                                  "shape, not both (accepted: 0 with a shape)")
        if self.k_ratio > 0 and self.n_harmonics == 0:
            raise ConfigError("pair.n_harmonics = 0: pair.stiffness_variation_ratio > 0 needs at least one "
                              "harmonic (accepted: 1-63)")

    @classmethod
    def from_table(cls, table: dict) -> "GearPair":
        """The pair of a ``[pair]`` table (keys of :data:`PAIR_FIELDS`, units in their names);
        a missing or unknown key, or a value out of range, raises a one-line
        :class:`~epicycle.errors.ConfigError` naming it."""
        if not isinstance(table, dict):
            raise ConfigError("pair: a table of the pair's parameters is needed (accepted: a [pair] table)")
        model = table.get("stiffness_model", "given")
        if model not in ("given", "potential-energy"):
            raise ConfigError(f"pair.stiffness_model = {model!r}: not known (accepted: 'given', 'potential-energy')")
        if model == "potential-energy":
            return cls._from_tooth_table(table)
        unknown = sorted(set(table) - set(PAIR_FIELDS) - {"stiffness_model"})
        if unknown:
            extra = (" (a tooth key: only with pair.stiffness_model = 'potential-energy')"
                     if unknown[0] in TOOTH_FIELDS or unknown[0] == "stiffness_table_points" else "")
            raise ConfigError(f"pair.{unknown[0]}: not known{extra} (accepted: {', '.join(PAIR_FIELDS)})")
        missing = [k for k in _REQUIRED if k not in table]
        if missing:
            raise ConfigError(f"pair.{missing[0]}: missing (a gear pair needs {', '.join(_REQUIRED)})")
        return cls(**_converted(table))

    @classmethod
    def _from_tooth_table(cls, table):
        """:meth:`from_table` with ``stiffness_model = "potential-energy"``: the teeth give the base
        radii and the stiffness curve (:meth:`from_teeth`)."""
        from epicycle.model.teeth import ToothGeometry
        given = sorted(k for k in _DERIVED if k in table)
        if given:
            raise ConfigError(f"pair.{given[0]}: not with pair.stiffness_model = 'potential-energy', which derives "
                              "it from the teeth (leave it out)")
        accepted = set(PAIR_FIELDS) | set(TOOTH_FIELDS) | {"stiffness_model", "stiffness_table_points"}
        unknown = sorted(set(table) - accepted)
        if unknown:
            raise ConfigError(f"pair.{unknown[0]}: not known (accepted: {', '.join(sorted(accepted - set(_DERIVED)))})")
        for key in ("module_mm", "pressure_angle_deg", "face_width_mm"):
            if key not in table:
                raise ConfigError(f"pair.{key}: missing (pair.stiffness_model = 'potential-energy' needs module_mm, "
                                  "pressure_angle_deg and face_width_mm)")
        teeth_kw, bores = {}, {}
        for key, (scale, lo, hi, unit, attr) in TOOTH_FIELDS.items():
            if key not in table:
                continue
            value = table[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"pair.{key} = {value!r}: a number is needed")
            check_range(f"pair.{key}", float(value), lo, hi, unit=unit)
            if attr is None:
                bores[key] = float(value) * scale if value > 0 else None
            else:
                teeth_kw[attr] = float(value) * scale
        points = table.get("stiffness_table_points", 256)
        check_int("pair.stiffness_table_points", points, 16, 16384)
        rest = {k: v for k, v in table.items() if k in PAIR_FIELDS}
        for key in ("teeth_pinion", "teeth_gear", "inertia_pinion_kgm2", "inertia_gear_kgm2", "pinion_speed_rpm"):
            if key not in rest:
                raise ConfigError(f"pair.{key}: missing")
        for key in ("teeth_pinion", "teeth_gear"):
            check_int(f"pair.{key}", rest[key], *PAIR_FIELDS[key][2:4])
        ha, hf = teeth_kw.get("addendum", 1.0), teeth_kw.get("dedendum", 1.25)
        if hf <= ha:
            raise ConfigError(f"pair.dedendum_coefficient = {hf:g}: must exceed the addendum coefficient {ha:g} "
                              "(no tip-root clearance otherwise)")
        gears = []
        for side, z in (("pinion", rest["teeth_pinion"]), ("gear", rest["teeth_gear"])):
            r_root = teeth_kw["module"] * (z / 2 - hf)
            bore = bores.get(f"bore_radius_{side}_mm")
            if r_root <= 0 or (bore is not None and bore >= r_root):
                raise ConfigError(f"pair.bore_radius_{side}_mm = {(bore or 0) * 1e3:g}: accepted between 0 and the "
                                  f"root radius {max(r_root, 0) * 1e3:.3f} mm (pair.teeth_{side} = {z}, "
                                  f"module {teeth_kw['module'] * 1e3:g} mm)")
            g = ToothGeometry(z, name=f"pair.{side}", bore_radius=bore, **teeth_kw)
            if g.undercut:
                z_min = math.ceil(2 * g.addendum / math.sin(g.pressure_angle) ** 2)
                raise ConfigError(f"pair.teeth_{side} = {z}: the teeth are undercut (accepted for "
                                  f"pair.stiffness_model = 'potential-energy': at least {z_min} teeth at "
                                  f"{math.degrees(g.pressure_angle):g} deg and addendum {g.addendum:g})")
            gears.append(g)
        kw = _converted(rest)                           # ranges checked by the pair itself
        for attr in ("teeth_pinion", "teeth_gear"):
            kw.pop(attr)
        return cls.from_teeth(gears[0], gears[1], kw.pop("I1"), kw.pop("I2"), kw.pop("speed_rpm"), points, **kw)

    @classmethod
    def from_teeth(cls, pinion, wheel, I1: float, I2: float, speed_rpm: float, points: int = 256, **kw) -> "GearPair":
        """The pair of two :class:`~epicycle.model.teeth.ToothGeometry` (external spur gears, one
        material) with its potential-energy mesh stiffness (docs/model.md section 14): the base
        radii m z cos(alpha) / 2, k_m the curve's mean, the curve over one mesh cycle at ``points``
        positions as :attr:`stiffness_shape`; ``kw`` the other parameters (zeta, b, e_amp, T1, ...)."""
        from epicycle.model.teeth import mesh_stiffness_curve
        if pinion.internal or wheel.internal:
            raise ConfigError("pair: two external gears (an internal gear meshes in a planetary train)")
        curve = mesh_stiffness_curve(pinion, wheel, points)
        shape = tuple(float(v) for v in np.asarray(curve.stiffness) / curve.mean - 1.0)
        r = [g.module * g.teeth * math.cos(g.pressure_angle) / 2 for g in (pinion, wheel)]
        return cls(pinion.teeth, wheel.teeth, r[0], r[1], I1, I2, float(curve.mean), speed_rpm,
                   stiffness_shape=shape, **kw)

    def to_table(self) -> dict:
        """The ``[pair]`` table of this pair (the inverse of :meth:`from_table`)."""
        out = {}
        for key, (attr, scale, *_rest) in PAIR_FIELDS.items():
            v = getattr(self, attr)
            out[key] = int(v) if key in _INTS else float(v) / scale
        return out

    def replace(self, **changes) -> "GearPair":
        """A copy with attributes changed (validated again)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return GearPair(**kw)

    # ---------------------------------------------------------------- derived quantities
    @property
    def equivalent_inertia(self) -> float:
        """I_e = (1 / I_1 + r_1^2 / (r_2^2 I_2))^-1 [kg m^2], referred to the pinion."""
        return 1.0 / (1.0 / self.I1 + self.r1 ** 2 / (self.r2 ** 2 * self.I2))

    @property
    def equivalent_mass(self) -> float:
        """m_e = I_e / r_1^2 [kg], the mass of the line-of-action coordinate."""
        return self.equivalent_inertia / self.r1 ** 2

    @property
    def natural_frequency(self) -> float:
        """omega_n = sqrt(k_m / m_e) [rad/s] of the linear pair in contact."""
        return math.sqrt(self.k_mean / self.equivalent_mass)

    @property
    def damping(self) -> float:
        """c = 2 zeta sqrt(k_m m_e) [N s/m]."""
        return 2.0 * self.zeta * math.sqrt(self.k_mean * self.equivalent_mass)

    @property
    def mesh_force(self) -> float:
        """F_m = T_1 / r_1 [N], the static mesh force."""
        return self.T1 / self.r1

    @property
    def static_deflection(self) -> float:
        """x_s = F_m / k_m [m], the static tooth deflection beyond the backlash."""
        return self.mesh_force / self.k_mean

    @property
    def mesh_frequency(self) -> float:
        """f_m = z_1 n_1 / 60 [Hz]."""
        return self.teeth_pinion * self.speed_rpm / 60.0

    @property
    def omega_m(self) -> float:
        """The mesh angular frequency [rad/s]."""
        return 2 * math.pi * self.mesh_frequency

    def speed_for_frequency_ratio(self, ratio: float) -> float:
        """The pinion speed [r/min] at which omega_m / omega_n = ``ratio``."""
        return ratio * self.natural_frequency / (2 * math.pi) * 60.0 / self.teeth_pinion

    def system(self) -> "PairSystem":
        """The assembled model (:class:`PairSystem`)."""
        return PairSystem(self)


def _converted(table: dict) -> dict:
    """The :class:`GearPair` keywords of a ``[pair]`` table's :data:`PAIR_FIELDS` entries, in SI units
    (whole numbers and numbers checked here, ranges by the pair)."""
    kw = {}
    for key, value in table.items():
        if key not in PAIR_FIELDS:
            continue
        attr, scale = PAIR_FIELDS[key][:2]
        if key in _INTS:
            check_int(f"pair.{key}", value)
            kw[attr] = value
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"pair.{key} = {value!r}: a number is needed")
            kw[attr] = float(value) * scale
    return kw


@dataclass(frozen=True)
class PairSystem:
    """The assembled gear pair: one coordinate (q, the pinion-referred relative rotation [rad]), one
    element (the mesh), packed for :mod:`epicycle.kernels` (:attr:`params`) as the planetary models'
    meshes are; the methods of :mod:`epicycle.solvers.methods` integrate it."""

    pair: GearPair

    family = "pair"
    dof_names = ("relative",)
    n_dof = 1
    n_meshes = 1

    @property
    def omega_m(self) -> float:
        return self.pair.omega_m

    @cached_property
    def M(self) -> np.ndarray:
        return np.array([[self.pair.equivalent_inertia]])

    @cached_property
    def G(self) -> np.ndarray:
        """x = G q + (imposed terms): the mesh deflection along the line of action is r_1 q - e(t)."""
        return np.array([[self.pair.r1]])

    @property
    def H(self) -> np.ndarray:
        return self.G.T

    @property
    def torque(self) -> np.ndarray:
        return np.array([self.pair.T1])

    @property
    def damping_matrix(self) -> np.ndarray:
        return self.H @ (self.pair.damping * self.G)

    @property
    def mean_stiffness_matrix(self) -> np.ndarray:
        return self.H @ (self.pair.k_mean * self.G)

    @cached_property
    def params(self):
        """The kernels' packed arrays (:class:`~epicycle.model.assembled.KernelParams`): the mesh's
        row of the element table, one phase group, no planetary or dense form (the generic
        right-hand side runs)."""
        from epicycle.model.assembled import KernelParams
        p = self.pair
        P = np.zeros((1, kernels.N_COLUMNS))
        P[0, kernels.GVAL] = p.r1
        P[0, kernels.HVAL] = p.r1
        P[0, kernels.KMEAN] = p.k_mean
        P[0, kernels.KVAR] = 2.0 * p.k_ratio * p.k_mean / math.pi        # Eq. (9): (2 k_a / pi) sum sin(h u) / h
        P[0, kernels.BLASH] = p.b
        P[0, kernels.DAMP] = p.damping
        P[0, kernels.EAMP] = p.e_amp
        gidx = np.zeros((1, 2), dtype=np.int64)                           # DOF 0, phase group 0
        PG = np.array([[1.0, 0.0, math.cos(p.e_phase), math.sin(p.e_phase)]])
        nharm = int(p.n_harmonics if p.k_ratio > 0 else 0)
        if p.stiffness_shape:                                              # k = k_m + k_m shape(u)
            from epicycle.model.assembled import stiffness_table_groups
            P[0, kernels.KVAR] = p.k_mean
            PG, _ = stiffness_table_groups(PG, [(np.asarray(p.stiffness_shape, dtype=float), 1, 0.0)])
            nharm = -1
        return KernelParams(gidx, P, np.ascontiguousarray(PG), np.linalg.inv(self.M), self.torque, np.zeros(1),
                            nharm, float(p.omega_m), None, None, None, None)

    def element_response(self, t, Y):
        """Deflection x [m], elastic and damping force [N] and contact branch of the mesh along states
        ``Y`` (T, 2) at times ``t`` (one compiled pass, as the planetary models')."""
        from epicycle.model.assembled import ElementResponse
        p = self.params
        return ElementResponse(*kernels.element_response(np.ascontiguousarray(t, dtype=float),
                                                          np.ascontiguousarray(Y, dtype=float),
                                                          p.gidx, p.P, p.PG, p.nharm, p.omega))
