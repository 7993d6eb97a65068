"""Integration methods: small immutable objects that own their compiled kernel call (diffrax style).

Each method has one method that integrates an assembled :class:`~epicycle.model.system.System` and
returns a :class:`RawSolution` (samples, raw status code, statistics); this module is the only
caller of the compiled solvers of :mod:`epicycle.kernels` (imported lazily, so that configuration
code can name a method without loading numba).

============================ ==================================================================
method                       kernel
============================ ==================================================================
:class:`Dopri5`              :func:`epicycle.kernels.dopri5_solve` (adaptive, event location)
:class:`RK4`                 :func:`epicycle.kernels.rk4_solve` (fixed step, Hermite output)
:class:`RK4Variational`      :func:`epicycle.kernels.rk4_monodromy` (state + monodromy matrix)
============================ ==================================================================

:func:`solver_status` turns a raw status into the human :class:`SolverStatus`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from epicycle.errors import ConfigError, check_int, check_range

__all__ = ["Dopri5", "RK4", "RK4Variational", "RawSolution", "solver_status", "METHODS"]

# raw status codes of the compiled solvers (mirrors epicycle.kernels; checked by a test)
SUCCESS, MAX_STEPS, STEP_UNDERFLOW, NON_FINITE, DIVERGED = 0, 1, 2, 3, 4
STATUS_TEXT = {SUCCESS: "success", MAX_STEPS: "too many steps", STEP_UNDERFLOW: "step size underflow",
               NON_FINITE: "non-finite state", DIVERGED: "diverged"}


@dataclass(frozen=True)
class RawSolution:
    """What a method's ``integrate`` returns: ``y[k]`` the state (q, qdot) at ``t_out[k]`` (NaN after
    a failure), the raw status ``code`` (0 success, see :data:`STATUS_TEXT`), ``t_stop`` [s], ``where``
    (index of the offending state component, -1 if none), statistics ``stats`` and ``wall_time`` [s]."""

    y: np.ndarray
    code: int
    t_stop: float
    where: int
    stats: dict
    wall_time: float
    method: str

    @property
    def ok(self) -> bool:
        return self.code == SUCCESS


def _kernel_args(system, specialised=True):
    """The kernels' arrays of ``system``; with ``specialised=False`` without the planetary form, so
    that the generic (reference) right-hand side runs."""
    p = system.params
    return tuple(p if specialised else p.generic())


def _check_specialised(value):
    if not isinstance(value, bool):
        raise ConfigError(f"solver.specialised = {value!r}: accepted true or false")


@dataclass(frozen=True)
class Dopri5:
    """Adaptive Dormand-Prince 5(4) with 4th-order dense output.

    ``rtol``/``atol`` act on the state (angles [rad] and angular velocities [rad/s]) with the
    usual mixed norm  sqrt(mean((err_i / (atol + rtol max(|y_i|, |y_new_i|)))^2)) <= 1.
    ``events=True`` (default) locates every contact change of Eq. (12) and cuts the step there
    (docs/model.md, section "Numerics"); ``False`` steps across them like scipy's ``solve_ivp``.
    ``fixed_step=True`` takes every step of size ``first_step`` without error control (for
    convergence-order tests only).  ``specialised=False`` runs the generic right-hand side instead
    of the model's specialised one (the reference: both give the same trajectory to rounding).
    """

    rtol: float = 1e-6
    atol: float = 1e-12
    first_step: float = 1e-6
    max_step: float = 1e-3
    events: bool = True
    fixed_step: bool = False
    specialised: bool = True

    name = "dopri5"

    def __post_init__(self):
        check_range("solver.rtol", self.rtol, 1e-14, 1e-1)
        check_range("solver.atol", self.atol, 1e-20, 1e-2)
        check_range("solver.first_step_s", self.first_step, 0, 1, lo_open=True, unit="s")
        check_range("solver.max_step_s", self.max_step, 0, 1, lo_open=True, unit="s")
        for key, v in (("solver.events", self.events), ("solver.fixed_step", self.fixed_step)):
            if not isinstance(v, bool):
                raise ConfigError(f"{key} = {v!r}: accepted true or false")
        _check_specialised(self.specialised)

    @property
    def periodicity_tolerance(self) -> float:
        """Tolerance of the Poincare-section check for this method's error: 300 rtol in [1e-7, 1e-3]."""
        return min(1e-3, max(1e-7, 300 * self.rtol))

    def integrate(self, system, y0, t_end, t_out, *, t0=0.0, max_steps=20_000_000,
                  divergence_limit=1.0) -> RawSolution:
        """Integrate ``system`` from ``y0`` at ``t0`` to ``t_end``, sampling at the sorted ``t_out``."""
        from epicycle import kernels as K
        y0 = np.ascontiguousarray(y0, dtype=float)
        t_out = np.ascontiguousarray(t_out, dtype=float)
        wall = time.perf_counter()
        Y, code, t_stop, where, st = K.dopri5_solve(
            y0, float(t0), float(t_end), t_out, self.rtol, self.atol, self.first_step, self.max_step,
            int(max_steps), float(divergence_limit), self.fixed_step, self.events,
            *_kernel_args(system, self.specialised))
        wall = time.perf_counter() - wall
        stats = {"accepted_steps": int(st[0]), "rejected_steps": int(st[1]), "rhs_calls": int(st[2]),
                 "contact_changes": int(st[3])}
        return RawSolution(Y, int(code), float(t_stop), int(where), stats, wall, self.name)

    def warm_up(self, system):
        """Compile (or load from numba's cache) this method's kernel for ``system``'s array types."""
        self.integrate(system, np.zeros(2 * system.n_dof), 0.0, np.empty(0), max_steps=1)


@dataclass(frozen=True)
class RK4:
    """Classical fixed-step Runge-Kutta of order 4 (cubic Hermite output); ``specialised`` as in
    :class:`Dopri5`."""

    step: float = 2e-6
    specialised: bool = True

    name = "rk4"
    events = False            # steps across contact changes
    periodicity_tolerance = 1e-4

    def __post_init__(self):
        check_range("solver.rk4_step_s", self.step, 0, 1e-2, lo_open=True, unit="s")
        _check_specialised(self.specialised)

    def integrate(self, system, y0, t_end, t_out, *, t0=0.0, max_steps=20_000_000,
                  divergence_limit=1.0) -> RawSolution:
        """Integrate ``system`` from ``y0`` at ``t0`` to ``t_end``, sampling at the sorted ``t_out``."""
        from epicycle import kernels as K
        y0 = np.ascontiguousarray(y0, dtype=float)
        t_out = np.ascontiguousarray(t_out, dtype=float)
        wall = time.perf_counter()
        Y, code, t_stop, where, st = K.rk4_solve(y0, float(t0), float(t_end), t_out, self.step, int(max_steps),
                                                 float(divergence_limit), *_kernel_args(system, self.specialised))
        wall = time.perf_counter() - wall
        stats = {"accepted_steps": int(st[0]), "rejected_steps": int(st[1]), "rhs_calls": int(st[2])}
        return RawSolution(Y, int(code), float(t_stop), int(where), stats, wall, self.name)

    def warm_up(self, system):
        self.integrate(system, np.zeros(2 * system.n_dof), 0.0, np.empty(0), max_steps=1)


@dataclass(frozen=True)
class RK4Variational:
    """Classical RK4 on the state and its variational equations (the monodromy matrix), for
    shooting and Floquet multipliers.  ``steps`` is the number of steps per mesh period;
    ``specialised`` as in :class:`Dopri5` (the planetary form's structured Jacobian products)."""

    steps: int = 1000
    specialised: bool = True

    name = "rk4-variational"

    def __post_init__(self):
        check_int("periodic.steps_per_period", self.steps, 4, 10 ** 7)
        _check_specialised(self.specialised)

    def integrate(self, system, y0, n_periods=1):
        """State trajectory at the RK4 steps over ``n_periods`` mesh periods from t = 0 and the
        monodromy matrix Phi = dy(T)/dy(0): returns ``(trajectory, Phi)``."""
        from epicycle import kernels as K
        T = n_periods * 2 * math.pi / system.omega_m
        Cd = -np.linalg.solve(system.M, system.damping_matrix)
        traj, Phi = K.rk4_monodromy(np.ascontiguousarray(y0, dtype=float), 0.0, T, int(n_periods * self.steps), Cd,
                                    *_kernel_args(system, self.specialised))
        return traj, Phi

    def warm_up(self, system):
        """Compile (or load from numba's cache) the kernel for ``system``'s array types (4 steps)."""
        from dataclasses import replace
        replace(self, steps=4).integrate(system, np.zeros(2 * system.n_dof))


METHODS = {"dopri5": Dopri5, "rk4": RK4}


@dataclass(frozen=True)
class SolverStatus:
    """``ok``; ``code`` (success / diverged / non-finite state / too many steps / step size
    underflow); a human ``message`` saying when, where and why; solver statistics ``info``."""

    ok: bool
    code: str
    message: str
    info: dict = field(default_factory=dict)



def solver_status(raw: RawSolution, system, max_steps: int, divergence_limit: float, events: bool = False):
    """The human :class:`SolverStatus` of a raw solution: when, where and why."""
    names = [f"theta_{d}" for d in system.dof_names] + [f"omega_{d}" for d in system.dof_names]
    st = raw.stats
    info = dict(st, wall_time_s=raw.wall_time, t_stop_s=raw.t_stop, method=raw.method)
    located = f", {st['contact_changes']:,} contact changes located" if events and "contact_changes" in st else ""
    if raw.code == SUCCESS:
        msg = (f"success: {st['accepted_steps']:,} steps accepted, {st['rejected_steps']:,} rejected, "
               f"{st['rhs_calls']:,} right-hand-side calls{located}, {raw.wall_time * 1e3:.1f} ms")
        return SolverStatus(True, "success", msg, info)
    state = names[raw.where] if 0 <= raw.where < len(names) else "state"
    if raw.code == DIVERGED:
        why = (f"|{state}| exceeded solver.divergence_limit_rad = {divergence_limit:g} rad "
               f"(deviation from the nominal rotation)")
    elif raw.code == NON_FINITE:
        why = f"{state} became NaN or infinite"
    elif raw.code == MAX_STEPS:
        why = f"solver.max_steps = {max_steps:,} reached; raise it or loosen solver.rtol"
    else:
        why = "the step size fell below 1e-14 t: the equations are too stiff or discontinuous there"
    msg = f"{STATUS_TEXT[raw.code]} at t = {raw.t_stop:.6g} s: {why}"
    return SolverStatus(False, STATUS_TEXT[raw.code], msg, info)
