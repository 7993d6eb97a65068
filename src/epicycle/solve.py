"""``simulate()``: the one entry point for time-domain simulation.

It assembles the model (:func:`epicycle.equations.build_system`), runs the compiled stepping loop
of :mod:`epicycle._kernels` from zero deviation, discards the lead time, samples the kept window,
checks periodicity on a Poincare section at the mesh period and returns a
:class:`~epicycle.result.Simulation` carrying the configuration, the solver status and statistics.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from . import _kernels
from .config import Config
from .equations import build_system, mesh_response, warnings_for
from .errors import EpicycleWarning
from .options import RK4, SolverOptions
from .result import Simulation, Periodicity, SolverStatus, build_dataset
from .train import characteristic_frequencies

__all__ = ["simulate", "periodicity"]

_STATUS_TEXT = {
    _kernels.MAX_STEPS: "too many steps",
    _kernels.STEP_UNDERFLOW: "step size underflow",
    _kernels.NON_FINITE: "non-finite state",
    _kernels.DIVERGED: "diverged",
}


def simulate(config: Config, options: SolverOptions | None = None) -> Simulation:
    """Simulate the configured train.

    Parameters
    ----------
    config : Config
        Train, mesh, operating point, crack and formulation (and default solver options).
    options : SolverOptions, optional
        Overrides ``config.solver``.

    Returns
    -------
    Simulation
        Check ``.status.ok``; on failure ``.status.message`` says when, where and why, and the
        dataset holds the samples computed before the failure.
    """
    options = options or config.solver
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EpicycleWarning)
        system = build_system(config.train, config.mesh, config.operating, config.crack, config.formulation)
    notes = warnings_for(system)
    for w in notes:
        warnings.warn(w, EpicycleWarning, stacklevel=2)
    freqs = characteristic_frequencies(config.train, config.operating.sun_speed_rpm)
    t_mesh = 1.0 / freqs.f_m
    lead = options.lead_time if options.lead_time is not None else config.train.teeth_ring * t_mesh
    t_end = lead + options.duration
    n_samples = max(1, int(round(options.duration * options.fs)))
    t_samples = lead + np.arange(n_samples) / options.fs
    n_sec = int(math.floor(options.duration / t_mesh + 1e-9)) + 1
    t_sec = lead + np.arange(n_sec) * t_mesh
    t_all = np.concatenate([t_samples, t_sec])
    order = np.argsort(t_all, kind="stable")
    t_sorted = t_all[order]
    y0 = np.zeros(2 * system.n_dof)
    method = options.method
    p = system.params
    _warm_up(method, y0, p)            # compile (or load from numba's cache) outside the timing
    wall = time.perf_counter()
    if isinstance(method, RK4):
        Y, code, t_stop, where, stats = _kernels.rk4_solve(
            y0, 0.0, t_end, t_sorted, method.step, options.max_steps, options.divergence_limit, *p)
    else:
        Y, code, t_stop, where, stats = _kernels.dopri5_solve(
            y0, 0.0, t_end, t_sorted, method.rtol, method.atol, method.first_step, method.max_step,
            options.max_steps, options.divergence_limit, False, method.events, np.zeros(y0.size), *p)
    wall = time.perf_counter() - wall
    Y_all = np.empty_like(Y)
    Y_all[order] = Y
    Ys, Yp = Y_all[:n_samples], Y_all[n_samples:]
    status = _status(system, code, t_stop, where, stats, wall, method, options, Y)
    n = system.n_dof
    ok_s = np.all(np.isfinite(Ys), axis=1)
    ok_p = np.all(np.isfinite(Yp), axis=1)
    tol = min(1e-3, max(1e-7, 300 * method.rtol)) if hasattr(method, "rtol") else 1e-4
    per = periodicity(system, t_sec[ok_p], Yp[ok_p, :n], Yp[ok_p, n:], tol=tol) if status.ok else \
        Periodicity("unknown", 0, float("nan"), "not checked: the solver failed")
    ds = build_dataset(system, config, t_samples[ok_s], Ys[ok_s], status, per, freqs, lead, notes)
    return Simulation(ds)


def _warm_up(method, y0, p):
    empty = np.empty(0)
    if isinstance(method, RK4):
        _kernels.rk4_solve(y0, 0.0, 0.0, empty, 1.0, 1, 1.0, *p)
    else:
        _kernels.dopri5_solve(y0, 0.0, 0.0, empty, 1e-6, 1e-12, 1e-6, 1e-3, 1, 1.0, False, True, np.zeros(y0.size), *p)


def _status(system, code, t_stop, where, stats, wall, method, options, Y):
    names = [f"theta_{d}" for d in system.dof_names] + [f"omega_{d}" for d in system.dof_names]
    info = dict(accepted_steps=int(stats[0]), rejected_steps=int(stats[1]), rhs_calls=int(stats[2]),
                wall_time_s=wall, t_stop_s=float(t_stop), method=method.name)
    located = ""
    if len(stats) > 3:
        info["contact_changes"] = int(stats[3])
        located = f", {stats[3]:,} contact changes located" if getattr(method, "events", False) else ""
    if code == _kernels.SUCCESS:
        msg = (f"success: {stats[0]:,} steps accepted, {stats[1]:,} rejected, "
               f"{stats[2]:,} right-hand-side calls{located}, {wall * 1e3:.1f} ms")
        return SolverStatus(True, "success", msg, info)
    state = names[where] if 0 <= where < len(names) else "state"
    if code == _kernels.DIVERGED:
        why = (f"|{state}| exceeded solver.divergence_limit_rad = {options.divergence_limit:g} rad "
               f"(deviation from the nominal rotation)")
    elif code == _kernels.NON_FINITE:
        why = f"{state} became NaN or infinite"
    elif code == _kernels.MAX_STEPS:
        why = f"solver.max_steps = {options.max_steps:,} reached; raise it or loosen solver.rtol"
    else:
        why = "the step size fell below 1e-14 t: the equations are too stiff or discontinuous there"
    msg = f"{_STATUS_TEXT[code]} at t = {t_stop:.6g} s: {why}"
    return SolverStatus(False, _STATUS_TEXT[code], msg, info)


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
