"""Periodic orbits by shooting, Floquet stability, speed sweeps."""

import math

import numpy as np
import pytest
import scipy.optimize
import scipy.special

import epicycle
from epicycle import kernels as K
from epicycle.model.equations import mesh_response
from epicycle.model.system import System
from epicycle.solvers.options import Dopri5, SolverOptions
from epicycle.analysis.periodic import (find_periodic_orbit, floquet_multipliers, gear_period_map, monodromy_python,
                                        shoot, simulate_periodic)


def _system(cfg):
    return System.from_config(cfg, warn=False)


def _mathieu_unstable(a, eps=0.2, steps=1500):
    """x'' + k (1 + eps cos(W t)) x = 0 with k = 1, W = 2 / sqrt(a): Mathieu a = 4k/W^2, q = eps a / 2."""
    W = 2 / math.sqrt(a)
    f = lambda t, y: np.array([y[1], -(1 + eps * math.cos(W * t)) * y[0]])  # noqa: E731
    jac = lambda t, y: np.array([[0.0, 1.0], [-(1 + eps * math.cos(W * t)), 0.0]])  # noqa: E731
    _, Phi, _ = monodromy_python(f, jac, np.zeros(2), 0.0, 2 * math.pi / W, steps)
    return np.max(np.abs(floquet_multipliers(Phi))) > 1 + 1e-7


def tongue_edge(unstable, stable, inside, iterations=30):
    """Bisection for the boundary of an instability tongue between a stable and an unstable point."""
    for _ in range(iterations):
        mid = (stable + inside) / 2
        if unstable(mid):
            inside = mid
        else:
            stable = mid
    return (stable + inside) / 2


def test_mathieu_first_tongue_matches_scipy():
    """First instability tongue at eps = 0.2: boundaries from our Floquet multipliers vs
    scipy.special.mathieu_b(1, q) and mathieu_a(1, q) with q = eps a / 2, within 1 %."""
    lo_ref = scipy.optimize.brentq(lambda a: a - scipy.special.mathieu_b(1, 0.1 * a), 0.5, 1.0)
    hi_ref = scipy.optimize.brentq(lambda a: a - scipy.special.mathieu_a(1, 0.1 * a), 1.0, 1.5)

    assert _mathieu_unstable(1.0) and not _mathieu_unstable(0.7) and not _mathieu_unstable(1.4)
    lo, hi = tongue_edge(_mathieu_unstable, 0.7, 1.0), tongue_edge(_mathieu_unstable, 1.4, 1.0)
    assert lo == pytest.approx(lo_ref, rel=0.01) and hi == pytest.approx(hi_ref, rel=0.01)


def _single_pair_sweep(omegas, zeta=0.05, Fm=0.1, Fa=0.02):
    """Kahraman & Singh (1990) form: x'' + 2 zeta x' + f(x) = Fm + Fa cos(W t), f the dead zone of
    half width 1 (Eq. 12 in units of the backlash).  RMS of x - mean over a period, by continuation."""
    def dead(x):
        return x - 1 if x > 1 else (x + 1 if x < -1 else 0.0)
    amp, y = [], None
    for W in omegas:
        f = lambda t, s: np.array([s[1], Fm + Fa * math.cos(W * t) - 2 * zeta * s[1] - dead(s[0])])  # noqa: E731
        jac = lambda t, s: np.array([[0.0, 1.0], [-(1.0 if abs(s[0]) > 1 else 0.0), -2 * zeta]])  # noqa: E731
        T = 2 * math.pi / W
        pm = lambda y0: monodromy_python(f, jac, y0, 0.0, T, 150)  # noqa: E731
        y0 = np.array([1 + Fm, 0.0]) if y is None else y
        y, ok, *_, traj = shoot(pm, y0, tol=1e-9)
        if not ok:                      # as find_periodic_orbit does: march, then shoot again
            for _ in range(60):
                y0 = pm(y0)[0]
            y, ok, *_, traj = shoot(pm, y0, tol=1e-9)
        assert ok, W
        amp.append(float(np.ptp(traj[:, 0])))
    return np.array(amp)


def test_single_gear_pair_softening_jump():
    """Up and down sweeps separate around the resonance (hysteresis), and the down sweep's jump lies
    at a lower frequency than the up sweep's: the softening of a clearance nonlinearity."""
    W = np.linspace(0.4, 1.2, 81)
    up = _single_pair_sweep(W)
    down = _single_pair_sweep(W[::-1])[::-1]
    assert np.max(np.abs(up - down)) > 0.3 * np.max(up)
    j_up = int(np.argmax(np.diff(up)))             # jump up while sweeping up
    j_down = int(np.argmax(np.diff(down)))          # where the down sweep falls (seen left to right: a rise)
    assert W[j_down] < W[j_up]


def test_compiled_monodromy_equals_python_twin(fan):
    s = _system(fan.replace({"crack.length_mm": 30.0, "operating.input_torque_percent": 100.0}))
    n = s.n_dof
    Minv = np.linalg.inv(s.M)
    C = s.damping_matrix

    def f(t, y):
        from epicycle.model.equations import rhs_python
        return rhs_python(s, t, y)

    def jac(t, y):
        r = mesh_response(s, np.array([t]), y[None, :n], y[None, n:])
        keff = r["k"][0] * (np.abs(r["x"][0]) > s.arrays.blash)
        Kt = s.H @ (keff[:, None] * s.G)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Kt, -Minv @ C]])
    rng = np.random.default_rng(2)
    y0 = np.concatenate([rng.normal(0, 1e-5, n), rng.normal(0, 0.1, n)])
    T = 2 * math.pi / s.omega_m
    yp, Pp, _ = monodromy_python(f, jac, y0, 0.0, T, 60)
    traj, Pc = K.rk4_monodromy(y0, 0.0, T, 60, -Minv @ C, *s.params)
    assert np.max(np.abs(traj[-1] - yp)) <= 1e-9 * np.max(np.abs(yp))
    assert np.max(np.abs(Pc - Pp)) <= 1e-7 * np.max(np.abs(Pp))


def test_orbit_equals_long_time_march_and_floquet_agrees(fan):
    cfg = fan.replace({"operating.input_torque_percent": 200.0, "crack.length_mm": 60.0})
    s = _system(cfg)
    orbit = find_periodic_orbit(s, steps_per_period=1000)
    assert orbit.converged and orbit.stable
    T = orbit.period
    t_end = 300 * T
    Y, code, *_ = K.dopri5_solve(np.zeros(2 * s.n_dof), 0.0, t_end, np.array([t_end]), 1e-10, 1e-15, 1e-7, 1e-4,
                                 10 ** 7, 1.0, False, True, *s.params)
    n = s.n_dof
    x_march = mesh_response(s, np.array([t_end]), Y[:, :n], Y[:, n:])["x"][0]
    x_orbit = mesh_response(s, np.array([0.0]), orbit.y0[None, :n], orbit.y0[None, n:])["x"][0]
    # the orbit is as accurate as RK4 at 1000 steps per mesh period: better than 1e-5
    assert np.max(np.abs(x_march - x_orbit)) <= 1e-5 * np.max(np.abs(x_orbit))
    # the 50 % healthy train: unstable period-1 orbit, and the time-march does not settle
    s50 = _system(fan)
    o50 = find_periodic_orbit(s50, steps_per_period=1000)
    assert o50.converged and not o50.stable
    assert epicycle.simulate(fan, SolverOptions(duration=0.3)).periodicity.verdict == "not periodic"


def test_synthesised_signal_equals_time_march(fan):
    cfg = fan.replace({"operating.input_torque_percent": 200.0, "solver.duration_s": 0.05})
    per = simulate_periodic(cfg)
    march = epicycle.simulate(cfg, SolverOptions(Dopri5(rtol=1e-10, atol=1e-15), duration=0.05, lead_time=0.3))
    a = per.dataset.F_sp.values
    b = march.dataset.F_sp.values
    per_lead = epicycle.simulate(cfg, SolverOptions(Dopri5(rtol=1e-10, atol=1e-15), duration=0.05,
                                                    lead_time=float(per.dataset.attrs["lead_time_s"])))
    assert per.status.info["method"] == "shooting"
    assert np.max(np.abs(a - per_lead.dataset.F_sp.values)) <= 1e-5 * np.max(np.abs(a))
    # after 0.3 s of time-marching from rest the transient is gone: the march is the orbit, sampled
    # on the march's own time axis
    per_03 = simulate_periodic(cfg, lead_time=0.3).dataset.F_sp.values
    assert b.shape == per_03.shape and np.max(np.abs(b - per_03)) <= 1e-5 * np.max(np.abs(b))


def test_speed_sweep_runs_and_marks_resonances():
    from epicycle.analysis.frequency_response import sweep_speed
    cfg = epicycle.load_preset("alshyyab2007")
    sw = sweep_speed(cfg, np.linspace(7000, 9500, 12), workers=1)
    ds = sw.dataset
    assert ds.rms_sp.shape == (2, 12) and int(ds.converged.sum()) >= 22
    assert any(7000 <= r[0] <= 9500 for r in sw.resonances)
    assert len(sw.plot().axes) == 2


def test_periodic_rejects_paper_formulation(fan):
    with pytest.raises(epicycle.ConfigError, match="lagrange"):
        gear_period_map(_system(fan.replace({"model.formulation": "paper"})))


@pytest.mark.model_warnings("the half backlash")
def test_fourier_series_feature_equals_finely_sampled_feature(fan):
    """The order amplitudes from the orbit's Fourier series equal the sampled estimator at 200 kHz
    (where aliasing of the mesh harmonics is negligible) within 3e-4; at the default 20 kHz the
    sampled estimator itself is off by about 0.4 % (aliasing), which the test also documents."""
    from epicycle.diagnosis.features import crack_feature, feature_options
    from epicycle.diagnosis.features import periodic_crack_feature
    cfg = fan.replace({"crack.length_mm": 60.0, "operating.input_torque_percent": 200.0})
    four = periodic_crack_feature(cfg)
    sampled = {}
    for fs in (20000.0, 200000.0):
        o = feature_options(cfg, 2, fs=fs)
        c = cfg.replace({"solver.duration_s": o.duration, "solver.lead_time_s": o.lead_time, "solver.fs_hz": fs})
        sim = simulate_periodic(c)
        sampled[fs] = crack_feature(sim.sensor(), sim.dataset)
    fine, coarse = sampled[200000.0], sampled[20000.0]
    for name in ("A_sun", "A_ring", "A_channel", "A_fc"):
        assert getattr(four, name) == pytest.approx(getattr(fine, name), rel=3e-4), name
    assert abs(coarse.A_sun / fine.A_sun - 1) > 1e-3          # aliasing at 20 kHz


def test_periodic_rejects_bad_period(capsys):
    from epicycle.cli.main import main
    assert main(["periodic", "--period", "0"]) == 2
    err = [e for e in capsys.readouterr().err.splitlines() if e.startswith("epicycle: error:")]
    assert len(err) == 1 and "periodic.n_periods = 0" in err[0] and "--period" in err[0] and "[1, 64]" in err[0]
