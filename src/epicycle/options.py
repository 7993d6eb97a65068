"""Solver methods and options: small immutable objects (diffrax style)."""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ConfigError, check_int, check_range

__all__ = ["Dopri5", "RK4", "SolverOptions", "METHODS"]


@dataclass(frozen=True)
class Dopri5:
    """Adaptive Dormand-Prince 5(4) with 4th-order dense output.

    ``rtol``/``atol`` act on the state (angles [rad] and angular velocities [rad/s]) with the
    usual mixed norm  sqrt(mean((err_i / (atol + rtol max(|y_i|, |y_new_i|)))^2)) <= 1.
    ``events=True`` (default) locates every contact change of Eq. (12) and cuts the step there
    (docs/model.md, section "Numerics"); ``False`` steps across them like scipy's ``solve_ivp``.
    """

    rtol: float = 1e-6
    atol: float = 1e-12
    first_step: float = 1e-6
    max_step: float = 1e-3
    events: bool = True

    def __post_init__(self):
        check_range("solver.rtol", self.rtol, 1e-14, 1e-1)
        check_range("solver.atol", self.atol, 1e-20, 1e-2)
        check_range("solver.first_step_s", self.first_step, 0, 1, lo_open=True, unit="s")
        check_range("solver.max_step_s", self.max_step, 0, 1, lo_open=True, unit="s")
        if not isinstance(self.events, bool):
            raise ConfigError(f"solver.events = {self.events!r}: accepted true or false")

    name = "dopri5"


@dataclass(frozen=True)
class RK4:
    """Classical fixed-step Runge-Kutta of order 4 (cubic Hermite output)."""

    step: float = 2e-6

    def __post_init__(self):
        check_range("solver.rk4_step_s", self.step, 0, 1e-2, lo_open=True, unit="s")

    name = "rk4"


METHODS = {"dopri5": Dopri5, "rk4": RK4}


@dataclass(frozen=True)
class SolverOptions:
    """What to integrate and what to keep.

    Parameters
    ----------
    method : Dopri5 or RK4
    duration : float
        Kept duration [s] after the lead time.
    lead_time : float or None
        Discarded transient [s]; ``None`` = one carrier revolution (z_r mesh periods).
    fs : float
        Output sampling rate [Hz].
    max_steps : int
        Give up after this many steps (status "too many steps").
    divergence_limit : float
        Stop when an angular deviation from the nominal rotation exceeds this [rad].
    """

    method: Dopri5 | RK4 = Dopri5()
    duration: float = 2.0
    lead_time: float | None = None
    fs: float = 20000.0
    max_steps: int = 20_000_000
    divergence_limit: float = 1.0

    def __post_init__(self):
        if not isinstance(self.method, (Dopri5, RK4)):
            raise ConfigError(f"solver.method = {self.method!r}: not known (accepted: 'dopri5', 'rk4')")
        check_range("solver.duration_s", self.duration, 0, 1e4, lo_open=True, unit="s")
        if self.lead_time is not None:
            check_range("solver.lead_time_s", self.lead_time, 0, 1e4, unit="s")
        check_range("solver.fs_hz", self.fs, 1, 1e8, unit="Hz")
        check_int("solver.max_steps", self.max_steps, 1, 10 ** 12)
        check_range("solver.divergence_limit_rad", self.divergence_limit, 0, 1e6, lo_open=True, unit="rad")
