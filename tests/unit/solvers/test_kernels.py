"""Analytic tier: compiled kernels against their readable twins, tableau and convergence order."""

import numpy as np
import pytest
import scipy.integrate._ivp.rk as scipy_rk

from epicycle import kernels as K
from epicycle.kernels import steppers
from epicycle.model.equations import mesh_response, rhs_python
from epicycle.model.system import System
from epicycle.solvers import stepping


def _system(cfg):
    return System.from_config(cfg, warn=False)


def _compiled_rhs(system):
    p = system.params
    n = system.n_dof

    def f(t, y):
        dy = np.empty(2 * n)
        K.rhs(t, np.ascontiguousarray(y, dtype=float), *p, dy, np.empty(3 * p.PG.shape[0]), np.empty(n), None)
        return dy
    return f


CASES = {
    "healthy": {},
    "crack-post2": {"crack.length_mm": 60.0, "crack.post": 2},
    "crack-post-inertia": {"crack.length_mm": 60.0, "crack.post": 4, "crack.post_inertia": True},
    "paper": {"model.formulation": "paper", "crack.length_mm": 30.0},
    "phased": {"mesh.error_phase_sun_planet_deg": [0.0, 72.0, 144.0, 216.0, 288.0],
               "mesh.stiffness_phase_ring_planet_deg": [0.0, 10.0, 20.0, 30.0, 40.0], "mesh.stiffness_harmonics": 6},
    "scatter": {"mesh.pin_position_error_um": [5.0, -3.0, 0.0, 2.0, 0.0],
                "mesh.half_backlash_sun_planet_um": [8.0, 9.0, 10.0, 11.0, 12.0],
                "mesh.error_amplitude_ring_planet_um": [5.0, 6.0, 7.0, 8.0, 9.0]},
    "scatter-compliant": {"mesh.pin_position_error_um": [5.0, -3.0, 0.0, 2.0, 0.0], "crack.model": "compliant-post",
                          "crack.length_mm": 40.0},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_rhs_equals_python_twin(fan, case):
    system = _system(fan.replace(CASES[case]))
    f = _compiled_rhs(system)
    rng = np.random.default_rng(1)
    n = system.n_dof
    for _ in range(50):
        y = np.concatenate([rng.normal(0, 2e-4, n), rng.normal(0, 2.0, n)])
        t = rng.uniform(0, 0.1)
        a, b = f(t, y), rhs_python(system, t, y)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.max(np.abs(b)))


def test_dopri5_tableau_matches_scipy():
    """Our Dormand-Prince coefficients equal scipy's RK45 tableau (independent source)."""
    A = np.array([[0, 0, 0, 0, 0], [K.A21, 0, 0, 0, 0], [K.A31, K.A32, 0, 0, 0], [K.A41, K.A42, K.A43, 0, 0],
                  [K.A51, K.A52, K.A53, K.A54, 0], [K.A61, K.A62, K.A63, K.A64, K.A65]])
    np.testing.assert_allclose(A, scipy_rk.RK45.A, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose([K.A71, 0, K.A73, K.A74, K.A75, K.A76], scipy_rk.RK45.B, rtol=1e-15)
    np.testing.assert_allclose([0, K.C2, K.C3, K.C4, K.C5, 1.0], scipy_rk.RK45.C, rtol=1e-15)
    # scipy's E is (4th minus 5th order); ours is 5th minus 4th
    np.testing.assert_allclose([K.E1, 0, K.E3, K.E4, K.E5, K.E6, K.E7], -scipy_rk.RK45.E, rtol=1e-12)


def test_dopri5_dense_output_order():
    """Dense output on y' = cos t: error of the continuous extension falls as h^5 (local, order 4)."""
    f = lambda t, y: np.array([np.cos(t)])  # noqa: E731
    errs = []
    for h in (0.2, 0.1, 0.05):
        y1, _, k = stepping.dopri5_step(f, 0.0, np.array([0.0]), h)
        errs.append(abs(stepping.dense(np.array([0.0]), y1, k, h, 0.37)[0] - np.sin(0.37 * h)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 4.6), orders


def _close(a, b, rtol):
    """|a - b| <= rtol * (largest |b| of that state component), for every sample and component."""
    scale = np.max(np.abs(b), axis=0)
    worst = np.max(np.abs(a - b) / np.where(scale > 0, scale, 1.0))
    assert worst <= rtol, f"largest relative difference {worst:.2e} > {rtol:.0e}"


def _smooth(fan):
    """Linear, smooth variant: no backlash, time-varying stiffness kept (Eq. 9)."""
    return fan.replace({"mesh.half_backlash_sun_planet_um": 0.0, "mesh.half_backlash_ring_planet_um": 0.0,
                        "operating.input_torque_percent": 100.0})


def test_compiled_dopri5_equals_python_twin(fan):
    system = _system(_smooth(fan).replace({"crack.length_mm": 20.0}))
    y0 = np.zeros(2 * system.n_dof)
    t_out = np.linspace(0, 1e-3, 11)
    Y, code, t_stop, where, stats = K.dopri5_solve(y0, 0.0, 1e-3, t_out, 1e-6, 1e-12, 1e-6, 1e-3, 10 ** 6, 1.0, False, False,
                                                   *system.params)
    Yp, acc, rej = stepping.dopri5(lambda t, y: rhs_python(system, t, y), 0.0, 1e-3, y0, t_out)
    assert code == K.SUCCESS and stats[0] == acc and stats[1] == rej
    _close(Y, Yp, rtol=1e-8)


def test_compiled_rk4_equals_python_twin(fan):
    system = _system(_smooth(fan))
    y0 = np.zeros(2 * system.n_dof)
    h, n = 2e-6, 200
    t_out = np.arange(n + 1) * h
    Y, code, *_ = K.rk4_solve(y0, 0.0, n * h, t_out, h, 10 ** 6, 1.0, *system.params)
    Yp = stepping.rk4(lambda t, y: rhs_python(system, t, y), 0.0, y0, h, n)
    assert code == K.SUCCESS
    _close(Y, Yp, rtol=1e-9)


def _reference_state(system, T):
    y0 = np.zeros(2 * system.n_dof)
    Y, code, *_ = K.dopri5_solve(y0, 0.0, T, np.array([T]), 1e-12, 1e-18, 1e-7, 1e-5, 10 ** 7, 1.0, False, True,
                                 *system.params)
    assert code == K.SUCCESS
    return Y[0]


def test_rk4_convergence_order_4(fan):
    system = _system(_smooth(fan))
    T = 2e-3
    ref = _reference_state(system, T)
    errs = []
    for h in (8e-6, 4e-6, 2e-6):
        Y, code, *_ = K.rk4_solve(np.zeros(2 * system.n_dof), 0.0, T, np.array([T]), h, 10 ** 7, 1.0, *system.params)
        errs.append(np.max(np.abs(Y[0] - ref)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 4) < 0.3), orders


def test_compiled_dopri5_convergence_order_5(fan):
    """Fixed steps of the compiled DOPRI5 loop: global error ~ h^5."""
    system = _system(_smooth(fan))
    T = 2e-3
    ref = _reference_state(system, T)
    errs = []
    for n_steps in (50, 100, 200):
        h = T / n_steps
        Y, code, t_stop, where, stats = K.dopri5_solve(np.zeros(2 * system.n_dof), 0.0, T, np.array([T]), 1e-6, 1e-12,
                                                       h, 1.0, 10 ** 6, 1.0, True, False, *system.params)
        assert code == K.SUCCESS and stats[0] >= n_steps and stats[1] == 0
        errs.append(np.max(np.abs(Y[0] - ref)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 5) < 0.4), orders


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_element_response_equals_mesh_response(fan, case):
    from epicycle.model.equations import mesh_response
    from epicycle.model.mesh import contact_state
    system = _system(fan.replace(CASES[case]))
    rng = np.random.default_rng(3)
    n = system.n_dof
    t = rng.uniform(0, 0.1, 50)
    Y = np.concatenate([rng.normal(0, 2e-4, (50, n)), rng.normal(0, 2.0, (50, n))], axis=1)
    p = system.params
    x, fe, fd, contact = K.element_response(t, Y, p.gidx, p.P, p.PG, p.nharm, p.omega)
    r = mesh_response(system, t, Y[:, :n], Y[:, n:])
    assert np.array_equal(contact, contact_state(r["x"], system.arrays.blash))
    for a, b in ((x, r["x"]), (fe, r["F_elastic"]), (fd, r["F_damping"])):
        assert np.max(np.abs(a - b)) <= 1e-9 * max(np.max(np.abs(b)), 1e-300)


def test_compiled_event_located_dopri5_equals_python_twin(fan):
    """Contact changes located: the 60 mm / 50 % case separates its teeth within the first 0.3 ms."""
    system = _system(fan.replace({"crack.length_mm": 60.0}))
    y0 = np.zeros(2 * system.n_dof)
    T = 6e-4
    t_out = np.linspace(0, T, 13)
    Y, code, t_stop, where, stats = K.dopri5_solve(y0, 0.0, T, t_out, 1e-6, 1e-12, 1e-6, 1e-3, 10 ** 6, 1.0, False,
                                                   True, *system.params)
    n = system.n_dof

    def deflections(t, y):
        r = mesh_response(system, np.array([t]), y[None, :n], y[None, n:])
        return r["x"][0], r["xdot"][0]

    Yp, acc, rej = stepping.dopri5(lambda t, y, s: rhs_python(system, t, y, s), 0.0, T, y0, t_out,
                                   events=(deflections, system.arrays.blash))
    assert code == K.SUCCESS and stats[3] > 0, stats
    assert stats[0] == acc and stats[1] == rej
    _close(Y, Yp, rtol=1e-8)


def test_first_exit_finds_the_first_sign_change():
    """Property: on random cubics the kernel's branch exit is a sign change with none before it."""
    rng = np.random.default_rng(5)
    th = np.linspace(0, 1, 20001)
    found = 0
    for _ in range(400):
        g0, d0, g1, d1 = abs(rng.normal()), rng.normal() * 3, rng.normal(), rng.normal() * 3
        g = stepping_cubic(g0, d0, g1, d1, th)
        r = steppers._first_exit(g0, d0, g1, d1, 1e-6)
        assert (r == 2.0) == (stepping.first_exit(g0, d0, g1, d1) is None)
        if r == 2.0:
            assert np.all(g >= -1e-12)
        else:
            found += 1
            assert abs(r - stepping.first_exit(g0, d0, g1, d1)) < 1e-11
            assert stepping_cubic(g0, d0, g1, d1, r) < 0 <= stepping_cubic(g0, d0, g1, d1, r - 1e-11)
            assert np.all(g[th < r - 1e-4] >= 0)
    assert 50 < found < 350


def stepping_cubic(g0, d0, g1, d1, th):
    th = np.asarray(th, float)
    return ((2 * th ** 3 - 3 * th ** 2 + 1) * g0 + (th ** 3 - 2 * th ** 2 + th) * d0
            + (-2 * th ** 3 + 3 * th ** 2) * g1 + (th ** 3 - th ** 2) * d1)


def test_event_location_converges_with_the_tolerance(fan):
    """Analytic property: with every contact change located the error of the 60 mm / 50 % start-up
    (to an rtol 1e-12 reference) falls in proportion to rtol; stepping across the kinks it does
    not (measured: 2e-7 vs 1e-5 at rtol 1e-6, 2e-9 at 1e-8)."""
    system = _system(fan.replace({"crack.length_mm": 60.0}))
    n = system.n_dof
    T = 0.01
    t_out = np.linspace(0, T, 2001)

    def run(rtol, events):
        Y, code, _, _, stats = K.dopri5_solve(np.zeros(2 * n), 0.0, T, t_out, rtol, rtol * 1e-6, 1e-6, 1e-3, 10 ** 7,
                                              1.0, False, events, *system.params)
        assert code == K.SUCCESS
        return mesh_response(system, t_out, Y[:, :n], Y[:, n:])["F"], stats

    ref, _ = run(1e-12, True)
    scale = np.max(np.abs(ref))
    err = {}
    for rtol in (1e-6, 1e-8):
        for ev in (True, False):
            F, stats = run(rtol, ev)
            err[rtol, ev] = np.max(np.abs(F - ref)) / scale
    assert err[1e-6, True] < 1e-6 and err[1e-8, True] < 1e-8, err
    assert err[1e-6, True] < err[1e-6, False] / 10, err


def _check_state_reference(y, n, max_dev):
    """The definition: the first non-finite component anywhere, else the first coordinate
    (i < n) beyond max_dev."""
    for i, v in enumerate(y):
        if not np.isfinite(v):
            return i, K.NON_FINITE
    for i in range(n):
        if abs(y[i]) > max_dev:
            return i, K.DIVERGED
    return -1, K.SUCCESS


def test_check_state_fast_pass_agrees_with_its_definition():
    """Property (hypothesis): the one-pass test for the common case and the search for the first
    offending component give the definition's answer, for states with infs, NaNs and coordinates
    beyond the bound at random places (also exactly at the bound, and a diverged velocity)."""
    from hypothesis import given, settings, strategies as st

    special = st.sampled_from([np.inf, -np.inf, np.nan, 1e3, -1e3, 999.0, 1e300])

    @settings(max_examples=300, deadline=None)
    @given(n=st.integers(1, 30), seed=st.integers(0, 2**32 - 1),
           hits=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), special), max_size=4))
    def check(n, seed, hits):
        y = np.random.default_rng(seed).normal(0.0, 10.0, 2 * n)
        for pos, value in hits:
            y[int(pos * 2 * n)] = value
        assert steppers._check_state(y, n, 999.0) == _check_state_reference(y, n, 999.0)

    check()
