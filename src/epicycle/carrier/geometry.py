"""The parametric carrier plate: posts, hub, rim, lightening holes and the crack path.

Coordinates are in the carrier frame [m]; post k (1..N) sits at angle psi_k = -2 pi (k - 1) / N
(clockwise numbering seen from the top, as the planets of the dynamic model) on the post circle.
Each post carries the planet's reaction as a tangential force along +e_theta (the direction the
planets drive the carrier).  The *leading* side of a post is its +e_theta side, the side the force
points to (the paper's "side of forces"); the *trailing* side is the other.

The crack follows the paper's description (Fan et al. 2016, section 3.1): through the thickness,
starting in the post-to-plate radius on the loaded side and growing at both ends along the common
tangent of the post circle and the hub circle, one end towards the hub and the other towards the
rim ("hub-to-rim damage" in the worst case).  A user polyline replaces that path if given.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from epicycle.errors import ConfigError

__all__ = ["borrowed_plate_values", "CarrierPlate", "CrackPath", "carrier_from_config", "POST_MODELS", "CRACK_SIDES", "HUB_CONSTRAINTS",
           "ANALYSES", "FAN2016_HUB_STIFFNESS", "SOLID_MESH_SIZE", "SOLID_TIP_SIZE"]

POST_MODELS = ("rigid", "elastic")
ANALYSES = ("plane-stress", "solid")
CRACK_SIDES = ("trailing", "leading")
HUB_CONSTRAINTS = ("torsional-spring", "clamped")
CRACK_PATHS = ("tangent", "polyline")

#: Hub torsional stiffness [N m/rad] that gives the fan2016 carrier Table 4's uncracked 0.17 deg
#: (computed by ``CarrierPlate.calibrated_hub_stiffness``; tests/unit/carrier/test_carrier_fe.py re-derives it).
FAN2016_HUB_STIFFNESS = 1.082e6


@dataclass(frozen=True)
class CrackPath:
    """A crack polyline [m] (first point to last) and which of its ends are free tips."""

    points: np.ndarray
    free_start: bool
    free_end: bool
    length: float


@dataclass(frozen=True)
class CarrierPlate:
    """A carrier plate in plane stress, SI units.

    Defaults are the ``fan2016`` carrier: the paper gives only the post circle (r_c), the post
    count, the load (5,290 N per post) and the material (structural steel); every other dimension is
    an assumption (docs/carrier_fe.md), and the hub's torsional stiffness is chosen so that the
    uncracked shift is Table 4's 0.17 deg.

    Parameters
    ----------
    n_posts : int
        Number of posts N (= planets).
    post_circle_radius : float
        r_c [m].
    post_radius, hub_radius, outer_radius, thickness : float
        [m].
    youngs_modulus : float
        E [Pa]; ``poisson_ratio`` nu.
    post_model : {"rigid", "elastic"}
        Posts as rigid inserts (a hole whose edge moves rigidly) or elastic discs of
        ``post_youngs_modulus`` loaded uniformly.
    hub_constraint : {"torsional-spring", "clamped"}
        The hub edge is rigid and held in translation; it turns against ``hub_torsional_stiffness``
        [N m/rad] (the twist of the hub shaft up to its constraint, Table 3 "on the top of hub") or
        not at all.
    post_load : float
        Tangential force on each post [N].
    hole_count, hole_radius, hole_circle_radius : lightening holes midway between posts.
    crack_post : int
        Cracked post (1..N).
    crack_side : {"trailing", "leading"}
    crack_inward_fraction : float or None
        Share of the length grown towards the hub; ``None``: in proportion to the two path lengths,
        so that both ends reach hub and rim together.
    crack_polyline : (k, 2) array or None
        A user crack path [m], carrier frame; a crack of length l is its first l metres.
    analysis : {"plane-stress", "solid"}
        Plane stress (P2 triangles), or the plate as a 3-D solid (the plane mesh extruded into
        ``layers`` layers of P2 tetrahedra) with the post load at ``post_load_height`` [m] above the
        mid-plane, so that its moment tilts the post with the plate's bending.
    mesh_size, tip_size : float
        Target element edge [m] far away and at the crack tips.
    min_ligament : float
        Closest a crack tip may come to another boundary [m].
    crack_face_contact : bool
        Frictionless contact between the crack faces (plane stress): faces that the load presses
        together close instead of passing through each other.  False: the linear open-crack solve.
    """

    n_posts: int = 5
    post_circle_radius: float = 0.116875
    post_radius: float = 0.020
    hub_radius: float = 0.045
    outer_radius: float = 0.170
    thickness: float = 0.012
    youngs_modulus: float = 200e9
    poisson_ratio: float = 0.3
    post_model: str = "rigid"
    post_youngs_modulus: float = 200e9
    hub_constraint: str = "torsional-spring"
    hub_torsional_stiffness: float = FAN2016_HUB_STIFFNESS
    post_load: float = 5290.0
    hole_count: int = 0
    hole_radius: float = 0.015
    hole_circle_radius: float = 0.100
    crack_post: int = 1
    crack_side: str = "leading"
    crack_inward_fraction: float | None = None
    crack_polyline: tuple | None = None
    analysis: str = "plane-stress"
    layers: int = 2
    post_load_height: float = 0.028
    mesh_size: float = 0.006
    tip_size: float = 0.0005
    min_ligament: float = 0.002
    crack_face_contact: bool = True

    # ---------------------------------------------------------------- positions
    def post_angles(self) -> np.ndarray:
        return -2 * np.pi * np.arange(self.n_posts) / self.n_posts

    def post_centers(self) -> np.ndarray:
        a = self.post_angles()
        return self.post_circle_radius * np.stack([np.cos(a), np.sin(a)], axis=1)

    def hole_centers(self) -> np.ndarray:
        if self.hole_count == 0:
            return np.zeros((0, 2))
        a = self.post_angles()[0] - np.pi / self.n_posts - 2 * np.pi * np.arange(self.hole_count) / self.hole_count
        return self.hole_circle_radius * np.stack([np.cos(a), np.sin(a)], axis=1)

    def tangential(self, k) -> np.ndarray:
        a = self.post_angles()[k - 1]
        return np.array([-math.sin(a), math.cos(a)])

    # ---------------------------------------------------------------- checks
    def validate(self) -> "CarrierPlate":
        """Refuse impossible geometry with one line naming the field."""
        N, rc, rp, rh, ro = self.n_posts, self.post_circle_radius, self.post_radius, self.hub_radius, self.outer_radius
        mm = 1e3
        if rc - rp <= rh:
            raise ConfigError(f"carrier.post_radius_mm = {rp * mm:g}: the posts overlap the hub (post circle "
                              f"{rc * mm:g} mm - post radius {rp * mm:g} mm <= hub radius {rh * mm:g} mm)")
        if rc + rp >= ro:
            raise ConfigError(f"carrier.outer_radius_mm = {ro * mm:g}: the posts reach past the rim "
                              f"(post circle + post radius = {(rc + rp) * mm:g} mm; accepted: more)")
        if N > 1 and 2 * rp >= 2 * rc * math.sin(math.pi / N):
            raise ConfigError(f"carrier.post_radius_mm = {rp * mm:g}: neighbouring posts overlap (accepted: "
                              f"< {rc * math.sin(math.pi / N) * mm:.4g} mm for {N} posts on {rc * mm:g} mm)")
        if self.analysis not in ANALYSES:
            raise ConfigError(f"carrier.analysis = {self.analysis!r}: not known (accepted: {', '.join(ANALYSES)})")
        if self.analysis == "solid" and self.post_model != "rigid":
            raise ConfigError(f"carrier.post_model = {self.post_model!r}: the solid analysis takes rigid posts "
                              "(accepted: 'rigid' with carrier.analysis = 'solid')")
        if not isinstance(self.crack_face_contact, bool):
            raise ConfigError(f"carrier.crack_face_contact = {self.crack_face_contact!r}: not a boolean "
                              "(accepted: true, false)")
        if self.post_model not in POST_MODELS:
            raise ConfigError(f"carrier.post_model = {self.post_model!r}: not known (accepted: {', '.join(POST_MODELS)})")
        if self.hub_constraint not in HUB_CONSTRAINTS:
            raise ConfigError(f"carrier.hub_constraint = {self.hub_constraint!r}: not known "
                              f"(accepted: {', '.join(HUB_CONSTRAINTS)})")
        if self.crack_side not in CRACK_SIDES:
            raise ConfigError(f"carrier.crack_side = {self.crack_side!r}: not known (accepted: {', '.join(CRACK_SIDES)})")
        if not 1 <= self.crack_post <= N:
            raise ConfigError(f"carrier.crack_post = {self.crack_post}: out of range (accepted 1-{N})")
        if self.tip_size > self.mesh_size:
            default_tip = self.tip_size in (type(self).tip_size, SOLID_TIP_SIZE)
            if default_tip and self.mesh_size not in (type(self).mesh_size, SOLID_MESH_SIZE):
                raise ConfigError(f"carrier.mesh_size_mm = {self.mesh_size * mm:g}: smaller than carrier.tip_size_mm = "
                                  f"{self.tip_size * mm:g} (accepted: at least the tip size)")
            raise ConfigError(f"carrier.tip_size_mm = {self.tip_size * mm:g}: larger than carrier.mesh_size_mm = "
                              f"{self.mesh_size * mm:g} (accepted: at most the mesh size)")
        if self.mesh_size > 0.25 * (ro - rh):
            raise ConfigError(f"carrier.mesh_size_mm = {self.mesh_size * mm:g}: too coarse for the plate (accepted: "
                              f"at most a quarter of rim - hub = {0.25 * (ro - rh) * mm:g} mm)")
        if self.crack_polyline is None and not self.max_crack_length() > 0:
            raise ConfigError(f"carrier.min_ligament_mm = {self.min_ligament * mm:g}: leaves no room for a crack "
                              f"between post {self.crack_post} and the hub or rim (the longest crack would be "
                              f"{self.max_crack_length() * mm:.3g} mm; accepted: a ligament that leaves a positive length)")
        for i, c in enumerate(self.hole_centers()):
            d_post = np.min(np.hypot(*(self.post_centers() - c).T))
            r = float(np.hypot(*c))
            if (r - self.hole_radius <= rh + self.min_ligament or r + self.hole_radius >= ro - self.min_ligament
                    or d_post <= rp + self.hole_radius + self.min_ligament):
                raise ConfigError(f"carrier.lightening_hole_radius_mm = {self.hole_radius * mm:g}: hole {i + 1} "
                                  f"at {r * mm:g} mm touches the hub, the rim or a post (accepted: a ligament of "
                                  f"at least carrier.min_ligament_mm = {self.min_ligament * mm:g} mm)")
        return self

    # ---------------------------------------------------------------- crack path
    def tangent_path(self):
        """The paper's path at the cracked post: (T_p, unit direction outwards, inward length, outward length).

        T_p is the tangent point on the post circle; the path runs inwards towards the tangent point on
        the hub circle and outwards towards the rim (or the first lightening hole or post it meets),
        each end stopping where its distance to the nearest boundary (hub, rim, another post or a
        hole) falls to the minimum ligament.  (The hub is tangent to the path, so a ligament taken
        along the path would leave the tip s^2 / (2 r_hub) from the hub: 0.044 mm for 2 mm.)
        """
        k = self.crack_post
        P = self.post_centers()[k - 1]
        R, rp, rh = self.post_circle_radius, self.post_radius, self.hub_radius
        er = P / R
        et = self.tangential(k)
        side = -1.0 if self.crack_side == "trailing" else 1.0
        cb = (rh - rp) / R
        n = cb * er + side * math.sqrt(max(0.0, 1 - cb * cb)) * et
        Tp, Th = P + rp * n, rh * n
        d = (Tp - Th) / np.hypot(*(Tp - Th))
        inward = min(float(np.hypot(*(Tp - Th))), self._first_hit(Tp, -d, self.min_ligament))
        outward = self._first_hit(Tp, d, self.min_ligament)
        return Tp, d, inward, outward

    def _first_hit(self, x0, d, ligament=0.0):
        """Distance from x0 along d to where the line first comes within ``ligament`` of a boundary
        other than the cracked post: the rim shrunk by it, the hub, other posts and holes grown by it."""
        b = float(x0 @ d)
        rim = self.outer_radius - ligament
        if rim <= 0 or float(np.hypot(*x0)) >= rim:
            return 0.0                       # the start itself is within the ligament of the rim
        c = float(x0 @ x0) - rim ** 2
        best = -b + math.sqrt(max(b * b - c, 0.0))
        circles = [(cen, self.post_radius + ligament) for i, cen in enumerate(self.post_centers())
                   if i != self.crack_post - 1]
        circles += [(cen, self.hole_radius + ligament) for cen in self.hole_centers()]
        circles += [(np.zeros(2), self.hub_radius + ligament)]
        for cen, r in circles:
            w = x0 - cen
            if float(np.hypot(*w)) <= r:
                return 0.0                   # the start itself is within the ligament of this boundary
            bb, cc = float(w @ d), float(w @ w) - r * r
            disc = bb * bb - cc
            if disc > 0:
                s = -bb - math.sqrt(disc)
                if s > 1e-12:
                    best = min(best, s)
        return best

    def clearance(self, x) -> float:
        """Distance [m] from a point to the nearest boundary but the cracked post's: rim, hub, the other
        posts, the lightening holes (negative outside the material)."""
        x = np.asarray(x, float)
        d = [self.outer_radius - float(np.hypot(*x)), float(np.hypot(*x)) - self.hub_radius]
        d += [float(np.hypot(*(x - c))) - self.post_radius for i, c in enumerate(self.post_centers())
              if i != self.crack_post - 1]
        d += [float(np.hypot(*(x - c))) - self.hole_radius for c in self.hole_centers()]
        return min(d)

    def max_crack_length(self) -> float:
        """Longest crack the path admits [m]."""
        if self.crack_polyline is not None:
            pts = np.asarray(self.crack_polyline, float)
            return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        _, _, Lin, Lout = self.tangent_path()
        f = self.inward_fraction()
        if f <= 0:
            return Lout
        if f >= 1:
            return Lin
        return min(Lin / f, Lout / (1 - f))

    def inward_fraction(self) -> float:
        if self.crack_inward_fraction is not None:
            return float(self.crack_inward_fraction)
        _, _, Lin, Lout = self.tangent_path()
        return Lin / (Lin + Lout) if Lin + Lout > 0 else 0.5      # no room at all: refused by validate()

    def crack_path(self, length) -> CrackPath | None:
        """The crack of ``length`` [m] (None for 0); refused when the path is shorter."""
        if length <= 0:
            return None
        Lmax = self.max_crack_length()
        if length > Lmax * (1 + 1e-12):
            what = ("carrier.crack_polyline_mm" if self.crack_polyline is not None else
                    f"the tangent path at post {self.crack_post} with crack_inward_fraction {self.inward_fraction():.3g}")
            raise ConfigError(f"crack length {length * 1e3:g} mm: longer than the crack path (accepted: at most "
                              f"{Lmax * 1e3:.4g} mm along {what})")
        if self.crack_polyline is not None:
            return self._polyline_prefix(np.asarray(self.crack_polyline, float), length)
        Tp, d, _, _ = self.tangent_path()
        f = self.inward_fraction()
        lin, lout = f * length, (1 - f) * length
        pts = [Tp - lin * d] if lin > 0 else []
        pts.append(Tp)
        if lout > 0:
            pts.append(Tp + lout * d)
        return CrackPath(np.asarray(pts), lin > 0, lout > 0, float(length))

    def _polyline_prefix(self, pts, length):
        seg = np.hypot(*np.diff(pts, axis=0).T)
        out, acc = [pts[0]], 0.0
        for a, b, L in zip(pts[:-1], pts[1:], seg):
            if acc + L >= length:
                out.append(a + (b - a) * (length - acc) / L)
                break
            out.append(b)
            acc += L
        start_on_post = abs(np.min(np.hypot(*(self.post_centers() - pts[0]).T)) - self.post_radius) < 1e-9
        return CrackPath(np.asarray(out), not start_on_post, True, float(length))

    # ---------------------------------------------------------------- identity
    def digest(self) -> str:
        """A hash of everything that changes the finite-element answer (the cache key's base)."""
        d = asdict(self)
        if d["crack_polyline"] is not None:
            d["crack_polyline"] = np.asarray(d["crack_polyline"], float).round(12).tolist()
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=float, allow_nan=False).encode()).hexdigest()[:16]

    def replace(self, **changes) -> "CarrierPlate":
        return replace(self, **changes)


_KEYS = {   # config key -> (field, scale to SI)
    "post_circle_radius_mm": ("post_circle_radius", 1e-3), "post_radius_mm": ("post_radius", 1e-3),
    "hub_radius_mm": ("hub_radius", 1e-3), "outer_radius_mm": ("outer_radius", 1e-3),
    "thickness_mm": ("thickness", 1e-3), "youngs_modulus_GPa": ("youngs_modulus", 1e9),
    "poisson_ratio": ("poisson_ratio", None), "post_model": ("post_model", None),
    "post_youngs_modulus_GPa": ("post_youngs_modulus", 1e9), "hub_constraint": ("hub_constraint", None),
    "hub_torsional_stiffness_N_m_per_rad": ("hub_torsional_stiffness", 1.0), "post_load_N": ("post_load", 1.0),
    "lightening_holes": ("hole_count", None), "lightening_hole_radius_mm": ("hole_radius", 1e-3),
    "lightening_hole_circle_mm": ("hole_circle_radius", 1e-3), "crack_post": ("crack_post", None),
    "crack_side": ("crack_side", None), "crack_inward_fraction": ("crack_inward_fraction", 1.0),
    "mesh_size_mm": ("mesh_size", 1e-3), "tip_size_mm": ("tip_size", 1e-3), "min_ligament_mm": ("min_ligament", 1e-3),
    "analysis": ("analysis", None), "layers": ("layers", None), "post_load_height_mm": ("post_load_height", 1e-3),
    "crack_face_contact": ("crack_face_contact", None),
}

#: [m] the peak stress is reported beyond this distance from the crack's ends (its tips and where it
#: meets a post), where the elastic field is singular and its element value grows with refinement
STRESS_CLEARANCE = 0.0025

#: Element sizes [m] of the solid analysis when the configuration gives none (its DOFs grow with the layers).
SOLID_MESH_SIZE, SOLID_TIP_SIZE = 0.012, 0.002


def borrowed_plate_values(cfg) -> tuple:
    """The warnings of a ``[carrier]`` section on a train that is not fan2016's: the plate's values it
    does not give (the fan2016 carrier's), and the post load taken from the operating point."""
    from epicycle.model.crack import is_fan2016_train
    if is_fan2016_train(cfg.train):
        return ()
    c = cfg.data.get("carrier", {})
    plate = CarrierPlate()
    out = []
    if "post_load_N" not in c and c.get("post_load", "operating") == "operating":
        load = cfg.operating.load_torque / (cfg.train.n_planets * cfg.train.r_c)
        out.append(f"carrier.post_load_N: not given; T_L / (N r_c) of the operating point = {load:.6g} N "
                   "(Table 3's 5290 N is the fan2016 train's)")
    named = []
    for key, (name, scale) in _KEYS.items():
        if key in c or key.startswith(("crack_", "mesh_", "tip_", "post_load", "min_", "lightening", "layers", "post_circle",
                                       "analysis", "post_model")):
            continue
        v = getattr(plate, name, None)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            named.append(f"{key} = {v / scale:g}" if scale else f"{key} = {v:g}")
    if named:
        out.append("carrier: not given, the fan2016 carrier's: " + ", ".join(named)
                   + " (the hub stiffness was tuned so that the fan2016 plate's uncracked post shift is Table 4's "
                   "0.17 deg)")
    return tuple(out)


def carrier_from_config(cfg) -> CarrierPlate:
    """The carrier plate of a configuration's ``[carrier]`` section (absent keys: the fan2016 carrier).

    The post count is ``gears.n_planets``; the post circle defaults to the train's carrier radius;
    ``post_load = "operating"`` takes the load from the operating point (T_L / (N r_c)); it is the
    default on a train that is not fan2016's (whose default is Table 3's 5290 N), and
    :func:`borrowed_plate_values` names what such a train still takes from the fan2016 carrier.
    """
    c = dict(cfg.data.get("carrier", {}))
    kw = {"n_posts": cfg.train.n_planets, "post_circle_radius": cfg.train.r_c}
    for key, (name, scale) in _KEYS.items():
        if key in c:
            kw[name] = c[key] * scale if scale is not None and not isinstance(c[key], str) else c[key]
    if kw.get("analysis") == "solid":
        kw.setdefault("mesh_size", SOLID_MESH_SIZE)
        kw.setdefault("tip_size", SOLID_TIP_SIZE)
    from epicycle.model.crack import is_fan2016_train
    # Table 3's 5290 N belongs to the fan2016 train; another train's posts carry its own operating load
    load = c.get("post_load", "given" if ("post_load_N" in c or is_fan2016_train(cfg.train)) else "operating")
    if load == "operating":
        if "post_load_N" in c:
            raise ConfigError("carrier: give post_load_N or post_load = \"operating\", not both")
        kw["post_load"] = cfg.operating.load_torque / (cfg.train.n_planets * cfg.train.r_c)
    elif load != "given":
        raise ConfigError(f"carrier.post_load = {load!r}: not known (accepted: 'given', 'operating')")
    path = c.get("crack_path", "polyline" if "crack_polyline_mm" in c else "tangent")
    if path not in CRACK_PATHS:
        raise ConfigError(f"carrier.crack_path = {path!r}: not known (accepted: {', '.join(CRACK_PATHS)})")
    if path == "polyline":
        if "crack_polyline_mm" not in c:
            raise ConfigError("carrier.crack_polyline_mm: missing (required with crack_path = \"polyline\")")
        kw["crack_polyline"] = tuple(tuple(1e-3 * float(v) for v in pt) for pt in c["crack_polyline_mm"])
    elif "crack_polyline_mm" in c:
        raise ConfigError("carrier.crack_polyline_mm: given with crack_path = \"tangent\" (accepted: crack_path = \"polyline\")")
    try:
        plate = CarrierPlate(**kw).validate()
    except ConfigError as exc:
        if c:
            raise
        raise ConfigError(f"{exc}; these are the fan2016 carrier's dimensions on this train's "
                          f"{cfg.train.r_c * 1e3:g} mm post circle: give the plate a [carrier] section") from None
    if plate.crack_polyline is not None:
        _check_polyline(plate)
    return plate


def _check_polyline(plate):
    pts = np.asarray(plate.crack_polyline, float)
    if len(pts) < 2 or np.any(np.hypot(*np.diff(pts, axis=0).T) <= 0):
        raise ConfigError("carrier.crack_polyline_mm: needs at least 2 distinct points [[x, y], ...] in mm")
    r = np.hypot(*pts.T)
    if np.any(r <= plate.hub_radius + plate.min_ligament) or np.any(r >= plate.outer_radius - plate.min_ligament):
        raise ConfigError("carrier.crack_polyline_mm: a point lies outside the plate (accepted: between hub and rim, "
                          "min_ligament_mm away)")
