"""The compliant-post crack model: load sharing, limits, monotonic unloading of the cracked planet."""

import math

import numpy as np
import pytest

import epicycle
from epicycle.model.crack import post_stiffness
from epicycle.model.equations import static_equilibrium
from epicycle.model.system import System
from epicycle.solvers.options import Dopri5, SolverOptions


def _compliant(fan, **changes):
    return fan.replace({"crack.model": "compliant-post", **changes})


def _system(cfg):
    return System.from_config(cfg, warn=False)


def test_post_stiffness_from_table3_table4(fan):
    """k_post = 5290 N / (r_c * 0.17 deg) for a sound post (Tables 3-4); softer when cracked."""
    k0 = post_stiffness(0.0, fan.crack.law, fan.train.r_c)
    assert k0 == pytest.approx(5290 / (0.116875 * math.radians(0.17)), rel=1e-12)
    k = post_stiffness(np.array([0.0, 60.0, 145.0]), fan.crack.law, fan.train.r_c)
    assert np.all(np.diff(k) < 0)


def test_static_load_sharing_matches_hand_solved_network(fan):
    """Each planet path is three springs in series, 1/k_eff,i = 1/k_sp + 1/k_rp + 4 cos^2(alpha) / k_post,i
    (the post spring acts on both meshes through cos alpha), in parallel across planets:
    F_i = (T_D / r_bs) k_eff,i / sum_j k_eff,j.  Zero backlash, so no offsets."""
    cfg = _compliant(fan, **{"crack.length_mm": 80.0, "crack.post": 2, "mesh.half_backlash_sun_planet_um": 0.0,
                             "mesh.half_backlash_ring_planet_um": 0.0})
    s = _system(cfg)
    _, F = static_equilibrium(s)
    kp = cfg.crack.post_stiffnesses(5, cfg.train.r_c)
    ca = math.cos(cfg.train.pressure_angle)
    k_eff = 1 / (1 / cfg.mesh.k_sp + 1 / cfg.mesh.k_rp + 4 * ca ** 2 / kp)
    expect = cfg.operating.input_torque / cfg.train.r_bs * k_eff / k_eff.sum()
    np.testing.assert_allclose(F[:5], expect, rtol=1e-9)
    np.testing.assert_allclose(F[5:10], expect, rtol=1e-9)                   # F_rp = F_sp per planet
    np.testing.assert_allclose(F[10:], 2 * ca * expect, rtol=1e-9)           # post force = 2 F cos(alpha)


def test_healthy_compliant_train_shares_load_equally(fan):
    sim = epicycle.simulate(_compliant(fan, **{"operating.input_torque_percent": 200.0}), SolverOptions(duration=0.1))
    F = sim.dataset.F_sp.values
    assert np.max(np.abs(F - F[:, :1])) <= 1e-9 * np.max(np.abs(F))
    assert sim.dataset.F_sp.mean("time").values == pytest.approx(np.full(5, 2 * 691.0 / (5 * fan.train.r_bs)), rel=1e-3)


def test_stiff_posts_approach_the_rigid_post_model(fan):
    """Stated limit: with k_post = 1e13 N/m (4 cos^2 alpha / k_post = 3.5e-4 of the mesh compliance)
    the mesh forces of a periodic case differ from the rigid-post model's by under 1e-3 of their
    peak; with the table's 1.5e7 N/m they differ by far more."""
    base = {"operating.input_torque_percent": 200.0}
    opts = SolverOptions(Dopri5(rtol=1e-9, atol=1e-14), duration=0.01, lead_time=0.05)
    rigid = epicycle.simulate(fan.replace(base), opts).dataset.F_sp.values
    stiff = epicycle.simulate(_compliant(fan, **base, **{"crack.post_stiffness_N_per_m": 1e13}), opts).dataset.F_sp.values
    table = epicycle.simulate(_compliant(fan, **base), opts).dataset.F_sp.values
    peak = np.max(np.abs(rigid))
    assert np.max(np.abs(stiff - rigid)) < 1e-3 * peak
    assert np.max(np.abs(table - rigid)) > 1e-2 * peak


def test_cracked_planet_unloads_monotonically(fan):
    means = []
    for l in (0.0, 30.0, 60.0, 100.0, 145.0):
        sim = epicycle.simulate(_compliant(fan, **{"crack.length_mm": l, "operating.input_torque_percent": 100.0}),
                                SolverOptions(duration=0.1))
        means.append(float(sim.dataset.F_sp.mean("time").values[0]))
    assert np.all(np.diff(means) < 0), means
    assert means[-1] < 0.5 * means[0]


def test_compliant_post_needs_lagrange(fan):
    with pytest.raises(epicycle.ConfigError, match="compliant-post"):
        System.from_config(_compliant(fan).replace({"model.formulation": "paper"}), warn=False)


def test_compliant_rhs_twin(fan):
    from epicycle import kernels as K
    from epicycle.model.equations import rhs_python
    s = _system(_compliant(fan, **{"crack.length_mm": 40.0, "crack.post": 4}))
    p = s.params
    rng = np.random.default_rng(0)
    n = s.n_dof
    for _ in range(20):
        y = np.concatenate([rng.normal(0, 2e-4, n), rng.normal(0, 2.0, n)])
        dy = np.empty(2 * n)
        K.rhs(0.01, y, *p, dy, np.empty(3 * p.PG.shape[0]), np.empty(n), None)
        b = rhs_python(s, 0.01, y)
        assert np.max(np.abs(dy - b)) <= 1e-9 * np.max(np.abs(b))
