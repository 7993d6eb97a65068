"""Analytic and property tier: balances, symmetry, the linear closed form, periodicity, failures."""

import math

import numpy as np
import pytest

import epicycle
from epicycle.model.system import System
from epicycle.solvers.options import Dopri5, SolverOptions


def _whole_periods(cfg, n_periods=200, per_period=32, lead=0.05):
    f_m = epicycle.characteristic_frequencies(cfg.train, cfg.operating.sun_speed_rpm).f_m
    return SolverOptions(Dopri5(rtol=1e-9, atol=1e-14), duration=n_periods / f_m, lead_time=lead, fs=per_period * f_m)


def test_healthy_planets_respond_identically(fan):
    """Equally spaced, in-phase, identical planets (the paper's assumption 6): all planets' mesh
    forces are equal at every sample, also in the irregular 50 % torque case."""
    ds = epicycle.simulate(fan, SolverOptions(duration=0.2)).dataset
    for v in ("x_sp", "x_rp", "F_sp", "F_rp"):
        a = ds[v].values
        assert np.max(np.abs(a - a[:, :1])) <= 1e-9 * np.max(np.abs(a)), v


def test_torque_balance_of_mean_mesh_forces(fan):
    """Averaged over whole mesh periods of a periodic steady state: N r_bs <F_sp> = T_D (sun) and
    N (r_bs <F_sp> + r_br <F_rp>) = T_L (carrier)."""
    cfg = fan.replace({"operating.input_torque_percent": 200.0})
    sim = epicycle.simulate(cfg, _whole_periods(cfg))
    assert sim.periodicity.verdict == "period-1"
    tr, op = cfg.train, cfg.operating
    F_sp = sim.dataset.F_sp.mean("time").values
    F_rp = sim.dataset.F_rp.mean("time").values
    assert tr.r_bs * F_sp.sum() == pytest.approx(op.input_torque, rel=1e-7)
    assert tr.r_bs * F_sp.sum() + tr.r_br * F_rp.sum() == pytest.approx(op.load_torque, rel=1e-7)


def test_linear_steady_amplitude_matches_closed_form(fan):
    """Constant stiffness, no backlash (so no contact loss), error excitation E sin(omega_m t):
    the steady amplitude of every mesh deflection equals |G q^ - E^| with
    q^ = (K - w^2 M + i w C)^-1 H (k + i w c) E^ (the linear frequency response)."""
    cfg = fan.replace({"mesh.stiffness_amplitude_ratio": 0.0, "mesh.half_backlash_sun_planet_um": 0.0,
                       "mesh.half_backlash_ring_planet_um": 0.0,
                       "mesh.error_phase_ring_planet_deg": 40.0})
    sim = epicycle.simulate(cfg, _whole_periods(cfg))
    system = System.from_config(cfg)
    a = system.arrays
    w = system.omega_m
    E = a.eamp * (a.ecos + 1j * a.esin)
    K, C, M = system.mean_stiffness_matrix, system.damping_matrix, system.M
    q = np.linalg.solve(K - w ** 2 * M + 1j * w * C, system.H @ ((a.kmean + 1j * w * a.damp) * E))
    x_hat = np.abs(system.G @ q - E)
    t = sim.dataset.time.values
    x = np.concatenate([sim.dataset.x_sp.values, sim.dataset.x_rp.values], axis=1)
    lockin = 2 * np.abs(np.mean((x - x.mean(0)) * np.exp(-1j * w * t)[:, None], axis=0))
    np.testing.assert_allclose(lockin, x_hat, rtol=1e-6)


def test_periodicity_detects_period_1_and_irregular(fan):
    per1 = epicycle.simulate(fan.replace({"operating.input_torque_percent": 200.0}), SolverOptions(duration=0.3))
    assert per1.periodicity.verdict == "period-1" and per1.periodicity.mismatch < 1e-5
    irregular = epicycle.simulate(fan, SolverOptions(duration=0.3))
    assert irregular.periodicity.verdict == "not periodic"
    assert "initial state" in irregular.periodicity.message


def test_paper_formulation_diverges_with_a_message(fan):
    """Eq. (5)/(18) as printed: the planet equation's sign mix gives the planets a negative stiffness
    k_sp - k_rp < 0 (docs/model.md section 4); the run must stop and say when and where."""
    sim = epicycle.simulate(fan.replace({"model.formulation": "paper"}), SolverOptions(duration=0.2))
    st = sim.status
    assert not st.ok and st.code == "diverged"
    assert "at t = " in st.message and "theta_" in st.message
    assert 0 < st.info["t_stop_s"] < 0.01
    assert np.all(np.isfinite(sim.dataset.F_sp.values))


def test_max_steps_reported(fan):
    sim = epicycle.simulate(fan, SolverOptions(duration=0.1, max_steps=500))
    assert sim.status.code == "too many steps" and "solver.max_steps = 500" in sim.status.message


def test_unbalanced_torque_accelerates_the_rigid_mode(fan):
    cfg = fan.replace({"operating.balanced": False, "operating.load_torque_Nm": 0.0})
    with pytest.warns(epicycle.EpicycleWarning, match="rigid-body mode"):
        sim = epicycle.simulate(cfg, SolverOptions(duration=0.5))
    # free carrier, 345.5 N m on the sun: the deviations grow until the divergence limit
    assert sim.status.code == "diverged"


def test_crack_warning_states_the_factor(fan):
    with pytest.warns(epicycle.EpicycleWarning, match=r"65x the half backlash"):
        System.from_config(fan.replace({"crack.length_mm": 60.0}))


@pytest.mark.model_warnings("the half backlash")
def test_crack_shift_enters_only_the_cracked_planet(fan):
    """Eq. (17): the imposed shift adds G[:, carrier] * Delta theta_f to the cracked planet's meshes."""
    cfg = fan.replace({"crack.length_mm": 60.0, "crack.post": 3})
    s = System.from_config(cfg)
    a_f = math.radians(float(cfg.crack.law.amplitude_deg(60.0)))
    N = cfg.train.n_planets
    expect = np.zeros(2 * N)
    expect[2], expect[N + 2] = -cfg.train.r_bs * a_f, -cfg.train.r_br * a_f
    np.testing.assert_allclose(s.arrays.crack, expect, rtol=1e-12)


def test_post_inertia_is_the_prescribed_motion_of_the_cracked_planet(fan):
    """crack.post_inertia: Q(t) = -m_i a_f omega^2 cos(omega t), m_i the cracked planet's share of the
    carrier column of M (m_p r_c^2 + I_p, and -I_p on the planet); the tangential load on the planet,
    m_p r_c a_f omega^2, is about 64 kN at 60 mm (issue 16's estimate from the preset)."""
    cfg = fan.replace({"crack.length_mm": 60.0, "crack.post": 2, "crack.post_inertia": True})
    s = System.from_config(cfg, warn=False)
    tr, a_f, w = cfg.train, s.crack.amplitude, s.omega_m
    f = s.inertial_forcing
    assert f[1] == pytest.approx(-(tr.mass_planet * tr.r_c ** 2 + tr.I_p) * a_f * w ** 2, rel=1e-12)
    assert f[3] == pytest.approx(tr.I_p * a_f * w ** 2, rel=1e-12) and np.count_nonzero(f) == 2
    # the same as the carrier column of M for planet 2 alone, times the post's acceleration
    m_col = np.zeros(s.n_dof)
    m_col[1], m_col[3] = tr.mass_planet * tr.r_c ** 2 + tr.I_p, -tr.I_p
    np.testing.assert_allclose(f, -m_col * a_f * w ** 2, rtol=1e-12)
    assert tr.mass_planet * tr.r_c * a_f * w ** 2 == pytest.approx(64e3, rel=0.05)
    off = System.from_config(cfg.replace({"crack.post_inertia": False}), warn=False)
    assert not np.any(off.inertial_forcing)
    compliant = System.from_config(cfg.replace({"crack.model": "compliant-post"}), warn=False)
    assert not np.any(compliant.inertial_forcing)


def test_a_pin_position_error_shifts_load_by_the_mesh_stiffness(fan):
    """Static load sharing with planet 1's pin 5 um ahead (mesh.pin_position_error_um): the pin
    error acts as a static carrier rotation e / r_c of that planet alone, so its meshes carry the
    extra deflection and the others share the difference; the total sun-mesh force still balances
    the input torque (T_D / r_bs).  Checked against an independent solve of K q = T - H k d0."""
    from epicycle.model.equations import static_equilibrium
    from epicycle.model.system import System
    cfg = fan.replace({"operating.input_torque_percent": 200.0})
    base = System.from_config(cfg, warn=False)
    e = np.array([5.0, 0.0, 0.0, 0.0, 0.0]) * 1e-6
    pin = System.from_config(cfg.replace({"mesh.pin_position_error_um": (e * 1e6).tolist()}), warn=False)
    q0, F0 = static_equilibrium(base)
    q1, F1 = static_equilibrium(pin)
    N = 5
    d0 = np.zeros(2 * N)
    d0[[0, N]] = pin.G[[0, N], 1] * e[0] / pin.train.r_c
    K = pin.H @ (pin.arrays.kmean[:, None] * pin.G)
    q_ind, *_ = np.linalg.lstsq(K, pin.torque + pin.H @ (pin.arrays.kmean * (pin.arrays.blash - d0)), rcond=None)
    F_ind = pin.arrays.kmean * (pin.G @ q_ind + d0 - pin.arrays.blash)
    np.testing.assert_allclose(F1, F_ind, rtol=1e-9)
    assert F1[0] != pytest.approx(F0[0], rel=1e-3)               # planet 1's sun mesh load changes
    np.testing.assert_allclose(F1[:N].sum(), F0[:N].sum(), rtol=1e-9)   # the torque balance holds
    np.testing.assert_allclose(F1[1], F1[2], rtol=1e-12)             # the sound planets alike
