"""Floquet stability on the gear kernel itself (issue 16), analytic tier.

The unloaded, backlash-free, undamped fan2016 train with a 20 % stiffness variation, driven at twice
the natural frequency of its highest mode (the middle of the first parametric-instability tongue):
its trivial orbit y = 0 is unstable.  The tangent stiffness must count every mesh in contact (by
contact state, whatever its deflection), or the monodromy of the unloaded train loses k(t) and every
multiplier reads 1.  Reference: an independent variational integration (scipy, rtol 1e-11) of
Phi' = [[0, I], [-M^-1 H diag(k(t)) G, 0]] Phi with k(t) from Eq. (9) evaluated here.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import epicycle
from epicycle.analysis.modal import modes
from epicycle.analysis.periodic import floquet_multipliers, rigid_mode
from epicycle.model.equations import jacobian_python
from epicycle.model.mesh import mesh_stiffness
from epicycle.model.system import System


#: a 20 % stiffness variation: the fundamental of Eq. (9), 2 k_a / pi, is 20 % of k_m
TWENTY_PERCENT = math.pi / 10


def _tongue_config(fan, ratio=TWENTY_PERCENT, torque_nm=0.0):
    base = fan.replace({"mesh.half_backlash_sun_planet_um": 0.0, "mesh.half_backlash_ring_planet_um": 0.0,
                        "mesh.damping_ratio": 0.0, "mesh.error_amplitude_sun_planet_um": 0.0,
                        "mesh.error_amplitude_ring_planet_um": 0.0, "mesh.stiffness_amplitude_ratio": ratio,
                        "operating.input_torque_percent": None, "operating.input_torque_Nm": torque_nm})
    f3 = max(m.frequency for m in modes(base).modes)
    tr = base.train
    rpm = 60 * tr.ratio_sun_carrier * 2 * f3 / tr.teeth_ring        # f_m = 2 f_3
    return base.replace({"operating.sun_speed_rpm": rpm}), f3


def _independent_multipliers(s):
    n = s.n_dof
    a = s.arrays
    phase = np.arctan2(a.ksin, a.kcos)
    ratio = np.divide(a.kvar * np.pi / 2, a.kmean, out=np.zeros_like(a.kmean), where=a.kmean != 0)
    Minv = np.linalg.inv(s.M)
    T = 2 * math.pi / s.omega_m

    def f(t, phi):
        k = mesh_stiffness(t, a.kmean, s.omega_m, ratio, s.mesh.n_harmonics, phase)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ (s.H @ (k[:, None] * s.G)), np.zeros((n, n))]])
        return (A @ phi.reshape(2 * n, 2 * n)).ravel()
    sol = solve_ivp(f, (0.0, T), np.eye(2 * n).ravel(), rtol=1e-11, atol=1e-13, method="DOP853")
    return floquet_multipliers(sol.y[:, -1].reshape(2 * n, 2 * n), rigid_mode(s.G))


def test_unloaded_backlash_free_train_in_the_tongue_is_unstable(fan):
    cfg, f3 = _tongue_config(fan)
    assert f3 == pytest.approx(3221.55, abs=0.01)
    s = System.from_config(cfg, warn=False)
    orbit = epicycle.periodic_orbit(s)
    ref = _independent_multipliers(s)
    assert orbit.converged and np.max(np.abs(orbit.y0)) == 0.0        # the trivial orbit
    assert not orbit.stable and np.max(np.abs(ref)) > 1.05
    assert orbit.max_multiplier == pytest.approx(float(np.max(np.abs(ref))), rel=1e-6)
    assert orbit.max_multiplier == pytest.approx(1.1699, abs=1e-3)     # issue 16's independent Floquet value
    # with a little torque the same answer (the old kernel only counted loaded meshes)
    loaded = epicycle.periodic_orbit(System.from_config(_tongue_config(fan, torque_nm=1e-3)[0], warn=False))
    assert loaded.max_multiplier == pytest.approx(orbit.max_multiplier, rel=1e-6)


def test_jacobian_twin_counts_meshes_by_contact_state(fan):
    cfg, _ = _tongue_config(fan)
    s = System.from_config(cfg, warn=False)
    n = s.n_dof
    J = jacobian_python(s, 1e-4, np.zeros(2 * n))
    a = s.arrays
    k = mesh_stiffness(1e-4, a.kmean, s.omega_m, np.full(a.kmean.size, TWENTY_PERCENT), s.mesh.n_harmonics,
                       np.arctan2(a.ksin, a.kcos))
    np.testing.assert_allclose(J[n:, :n], -np.linalg.solve(s.M, s.H @ (k[:, None] * s.G)), rtol=1e-12)


def test_orbit_deep_in_the_tongue_where_the_march_grows(fan):
    """|mu| ~ 1.28: the 60-period march diverges; Newton from the linear periodic response finds the
    unstable orbit, which is periodic (one tight DOPRI5 period returns to it) with the LTP multipliers."""
    cfg, _ = _tongue_config(fan, ratio=0.5)
    cfg = cfg.replace({"mesh.error_amplitude_sun_planet_um": 10.0})
    s = System.from_config(cfg, warn=False)
    orbit = epicycle.periodic_orbit(s)
    assert orbit.converged and "linear periodic response" in orbit.message and "march" in orbit.message
    assert not orbit.stable and orbit.max_multiplier > 1.25
    assert orbit.max_multiplier == pytest.approx(float(np.max(np.abs(_independent_multipliers(s)))), rel=1e-6)
    raw = epicycle.Dopri5(rtol=1e-11, atol=1e-16).integrate(s, orbit.y0, orbit.period, np.array([orbit.period]))
    assert np.max(np.abs(raw.y[0] - orbit.y0)) <= 1e-6 * np.max(np.abs(orbit.y0))


def test_cli_reports_the_unloaded_train_unstable(fan, tmp_path, capsys):
    import json
    import tomli_w
    cfg, _ = _tongue_config(fan)
    path = tmp_path / "tongue.toml"
    path.write_text(tomli_w.dumps(cfg.data))
    from epicycle.cli.main import main
    assert main(["periodic", "--config", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stable"] is False and out["floquet_multipliers_abs"][0] == pytest.approx(1.1699, abs=1e-3)


class _OneMesh(System):
    """A System of one DOF and one element (no sun and carrier, so no torque vector of the train)."""

    @property
    def torque(self):
        return np.zeros(self.n_dof)


def _single_mesh(fan, a, eps=0.2):
    """x'' + (1 + eps sin(W t)) x = 0 through the gear kernel: one DOF, one element (M = G = H = 1,
    k_mean = 1, the first harmonic of Eq. (9) only, amplitude eps), W = 2 / sqrt(a) (Mathieu a = 4/W^2,
    q = eps a / 2)."""
    from dataclasses import fields, replace
    from epicycle.model.assembled import MeshArrays
    s = System.from_config(fan, warn=False)
    s = _OneMesh(*(getattr(s, f.name) for f in fields(s)))
    one, zero = np.ones(1), np.zeros(1)
    arrays = MeshArrays(kmean=one, kvar=eps * one, kcos=one, ksin=zero, blash=zero, damp=zero, eamp=zero,
                        ecos=one, esin=zero, crack=zero)
    return replace(s, M=np.eye(1), G=np.eye(1), H=np.eye(1), arrays=arrays, omega_m=2 / math.sqrt(a),
                   mesh=replace(s.mesh, n_harmonics=1))


def test_mathieu_tongue_through_the_gear_kernel(fan):
    """The first tongue of the single-mesh Mathieu case, mapped with the compiled variational kernel
    (stability.ltp_max_multiplier), has its edges within 1 % of scipy's characteristic values
    b_1(q) and a_1(q) (eps = 0.2)."""
    import scipy.optimize
    import scipy.special
    from epicycle.analysis.stability import ltp_max_multiplier
    lo_ref = scipy.optimize.brentq(lambda a: a - scipy.special.mathieu_b(1, 0.1 * a), 0.5, 1.0)
    hi_ref = scipy.optimize.brentq(lambda a: a - scipy.special.mathieu_a(1, 0.1 * a), 1.0, 1.5)

    def unstable(a):
        return ltp_max_multiplier(_single_mesh(fan, a), steps_per_period=1500) > 1 + 1e-7

    grid = np.linspace(0.7, 1.4, 36)                       # the map, then its edges by bisection
    flags = np.array([unstable(a) for a in grid])
    assert flags[np.argmin(np.abs(grid - 1.0))] and not flags[0] and not flags[-1]

    from test_periodic import tongue_edge
    lo, hi = tongue_edge(unstable, 0.7, 1.0), tongue_edge(unstable, 1.4, 1.0)
    assert lo == pytest.approx(lo_ref, rel=0.01) and hi == pytest.approx(hi_ref, rel=0.01)


def test_fan2016_map_has_the_principal_tongue_at_twice_the_highest_mode(fan):
    from epicycle.analysis.stability import stability_map
    f3 = max(m.frequency for m in modes(fan).modes)
    tr = fan.train
    centre = 60 * tr.ratio_sun_carrier * 2 * f3 / tr.teeth_ring
    sm = stability_map(fan, [0.8 * centre, centre], values=[0.0, 0.6], workers=1, progress=False)
    mu = sm.dataset.max_multiplier.values
    assert mu[1, 1] > 1.0 and mu[1, 0] < 1.0 and mu[0, 1] < 1.0        # unstable only inside the tongue
    assert any(abs(c[0] - centre) < 1e-6 * centre and c[1] == 1 for c in sm.combinations)


def test_stability_map_points_are_cached(fan, monkeypatch):
    import epicycle.analysis.stability as st
    speeds, values = [12000.0, 13000.0], [0.0, 0.5]
    first = st.stability_map(fan, speeds, values=values, workers=1, progress=False)
    monkeypatch.setattr(st, "ltp_max_multiplier", lambda *a, **k: pytest.fail("recomputed a cached point"))
    again = st.stability_map(fan, speeds, values=values, workers=1, progress=False)
    np.testing.assert_array_equal(first.dataset.max_multiplier.values, again.dataset.max_multiplier.values)
    with pytest.raises(pytest.fail.Exception):
        st.stability_map(fan, speeds, values=[0.25], workers=1, progress=False)    # a new point is computed
