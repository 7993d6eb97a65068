"""Periodic steady states by shooting, Floquet stability, and signals synthesised from one period.

The model is periodic with the mesh period T_m (every forcing is a function of omega_m t), so a
steady state is a fixed point of the period map y(0) -> y(n T_m).  Newton's method on
r(y0) = y(n T_m) - y0 uses the monodromy matrix Phi = dy(n T_m)/dy0 from the variational equations,
integrated in the compiled core (:func:`epicycle.kernels.rk4_monodromy`; readable twin:
:func:`monodromy_python`).  The rigid-body mode (Willis kinematics) makes Phi - I singular: the
Newton step is the least-norm solution, and the Floquet multipliers are those of the monodromy
restricted to a complement of the rigid-body mode (on which the mesh forces do not depend).

References
----------
Nayfeh AH, Balachandran B. Applied Nonlinear Dynamics. Wiley 1995, ch. 7 (shooting, Floquet theory).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epicycle.model.system import as_system
from epicycle.solvers.options import PeriodicOptions

__all__ = ["PeriodicOrbit", "shoot", "floquet_multipliers", "monodromy_python", "gear_period_map",
           "find_periodic_orbit", "periodic_orbit", "rigid_mode", "simulate_periodic",
           "orbit_order_amplitudes", "steps_for", "linear_periodic_guess"]


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit: initial state ``y0`` at t = 0 (mod the period), ``period`` [s] (``n``
    mesh periods), Floquet ``multipliers``, ``stable``, Newton ``iterations``, ``converged``,
    ``residual`` (relative) and a human ``message``; ``trajectory`` holds the states at the RK4
    steps over one period."""

    y0: np.ndarray
    period: float
    n: int
    multipliers: np.ndarray
    stable: bool
    iterations: int
    converged: bool
    residual: float
    message: str
    trajectory: np.ndarray | None = None

    @property
    def max_multiplier(self) -> float:
        return float(np.max(np.abs(self.multipliers))) if self.multipliers.size else math.nan

    def plot(self, ax=None):
        """Floquet multipliers in the complex plane with the unit circle; returns the figure
        (delegates to :func:`epicycle.plotting.plot_floquet`)."""
        from epicycle.plotting import plot_floquet
        return plot_floquet(self, ax=ax)


def rigid_mode(G):
    """Unit null vector of G (the rigid-body mode), or None if G has full column rank."""
    _, s, vt = np.linalg.svd(G)
    if s.size < G.shape[1] or s[-1] < 1e-10 * s[0]:
        v = vt[-1]
        return v / np.linalg.norm(v)
    return None


def floquet_multipliers(Phi, null=None):
    """Eigenvalues of the monodromy ``Phi`` (2n x 2n, state (q, qdot)), without the rigid-body pair.

    With ``null`` (the rigid-body mode in q) the monodromy is written in a basis (z, s, zdot, sdot)
    with q = Q z + null s; since the forces depend on neither s nor sdot, the (z, zdot) block carries
    every other multiplier exactly.
    """
    if null is None:
        return np.linalg.eigvals(Phi)
    n = null.size
    Q, _ = np.linalg.qr(np.column_stack([null, np.eye(n)]))
    B = np.concatenate([Q[:, 1:n], Q[:, :1]], axis=1)           # complement first, then the null vector
    T = np.zeros((2 * n, 2 * n))
    T[:n, :n] = B
    T[n:, n:] = B
    P = np.linalg.solve(T, Phi @ T)
    keep = np.r_[0:n - 1, n:2 * n - 1]
    return np.linalg.eigvals(P[np.ix_(keep, keep)])


def shoot(period_map, y0, scale=None, tol=1e-9, max_iter=25, null=None):
    """Newton iteration for y(T) = y0 on ``period_map(y0) -> (yT, Phi, trajectory)``.

    Returns (y0, converged, iterations, residual, Phi, trajectory).  The residual is
    max |y(T) - y0| / scale per component group; steps are halved while they do not reduce it.
    """
    y = np.asarray(y0, dtype=float).copy()
    nn = y.size
    scale = np.ones(nn) if scale is None else np.maximum(scale, 1e-300)
    yT, Phi, traj = period_map(y)
    res = float(np.max(np.abs(yT - y) / scale))
    it = 0
    while res > tol and it < max_iter:
        it += 1
        step, *_ = np.linalg.lstsq(Phi - np.eye(nn), -(yT - y), rcond=1e-12)
        lam = 1.0
        while lam > 1e-3:
            y_try = y + lam * step
            yT_try, Phi_try, traj_try = period_map(y_try)
            res_try = float(np.max(np.abs(yT_try - y_try) / scale))
            if np.isfinite(res_try) and res_try < res:
                break
            lam /= 2
        else:
            break
        y, yT, Phi, traj, res = y_try, yT_try, Phi_try, traj_try, res_try
    return y, res <= tol, it, res, Phi, traj


def monodromy_python(f, jac, y0, t0, T, n_steps):
    """Readable twin of :func:`epicycle.kernels.rk4_monodromy` for any ``f(t, y)``, ``jac(t, y)``."""
    h = T / n_steps
    y = np.asarray(y0, dtype=float).copy()
    Phi = np.eye(y.size)
    traj = [y.copy()]
    t = t0
    for _ in range(n_steps):
        k1, P1 = f(t, y), jac(t, y) @ Phi
        k2, P2 = f(t + h / 2, y + h / 2 * k1), jac(t + h / 2, y + h / 2 * k1) @ (Phi + h / 2 * P1)
        k3, P3 = f(t + h / 2, y + h / 2 * k2), jac(t + h / 2, y + h / 2 * k2) @ (Phi + h / 2 * P2)
        k4, P4 = f(t + h, y + h * k3), jac(t + h, y + h * k3) @ (Phi + h * P3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        Phi = Phi + h / 6 * (P1 + 2 * P2 + 2 * P3 + P4)
        t += h
        traj.append(y.copy())
    return y, Phi, np.array(traj)


def gear_period_map(system, n=1, steps_per_period=1000):
    """The compiled period map of an assembled system over ``n`` mesh periods, starting at t = 0
    (:class:`~epicycle.solvers.methods.RK4Variational`)."""
    from epicycle.errors import ConfigError, check_int
    from epicycle.solvers.methods import RK4Variational
    if system.formulation != "lagrange":
        raise ConfigError("periodic orbits need model.formulation = 'lagrange' (the printed equations diverge)")
    check_int("periodic.n_periods", n, 1, 64)
    method = RK4Variational(steps_per_period)
    T = n * 2 * math.pi / system.omega_m

    def period_map(y0):
        traj, Phi = method.integrate(system, y0, n)
        return traj[-1].copy(), Phi, traj
    return period_map, T


def _scale(system, y):
    n = system.n_dof
    sq = max(float(np.max(np.abs(y[:n]))), 1e-9)
    sv = max(float(np.max(np.abs(y[n:]))), 1e-6)
    return np.r_[np.full(n, sq), np.full(n, sv)]


def find_periodic_orbit(system, y_guess=None, n=1, steps_per_period=None, options: PeriodicOptions | None = None):
    """Periodic orbit of ``n`` mesh periods; falls back to time-marching when Newton fails.

    Without a guess (or when Newton from the guess fails) the system is first marched
    ``options.march_periods`` mesh periods from the guess (zero deviation by default) with
    ``options.march`` and Newton restarts from there.  The message says which route was taken.
    ``steps_per_period`` defaults to :func:`steps_for` with the options' step rule.
    """
    options = options or _options_of(system)
    if steps_per_period is None:
        steps_per_period = steps_for(system, 1, options.steps_per_fastest_period, options.min_steps)
    period_map, T = gear_period_map(system, n, steps_per_period)
    null = rigid_mode(system.G)
    nn = 2 * system.n_dof
    y0 = np.zeros(nn) if y_guess is None else np.asarray(y_guess, dtype=float)
    # starts in order; "march" and "linear" are computed only when reached
    tries = [("continuation from the previous orbit", y0)] if y_guess is not None else []
    tries += [(f"after time-marching {options.march_periods} mesh periods", "march"),
              ("from the linear periodic response", "linear")]
    msgs = []
    for label, start in tries:
        if isinstance(start, str) and start == "march":
            start = _march(system, y0, options.march_periods * 2 * math.pi / system.omega_m, options)
            if start is None:
                msgs.append(f"time-marching {options.march_periods} mesh periods failed (the response grows)")
                continue
        elif isinstance(start, str):
            start = linear_periodic_guess(system)
        y, ok, it, res, Phi, traj = shoot(period_map, start, _scale(system, start), options.newton_tol,
                                          options.max_newton)
        if ok:
            mult = floquet_multipliers(Phi, null)
            stable = bool(np.max(np.abs(mult)) < 1 + 1e-6)
            msg = (f"period-{n} orbit found by shooting ({label}): {it} Newton iterations, residual {res:.1e}; "
                   f"{'stable' if stable else 'unstable'} (largest Floquet multiplier {np.max(np.abs(mult)):.4f})")
            if msgs:
                msg += " (first: " + "; ".join(msgs) + ")"
            return PeriodicOrbit(y, T, n, mult, stable, it, True, res, msg, traj)
        msgs.append(f"Newton {label} did not converge ({it} iterations, residual {res:.1e})")
        y0 = y
    return PeriodicOrbit(y0, T, n, np.array([]), False, 0, False, math.nan,
                         "; ".join(msgs) + f": no period-{n} orbit found; use simulate() (time-marching)")


def linear_periodic_guess(system):
    """Initial state (t = 0) of the periodic response of the mean linear system (mean stiffness, no
    backlash) to the mesh excitation: the static deflection under the torques and the mean crack
    shift, plus the first-harmonic response to the transmission errors (Eq. 8) and the breathing
    crack shift (Eq. 16), from (K - w^2 M + i w C) Q = H (k + i w c) X_h.  A start for Newton where
    time-marching grows (inside an instability tongue); for a backlash-free train the period map is
    affine, so Newton converges from it (or from any start) in one step."""
    a = system.arrays
    w = system.omega_m
    K = system.mean_stiffness_matrix
    C = system.damping_matrix
    M = system.M
    # static part: x = G q + d (1 - cos w t) - e(t); the mean of d (1 - cos) is d
    static = a.crack + (a.offset if a.offset is not None else 0.0)
    q0, *_ = np.linalg.lstsq(K, system.torque - system.H @ (a.kmean * static), rcond=None)
    # first harmonic: e = E sin(w t + phi) = Im(E e^{i phi} e^{i w t}); crack part -d cos(w t)
    exc = a.eamp * (a.ecos + 1j * a.esin) / 1j + a.crack     # complex amplitude of (e - d cos w t) ~ e^{i w t}
    rhs = system.H @ ((a.kmean + 1j * w * a.damp) * exc)
    Q, *_ = np.linalg.lstsq(K - w ** 2 * M + 1j * w * C, rhs, rcond=None)
    q = q0 + Q.real
    qdot = (1j * w * Q).real
    return np.concatenate([q, qdot])


def _options_of(system) -> PeriodicOptions:
    """The periodic-route options of the system's configuration (``[periodic]``), else the defaults."""
    cfg = system.config
    return cfg.periodic if cfg is not None else PeriodicOptions()


def _march(system, y0, duration, options):
    raw = options.march.integrate(system, y0, duration, np.array([duration]), max_steps=options.max_steps)
    return raw.y[0].copy() if raw.ok else None


def steps_for(system, n=1, per_fastest_period=40, minimum=400):
    """RK4 steps for n mesh periods: ``per_fastest_period`` steps per period of the fastest mode."""
    from epicycle.analysis.modal import system_modes
    f_max = float(np.max(np.abs(system_modes(system).frequencies)))
    T = n * 2 * math.pi / system.omega_m
    return max(minimum, int(math.ceil(T * f_max * per_fastest_period / n)))


def periodic_orbit(model, n=1, options: PeriodicOptions | None = None) -> PeriodicOrbit:
    """The period-``n`` orbit of a configuration or :class:`~epicycle.model.system.System` by shooting."""
    return find_periodic_orbit(as_system(model), n=n, options=options)


def simulate_periodic(model, n=1, duration=None, fs=None, lead_time=None, options: PeriodicOptions | None = None):
    """The steady state by shooting, synthesised as a time signal; a :class:`~epicycle.result.Simulation`.

    The orbit is sampled at t = lead + k / fs (the same time axis as :func:`epicycle.simulate`), the
    state at t being the orbit's at t mod (n T_m), by ``options.synthesis``.  Falls back to
    :func:`epicycle.simulate` (with the reason in its periodicity message) when no orbit is found.
    """
    import time as _time

    from epicycle.analysis.solve import simulate
    from epicycle.model.train import characteristic_frequencies
    from epicycle.result import Periodicity, build_dataset
    from epicycle.solvers.methods import solver_status

    system = as_system(model)
    options = options or _options_of(system)
    config = system.config
    opts = config.solver
    duration = opts.duration if duration is None else duration
    fs = opts.fs if fs is None else fs
    freqs = characteristic_frequencies(config.train, config.operating.sun_speed_rpm)
    lead = (config.train.teeth_ring / freqs.f_m) if lead_time is None else lead_time
    wall = _time.perf_counter()
    orbit = find_periodic_orbit(system, n=n, options=options)
    if not orbit.converged:
        sim = simulate(system)
        p = sim.periodicity
        sim.periodicity = Periodicity(p.verdict, p.period, p.mismatch, orbit.message + "; " + p.message)
        return sim
    t = lead + np.arange(int(round(duration * fs))) / fs
    tau = np.mod(t, orbit.period)
    order = np.argsort(tau)
    raw = options.synthesis.integrate(system, orbit.y0, orbit.period, tau[order], max_steps=options.max_steps)
    Ys = np.empty_like(raw.y)
    Ys[order] = raw.y
    wall = _time.perf_counter() - wall
    status = solver_status(raw, system, options.max_steps, 1.0, options.synthesis.events)
    if status.ok:
        status = type(status)(True, "success", f"success (periodic route): {orbit.message}; synthesised {t.size} "
                              f"samples in {wall * 1e3:.0f} ms",
                              dict(status.info, method="shooting", wall_time_s=wall, newton_iterations=orbit.iterations,
                                   max_floquet_multiplier=orbit.max_multiplier))
    per = Periodicity(f"period-{n}", n, orbit.residual, orbit.message)
    return build_dataset(system, t, Ys, status, per, freqs, lead)


def orbit_order_amplitudes(system, orbit, orders, sensor=None, n_window=1 << 14):
    """Carrier-order amplitudes of the sensor channels computed from the orbit's Fourier series.

    With every planet force periodic in the orbit period T_o = n T_m (harmonic k at k z_r / n carrier
    orders) and the sensor weight periodic in the carrier angle (coefficients W_l), the sensor channel
    s(t) = sum_i w(Omega_c t - 2 pi (i-1)/N - psi) F_i(t) has the carrier-order coefficients

        c_o = sum_i sum_k F_ik W_(o - k z_r/n) exp(-i (o - k z_r/n) (2 pi (i-1)/N + psi)),

    and the amplitude 2 |c_o| is what :func:`epicycle.signals.spectrum.order_amplitudes` estimates from
    samples over whole revolutions, without the sampling.  Returns {"sun", "ring", "total"}: arrays
    of amplitudes [N] at ``orders``.
    """
    from epicycle.signals.sensor import Sensor
    sensor = sensor or Sensor()
    N = system.train.n_planets
    z_r = system.train.teeth_ring
    if z_r % orbit.n:
        raise ValueError("the orbit period does not divide the carrier revolution")
    q = z_r // orbit.n                                  # carrier orders per orbit harmonic
    traj = orbit.trajectory[:-1]                       # uniform RK4 steps over one period
    M = traj.shape[0]
    t = np.arange(M) * orbit.period / M
    _, fe, fd, _ = system.element_response(t, traj)
    F = fe + fd
    Fk = np.fft.fft(F[:, :2 * N], axis=0) / M          # coefficients of exp(+i k w_o t)
    k = np.fft.fftfreq(M, 1 / M).astype(int)
    phi = 2 * np.pi * np.arange(n_window) / n_window
    d = (phi + np.pi) % (2 * np.pi) - np.pi
    W = np.fft.fft(sensor.weights(d, N)) / n_window     # coefficients of exp(+i l phi)
    lw = np.fft.fftfreq(n_window, 1 / n_window).astype(int)
    Wd = dict(zip(lw.tolist(), W))
    accelerometer = getattr(sensor, "kind", "mesh-force") == "accelerometer"
    scale = 1.0
    if accelerometer:
        from epicycle.errors import ConfigError
        from epicycle.signals.sensor import path_mass
        if sensor.transmission_path.kind != "mass-scale":
            raise ConfigError(f"sensor.path = {sensor.transmission_path.kind!r}: the orbit's order amplitudes take the "
                              "mass-scale path only (a frequency-response or modal path acts on time records: "
                              "crack_feature of a simulation)")
        scale = 1.0 / path_mass(system.config, sensor)
    out = {"sun": [], "ring": []}
    for o in np.atleast_1d(orders):
        l = int(o) - k * q
        Wl = np.array([Wd.get(int(v), 0.0) for v in l])
        for name, cols in (("sun", slice(0, N)), ("ring", slice(N, 2 * N))):
            c = 0.0
            for i in range(N):
                beta = 2 * np.pi * i / N + sensor.angle
                c = c + np.sum(Fk[:, cols][:, i] * Wl * np.exp(-1j * l * beta))
            out[name].append(c)
    sun, ring = np.array(out["sun"]), np.array(out["ring"])
    if not accelerometer:
        return {"sun": 2 * np.abs(sun), "ring": 2 * np.abs(ring), "total": 2 * np.abs(sun + ring)}
    path = ring * scale
    motion = _motion_order_coefficients(system, traj, t, F, np.atleast_1d(orders), q, sensor.angle)
    total = (motion if "motion" in sensor.terms else 0.0) + (path if "path" in sensor.terms else 0.0)
    return {"motion": 2 * np.abs(motion), "path": 2 * np.abs(path), "total": 2 * np.abs(total)}


def _motion_order_coefficients(system, traj, t, F, orders, q, psi):
    """Carrier-order coefficients of the accelerometer's motion term over a periodic orbit.

    The ring's carrier-frame acceleration z(t) = a_x + i a_y (r'' + 2 W J r' - W^2 r, r'' from the
    equations of motion) has the orbit's Fourier series z = sum_k Z_k exp(i k w_o t); the fixed-frame
    projection Re(z exp(i (W t - psi))) puts Z_k exp(-i psi)/2 at order k q + 1 and conj(Z_k) exp(i psi)/2
    at order -(k q + 1) (q = carrier orders per orbit harmonic)."""
    from epicycle.model.lateral import ring_acceleration_carrier_axes
    n = system.n_dof
    ax, ay = ring_acceleration_carrier_axes(system.accelerations(t, F), traj[:, n:], traj[:, :n],
                                            system.train.n_planets, system.omega_c)
    M = traj.shape[0]
    Z = np.fft.fft(ax + 1j * ay) / M
    kk = np.fft.fftfreq(M, 1 / M).astype(int)
    out = []
    for o in orders:
        c = 0.5 * np.exp(-1j * psi) * np.sum(Z[kk * q + 1 == o]) + 0.5 * np.exp(1j * psi) * np.conj(np.sum(Z[-(kk * q + 1) == o]))
        out.append(c)
    return np.array(out)
