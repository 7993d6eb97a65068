"""Reference tier for the lateral model: closed forms and independent calculations.

* the steady-state response of the linear model (no backlash, constant stiffness) to a harmonic
  transmission error, time-marched by the package, against a complex solve of (K - W^2 M + i W C) X = F;
* a single translational mode against its closed form sqrt(k/m);
* the planet modes against the 3-DOF problem of one planet between a still sun, ring and carrier
  (Lin & Parker 1999: in a planet mode the central members do not move);
* reduction: with stiff supports the frequencies and a periodic orbit's mesh forces tend to the
  torsional model's, at the rate O(1/s) of the stiffness factor s.
"""

import math

import numpy as np
import pytest
import scipy.linalg as sla

import epicycle
from epicycle.analysis.modal import modes
from epicycle.model.system import System
from epicycle.solvers.options import Dopri5, SolverOptions

SUPPORTS = ("sun_bearing_N_per_m", "ring_bearing_N_per_m", "carrier_bearing_N_per_m", "ring_torsional_N_m_per_rad",
            "planet_bearing_radial_N_per_m", "planet_bearing_tangential_N_per_m")


@pytest.fixture(scope="module")
def lateral():
    return epicycle.load_preset("fan2016_lateral")


def _stiffened(cfg, s):
    lat = cfg.lateral
    values = (lat.k_sun, lat.k_ring, lat.k_carrier, lat.k_ring_torsion, lat.k_planet_radial, lat.k_planet_tangential)
    return cfg.replace({f"lateral.{k}": v * s for k, v in zip(SUPPORTS, values)})


def test_linear_response_against_complex_solve(lateral):
    """Linear model forced by the transmission error e_j = E sin(W t + phi_j) of every mesh: the
    time-marched steady state (DOPRI5, rtol 1e-10) has, at W, the amplitudes of the complex solve
    of (K - W^2 M + i W C) X = H (k + i W c) E_hat, to 1e-6 of the largest."""
    N = lateral.train.n_planets
    cfg = lateral.replace({"mesh.stiffness_amplitude_ratio": 0.0, "mesh.half_backlash_sun_planet_um": 0.0,
                           "mesh.half_backlash_ring_planet_um": 0.0,
                           "mesh.error_phase_sun_planet_deg": [0.0, 40.0, 95.0, 170.0, 300.0][:N],
                           "mesh.error_phase_ring_planet_deg": [10.0, 80.0, 200.0, 250.0, 330.0][:N]})
    s = System.from_config(cfg, warn=False)
    W = s.omega_m
    T = 2 * math.pi / W
    lead = 300 * T                                    # every transient down by e^-20 or more
    fs = 64 / T
    opts = SolverOptions(method=Dopri5(rtol=1e-10, atol=1e-16), duration=8 * T, lead_time=lead, fs=fs)
    sim = epicycle.simulate(s, opts)
    assert sim.status.ok
    t = sim.dataset.time.values
    q = np.concatenate([sim.dataset.theta.values, sim.dataset.theta_ring.values[:, None],
                        sim.dataset.displacement.values], axis=1)
    n8 = 8 * 64
    coeff = 2 * np.mean(q[:n8] * np.exp(-1j * W * t[:n8])[:, None], axis=0)     # q ~ Re(X e^{iWt})
    a = s.arrays
    phase = np.arctan2(a.esin, a.ecos)
    e_hat = a.eamp * np.exp(1j * (phase - math.pi / 2))                          # E sin(Wt + phi) = Re(E e^{i(phi - pi/2)} e^{iWt})
    K, C, M = s.mean_stiffness_matrix, s.damping_matrix, s.M
    F = s.H @ ((a.kmean + 1j * W * a.damp) * e_hat)
    X = np.linalg.solve(K - W ** 2 * M + 1j * W * C, F)
    scale = np.abs(X).max()
    # the rigid-body coordinate carries an arbitrary constant drift only in the mean, not at W
    assert np.abs(coeff - X).max() < 1e-6 * scale, np.abs(coeff - X).max() / scale


def test_single_translational_mode_closed_form(lateral):
    """With the ring meshes made soft (1e3 N/m against a 1e9 N/m ring bearing) the ring's translational
    pair tends to sqrt(k_r / m_r); the coupling shifts it by at most N k_rp / (2 k_r) relative (2.5e-6)."""
    cfg = lateral.replace({"mesh.stiffness_ring_planet_N_per_m": 1e3, "mesh.stiffness_sun_planet_N_per_m": 9e8,
                           "mesh.damping_sun_planet_Ns_per_m": 1.0, "mesh.damping_ring_planet_Ns_per_m": 1.0,
                           "mesh.contact_ratio": None, "mesh.single_tooth_stiffness_N_per_mm_um": None,
                           "mesh.damping_ratio": None})
    f_closed = math.sqrt(cfg.lateral.k_ring / cfg.lateral.ring_mass) / (2 * math.pi)
    res = modes(cfg)
    f = np.array([m.frequency for m in res.modes if m.kind == "translational"])
    best = f[np.argmin(np.abs(f - f_closed))]
    assert abs(best / f_closed - 1) < 2.5e-6 * 2
    assert np.sum(np.abs(f / f_closed - 1) < 1e-5) == 2                       # a pair


def test_planet_modes_against_one_planet_problem(lateral):
    """Planet modes (multiplicity N - 3): the eigenproblem of one planet (rotation, radial, tangential)
    on its bearing, meshing with a still sun and ring (Lin & Parker 1999)."""
    s = System.from_config(lateral, warn=False)
    tr = s.train
    a_s, a_r = s.alpha
    g_s = np.array([-tr.r_bp, -math.sin(a_s), -math.cos(a_s)])       # x_sn on (theta_p, zeta, eta)
    g_r = np.array([tr.r_bp, math.sin(a_r), -math.cos(a_r)])         # x_rn
    lat = lateral.lateral
    K = (s.mesh.k_sp * np.outer(g_s, g_s) + s.mesh.k_rp * np.outer(g_r, g_r)
         + np.diag([0.0, lat.k_planet_radial, lat.k_planet_tangential]))
    M = np.diag([tr.I_p, tr.mass_planet, tr.mass_planet])
    f_ref = np.sqrt(sla.eigh(K, M, eigvals_only=True)) / (2 * math.pi)
    res = modes(lateral)
    f = np.unique(np.round([m.frequency for m in res.modes if m.kind == "planet"], 6))
    assert all(m.multiplicity == tr.n_planets - 3 for m in res.modes if m.kind == "planet")
    np.testing.assert_allclose(np.sort(f), np.sort(f_ref), rtol=1e-9)


def test_reduction_to_torsional_frequencies(fan, lateral):
    """Supports stiffened by s = 1e2, 1e3, 1e4: the lowest 2 + N lateral frequencies tend to the
    torsional model's, the error falling tenfold per decade of s (O(1/s))."""
    ft = np.sort([m.frequency for m in modes(fan).modes])
    errors = []
    for s in (1e2, 1e3, 1e4):
        fl = np.sort([m.frequency for m in modes(_stiffened(lateral, s)).modes])[:ft.size]
        errors.append(np.max(np.abs(fl[1:] / ft[1:] - 1)))
    rates = np.log10(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-3
    np.testing.assert_allclose(rates, 1.0, atol=0.05)


def test_reduction_periodic_orbit_mesh_forces(fan):
    """A healthy period-1 orbit (linear regime: no contact loss) of the lateral model with supports
    stiffened by s = 1e2, 1e3, 1e4 tends to the torsional orbit: mean and peak-to-peak mesh forces,
    error O(1/s)."""
    from epicycle.analysis.periodic import find_periodic_orbit
    base = fan.replace({"operating.input_torque_percent": 100.0, "mesh.error_amplitude_sun_planet_um": 2.0,
                        "mesh.error_amplitude_ring_planet_um": 2.0})
    lat = epicycle.load_preset("fan2016_lateral")

    def forces(system):
        orbit = find_periodic_orbit(system, n=1)
        assert orbit.converged, orbit.message
        traj = orbit.trajectory[:-1]
        t = np.arange(traj.shape[0]) * orbit.period / traj.shape[0]
        _, fe, fd, _ = system.element_response(t, traj)
        F = (fe + fd)[:, :system.n_meshes]
        return np.concatenate([F.mean(axis=0), F.max(axis=0) - F.min(axis=0)])

    ref = forces(System.from_config(base, warn=False))
    errors = []
    for s in (1e2, 1e3, 1e4):
        cfg = _stiffened(lat, s).replace({"operating.input_torque_percent": 100.0,
                                          "mesh.error_amplitude_sun_planet_um": 2.0,
                                          "mesh.error_amplitude_ring_planet_um": 2.0, "crack.post_inertia": False})
        errors.append(np.max(np.abs(forces(System.from_config(cfg, warn=False)) - ref)) / np.abs(ref).max())
    rates = np.log10(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((rates > 0.9) & (rates < 1.2)), (errors, rates)
    assert errors[-1] < 2e-3, errors
