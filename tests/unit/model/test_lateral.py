"""Lateral model: modal structure, kinematics, kernel twin, symmetry, accelerometer, config and CLI."""

import math
from collections import Counter

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import epicycle
from epicycle import kernels as K
from epicycle.analysis.modal import modes
from epicycle.cli.main import main
from epicycle.errors import ConfigError
from epicycle.model.equations import rhs_python
from epicycle.model.lateral import lateral_dof_names, ring_acceleration
from epicycle.model.system import System

TRAINS = {3: (36, 48), 4: (38, 46), 5: (38, 47), 6: (60, 30)}    # N: (z_s, z_p), equally spaced


@pytest.fixture(scope="module")
def lateral():
    return epicycle.load_preset("fan2016_lateral")


def _train(cfg, N):
    zs, zp = TRAINS[N]
    return cfg.replace({"gears.n_planets": N, "gears.teeth_sun": zs, "gears.teeth_planet": zp,
                        "gears.teeth_ring": zs + 2 * zp})


@pytest.mark.parametrize("N", sorted(TRAINS))
def test_modal_structure(lateral, N):
    """Lin & Parker (1999): 6 rotational modes (multiplicity 1, the rigid-body mode among them), 6
    translational pairs, and for N >= 4 three planet-mode frequencies of multiplicity N - 3."""
    res = modes(_train(lateral, N))
    c = Counter((m.kind, m.multiplicity) for m in res.modes)
    assert c[("rigid-body", 1)] + c[("rotational", 1)] == 6
    assert c[("translational", 2)] == 12
    if N >= 4:
        assert c[("planet", N - 3)] == 3 * (N - 3)
    assert sum(c.values()) == 3 * (N + 3) and set(k for k, _ in c) <= {"rigid-body", "rotational", "translational", "planet"}


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(sorted(TRAINS)), st.floats(0.3, 3), st.floats(0.3, 3), st.floats(0.3, 3), st.floats(0.1, 10),
       st.floats(0.1, 10), st.floats(0.1, 10), st.floats(0.1, 10))
def test_modal_structure_unequal_members(lateral, N, ms, mc, mr, ks, kr, kc, kp):
    """The classification holds for any central-member masses and supports (identical, equally spaced
    planets are what it needs)."""
    cfg = _train(lateral, N).replace({
        "masses.sun_kg": 15.42 * ms, "masses.carrier_kg": 20 * mc, "lateral.ring_kg": 6 * mr,
        "lateral.sun_bearing_N_per_m": 1e8 * ks, "lateral.ring_bearing_N_per_m": 1e9 * kr,
        "lateral.carrier_bearing_N_per_m": 1e9 * kc, "lateral.planet_bearing_radial_N_per_m": 1e8 * kp})
    c = Counter(m.kind for m in modes(cfg).modes)
    assert c["rigid-body"] + c["rotational"] == 6 and c["translational"] == 12 and c["planet"] == 3 * max(N - 3, 0)


def test_unequal_planets_are_mixed(lateral):
    """A planet mass error breaks the symmetry: modes that are neither class are reported as mixed."""
    s = System.from_config(lateral, warn=False)
    M = s.M.copy()
    i = s.dof_names.index("planet1_r")
    M[i, i] *= 1.3
    from dataclasses import replace
    from epicycle.analysis.modal import system_modes
    res = system_modes(replace(s, M=M))
    assert any(m.kind == "mixed" for m in res.modes)


def test_kinematic_mode_deflects_nothing(lateral):
    """The Willis motion with the ring fixed (sun 1, carrier 1/i, planets by their ratio, each planet
    centre carried by the carrier) deflects no mesh and no support: one zero frequency."""
    s = System.from_config(lateral, warn=False)
    tr = s.train
    names = s.dof_names
    q = np.zeros(s.n_dof)
    q[0] = 1.0
    q[1] = 1.0 / tr.ratio_sun_carrier
    rel = tr.r_bs * (q[0] - q[1]) / tr.r_bp           # planet relative rotation that keeps x_sp = 0
    for i in range(tr.n_planets):
        q[2 + i] = rel
        q[names.index(f"planet{i + 1}_t")] = tr.r_c * q[1]
    assert np.abs(s.G @ q).max() < 1e-12 * np.abs(s.G).max()
    assert sum(m.kind == "rigid-body" for m in modes(lateral).modes) == 1


@pytest.mark.parametrize("changes", [
    {}, {"crack.length_mm": 60.0}, {"crack.length_mm": 60.0, "crack.model": "compliant-post"},
    {"lateral.carrier_speed_terms": True, "mesh.pin_position_error_um": [5.0, 0.0, -3.0, 0.0, 0.0]},
    {"crack.length_mm": 30.0, "crack.model": "compliant-post", "lateral.post_compliance_radial": True}])
def test_kernel_matches_twin(lateral, changes):
    """The compiled right-hand side (meshes in the loop, supports in the sparse operator) equals the
    readable twin (every element through mesh_response, M^-1 by a solve)."""
    s = System.from_config(lateral.replace(changes), warn=False)
    p = s.params
    rng = np.random.default_rng(3)
    n = s.n_dof
    for t in (0.0, 1.3e-4, 7.7e-3):
        y = np.concatenate([rng.normal(0, 2e-5, n), rng.normal(0, 2e-2, n)])
        dy = np.empty(2 * n)
        K.rhs(t, y, *p, dy, np.empty(3 * p.PG.shape[0]), np.empty(n), None)
        ref = rhs_python(s, t, y)
        assert np.abs(dy - ref).max() <= 1e-9 * np.abs(ref).max()
        x, fe, fd, _ = s.element_response(np.array([t]), y[None, :])
        from epicycle.model.equations import mesh_response
        r = mesh_response(s, np.array([t]), y[None, :n], y[None, n:])
        np.testing.assert_allclose(fe + fd, r["F"], rtol=1e-10, atol=1e-9 * np.abs(r["F"]).max())


def test_carrier_speed_terms_structure(lateral):
    """Coriolis terms are skew (no work), centripetal terms a negative stiffness m W^2 on every
    translation, the planets' steady centrifugal load m_p W^2 r_c on their radial coordinate."""
    on = System.from_config(lateral.replace({"lateral.carrier_speed_terms": True}), warn=False)
    off = System.from_config(lateral, warn=False)
    W = 2 * math.pi * on.operating.sun_speed_rpm / 60 / on.train.ratio_sun_carrier
    dC = on.damping_matrix - off.damping_matrix
    rows = [i for i, nm in enumerate(on.element_names) if nm.startswith("coriolis")]
    Cg = on.H[:, rows] @ (on.arrays.damp[rows, None] * on.G[rows])
    assert np.abs(Cg + Cg.T).max() < 1e-12 * np.abs(Cg).max()
    np.testing.assert_array_equal(dC, Cg)                 # the only new damping: Coriolis
    dK = on.mean_stiffness_matrix - off.mean_stiffness_matrix
    sym, skew = (dK + dK.T) / 2, (dK - dK.T) / 2
    masses = np.diag(on.M).copy()
    trans = np.arange(3 + on.train.n_planets, on.n_dof)            # the translations
    np.testing.assert_allclose(np.diag(sym)[trans], -masses[trans] * W ** 2, rtol=1e-12,
                               atol=1e-15 * np.abs(off.mean_stiffness_matrix).max())   # the difference cancels 1e9 N/m
    assert np.abs(np.diag(sym)[:3 + on.train.n_planets]).max() == 0
    assert np.abs(skew).max() > 0                                  # housing-fixed dampers seen from the carrier frame
    assert np.abs(on.stationary_stiffness_matrix - off.stationary_stiffness_matrix).max() == 0
    i = on.dof_names.index("planet2_r")
    assert on.torque[i] == pytest.approx(on.train.mass_planet * W ** 2 * on.train.r_c)


def test_ring_acceleration_kinematics():
    """A point at rest in the fixed frame, seen from the rotating carrier frame, has zero fixed-frame
    acceleration; a point at rest in the carrier frame has the centripetal -W^2 r."""
    W, N = 37.0, 5
    t = np.linspace(0, 0.3, 401)
    n = len(lateral_dof_names(N))
    ix = lateral_dof_names(N).index("ring_x")
    X = np.array([3e-5, -2e-5])
    c, s_ = np.cos(W * t), np.sin(W * t)
    q = np.zeros((t.size, n))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    q[:, ix], q[:, ix + 1] = c * X[0] + s_ * X[1], -s_ * X[0] + c * X[1]      # R(-Wt) X
    qd[:, ix], qd[:, ix + 1] = W * (-s_ * X[0] + c * X[1]), W * (-c * X[0] - s_ * X[1])
    qdd[:, ix], qdd[:, ix + 1] = -W ** 2 * q[:, ix], -W ** 2 * q[:, ix + 1]
    assert np.abs(ring_acceleration(t, qdd, qd, q, N, W)).max() < 1e-12
    q2 = np.zeros_like(q)
    q2[:, ix] = 1e-4
    a = ring_acceleration(t, np.zeros_like(q), np.zeros_like(q), q2, N, W)
    np.testing.assert_allclose(np.hypot(a[:, 0], a[:, 1]), W ** 2 * 1e-4, rtol=1e-12)


def test_healthy_train_is_symmetric(lateral):
    """Identical in-phase planets, healthy, in a stable regime (100 % torque, 2 um errors: no contact
    loss): every planet carries the same mesh forces and the sun does not translate (the planets'
    forces on it cancel), to rounding.  (In the paper's case, 50 % torque with errors as large as the
    backlash, the symmetric state is unstable and rounding grows into unequal planet loads.)"""
    cfg = lateral.replace({"solver.duration_s": 0.02, "operating.input_torque_percent": 100.0,
                           "mesh.error_amplitude_sun_planet_um": 2.0, "mesh.error_amplitude_ring_planet_um": 2.0})
    sim = epicycle.simulate(cfg)
    F = sim.dataset.F_sp.values
    assert np.abs(F - F[:, :1]).max() < 1e-6 * np.abs(F).max()
    i = list(sim.dataset.tdof.values).index("sun_x")
    planet_motion = np.abs(sim.dataset.displacement.values[:, -2:]).max()
    assert np.abs(sim.dataset.displacement.values[:, i:i + 2]).max() < 1e-9 * planet_motion


def test_static_torque_balance(lateral):
    """Static equilibrium: the ring support holds the reaction torque T_D (i - 1), the sun meshes share
    T_D / r_bs equally."""
    from epicycle.model.equations import static_equilibrium
    s = System.from_config(lateral.replace({"mesh.half_backlash_sun_planet_um": 0.0,
                                            "mesh.half_backlash_ring_planet_um": 0.0}), warn=False)
    q, F = static_equilibrium(s)
    N = s.train.n_planets
    T_D = s.operating.input_torque
    np.testing.assert_allclose(F[:N], T_D / s.train.r_bs / N, rtol=1e-9)
    ring = s.element_names.index("ring-torsional-support")
    np.testing.assert_allclose(-F[ring], T_D * (s.train.ratio_sun_carrier - 1), rtol=1e-9)


def test_accelerometer_channels(lateral):
    """The total channel is the sum of the selected terms; 'motion' is the fixed-frame ring
    acceleration on the sensor axis; 'path' is sum w F_rp / m_path; units m/s^2."""
    sim = epicycle.simulate(lateral.replace({"crack.length_mm": 60.0, "solver.duration_s": 0.18}))
    psi = math.radians(30.0)
    sig = sim.sensor(epicycle.Sensor(angle=psi, kind="accelerometer", path_mass=4.0))
    a = sim.dataset.a_ring.values
    np.testing.assert_allclose(sig.motion.values, a[:, 0] * math.cos(psi) + a[:, 1] * math.sin(psi))
    np.testing.assert_allclose(sig.path.values, np.sum(sig.weight.values * sim.dataset.F_rp.values, axis=1) / 4.0)
    np.testing.assert_allclose(sig.total.values, sig.motion.values + sig.path.values)
    assert sig.attrs["units"] == "m/s^2" and sig.total.attrs["units"] == "m/s^2"
    only = sim.sensor(epicycle.Sensor(kind="accelerometer", terms=("motion",)))
    np.testing.assert_allclose(only.total.values, only.motion.values)
    from epicycle.diagnosis.features import crack_feature
    f = crack_feature(sig.dataset, sim.dataset, 1)
    assert f.A_channel > 0 and math.isnan(f.A_sun_planet) and f.A_ring_planet > 0


def test_ring_acceleration_equals_differentiated_motion(lateral):
    """The stored acceleration (from the equations of motion) equals the second derivative of the
    fixed-frame ring position sampled densely: central differences converge to it at second order, in a
    model without backlash (the acceleration jumps at a contact change)."""
    sim = epicycle.simulate(lateral.replace({"solver.duration_s": 0.01, "solver.fs_hz": 400000.0,
                                             "solver.rtol": 1e-10, "solver.atol": 1e-16,
                                             "operating.input_torque_percent": 100.0, "crack.length_mm": 100.0,
                                             "crack.model": "compliant-post",
                                             "mesh.error_amplitude_sun_planet_um": 2.0,
                                             "mesh.error_amplitude_ring_planet_um": 2.0,
                                             "mesh.half_backlash_sun_planet_um": 0.0,
                                             "mesh.half_backlash_ring_planet_um": 0.0}))
    ds = sim.dataset
    t = ds.time.values
    i = list(ds.tdof.values).index("ring_x")
    x, y = ds.displacement.values[:, i], ds.displacement.values[:, i + 1]
    W = 2 * math.pi * sim.frequencies.f_c
    X, Y = np.cos(W * t) * x - np.sin(W * t) * y, np.sin(W * t) * x + np.cos(W * t) * y
    a = ds.a_ring.values[:, 0]

    def error(k):                    # central differences on every k-th sample
        h = k * (t[1] - t[0])
        aX = (X[2 * k:] - 2 * X[k:-k] + X[:-2 * k]) / h ** 2
        return np.abs(aX - a[k:-k]).max()
    e1, e2 = error(1), error(2)
    assert e1 < 1e-3 * np.ptp(a)
    assert 3.5 < e2 / e1 < 4.5                      # the difference is the O(h^2) truncation alone


def test_netcdf_round_trip_and_cli(tmp_path, capsys):
    """`epicycle simulate --model lateral --crack-length 60 --sensor accelerometer --out` writes the
    accelerometer channel in m/s^2 and the lateral states; load_result reads them back."""
    out = tmp_path / "lat.nc"
    assert main(["simulate", "--model", "lateral", "--crack-length", "60", "--sensor", "accelerometer",
                 "--duration", "0.02", "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    ds = xr.open_dataset(out)
    assert ds.sensor_total.attrs["units"] == "m/s^2" and "sensor_motion" in ds and "sensor_path" in ds
    assert {"displacement", "velocity", "F_support", "a_ring", "theta_ring"} <= set(ds.data_vars)
    assert ds.attrs["model_type"] == "lateral" and ds.attrs["sensor_sensor_kind"] == "accelerometer"
    ds.close()
    sim = epicycle.load_result(out)
    assert sim.config.model_type == "lateral"
    from epicycle.analysis.initial_states import state_of
    y0, t0, _ = state_of(sim)
    assert y0.size == 2 * 3 * (5 + 3)


@pytest.mark.parametrize("changes,field", [
    ({"lateral.ring_bearing_N_per_m": -1e8}, "lateral.ring_bearing_N_per_m"),
    ({"lateral.planet_bearing_radial_N_per_m": 0.0}, "lateral.planet_bearing_radial_N_per_m"),
    ({"model.type": "torsional", "lateral.planet_bearing_radial_N_per_m": 1e8}, "only with model.type = 'lateral'"),
    ({"model.type": "spatial"}, "model.type = 'spatial': not known"),
    ({"model.formulation": "paper"}, "model.formulation = 'paper': the lateral model"),
    ({"model.type": "torsional", "sensor.kind": "accelerometer"}, "sensor.path_mass_kg: needed for the mass-scale path on the torsional model"),
    ({"sensor.terms": ["motion", "wind"]}, "sensor.terms"),
    ({"model.type": "torsional", "sensor.kind": "accelerometer", "sensor.terms": ["motion", "path"]},
     "sensor.terms: 'motion' needs model.type = 'lateral'"),
    ({"lateral.support_damping_ratio": 2.0}, "lateral.support_damping_ratio"),
])
def test_bad_lateral_config(lateral, changes, field):
    data = {k: dict(v) for k, v in lateral.data.items()}
    if changes.get("model.type") == "torsional":
        data.pop("lateral", None)
        data["sensor"].pop("terms", None)
        if "sensor.kind" not in changes:
            data["sensor"].pop("kind", None)
    cfg = epicycle.Config(data)
    with pytest.raises(ConfigError, match=None) as e:
        cfg.replace(changes)
    assert field in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("argv,field", [
    (["simulate", "--sensor", "accelerometer"], "sensor.path_mass_kg: needed for the mass-scale path on the torsional model"),
    (["simulate", "--model", "lateral", "--formulation", "paper"], "model.formulation = 'paper'"),
    (["modes", "--preset", "fan2016", "--model", "cylindrical"], "--model"),
])
def test_cli_bad_lateral_input(capsys, argv, field):
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ln]
    assert code == 2 and len(err) == 1 and field in err[0], err


def test_cli_modes_lateral(capsys):
    """`epicycle modes --model lateral` prints every mode with its class and multiplicity."""
    assert main(["modes", "--model", "lateral", "--json"]) == 0
    import json
    out = json.loads(capsys.readouterr().out)
    kinds = Counter(m["kind"] for m in out["modes"])
    assert kinds["translational"] == 12 and kinds["planet"] == 6 and len(out["modes"]) == 24
    assert main(["modes", "--model", "lateral"]) == 0
    text = capsys.readouterr().out
    assert "translational" in text and "x2" in text


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["ring_kg", "sun_bearing_N_per_m", "ring_torsional_N_m_per_rad", "planet_bearing_tangential_N_per_m",
                        "carrier_shaft_N_m_per_rad", "support_damping_ratio", "carrier_speed_terms"]),
       st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10 ** 16, 10 ** 16), st.booleans(),
                 st.text(max_size=4)))
def test_lateral_keys_accept_or_refuse_in_one_line(lateral, key, value):
    """Any value of a [lateral] key gives a model or a one-line ConfigError naming the key."""
    try:
        cfg = lateral.replace({f"lateral.{key}": value})
    except ConfigError as e:
        assert f"lateral.{key}" in str(e) and "\n" not in str(e)
        return
    s = System.from_config(cfg, warn=False)
    assert np.all(np.isfinite(s.M)) and np.all(np.isfinite(s.arrays.kmean))


def test_periodic_route_accelerometer_feature(lateral):
    """The accelerometer's order amplitudes from a periodic orbit's Fourier series (the motion term at
    orders k z_r +/- 1 only, the path term through the window) equal the sampled estimator on the
    orbit synthesised at 200 kHz, at N f_c, f_c and the orders z_r - 1, z_r + 1."""
    from epicycle.analysis.periodic import find_periodic_orbit, orbit_order_amplitudes, simulate_periodic
    from epicycle.diagnosis.features import feature_options
    from epicycle.model.system import System
    from epicycle.signals.spectrum import order_amplitudes
    cfg = lateral.replace({"operating.input_torque_percent": 100.0, "crack.length_mm": 100.0,
                           "crack.model": "compliant-post", "mesh.error_amplitude_sun_planet_um": 2.0,
                           "mesh.error_amplitude_ring_planet_um": 2.0})
    s = System.from_config(cfg, warn=False)
    orbit = find_periodic_orbit(s)
    assert orbit.converged, orbit.message
    z = cfg.train.teeth_ring
    orders = [cfg.train.n_planets, 1, z - 1, z + 1]
    sensor = epicycle.Sensor(angle=0.4, kind="accelerometer")
    four = orbit_order_amplitudes(s, orbit, orders, sensor)
    o = feature_options(cfg, 1, fs=200000.0)
    sim = simulate_periodic(cfg.replace({"solver.duration_s": o.duration, "solver.lead_time_s": o.lead_time,
                                         "solver.fs_hz": 200000.0}))
    sig = sim.sensor(sensor)
    for name in ("motion", "path", "total"):
        a, _ = order_amplitudes(sig[name].values, 200000.0, sim.frequencies.f_c, orders, t0=float(sig.time.values[0]))
        scale = max(float(np.max(a)), 1e-300)
        np.testing.assert_allclose(four[name], a, rtol=0, atol=1e-3 * scale, err_msg=name)
    assert four["motion"][0] < 1e-9 * four["motion"][2]          # no motion at N f_c in a periodic state
