"""The carrier-plate finite-element analysis: analytic properties, the cache, files, bad input.

Tiers: analytic and property tests (patch test, torque balance, symmetry of the healthy plate,
superposition of the hub's twist, rigid limit of elastic posts, Williams field), store tests (the
cache's life), bad input (one line naming the field, exit 2); the reference tests are in
tests/reference/test_carrier_fe_reference.py.
"""

import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import epicycle
from epicycle.carrier.analysis import (CarrierFECase, PlateSolution, _cache_file, analyse_carrier, analyse_plate,
                                       calibrated_hub_stiffness)
from epicycle.carrier.elasticity import EdgeTraction, solve_plane_stress
from epicycle.carrier.fracture import williams_field
from epicycle.carrier.geometry import FAN2016_HUB_STIFFNESS, CarrierPlate, carrier_from_config
from epicycle.carrier.meshing import CrackLine, SizeField, mesh_domain, polygon_loop
from epicycle.cli.main import main
from epicycle.errors import ConfigError
from epicycle.model.crack import read_shift_table, shift_table_load_case

COARSE = dict(mesh_size=0.012, tip_size=0.001)


def test_patch_test_uniform_tension_is_exact():
    size = SizeField(0.02, 0.02)
    mesh = mesh_domain(polygon_loop([[0, 0], [0.1, 0], [0.1, 0.2], [0, 0.2]], size, [1, 2, 3, 4]), size=size)
    bottom = mesh.nodes_with_marker(1)
    n0 = bottom[np.argmin(mesh.p[bottom, 0])]
    n1 = bottom[np.argmax(mesh.p[bottom, 0])]
    sol = solve_plane_stress(mesh, 70e9, 0.33, 0.005, tractions=[EdgeTraction(3, (0, 5e6)), EdgeTraction(1, (0, -5e6))],
                             point_fixes=[(n0, 0), (n0, 1), (n1, 1)])
    stress, vm = sol.element_stress()
    np.testing.assert_allclose(stress[:, 1], 5e6, rtol=1e-8)
    np.testing.assert_allclose(stress[:, [0, 2]], 0, atol=1e-6 * 5e6)
    u = sol.nodal_displacement()                  # eps_yy = sigma / E, eps_xx = -nu sigma / E
    top = mesh.nodes_with_marker(3)
    np.testing.assert_allclose(u[top, 1] - u[n0, 1], 0.2 * 5e6 / 70e9, rtol=1e-8)


def test_crack_cut_opens_under_tension():
    size = SizeField(0.01, 0.001, np.array([[-0.02, 0.0], [0.02, 0.0]]))
    mesh = mesh_domain(polygon_loop([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]], size, [1, 2, 3, 4]),
                       cracks=[CrackLine(np.array([[-0.02, 0.0], [0.02, 0.0]]))], size=size)
    on_crack = np.flatnonzero((np.abs(mesh.p[:, 1]) < 1e-12) & (np.abs(mesh.p[:, 0]) < 0.02 - 1e-9))
    xs = mesh.p[on_crack, 0]
    assert len(on_crack) > 0 and all(np.sum(np.isclose(xs, x)) == 2 for x in xs)      # two faces, tips single
    bottom = mesh.nodes_with_marker(1)
    n0, n1 = bottom[np.argmin(np.abs(mesh.p[bottom, 0]))], bottom[np.argmax(mesh.p[bottom, 0])]
    sol = solve_plane_stress(mesh, 200e9, 0.3, 0.01, tractions=[EdgeTraction(3, (0, 1e6)), EdgeTraction(1, (0, -1e6))],
                             point_fixes=[(n0, 0), (n0, 1), (n1, 1)])
    u = sol.nodal_displacement()
    centre = on_crack[np.argsort(np.abs(xs))[:2]]
    opening = abs(u[centre[0], 1] - u[centre[1], 1])
    # the crack opening at the centre, infinite plate: 4 sigma a / E (plane stress); a/b = 0.1 adds ~1 %
    assert opening == pytest.approx(4 * 1e6 * 0.02 / 200e9, rel=0.03)


def test_williams_field_derivative_matches_finite_differences():
    E, nu = 200e9, 0.3
    mu, kappa = E / (2 * (1 + nu)), (3 - nu) / (1 + nu)

    def disp(x1, x2, mode):
        r, th = math.hypot(x1, x2), math.atan2(x2, x1)
        c, s = math.cos(th / 2), math.sin(th / 2)
        f = math.sqrt(r / (2 * math.pi)) / (2 * mu)
        if mode == 1:
            return np.array([f * c * (kappa - 1 + 2 * s * s), f * s * (kappa + 1 - 2 * c * c)])
        return np.array([f * s * (kappa + 1 + 2 * c * c), -f * c * (kappa - 1 - 2 * s * s)])

    for mode in (1, 2):
        for r, th in ((1e-3, 0.3), (2e-3, -2.0), (5e-4, 2.9)):
            x1, x2 = r * math.cos(th), r * math.sin(th)
            h = 1e-9
            fd = (disp(x1 + h, x2, mode) - disp(x1 - h, x2, mode)) / (2 * h)
            sig, du = williams_field(np.array(r), np.array(th), mode, E, nu)
            np.testing.assert_allclose(du, fd, rtol=1e-5)
            # Hooke: the stress is the plane-stress stress of the displacement's gradient
            g = np.column_stack([fd, (disp(x1, x2 + h, mode) - disp(x1, x2 - h, mode)) / (2 * h)])
            lam = E * nu / (1 - nu ** 2)
            eps = 0.5 * (g + g.T)
            s_ = lam * np.trace(eps) * np.eye(2) + 2 * mu * eps
            np.testing.assert_allclose(sig, [s_[0, 0], s_[1, 1], s_[0, 1]], rtol=1e-5, atol=1e-6 * np.abs(sig).max())


def test_healthy_plate_is_symmetric_and_in_torque_balance():
    plate = CarrierPlate(**COARSE)
    s = analyse_plate(plate, 0.0)
    np.testing.assert_allclose(s.shift_deg, s.shift_deg.mean(), rtol=1e-5)           # N-fold symmetry
    # the hub turns by the posts' torque over its stiffness: N F r_c / k_hub
    assert math.radians(s.hub_rotation_deg) == pytest.approx(
        plate.n_posts * plate.post_load * plate.post_circle_radius / plate.hub_torsional_stiffness, rel=1e-9)


def test_hub_twist_superposes_and_the_default_reproduces_table4_uncracked():
    plate = CarrierPlate(**COARSE)
    clamped = analyse_plate(plate.replace(hub_constraint="clamped"), 0.0725)
    spring = analyse_plate(plate, 0.0725)
    np.testing.assert_allclose(spring.shift_deg - spring.hub_rotation_deg, clamped.shift_deg, rtol=1e-8)
    # the default hub stiffness is the one that gives Table 4's 0.17 deg at the default mesh
    k = calibrated_hub_stiffness(CarrierPlate(), 0.17)
    assert FAN2016_HUB_STIFFNESS == pytest.approx(k, rel=1e-3)
    assert analyse_plate(CarrierPlate(), 0.0).shift_deg == pytest.approx(0.17, abs=2e-4)


def test_stiff_elastic_posts_tend_to_rigid_posts():
    rigid = analyse_plate(CarrierPlate(hub_constraint="clamped", **COARSE), 0.05).shift_deg
    soft = analyse_plate(CarrierPlate(hub_constraint="clamped", post_model="elastic", **COARSE), 0.05).shift_deg
    stiff = analyse_plate(CarrierPlate(hub_constraint="clamped", post_model="elastic", post_youngs_modulus=2e14,
                                       **COARSE), 0.05).shift_deg
    assert np.all(soft > stiff)
    np.testing.assert_allclose(stiff, rigid, rtol=3e-3)


def test_crack_softens_its_post_and_grows_monotonically():
    plate = CarrierPlate(hub_constraint="clamped", **COARSE)
    s = [analyse_plate(plate, l).shift_deg[0] for l in (0.0, 0.05, 0.1, 0.145)]
    assert np.all(np.diff(s) > 0)


def test_trailing_side_and_polyline_paths():
    plate = CarrierPlate(crack_side="trailing", **COARSE)
    tp, d, lin, lout = plate.tangent_path()
    assert lin > 0 and lout > 0
    assert np.hypot(*(tp - plate.post_centers()[0])) == pytest.approx(plate.post_radius)
    # the path's direction is tangent to the post circle at T_p
    assert abs((tp - plate.post_centers()[0]) @ d) < 1e-12
    poly = CarrierPlate(crack_polyline=((0.1, 0.03), (0.08, 0.05), (0.07, 0.07)), **COARSE)
    path = poly.crack_path(0.03)
    assert path.length == 0.03 and len(path.points) == 3
    s = analyse_plate(poly, 0.03)
    assert s.sif.shape == (2, 2) and np.all(np.isfinite(s.sif))


@pytest.fixture
def small_run(tmp_path):
    plate = CarrierPlate(**COARSE)
    res = analyse_carrier(plate, [0, 10, 20, 30], workers=1, progress=False, cache_dir=tmp_path / "cache")
    return plate, res, tmp_path


def test_cache_life_hit_damaged_entry_and_no_cache(small_run, monkeypatch):
    plate, res, tmp = small_run
    cache = tmp / "cache"
    files = sorted(cache.glob("*.npz"))
    assert len(files) == 4 and not list(cache.glob("*.tmp*"))       # written whole, no temporaries left
    calls = []
    monkeypatch.setattr(CarrierFECase, "run", lambda self: calls.append(self.length) or analyse_plate(self.plate, self.length))
    again = analyse_carrier(plate, [0, 10, 20, 30], workers=1, progress=False, cache_dir=cache)
    assert again.cached == 4 and calls == []
    np.testing.assert_array_equal(again.shift_deg, res.shift_deg)
    # a truncated entry (a kill during a copy by hand, a full disk) is recomputed, the others kept
    damaged = _cache_file(cache, plate, 0.02)
    damaged.write_bytes(damaged.read_bytes()[:100])
    third = analyse_carrier(plate, [0, 10, 20, 30], workers=1, progress=False, cache_dir=cache)
    assert third.cached == 3 and calls == [pytest.approx(0.02)]
    np.testing.assert_allclose(third.shift_deg, res.shift_deg, rtol=1e-12)
    # another geometry does not hit this one's entries
    other = analyse_carrier(plate.replace(thickness=0.02), [0, 10, 20, 30], workers=1, progress=False,
                            cache_dir=cache, use_cache=False)
    assert other.cached == 0 and not np.allclose(other.shift_deg, res.shift_deg)


def test_files_round_trip_into_the_crack_models(small_run, fan):
    plate, res, tmp = small_run
    files = res.write(tmp / "out", figures=False)
    lengths, shifts = read_shift_table(files["shift_table"])
    np.testing.assert_allclose(lengths, res.lengths_mm)
    np.testing.assert_allclose(shifts, res.shift_deg, rtol=1e-8)
    assert shift_table_load_case(files["shift_table"])["post_force_N"] == plate.post_load
    law = json.loads(files["shift_law"].read_text())
    assert [law["a1"], law["a2"], law["a3"]] == pytest.approx(list(res.law.coefficients_deg))
    cfg = fan.replace({"crack.coefficients_deg": None, "crack.post_force_N": None, "crack.post_shift0_deg": None,
                       "crack.shift_table": str(files["shift_table"]),
                       "crack.model": "compliant-post", "crack.length_mm": 25.0})
    assert cfg.crack.post_force == plate.post_load
    assert cfg.crack.post_shift0_deg == pytest.approx(res.shift_deg[0, 0])
    k = cfg.crack.post_stiffnesses(5, plate.post_circle_radius)
    # a sound post's stiffness is F / (r_c shift0), the table's own first column
    assert k[1] == pytest.approx(res.post_stiffness[0, 1], rel=1e-6)
    assert k[0] < k[1]


def test_cli_writes_everything_and_simulate_takes_the_table(tmp_path, capsys):
    out = tmp_path / "fe"
    code = main(["carrier-fe", "--lengths", "0:30:4", "--mesh-size", "12", "--tip-size", "1", "--out", str(out),
                 "--workers", "1", "--no-progress", "--cache", str(tmp_path / "c"), "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)                      # strict JSON (no NaN)
    assert summary["lengths_mm"] == [0, 10, 20, 30] and summary["K_I_MPa_sqrt_m"][0] == [None, None]
    for name in ("shift_table", "shift_law", "post_stiffness", "sif", "mesh", "deformed", "stress", "shift_curves"):
        assert os.path.getsize(summary["files"][name]) > 0
    import xarray as xr
    with xr.open_dataset(summary["files"]["field_030.000mm"]) as ds:
        assert ds.attrs["crack_length_mm"] == 30 and ds.von_mises.size == ds.triangles.shape[0]
        np.testing.assert_allclose(ds.shift_deg.values, summary["shift_deg"][-1])
    code = main(["simulate", "--crack-model", "compliant-post", "--shift-table", str(out / "shift_table.csv"),
                 "--crack-length", "20", "--duration", "0.02", "--json"])
    assert code == 0
    out_sim = json.loads(capsys.readouterr().out)
    assert out_sim["status"] == "success" and out_sim["crack_length_mm"] == 20
    assert out_sim["crack_model"] == "compliant-post" and "shift_table.csv" in out_sim["shift_law_source"]


@pytest.mark.parametrize("argv,message", [
    (["--lengths", "0:200:5"], "crack length 150 mm: longer than the crack path (accepted: at most 148.3 mm"),
    (["--lengths", "0,10"], "--lengths: expected at least 4 finite crack lengths"),
    (["--lengths", "10:40:4"], "--lengths: needs 0 mm"),
    (["--crack-post", "6"], "carrier.crack_post = 6: out of range"),
    (["--tip-size", "0"], "carrier.tip_size_mm = 0"),
    (["--mesh-size", "100"], "carrier.mesh_size_mm = 100: too coarse"),
    (["--preset", "alshyyab2007"], "the posts overlap the hub (post circle 39 mm"),      # fan2016's plate on a small train
])
def test_cli_bad_input_one_line_exit_2(tmp_path, capsys, argv, message):
    code = main(["carrier-fe", "--out", str(tmp_path / "o"), "--no-progress", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err


@pytest.mark.parametrize("section,message", [
    ("post_radius_mm = 80.0", "carrier.post_radius_mm = 80: the posts overlap the hub"),
    ("hub_radius_mm = 100.0", "carrier.post_radius_mm = 20: the posts overlap the hub"),
    ("thickness_mm = 0.0", "carrier.thickness_mm = 0.0: out of range"),
    ("thickness_mm = -3.0", "carrier.thickness_mm = -3.0: out of range"),
    ("post_radius_mm = 70.0\nhub_radius_mm = 10.0\nouter_radius_mm = 300.0",
     "carrier.post_radius_mm = 70: neighbouring posts overlap"),
    ("outer_radius_mm = 130.0", "carrier.outer_radius_mm = 130: the posts reach past the rim"),
    ("post_model = \"wood\"", "carrier.post_model = 'wood': not known"),
    ("lightening_holes = 5\nlightening_hole_radius_mm = 50.0", "carrier.lightening_hole_radius_mm = 50"),
    ("crack_polyline_mm = [[300.0, 0.0], [310.0, 0.0]]", "carrier.crack_polyline_mm: a point lies outside"),
    ("crack_post = 9", "carrier.crack_post = 9: out of range"),
    ("nonsense = 1", "carrier.nonsense: unknown key"),
])
def test_bad_geometry_in_the_config(tmp_path, capsys, section, message):
    cfg = tmp_path / "c.toml"
    cfg.write_text(epicycle.config.preset_text("fan2016") + f"\n[carrier]\n{section}\n")
    code = main(["carrier-fe", str(cfg), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err


_KEYS = {"post_radius_mm": st.floats(-10, 200), "hub_radius_mm": st.floats(-10, 200),
         "outer_radius_mm": st.floats(-10, 400), "thickness_mm": st.floats(-5, 50),
         "lightening_holes": st.integers(-1, 12), "lightening_hole_radius_mm": st.floats(0, 60),
         "crack_inward_fraction": st.floats(-0.5, 1.5), "crack_side": st.sampled_from(["leading", "trailing", "x"]),
         "mesh_size_mm": st.floats(-1, 80), "tip_size_mm": st.floats(-1, 10),
         "post_load": st.sampled_from(["given", "operating", "?"])}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(sorted(_KEYS)), st.none(), max_size=6).flatmap(
    lambda d: st.fixed_dictionaries({k: _KEYS[k] for k in d})), st.floats(0, 400))
def test_any_carrier_section_is_accepted_or_refused_in_one_line(fan, section, length_mm):
    """Geometry only (no solve): a plate is built and its crack path answers, or a ConfigError says why."""
    try:
        plate = carrier_from_config(fan.replace({f"carrier.{k}": v for k, v in section.items()}))
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).split(" ", 1)[0].rstrip(":").startswith(("carrier", "crack"))
        return
    try:
        path = plate.crack_path(length_mm * 1e-3)
    except ConfigError as exc:
        assert "longer than the crack path" in str(exc)
        return
    if path is not None:
        r = np.hypot(*path.points.T)
        assert np.all(r > plate.hub_radius) and np.all(r < plate.outer_radius)
        assert path.length == pytest.approx(float(np.sum(np.hypot(*np.diff(path.points, axis=0).T))))


def test_plate_solution_npz_round_trip(tmp_path):
    s = analyse_plate(CarrierPlate(**COARSE), 0.02)
    s.to_npz(tmp_path / "s.npz")
    t = PlateSolution.from_npz(tmp_path / "s.npz")
    np.testing.assert_array_equal(t.shift_deg, s.shift_deg)
    np.testing.assert_array_equal(t.sif, s.sif)
    assert t.length == s.length and t.n_dofs == s.n_dofs


# ------------------------------------------------------------------ the solid (3-D) analysis
SOLID = dict(analysis="solid", mesh_size=0.016, tip_size=0.003, layers=1)


def test_solid_without_load_offset_or_poisson_equals_plane_stress():
    """With nu = 0 and the load on the mid-plane, the extruded solid is the plane-stress plate: its
    discrete space holds the extruded plane solution, so the two agree to the discretisation."""
    for L in (0.0, 0.1):
        kw = dict(hub_constraint="clamped", poisson_ratio=0.0, mesh_size=0.016, tip_size=0.003)
        plane = analyse_plate(CarrierPlate(**kw), L).shift_deg
        solid = analyse_plate(CarrierPlate(**dict(kw, **SOLID, post_load_height=0.0)), L).shift_deg
        np.testing.assert_allclose(solid, plane, rtol=2e-3)


def test_solid_load_above_the_midplane_tilts_the_posts_in_torque_balance():
    plate = CarrierPlate(**SOLID)
    low = analyse_plate(plate.replace(post_load_height=0.0), 0.0)
    high = analyse_plate(plate, 0.0)
    assert np.all(high.shift_deg > low.shift_deg + 1e-3)          # the moment F h tilts every post
    own = high.shift_deg - high.hub_rotation_deg                  # N-fold symmetry, to this coarse mesh's
    np.testing.assert_allclose(own, own.mean(), rtol=1e-2)          # asymmetry (one 16 mm mesh for all posts)
    # the moments h e_z x F have no axial part: the hub still carries N F r_c
    assert math.radians(high.hub_rotation_deg) == pytest.approx(
        plate.n_posts * plate.post_load * plate.post_circle_radius / plate.hub_torsional_stiffness, rel=1e-7)
    assert high.sif.shape == (0, 2)


def test_solid_refuses_elastic_posts(tmp_path, capsys):
    code = main(["carrier-fe", "--analysis", "solid", "--post-model", "elastic", "--out", str(tmp_path / "o"),
                 "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "the solid analysis takes rigid posts" in err[0]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(st.text(max_size=40), st.builds(lambda k, v: f"# {k} = {v}", st.text(max_size=12),
                                                            st.one_of(st.floats(allow_nan=True), st.text(max_size=8)))),
                max_size=12))
def test_shift_table_load_case_reads_any_text(tmp_path, lines):
    """The load-case reader takes any text: numbers from '# key = value' lines, nothing else, never raises."""
    p = tmp_path / "t.csv"
    p.write_text("\n".join(lines), encoding="utf-8")
    out = shift_table_load_case(p)
    assert all(isinstance(v, float) and math.isfinite(v) for v in out.values())


def test_cache_entries_of_another_length_scaled_or_nan_are_recomputed(small_run, monkeypatch):
    """Issue 31, item 4: a cache entry replaced by another length's, with NaN shifts or with scaled
    values is not used."""
    import shutil
    plate, res, tmp = small_run
    cache = tmp / "cache"
    calls = []
    monkeypatch.setattr(CarrierFECase, "run", lambda self: calls.append(self.length) or analyse_plate(self.plate, self.length))
    shutil.copy(_cache_file(cache, plate, 0.03), _cache_file(cache, plate, 0.01))       # 30 mm's entry as 10 mm's
    bad = _cache_file(cache, plate, 0.02)
    z = dict(np.load(bad))
    z["shift_deg"] = np.full_like(z["shift_deg"], np.nan)
    np.savez_compressed(bad, **z)
    scaled = _cache_file(cache, plate, 0.0)                       # values scaled, checksum kept
    z = dict(np.load(scaled))
    z["shift_deg"] = 2 * z["shift_deg"]
    np.savez_compressed(scaled, **z)
    again = analyse_carrier(plate, [0, 10, 20, 30], workers=1, progress=False, cache_dir=cache)
    assert sorted(calls) == [0.0, pytest.approx(0.01), pytest.approx(0.02)] and again.cached == 1
    np.testing.assert_allclose(again.shift_deg, res.shift_deg, rtol=1e-12)


def test_a_singular_plate_is_refused_in_one_line_and_nothing_cached(tmp_path, capsys):
    """Issue 31, item 3: a crack polyline that cuts the rim free (coarse mesh) gives NaN shifts: one
    line, exit 2, no shift table written, no NaN cache entry."""
    from epicycle.config import preset_text
    cfg = tmp_path / "c.toml"
    cfg.write_text(preset_text("fan2016") + "\n[carrier]\ncrack_polyline_mm = [[130, 0], [150, 0]]\nmesh_size_mm = 12\n")
    import os
    os.environ["EPICYCLE_CACHE"], old = str(tmp_path / "cache"), os.environ.get("EPICYCLE_CACHE")
    try:
        code = main(["carrier-fe", str(cfg), "--out", str(tmp_path / "fe"), "--no-progress", "--workers", "1",
                     "--lengths", "0:20:4"])
    finally:
        os.environ.pop("EPICYCLE_CACHE") if old is None else os.environ.__setitem__("EPICYCLE_CACHE", old)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "singular" in err[0] and "carrier.crack_polyline_mm" in err[0]
    assert not (tmp_path / "fe" / "shift_table.csv").exists()
    for f in (tmp_path / "cache").rglob("*.npz"):
        assert np.all(np.isfinite(np.load(f)["shift_deg"]))


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=400))
def test_any_bytes_as_a_cache_entry_are_rejected_not_raised(tmp_path, data):
    """Cache entries under attack: arbitrary bytes as an FE cache entry give the errors the reader
    turns into a recomputation, never another exception."""
    import zipfile
    p = tmp_path / "e.npz"
    p.write_bytes(data)
    with pytest.raises((OSError, ValueError, KeyError, EOFError, TypeError, zipfile.BadZipFile)):
        PlateSolution.from_npz(p)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.012, 0.030), st.sampled_from([0, 5]), st.sampled_from(["leading", "trailing"]),
       st.floats(0.001, 0.004))
def test_the_longest_crack_keeps_the_minimum_ligament_to_every_boundary(rp, holes, side, lig):
    """Issue 35: the ligament is the tip's distance to the nearest boundary, not a length along the path
    (the path is tangent to the hub, so a length along it left the tip 0.044 mm from the hub)."""
    try:
        p = CarrierPlate(post_radius=rp, hole_count=holes, crack_side=side, min_ligament=lig).validate()
    except ConfigError:
        return
    c = p.crack_path(p.max_crack_length())
    for x in (c.points[0], c.points[-1]):
        assert p.clearance(x) >= lig * (1 - 1e-9)
        # and the ligament is reached at one end at least (the path is as long as it may be)
    assert min(p.clearance(c.points[0]), p.clearance(c.points[-1])) == pytest.approx(lig, rel=1e-6)


def test_peak_stress_is_reported_away_from_the_crack_ends_and_settles_with_the_mesh():
    from epicycle.carrier.analysis import STRESS_CLEARANCE
    peaks, raw = [], []
    for ms, ts in ((0.012, 0.001), (0.006, 0.0005)):
        s = analyse_plate(CarrierPlate(mesh_size=ms, tip_size=ts), 0.145)
        peaks.append(s.max_von_mises)
        raw.append(s.von_mises.max())
    assert STRESS_CLEARANCE > 0
    assert abs(peaks[1] - peaks[0]) < 0.05 * peaks[1]          # settled (the tip's value grows 30 %)
    assert raw[1] > 1.2 * raw[0] and peaks[1] < raw[1]
