"""Static analysis of a carrier plate: post shifts, stresses, stress intensity factors (Table 4).

:func:`analyse_plate` solves one crack length; :func:`analyse_carrier` runs a list of lengths on
the case runner (each length a :class:`CarrierFECase`), with an on-disk cache keyed by a hash of
the geometry, and returns a :class:`CarrierFEResult`: the shift table in the format that
``crack.shift_table`` reads, its cubic fit (Eq. (14)) and the post stiffnesses of the
compliant-post model.

References
----------
Fan L, Wang S, Wang X, Han F, Lyu H. Chin J Aeronaut 2016;29(3). Section 3.2, Tables 3-4, Eq. (14).
"""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from epicycle.carrier.geometry import STRESS_CLEARANCE, CarrierPlate

__all__ = ["PlateSolution", "CarrierFECase", "CarrierFEResult", "analyse_plate", "analyse_carrier",
           "default_cache_dir", "FE_MODEL_VERSION"]

#: Bumped whenever a change alters the numbers (it is part of the cache key).
FE_MODEL_VERSION = 2

RIM, HUB, POST0, HOLE0 = 1, 2, 10, 100


@dataclass
class PlateSolution:
    """One static solve.

    ``shift_deg`` (N,): each post's angular shift about the carrier axis [deg] (tangential
    displacement of its centre over r_c, along the load); ``hub_rotation_deg``; ``sif`` (n_tips, 2):
    (K_I, K_II) [Pa m^0.5] at each free tip; ``tips`` (n_tips, 2) [m]; ``max_von_mises`` [Pa] (element
    means, beyond :data:`STRESS_CLEARANCE` of the crack's ends, where the field is singular); the
    fields for figures: ``p`` nodes [m], ``t`` triangles, ``u`` nodal displacement [m],
    ``von_mises`` per element [Pa]; ``n_dofs``; ``closed_fraction`` the share of crack-face node
    pairs in contact, ``tip_closed`` (n_tips,) whether the pair next to each tip is.
    """

    length: float
    shift_deg: np.ndarray
    hub_rotation_deg: float
    sif: np.ndarray
    tips: np.ndarray
    sif_radius: np.ndarray
    max_von_mises: float
    p: np.ndarray
    t: np.ndarray
    u: np.ndarray
    von_mises: np.ndarray
    n_dofs: int
    crack_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    closed_fraction: float = 0.0
    tip_closed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def to_netcdf(self, path, plate=None):
        """The field as netCDF: nodes, triangles, displacement [m], von Mises stress [Pa] per triangle."""
        import xarray as xr
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        ds = xr.Dataset(
            {"x": ("node", self.p[:, 0], {"units": "m"}), "y": ("node", self.p[:, 1], {"units": "m"}),
             "u_x": ("node", self.u[:, 0], {"units": "m"}), "u_y": ("node", self.u[:, 1], {"units": "m"}),
             "triangles": (("triangle", "vertex"), self.t.astype("int32")),
             "von_mises": ("triangle", self.von_mises, {"units": "Pa"}),
             "shift_deg": ("post", self.shift_deg, {"units": "deg"})},
            attrs={"crack_length_mm": self.length * 1e3, "hub_rotation_deg": self.hub_rotation_deg,
                   "n_dofs": self.n_dofs, "geometry": plate.digest() if plate is not None else "",
                   "analysis": plate.analysis if plate is not None else "",
                   "title": "epicycle carrier-fe: one static solve (displacement of the mesh vertices; for the "
                            "solid analysis, of the mid-plane)"})
        ds.to_netcdf(path)
        return Path(path)

    def to_npz(self, path):
        """The solution's arrays and their checksum (:meth:`from_npz` verifies it)."""
        arrays = {k: np.asarray(v) for k, v in self.__dict__.items()}
        np.savez_compressed(path, _checksum=np.array(_npz_checksum(arrays)), **arrays)

    @classmethod
    def from_npz(cls, path):
        """A solution written by :meth:`to_npz`; ValueError when its checksum does not match (an
        entry edited, scaled, truncated or written by something else) or a field is missing."""
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        stored = str(d.pop("_checksum", ""))
        if stored != _npz_checksum(d):
            raise ValueError("the entry's checksum does not match its values")
        for k in ("length", "hub_rotation_deg", "max_von_mises", "closed_fraction"):
            d[k] = float(d[k])
        d["n_dofs"] = int(d["n_dofs"])
        return cls(**d)


def _npz_checksum(arrays: dict) -> str:
    import hashlib
    h = hashlib.blake2b(digest_size=16)
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode() + b"\0" + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()


def plate_mesh(plate: CarrierPlate, crack=None):
    """The plate's mesh (a :class:`~epicycle.carrier.meshing.CrackedMesh`) with ``crack`` cut open."""
    from epicycle.carrier.meshing import CrackLine, SizeField, circle_loop, mesh_domain

    fine = []                      # refined like a tip: the free tips, and where the crack meets a post
    if crack is not None:
        if crack.free_start:
            fine.append(crack.points[0])
        if crack.free_end:
            fine.append(crack.points[-1])
        for q in crack.points:
            if np.any(np.abs(np.hypot(*(plate.post_centers() - q).T) - plate.post_radius) < 1e-9 * plate.outer_radius):
                fine.append(q)
    size = SizeField(plate.mesh_size, plate.tip_size, np.asarray(fine).reshape(-1, 2))
    outer = circle_loop((0.0, 0.0), plate.outer_radius, size, RIM)
    loops = [circle_loop((0.0, 0.0), plate.hub_radius, size, HUB, hole=True)]
    rigid = plate.post_model == "rigid"
    for k, c in enumerate(plate.post_centers(), start=1):
        start = 0.0
        if crack is not None:                         # a crack that touches this post starts a vertex there
            for q in crack.points:
                if abs(np.hypot(*(q - c)) - plate.post_radius) < 1e-9 * plate.outer_radius:
                    start = math.atan2(q[1] - c[1], q[0] - c[0])
        loops.append(circle_loop(c, plate.post_radius, size, POST0 + k, hole=rigid, start_angle=start,
                                 regular=not rigid))          # an elastic disc: its centroid on the centre
    for i, c in enumerate(plate.hole_centers(), start=1):
        loops.append(circle_loop(c, plate.hole_radius, size, HOLE0 + i, hole=True))
    cracks = [] if crack is None else [CrackLine(crack.points, crack.free_start, crack.free_end)]
    mesh = mesh_domain(outer, loops, cracks, size)
    if not rigid:                 # elastic posts: region k = the triangles inside post k's circle
        cen = mesh.p[mesh.t].mean(axis=1)
        region = np.zeros(len(mesh.t), dtype=int)
        for k, c in enumerate(plate.post_centers(), start=1):
            region[np.hypot(*(cen - c).T) < plate.post_radius] = k
        mesh = replace(mesh, region=region)
    return mesh


def analyse_plate(plate: CarrierPlate, length: float) -> PlateSolution:
    """Solve the plate with a crack of ``length`` [m] at ``plate.crack_post`` (0: uncracked)."""
    from epicycle.carrier.elasticity import RigidInsert, solve_plane_stress
    from epicycle.carrier.fracture import tip_stress_intensities

    crack = plate.crack_path(length)
    mesh = plate_mesh(plate, crack)
    if plate.analysis == "solid":
        return _analyse_solid(plate, length, mesh, crack)
    clamped = plate.hub_constraint == "clamped"
    inserts = [RigidInsert(HUB, (0.0, 0.0), spring=(0.0, 0.0, 0.0 if clamped else plate.hub_torsional_stiffness),
                           fixed=(True, True, clamped))]
    F = plate.post_load
    centers = plate.post_centers()
    region_E, region_loads = None, ()
    if plate.post_model == "rigid":
        for k, c in enumerate(centers, start=1):
            et = plate.tangential(k)
            inserts.append(RigidInsert(POST0 + k, tuple(c), load=(F * et[0], F * et[1], 0.0)))
    else:
        region_E = {k: plate.post_youngs_modulus for k in range(1, plate.n_posts + 1)}
        region_loads = [(k, tuple(F * plate.tangential(k))) for k in range(1, plate.n_posts + 1)]
    sol = solve_plane_stress(mesh, plate.youngs_modulus, plate.poisson_ratio, plate.thickness, inserts,
                             region_E=region_E, region_loads=region_loads, contact=plate.crack_face_contact)
    if plate.post_model == "rigid":             # the centre's tangential displacement over r_c
        tang = np.array([sol.insert_motion[k, :2] @ plate.tangential(k) for k in range(1, plate.n_posts + 1)])
        shift = np.rad2deg(tang / plate.post_circle_radius)
    else:
        shift = np.rad2deg(_region_mean_rotation(sol, plate.n_posts))
    sif, radii = tip_stress_intensities(sol, mesh, crack.points if crack is not None else None, plate.tip_size)
    tips = [tip for tip, _ in mesh.tips]
    _, vm = sol.element_stress()
    return PlateSolution(length=float(length), shift_deg=shift,
                         hub_rotation_deg=float(np.rad2deg(sol.insert_motion[0, 2])),
                         sif=np.asarray(sif).reshape(-1, 2), tips=np.asarray(tips).reshape(-1, 2),
                         sif_radius=np.asarray(radii), max_von_mises=_peak_away_from_singular_points(mesh, vm, crack),
                         p=mesh.p, t=mesh.t,
                         u=sol.nodal_displacement(), von_mises=vm, n_dofs=int(sol.basis.N),
                         crack_points=np.zeros((0, 2)) if crack is None else crack.points,
                         **_contact_fields(sol, mesh))


def _peak_away_from_singular_points(mesh, vm, crack) -> float:
    """The largest element von Mises stress [Pa] whose centroid lies beyond :data:`STRESS_CLEARANCE`
    from both ends of the crack (all elements without a crack)."""
    vm = np.asarray(vm, float)
    if crack is None or len(crack.points) == 0:
        return float(vm.max())
    cen = mesh.p[mesh.t].mean(axis=1)
    ends = np.asarray([crack.points[0], crack.points[-1]], float)
    d = np.min(np.hypot(cen[:, None, 0] - ends[None, :, 0], cen[:, None, 1] - ends[None, :, 1]), axis=1)
    far = d > STRESS_CLEARANCE
    return float(vm[far].max()) if np.any(far) else float(vm.max())


def _contact_fields(sol, mesh) -> dict:
    """The crack faces' state: the share of face pairs closed, and for each tip whether the face
    pair nearest to it is closed (K_I is then 0 up to the discretisation)."""
    c = sol.contact
    if c is None or not len(c.closed):
        return {"closed_fraction": np.float64(0.0), "tip_closed": np.zeros(len(mesh.tips), dtype=bool)}
    near = [bool(c.closed[int(np.argmin(np.hypot(*(c.pairs.position - tip).T)))]) for tip, _ in mesh.tips]
    return {"closed_fraction": np.float64(c.closed_fraction), "tip_closed": np.asarray(near, dtype=bool)}


def _analyse_solid(plate, length, mesh, crack):
    """The plate as an extruded 3-D solid: posts loaded at their load height (force and moment)."""
    from epicycle.carrier.solid import RigidInsert3D, solve_solid
    clamped = plate.hub_constraint == "clamped"
    inserts = [RigidInsert3D(HUB, (0.0, 0.0, 0.0), spring=(0.0,) * 5 + (0.0 if clamped else plate.hub_torsional_stiffness,),
                             fixed=(True,) * 5 + (clamped,))]
    h = plate.post_load_height
    for k, c in enumerate(plate.post_centers(), start=1):
        F = plate.post_load * np.array([*plate.tangential(k), 0.0])
        inserts.append(RigidInsert3D(POST0 + k, (c[0], c[1], 0.0), load=tuple(F) + tuple(np.cross([0.0, 0.0, h], F))))
    sol = solve_solid(mesh, plate.thickness, plate.layers, plate.youngs_modulus, plate.poisson_ratio, inserts)
    shift = np.array([sol.point_motion(k, (c[0], c[1], h))[:2] @ plate.tangential(k)
                      for k, c in enumerate(plate.post_centers(), start=1)]) / plate.post_circle_radius
    vm = sol.column_von_mises(plate.youngs_modulus, plate.poisson_ratio, len(mesh.t), plate.layers)
    return PlateSolution(length=float(length), shift_deg=np.rad2deg(shift),
                         hub_rotation_deg=float(np.rad2deg(sol.insert_motion[0, 5])),
                         sif=np.zeros((0, 2)), tips=np.zeros((0, 2)), sif_radius=np.zeros(0),
                         max_von_mises=_peak_away_from_singular_points(mesh, vm, crack), p=mesh.p, t=mesh.t,
                         u=sol.midplane_displacement(len(mesh.p),
                                                                                                       plate.layers),
                         von_mises=vm, n_dofs=sol.n_dofs,
                         crack_points=np.zeros((0, 2)) if crack is None else crack.points)


def _region_mean_rotation(sol, n_posts):
    """Each elastic post's rotation about the carrier axis [rad]: the area mean of (x u_y - y u_x) / |x|^2
    over its disc (exactly theta for a rigid rotation theta, whatever the disc's discretised shape)."""
    from skfem import Basis
    out = np.zeros(n_posts)
    for k in range(1, n_posts + 1):
        elems = np.flatnonzero(sol.mesh.region == k)
        rb = Basis(sol.basis.mesh, sol.basis.elem, elements=elems, intorder=4)
        u = np.asarray(rb.interpolate(sol.u))                   # (2, ne, nq)
        x = np.asarray(rb.global_coordinates())
        w = rb.dx
        out[k - 1] = float(np.sum((x[0] * u[1] - x[1] * u[0]) / (x[0] ** 2 + x[1] ** 2) * w) / w.sum())
    return out


def default_cache_dir() -> Path:
    base = os.environ.get("EPICYCLE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "epicycle")
    return Path(base) / "carrier-fe"


def _finite(sol, plate) -> bool:
    """A solution whose shifts, hub rotation and peak stress are finite, one shift per post."""
    shift = np.asarray(sol.shift_deg, dtype=float)
    return (shift.shape == (plate.n_posts,) and bool(np.all(np.isfinite(shift)))
            and math.isfinite(sol.hub_rotation_deg) and math.isfinite(sol.max_von_mises))


def _valid_entry(sol, plate, length):
    """A cache entry if it is this plate's at this length, finite and of the right shape; else
    ValueError (the caller recomputes it)."""
    if not (isinstance(sol.length, float) and abs(sol.length - length) <= 1e-9 * max(1.0, abs(length))):
        raise ValueError("a cache entry of another length")
    if not _finite(sol, plate):
        raise ValueError("a cache entry with non-finite values")
    return sol


def _cache_file(cache_dir, plate, length):
    return Path(cache_dir) / f"v{FE_MODEL_VERSION}-{plate.digest()}-{round(length * 1e9):d}nm.npz"


@dataclass(frozen=True)
class CarrierFECase:
    """One crack length of a carrier-plate analysis (a case for :func:`epicycle.studies.runner.run_cases`)."""

    plate: CarrierPlate
    length: float

    def run(self) -> PlateSolution:
        with np.errstate(all="ignore"):          # a singular system is judged after, by its shifts
            return analyse_plate(self.plate, self.length)


def calibrated_hub_stiffness(plate: CarrierPlate, target_deg: float) -> float:
    """Hub torsional stiffness [N m/rad] that makes the uncracked post shift ``target_deg``.

    The posts' shift is the hub's rotation N F r_c / k_hub plus the plate's own deformation with the
    hub clamped (superposition), so one clamped solve gives k_hub exactly.
    """
    from epicycle.errors import ConfigError
    own = float(np.mean(analyse_plate(plate.replace(hub_constraint="clamped"), 0.0).shift_deg))
    if own >= target_deg:
        raise ConfigError(f"target shift {target_deg:g} deg: the clamped plate alone shifts {own:.4g} deg "
                          f"(accepted: more than that)")
    return plate.n_posts * plate.post_load * plate.post_circle_radius / math.radians(target_deg - own)


@dataclass
class CarrierFEResult:
    """The shift table of a carrier plate over crack lengths, and what the crack models take from it.

    ``lengths_mm`` (L,); ``shift_deg`` (L, N) each post's shift [deg]; ``hub_rotation_deg`` (L,);
    ``sif`` (L, 2, 2): (K_I, K_II) [Pa m^0.5] at the crack's start and end tips (NaN where that end
    is not a free tip; for the tangent path the start is the hub-side tip); ``solutions``: the
    :class:`PlateSolution` of every length; ``law``: the cubic fit of the cracked post's extra
    shift (Eq. (14)); ``cached``: how many lengths came from the cache; ``seconds``: wall time.
    """

    plate: CarrierPlate
    lengths_mm: np.ndarray
    shift_deg: np.ndarray
    hub_rotation_deg: np.ndarray
    sif: np.ndarray
    max_von_mises: np.ndarray
    solutions: list
    law: object
    cached: int = 0
    seconds: float = 0.0

    @property
    def post_stiffness(self) -> np.ndarray:
        """(L, N) tangential stiffness of each post [N/m], F / (r_c shift): straight from the table."""
        return self.plate.post_load / (self.plate.post_circle_radius * np.deg2rad(self.shift_deg))

    @property
    def model_post_stiffness(self) -> np.ndarray:
        """(L,) the cracked post's stiffness [N/m] in the compliant-post model (from the fitted law)."""
        from epicycle.model.crack import post_stiffness
        k = self.plate.crack_post - 1
        return post_stiffness(self.lengths_mm, self.law, self.plate.post_circle_radius, self.plate.post_load,
                              float(self.shift_deg[self._i0, k]))

    @property
    def _i0(self) -> int:
        return int(np.argmin(np.abs(self.lengths_mm)))

    def contact_warnings(self) -> list:
        """Lengths and tips where the crack faces press together at the tip.

        With ``crack_face_contact`` (the default): where the face pair next to the tip is closed
        (K_I there is 0 up to the discretisation).  Without: where K_I < 0, i.e. where the faces of
        the open-crack solve pass through each other and its compliance is overstated.
        """
        out = []
        for i, (l, sol) in enumerate(zip(self.lengths_mm, self.solutions)):
            closed = _closed_by_end(sol)
            for j, name in enumerate(("start", "end")):
                if not np.isfinite(self.sif[i, j, 0]):
                    continue
                if (closed[j] if self.plate.crack_face_contact else self.sif[i, j, 0] < 0):
                    out.append((float(l), name))
        return out

    @property
    def closed_fraction(self) -> np.ndarray:
        """(L,) share of the crack faces' node pairs in contact at each length."""
        return np.array([float(s.closed_fraction) for s in self.solutions])

    def shift_table_text(self) -> str:
        p = self.plate
        head = [f"# epicycle carrier-fe: post shift [deg] about the carrier axis, crack at post {p.crack_post}",
                f"# post_force_N = {p.post_load:.10g}",
                f"# post_circle_radius_mm = {p.post_circle_radius * 1e3:.10g}",
                f"# geometry = {p.digest()}",
                "crack_length_mm," + ",".join(f"post{k}" for k in range(1, p.n_posts + 1))]
        rows = [f"{l:.6g}," + ",".join(f"{v:.9g}" for v in s) for l, s in zip(self.lengths_mm, self.shift_deg)]
        return "\n".join(head + rows) + "\n"

    def summary(self) -> dict:
        p = self.plate
        return {
            "geometry": p.digest(), "n_posts": p.n_posts, "crack_post": p.crack_post, "post_model": p.post_model,
            "post_load_N": p.post_load, "lengths_mm": self.lengths_mm, "shift_deg": self.shift_deg,
            "hub_rotation_deg": self.hub_rotation_deg,
            "K_I_MPa_sqrt_m": self.sif[:, :, 0] / 1e6, "K_II_MPa_sqrt_m": self.sif[:, :, 1] / 1e6,
            "max_von_mises_MPa": self.max_von_mises / 1e6, "stress_clearance_mm": STRESS_CLEARANCE * 1e3,
            "shift_law_coefficients_deg": list(self.law.coefficients_deg),
            "post_stiffness_N_per_m": self.post_stiffness, "model_post_stiffness_N_per_m": self.model_post_stiffness,
            "crack_face_contact": p.crack_face_contact, "closed_fraction": self.closed_fraction,
            "contact": [{"length_mm": l, "tip": t} for l, t in self.contact_warnings()],
            "n_dofs": [s.n_dofs for s in self.solutions], "cached": self.cached, "seconds": self.seconds,
        }

    def write(self, out_dir, figures=True) -> dict:
        """Write shift_table.csv, shift_law.json, post_stiffness.csv, sif.csv and (with
        ``figures``) mesh, deformed shape, stress and shift-curve figures; returns {name: path}."""
        from epicycle.strict_json import dumps
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files = {"shift_table": out / "shift_table.csv", "shift_law": out / "shift_law.json",
                 "post_stiffness": out / "post_stiffness.csv", "sif": out / "sif.csv"}
        files["shift_table"].write_text(self.shift_table_text())
        a1, a2, a3 = self.law.coefficients_deg
        files["shift_law"].write_text(dumps({
            "law": "a_f = a1 l^3 + a2 l^2 + a3 l [deg], l [mm] (Fan et al. 2016, Eq. (14))",
            "a1": a1, "a2": a2, "a3": a3, "post": self.plate.crack_post,
            "shift0_deg": float(self.shift_deg[self._i0, self.plate.crack_post - 1]),
            "max_length_mm": float(self.lengths_mm.max()), "geometry": self.plate.digest()}, indent=2) + "\n")
        N = self.plate.n_posts
        lines = ["crack_length_mm," + ",".join(f"post{k}_N_per_m" for k in range(1, N + 1)) + ",model_cracked_post_N_per_m"]
        for l, k, km in zip(self.lengths_mm, self.post_stiffness, self.model_post_stiffness):
            lines.append(f"{l:.6g}," + ",".join(f"{v:.9g}" for v in k) + f",{km:.9g}")
        files["post_stiffness"].write_text("\n".join(lines) + "\n")
        lines = ["crack_length_mm,tip,K_I_MPa_sqrt_m,K_II_MPa_sqrt_m"]
        for l, s in zip(self.lengths_mm, self.sif):
            for name, (k1, k2) in zip(("start", "end"), s):
                if np.isfinite(k1):
                    lines.append(f"{l:.6g},{name},{k1 / 1e6:.6g},{k2 / 1e6:.6g}")
        files["sif"].write_text("\n".join(lines) + "\n")
        for sol in self.solutions:
            name = f"field_{sol.length * 1e3:07.3f}mm"
            files[name] = sol.to_netcdf(out / "fields" / f"{name}.nc", self.plate)
        if figures:
            from epicycle.carrier import plotting
            for name, fig in plotting.carrier_figures(self).items():
                path = out / f"{name}.png"
                fig.savefig(path, dpi=110)
                files[name] = path
        return files


def _closed_by_end(sol: PlateSolution) -> np.ndarray:
    out = np.zeros(2, dtype=bool)
    pts = sol.crack_points
    for tip, c in zip(sol.tips, np.asarray(sol.tip_closed, dtype=bool).reshape(-1)):
        out[0 if len(pts) and np.allclose(tip, pts[0]) else 1] = c
    return out


def _sif_by_end(sol: PlateSolution) -> np.ndarray:
    out = np.full((2, 2), np.nan)
    pts = sol.crack_points
    for tip, k in zip(sol.tips, sol.sif):
        j = 0 if len(pts) and np.allclose(tip, pts[0]) else 1
        out[j] = k
    return out


def analyse_carrier(plate: CarrierPlate, lengths_mm, *, workers=None, scheduler=None, progress=True,
                    cache_dir=None, use_cache=True) -> CarrierFEResult:
    """Analyse ``plate`` at every crack length [mm] on the case runner (cached by geometry hash).

    Raises
    ------
    ConfigError
        A length the crack path cannot hold (before anything runs), or a singular system (a crack
        that cuts part of the plate free: non-finite shifts are never written nor cached).
    RuntimeError
        A length whose solve failed (its message names the length).
    """
    import time

    from epicycle.errors import ConfigError
    from epicycle.model.crack import fit_shift_law
    from epicycle.studies.runner import run_cases
    t0 = time.perf_counter()
    plate = plate.validate()
    lengths = np.asarray(lengths_mm, dtype=float)
    if lengths.ndim != 1 or len(lengths) < 4 or not np.all(np.isfinite(lengths)) or np.any(lengths < 0):
        raise ConfigError("--lengths: expected at least 4 finite crack lengths >= 0 mm (a cubic fit needs 4)")
    if not np.any(lengths == 0):
        raise ConfigError("--lengths: needs 0 mm (the uncracked plate the shift law is measured from)")
    for l in lengths:
        plate.crack_path(l * 1e-3)                       # refuses a length the path cannot hold
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    sols: list = [None] * len(lengths)
    if use_cache:
        for i, l in enumerate(lengths):
            f = _cache_file(cache, plate, l * 1e-3)
            if f.is_file():
                try:
                    sols[i] = _valid_entry(PlateSolution.from_npz(f), plate, l * 1e-3)
                except (OSError, ValueError, KeyError, EOFError, TypeError, zipfile.BadZipFile):
                    sols[i] = None                       # a damaged entry is recomputed
    n_cached = sum(s is not None for s in sols)
    todo = [i for i, s in enumerate(sols) if s is None]
    outcomes = run_cases([CarrierFECase(plate, lengths[i] * 1e-3) for i in todo], workers=workers,
                         scheduler=scheduler, progress=progress and bool(todo), desc="carrier-fe")
    for i, out in zip(todo, outcomes):
        if not out.ok:
            raise RuntimeError(f"carrier-fe: crack length {lengths[i]:g} mm failed: {out.error}")
        if not _finite(out.value, plate):
            raise ConfigError(f"[carrier] at crack length {lengths[i]:g} mm: the finite-element system is singular "
                              "(its post shifts are not finite: the crack cuts a part of the plate free, or the mesh is "
                              "degenerate); change carrier.crack_polyline_mm or the mesh size")
        sols[i] = out.value
        if use_cache:
            cache.mkdir(parents=True, exist_ok=True)
            f = _cache_file(cache, plate, lengths[i] * 1e-3)
            tmp = f.with_name(f.name + f".{os.getpid()}.tmp.npz")
            out.value.to_npz(tmp)
            os.replace(tmp, f)                           # atomic: a reader never sees half a file
    shift = np.stack([s.shift_deg for s in sols])
    law = fit_shift_law(lengths, shift, plate.crack_post, source=f"epicycle carrier-fe {plate.digest()}")
    return CarrierFEResult(plate, lengths, shift, np.array([s.hub_rotation_deg for s in sols]),
                           np.stack([_sif_by_end(s) for s in sols]), np.array([s.max_von_mises for s in sols]),
                           sols, law, n_cached, time.perf_counter() - t0)
