"""A configuration's mesh-stiffness model made into the meshes' mean stiffnesses and curves.

``mesh.stiffness_model`` selects (docs/model.md section 14):

============== ==================================================================================
model          mean stiffness k_sp, k_rp                    variation over a mesh cycle
============== ==================================================================================
paper          Eq. (10) with the given gamma and k', or     Eq. (9)'s square-wave series
               the given stiffnesses (Fan et al. 2016)
iso6336        Eq. (10) = ISO 6336-1 c_gamma_alpha, with    Eq. (9)'s series
               c' (method B) and eps_alpha from the teeth
potential-     the mean of the curve                        the potential-energy curve from the
energy                                                      teeth (:mod:`epicycle.model.teeth`)
table          the mean of the table                        the table (CSV: mesh position in
                                                            cycles, stiffness in N/m)
fourier        as ``paper``                                 1 + sum a_h cos + b_h sin of the given
                                                            harmonics, relative to the mean
============== ==================================================================================
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from epicycle.errors import ConfigError
from epicycle.model.mesh import MeshParameters, mean_mesh_stiffness, mesh_damping, parker_lin_phases
from epicycle.model.stiffness_curves import (STIFFNESS_MODELS, FourierStiffness, TabulatedStiffness,
                                             read_stiffness_table)
from epicycle.model.teeth import (ToothGeometry, iso6336_mesh_stiffness, iso6336_single_tooth_stiffness,
                                  mesh_stiffness_curve, pair_geometry)

__all__ = ["StiffnessLaw", "stiffness_law", "train_teeth", "tooth_fault", "faulted_tables", "mesh_parameters"]

MESHES = ("sun_planet", "ring_planet")


@dataclass(frozen=True)
class StiffnessLaw:
    """What a stiffness model gives the builder: mean stiffnesses [N/m] (None: the ``paper`` way,
    from gamma and k' or the given values), curves (None: Eq. (9)) and notes for the record."""

    model: str
    k_sp: float | None = None
    k_rp: float | None = None
    curve_sp: object = None
    curve_rp: object = None
    notes: tuple = ()


def train_teeth(train, gears: dict):
    """The sun, planet and ring :class:`~epicycle.model.teeth.ToothGeometry` of a train and the
    ``[gears]`` table's tooth keys (dedendum, material, bores)."""
    common = dict(module=train.module, pressure_angle=train.pressure_angle, addendum=train.addendum_coefficient,
                  dedendum=gears.get("dedendum_coefficient", 1.25),
                  youngs_modulus=gears.get("youngs_modulus_GPa", 206.0) * 1e9,
                  poisson_ratio=gears.get("poisson_ratio", 0.3))
    bore = lambda k: gears[k] * 1e-3 if k in gears else None  # noqa: E731
    return (ToothGeometry(train.teeth_sun, face_width=train.face_width_sun, bore_radius=bore("bore_radius_sun_mm"),
                          name="gears.sun", **common),
            ToothGeometry(train.teeth_planet, face_width=train.face_width_planet,
                          bore_radius=bore("bore_radius_planet_mm"), name="gears.planet", **common),
            ToothGeometry(train.teeth_ring, face_width=train.face_width_ring, internal=True, name="gears.ring", **common))


def stiffness_law(mesh: dict, gears: dict, train, operating, folder: Path | None) -> StiffnessLaw:
    """The :class:`StiffnessLaw` of a configuration's ``[mesh]`` and ``[gears]`` tables (validated
    values), its train and operating point; ``folder``: where relative table paths are read from."""
    model = mesh.get("stiffness_model", "paper")
    if model not in STIFFNESS_MODELS:
        raise ConfigError(f"mesh.stiffness_model = {model!r}: not known (accepted: "
                          f"{', '.join(map(repr, STIFFNESS_MODELS))})")
    given = [k for k in ("stiffness_table_sun_planet", "stiffness_table_ring_planet") if k in mesh]
    if given and model != "table":
        raise ConfigError(f"mesh.{given[0]}: only with mesh.stiffness_model = 'table'")
    given = [k for k in ("stiffness_fourier_sun_planet", "stiffness_fourier_ring_planet") if k in mesh]
    if given and model != "fourier":
        raise ConfigError(f"mesh.{given[0]}: only with mesh.stiffness_model = 'fourier'")
    tooth_keys = [k for k in ("bore_radius_sun_mm", "bore_radius_planet_mm") if k in gears]
    if tooth_keys and model != "potential-energy":
        raise ConfigError(f"gears.{tooth_keys[0]}: only with mesh.stiffness_model = 'potential-energy' "
                          "(the fillet-foundation term)")
    if model == "paper":
        return StiffnessLaw(model)
    if model == "fourier":
        curves = []
        for name in MESHES:
            rows = mesh.get(f"stiffness_fourier_{name}")
            curves.append(None if rows is None else FourierStiffness(
                tuple(int(r[0]) for r in rows), tuple(float(r[1]) for r in rows), tuple(float(r[2]) for r in rows),
                field=f"mesh.stiffness_fourier_{name}"))
        if curves == [None, None]:
            raise ConfigError("mesh.stiffness_fourier_sun_planet: mesh.stiffness_model = 'fourier' needs it or "
                              "mesh.stiffness_fourier_ring_planet (rows [h, a_h, b_h])")
        return StiffnessLaw(model, curve_sp=curves[0], curve_rp=curves[1])
    _refuse_means(mesh, model)
    if model == "table":
        curves = []
        for name in MESHES:
            key = f"stiffness_table_{name}"
            if key not in mesh:
                raise ConfigError(f"mesh.{key}: missing (mesh.stiffness_model = 'table' needs a table for both meshes)")
            path = Path(mesh[key])
            if not path.is_absolute() and folder is not None:
                path = folder / path
            curves.append(read_stiffness_table(path, field=f"mesh.{key}"))
        return StiffnessLaw(model, curves[0].mean, curves[1].mean, curves[0], curves[1],
                            tuple(f"mesh.stiffness_table_{n}: {c.source}, mean {c.mean:.6g} N/m"
                                  for n, c in zip(MESHES, curves)))
    if train.shifted:
        named = next(f"gears.profile_shift_{k}" for k in ("sun", "planet", "ring")
                     if getattr(train, f"profile_shift_{k}"))
        raise ConfigError(f"{named}: profile shifts are not modelled by mesh.stiffness_model = {model!r} (its teeth "
                          "are standard; accepted with 'paper', 'table' or 'fourier')")
    sun, planet, ring = train_teeth(train, gears)
    for gear in (sun, planet):           # the tooth-level models integrate an involute down to the root
        if gear.undercut:
            z_min = 2 * gear.addendum / math.sin(gear.pressure_angle) ** 2
            raise ConfigError(f"{gear.name.replace('gears.', 'gears.teeth_')} = {gear.teeth}: the teeth are undercut "
                              f"(the generating rack cuts below the base circle; accepted for mesh.stiffness_model = "
                              f"{model!r}: at least {math.ceil(z_min)} teeth at {math.degrees(gear.pressure_angle):g} "
                              f"deg and addendum {gear.addendum:g}, profile shifts not modelled)")
    pairs = ((sun, planet), (planet, ring))
    if model == "iso6336":
        means, notes = [], []
        width = (train.face_width_sun, train.face_width_ring)
        f_t = operating.input_torque / (train.pitch_radii[0] * train.n_planets)    # per planet, at the pitch circle
        for (pinion, wheel), b, name in zip(pairs, width, MESHES):
            _, eps, _ = pair_geometry(pinion, wheel)
            c1 = iso6336_single_tooth_stiffness(pinion.teeth, wheel.teeth, internal=wheel.internal,
                                                pressure_angle=train.pressure_angle, dedendum=pinion.dedendum,
                                                load_per_width=f_t / (b * 1e3))
            means.append(iso6336_mesh_stiffness(c1, eps, b))
            notes.append(f"{name}: c' = {c1:.4g} N/(mm um), eps_alpha = {eps:.4f} (ISO 6336-1 method B), "
                         f"F_t/b = {f_t / (b * 1e3):.4g} N/mm")
        return StiffnessLaw(model, means[0], means[1], notes=tuple(notes))
    for key in ("bore_radius_sun_mm", "bore_radius_planet_mm"):
        if key not in gears:
            raise ConfigError(f"gears.{key}: missing (mesh.stiffness_model = 'potential-energy' needs the sun's and "
                              "the planets' bore radii for the fillet-foundation term, Sainsot et al. 2004)")
    n_points = mesh.get("stiffness_table_points", 1024)
    curves = [mesh_stiffness_curve(p, w, n_points) for p, w in pairs]
    tab = [TabulatedStiffness(tuple(c.theta), tuple(c.stiffness), source="potential-energy",
                              field=f"mesh.stiffness_model ({name})") for c, name in zip(curves, MESHES)]
    return StiffnessLaw(model, tab[0].mean, tab[1].mean, tab[0], tab[1],
                        tuple(f"{name}: potential-energy mean {t.mean:.6g} N/m, eps_alpha = {c.contact_ratio:.4f}"
                              for name, t, c in zip(MESHES, tab, curves)))


def _refuse_means(mesh, model):
    """The models that compute the mean stiffness refuse the keys that would give it too."""
    for key in ("stiffness_sun_planet_N_per_m", "stiffness_ring_planet_N_per_m", "single_tooth_stiffness_N_per_mm_um",
                "contact_ratio", "stiffness_amplitude_ratio", "stiffness_harmonics"):
        if key in mesh and not (model == "iso6336" and key in ("stiffness_amplitude_ratio", "stiffness_harmonics")):
            raise ConfigError(f"mesh.{key}: not with mesh.stiffness_model = {model!r}, which computes it "
                              "(remove the key, or choose 'paper')")


def tooth_fault(table: dict):
    """The :class:`~epicycle.model.tooth_faults.ToothFault` of a configuration's ``[fault]`` table
    (validated values; lengths in mm, angles in degrees)."""
    from epicycle.model.tooth_faults import ToothFault
    for key in ("gear", "kind"):
        if key not in table:
            raise ConfigError(f"fault.{key}: missing (a [fault] needs fault.gear and fault.kind)")
    mm = 1e-3
    return ToothFault(gear=table["gear"], kind=table["kind"], tooth=table.get("tooth", 1),
                      planet=table.get("planet", 1), depth=table.get("depth_mm", 0.0) * mm,
                      angle=math.radians(table.get("angle_deg", 45.0)), face_fraction=table.get("face_fraction", 1.0),
                      position=table.get("position", 0.5), length=table.get("length_mm", 0.0) * mm,
                      width=table.get("width_mm", 0.0) * mm)


def faulted_tables(fault, model: str, gears: dict, train, phases, points: int):
    """The 2N mesh tables and healthy means of ``fault`` on the train (the potential-energy model
    only: the fault is a change of one tooth's compliance)."""
    if model != "potential-energy":
        raise ConfigError(f"fault: a tooth fault needs mesh.stiffness_model = 'potential-energy' (got {model!r}: "
                          "the fault changes one tooth's compliance, which only that model computes)")
    sun, planet, ring = train_teeth(train, gears)
    return _fault_tables(fault, sun, planet, ring, train.n_planets, tuple(float(p) for p in phases), int(points))


@functools.lru_cache(maxsize=16)
def _fault_tables(fault, sun, planet, ring, n_planets, phases, points):
    """:func:`~epicycle.model.tooth_faults.fault_tables`, kept for the next configuration of the same
    fault on the same teeth (a detection study's cases of one size: seconds each otherwise); the
    tables are made read-only, since every such configuration shares them."""
    from epicycle.model.tooth_faults import fault_tables
    tables, means = fault_tables(fault, {"sun": sun, "planet": planet, "ring": ring}, n_planets, phases, points)
    for shape, _, _ in tables:
        shape.setflags(write=False)
    return tables, means


def _either(table, direct, derived_keys):
    """True when ``table`` gives every key of ``direct``; else it must give every key of ``derived_keys``."""
    has_direct = all(k in table for k in direct)
    if not has_direct and not all(k in table for k in derived_keys):
        raise ConfigError(f"mesh: give {' and '.join(direct)}, or {' and '.join(derived_keys)}")
    return has_direct


def mesh_parameters(m: dict, train, gears: dict, operating, folder, fault_table=None):
    """The :class:`~epicycle.model.mesh.MeshParameters` of a configuration's ``[mesh]`` table (validated
    values), its ``[gears]`` table, train and operating point, and its ``[fault]`` table (or None)."""
    N = train.n_planets
    law = stiffness_law(m, gears, train, operating, folder)
    if law.k_sp is not None:
        k_sp, k_rp = law.k_sp, law.k_rp
    elif _either(m, ("stiffness_sun_planet_N_per_m", "stiffness_ring_planet_N_per_m"),
                 ("contact_ratio", "single_tooth_stiffness_N_per_mm_um")):
        k_sp, k_rp = m["stiffness_sun_planet_N_per_m"], m["stiffness_ring_planet_N_per_m"]
    else:   # Eq. (10); k' in N/(mm um) = 1e9 N/m^2
        kp = m["single_tooth_stiffness_N_per_mm_um"] * 1e9
        k_sp = float(mean_mesh_stiffness(m["contact_ratio"], kp, train.face_width_sun))
        k_rp = float(mean_mesh_stiffness(m["contact_ratio"], kp, train.face_width_ring))
    if _either(m, ("damping_sun_planet_Ns_per_m", "damping_ring_planet_Ns_per_m"), ("damping_ratio",)):
        c_sp, c_rp = m["damping_sun_planet_Ns_per_m"], m["damping_ring_planet_Ns_per_m"]
    else:   # Eq. (13)
        c_sp = float(mesh_damping(m["damping_ratio"], k_sp, train.mass_sun, train.mass_planet))
        c_rp = float(mesh_damping(m["damping_ratio"], k_rp, train.mass_planet))
    um = 1e-6
    phasing = m.get("phasing", "in-phase")
    if phasing not in ("in-phase", "parker-lin"):
        raise ConfigError(f"mesh.phasing = {phasing!r}: not known (accepted: 'in-phase', 'parker-lin')")
    extra = parker_lin_phases(train.teeth_sun, N) if phasing == "parker-lin" else np.zeros(N)

    def deg(key):
        vals = m[key] if isinstance(m.get(key), list) else [m.get(key, 0.0)] * N
        return [math.radians(v) + float(x) for v, x in zip(vals, extra)]
    def per(key):                         # [um] -> [m]: a number, or one value per planet
        v = m.get(key, 0.0)
        return tuple(x * um for x in v) if isinstance(v, list) else v * um
    for key in ("error_phase_sun_planet_deg", "error_phase_ring_planet_deg",
                "stiffness_phase_sun_planet_deg", "stiffness_phase_ring_planet_deg",
                "half_backlash_sun_planet_um", "half_backlash_ring_planet_um",
                "error_amplitude_sun_planet_um", "error_amplitude_ring_planet_um", "pin_position_error_um"):
        if isinstance(m.get(key), list) and len(m[key]) != N:
            raise ConfigError(f"mesh.{key}: {len(m[key])} values for {N} planets (accepted: one value or {N})")
    fault, tables = None, None
    if fault_table is not None:
        fault = tooth_fault(fault_table)
        phases = deg("stiffness_phase_sun_planet_deg") + deg("stiffness_phase_ring_planet_deg")
        tables, (k_sp, k_rp) = faulted_tables(fault, law.model, gears, train, phases,
                                              m.get("stiffness_table_points", 1024))
        # the means of the same samples the tables are relative to (the damping of Eq. (13) then
        # follows them too)
        c_sp = float(mesh_damping(m["damping_ratio"], k_sp, train.mass_sun, train.mass_planet)) \
            if "damping_ratio" in m else c_sp
        c_rp = float(mesh_damping(m["damping_ratio"], k_rp, train.mass_planet)) if "damping_ratio" in m else c_rp
    return MeshParameters(
        fault=fault, fault_tables=tables,
        k_sp=k_sp, k_rp=k_rp, c_sp=c_sp, c_rp=c_rp,
        B_sp=per("half_backlash_sun_planet_um"), B_rp=per("half_backlash_ring_planet_um"),
        E_sp=per("error_amplitude_sun_planet_um"), E_rp=per("error_amplitude_ring_planet_um"),
        n_planets=N, amplitude_ratio=m.get("stiffness_amplitude_ratio", 0.5),
        n_harmonics=m.get("stiffness_harmonics", 3),
        phase_sp=tuple(deg("stiffness_phase_sun_planet_deg")), phase_rp=tuple(deg("stiffness_phase_ring_planet_deg")),
        error_phase_sp=tuple(deg("error_phase_sun_planet_deg")), error_phase_rp=tuple(deg("error_phase_ring_planet_deg")),
        pin_errors=tuple(v * um for v in pin) if isinstance(pin := m.get("pin_position_error_um", 0.0), list)
        else (pin * um,) * N,
        curve_sp=law.curve_sp, curve_rp=law.curve_rp, table_points=m.get("stiffness_table_points", 1024),
        stiffness_model=law.model, stiffness_notes=law.notes)

