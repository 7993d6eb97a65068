"""``simulate()``: the one entry point for time-domain simulation.

It takes the model (:meth:`epicycle.equations.System.from_config`), integrates it with the
configured method (:mod:`epicycle.methods`) from zero deviation (or a given state), discards the lead time, samples the kept window,
checks periodicity on a Poincare section at the mesh period and returns a
:class:`~epicycle.result.Simulation` carrying the configuration, the solver status and statistics.
"""

from __future__ import annotations

import math

import numpy as np

from .equations import System, as_system, mesh_response
from .methods import solver_status
from .options import SolverOptions
from .result import Periodicity, Simulation, build_dataset
from .train import characteristic_frequencies

__all__ = ["check_memory", "physical_memory", "simulate", "periodicity", "sample_times", "initial_state", "state_of", "random_state", "rigid_body_modes"]


def sample_times(system: System, options: SolverOptions):
    """(lead time [s], kept sample times, Poincare-section times) of a run of ``options``."""
    train = system.train
    t_mesh = 1.0 / characteristic_frequencies(train, system.operating.sun_speed_rpm).f_m
    lead = options.lead_time if options.lead_time is not None else train.teeth_ring * t_mesh
    n_samples = max(1, int(round(options.duration * options.fs)))
    t_samples = lead + np.arange(n_samples) / options.fs
    n_sec = int(math.floor(options.duration / t_mesh + 1e-9)) + 1
    t_sec = lead + np.arange(n_sec) * t_mesh
    return lead, t_samples, t_sec


def physical_memory() -> int:
    """This machine's physical memory [bytes] (0 when the system does not say)."""
    import os
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def check_memory(system: System, options: SolverOptions, fraction: float = 0.5):
    """Refuse, before anything is allocated, a run whose samples would take more than ``fraction`` of
    the machine's memory: per output sample the state (twice: the solver's and the result's), the
    element deflections, forces and contact states, and the time."""
    from .errors import ConfigError
    n = int(round(options.duration * options.fs))
    per = 8 * (4 * system.n_dof + 4 * system.G.shape[0] + 2)
    need, have = n * per, physical_memory()
    if have and need > fraction * have:
        raise ConfigError(f"solver.duration_s = {options.duration:g}: {n:,} samples at solver.fs_hz = {options.fs:g} "
                          f"would hold about {need / 2 ** 30:.3g} GiB (accepted: at most {fraction:.0%} of this "
                          f"machine's {have / 2 ** 30:.3g} GiB; shorten the run or lower fs)")


def initial_state(system: System, options: SolverOptions):
    """(state y0, text) of ``options.initial_state`` for ``system`` (see :class:`SolverOptions`)."""
    from .equations import static_equilibrium
    from .errors import ConfigError
    n = system.n_dof
    kind = options.initial_state
    if kind == "zero":
        return np.zeros(2 * n), "zero deviation from the nominal rotation"
    if kind == "static":
        try:
            q, _ = static_equilibrium(system)
        except ValueError:
            raise ConfigError("solver.initial_state = 'static': at this load some meshes are out of contact in the "
                              "static equilibrium (use 'zero' or 'random')") from None
        return np.concatenate([q, np.zeros(n)]), "static equilibrium (mean stiffness, every mesh in contact)"
    s = options.initial_scale
    return (random_state(system, options.initial_seed, s),
            f"random (seed {options.initial_seed}, {s:g} rad on the angles, {s:g} x omega_m on the rates, "
            "no rigid-body velocity)")


def rigid_body_modes(system: System) -> np.ndarray:
    """The motions that load no spring (columns, orthonormal): the null space of the mean stiffness
    matrix, the train's free rotation (the torques drive it, no spring holds it)."""
    from scipy.linalg import null_space
    return null_space(np.asarray(system.mean_stiffness_matrix, dtype=float), rcond=1e-9)


def random_state(system: System, seed: int, scale: float) -> np.ndarray:
    """A seeded random initial state: Gaussian angles of ``scale`` [rad] and rates of
    ``scale`` x omega_m [rad/s], the rates' rigid-body part removed (projected out in the
    kinetic-energy inner product, so that no free rotation drifts the run towards the divergence
    limit: a start perturbs the meshes, not the train's speed)."""
    n = system.n_dof
    rng = np.random.default_rng(seed)
    q, v = rng.normal(0.0, scale, n), rng.normal(0.0, scale * system.omega_m, n)
    R = rigid_body_modes(system)
    if R.size:
        M = np.asarray(system.M, dtype=float)
        MR = M @ R
        v = v - R @ np.linalg.solve(R.T @ MR, MR.T @ v)
    return np.concatenate([q, v])


def state_of(sim):
    """(state y0, time t0, text) at the last sample of a previous :class:`Simulation`, to start a new
    run from (``simulate(..., y0=y0, t0=t0)``)."""
    from .errors import ConfigError
    ds = sim.dataset
    if ds.sizes.get("time", 0) == 0:
        raise ConfigError("initial state: the previous result has no samples")
    if "u_post" in ds:
        raise ConfigError("initial state: a compliant-post result does not store its post velocities; "
                          "start it from 'zero', 'static' or 'random'")
    if "displacement" in ds:                    # lateral model: the rotations, then ring and translations
        y0 = np.concatenate([ds.theta.values[-1], [ds.theta_ring.values[-1]], ds.displacement.values[-1],
                             ds.omega.values[-1], [ds.omega_ring.values[-1]], ds.velocity.values[-1]])
    else:
        y0 = np.concatenate([ds.theta.values[-1], ds.omega.values[-1]])
    t0 = float(ds.time.values[-1])
    return y0, t0, f"the last sample (t = {t0:.6g} s) of a previous result"


def simulate(model, options: SolverOptions | None = None, y0=None, t0: float = 0.0,
             initial_note: str | None = None) -> Simulation:
    """Simulate the configured train.

    Parameters
    ----------
    model : Config or System
        A configuration (train, mesh, operating point, crack, formulation and default solver options;
        the model is built with :meth:`System.from_config`, which raises its warnings once) or an
        assembled :class:`~epicycle.equations.System` (built from a configuration).
    options : SolverOptions, optional
        Overrides ``config.solver``.
    y0 : ndarray, optional
        Initial state (q, qdot) at ``t0``, deviations from the nominal rotation; default: the
        options' ``initial_state`` ("zero", "static" or a seeded "random" perturbation).
    t0 : float
        Start time [s] (the forcing's phase is that of t0; :func:`state_of` continues a previous run).

    Returns
    -------
    Simulation
        Check ``.status.ok``; on failure ``.status.message`` says when, where and why, and the
        dataset holds the samples computed before the failure.
    """
    system = as_system(model)
    config = system.config
    if config is None:
        raise ValueError("simulate: the System was not built from a configuration (use System.from_config)")
    options = options or config.solver
    freqs = characteristic_frequencies(config.train, config.operating.sun_speed_rpm)
    check_memory(system, options)
    lead, t_samples, t_sec = sample_times(system, options)
    t_samples, t_sec = t_samples + t0, t_sec + t0
    # the kernel samples the merged sorted times; the sections' places in them (a section at a sample's
    # time comes after it), the samples' places the rest
    sec_at = np.searchsorted(t_samples, t_sec, side="right") + np.arange(t_sec.size)
    is_sample = np.ones(t_samples.size + t_sec.size, dtype=bool)
    is_sample[sec_at] = False
    t_all = np.empty(is_sample.size)
    t_all[is_sample] = t_samples
    t_all[sec_at] = t_sec
    if y0 is None:
        y0, note = initial_state(system, options)
    else:
        y0, note = np.asarray(y0, dtype=float), initial_note or "given by the caller"
    if y0.shape != (2 * system.n_dof,):
        from .errors import ConfigError
        raise ConfigError(f"solver.initial_state: a state of {y0.size} values, this model ({system.family}, "
                          f"{system.train.n_planets} planets{', compliant posts' if system.compliant else ''}) has "
                          f"{2 * system.n_dof} (a result of another train or model?)")
    method = options.method
    method.warm_up(system)            # compile (or load from numba's cache) outside the timing
    raw = method.integrate(system, y0, t0 + lead + options.duration, t_all, t0=t0,
                           max_steps=options.max_steps, divergence_limit=options.divergence_limit)
    status = solver_status(raw, system, options.max_steps, options.divergence_limit, method.events)
    Ys, Yp = raw.y[is_sample], raw.y[sec_at]
    del raw                           # the merged samples: freed before the result's arrays are made
    n = system.n_dof
    ok_s = np.all(np.isfinite(Ys), axis=1)
    ok_p = np.all(np.isfinite(Yp), axis=1)
    per = periodicity(system, t_sec[ok_p], Yp[ok_p, :n], Yp[ok_p, n:], tol=method.periodicity_tolerance) \
        if status.ok else Periodicity("unknown", 0, float("nan"), "not checked: the solver failed")
    if status.ok and options.attractor_starts > 0 and ok_p.all():
        from dataclasses import replace
        from .attractors import attractor_check
        check = attractor_check(system, options, t0, t_sec, Yp, per, note)
        per = replace(per, message=f"{per.message}; {check.message}", attractors=check)
    if not ok_s.all():
        t_samples, Ys = t_samples[ok_s], Ys[ok_s]
    return build_dataset(system, t_samples, Ys, status, per, freqs, lead, attrs={"initial_state": note})


def periodicity(system, t_sec, q_sec, qdot_sec, max_period=8, tol=None):
    """Period of the response on the Poincare section t_k = t_0 + k T_m (T_m the mesh period).

    Compares mesh deflections and their rates (which do not see the rigid-body mode) at sections
    k and k + n.  The mismatch d_n is the largest difference over the window, relative to the
    largest value of that quantity; the verdict is period-n for the smallest n <= ``max_period``
    with d_n < ``tol`` (default 1e-4; :func:`simulate` uses 300 rtol within [1e-7, 1e-3], the
    level of the solver's own error at the sections), otherwise "not periodic".

    Returns
    -------
    Periodicity
    """
    tol = 1e-4 if tol is None else tol
    if len(t_sec) < 2 * max_period + 2:
        return Periodicity("unknown", 0, float("nan"),
                           f"not checked: {len(t_sec)} mesh periods kept, need {2 * max_period + 2}")
    r = mesh_response(system, t_sec, q_sec, qdot_sec)
    parts = [r["x"], r["xdot"]]
    mism = []
    for n in range(1, max_period + 1):
        d = max(float(np.max(np.abs(a[n:] - a[:-n]))) / max(float(np.max(np.abs(a))), 1e-300) for a in parts)
        mism.append(d)
        if d < tol:
            return Periodicity(f"period-{n}", n, d,
                               f"period-{n}: sections {n} mesh periods apart agree to {d:.1e} "
                               f"(relative) over {len(t_sec)} mesh periods")
    best = int(np.argmin(mism)) + 1
    return Periodicity("not periodic", 0, min(mism),
                       f"not periodic up to period-{max_period}: best mismatch {min(mism):.1e} at n = {best} "
                       f"(tolerance {tol:.0e}); the response may be quasi-periodic, chaotic or still in its "
                       "transient, and may depend on the initial state (lengthen solver.lead_time_s to check)")
