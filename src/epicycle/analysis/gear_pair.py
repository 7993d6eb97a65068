"""Time response and frequency sweeps of the single gear pair (:mod:`epicycle.model.gear_pair`):
:func:`simulate_pair` (one run, a :class:`PairSimulation`) and :func:`pair_frequency_response` (the
mesh frequency swept up and down by continuation, a :class:`PairFrequencyResponse` with its jumps).

Both integrate with the methods of :mod:`epicycle.solvers.methods` (the generic compiled right-hand
side, contact changes located); a sweep's speeds run in one process (a whole sweep of 200 speeds
is seconds), the states carried from each speed to the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from epicycle.errors import ConfigError, check_int, check_range
from epicycle.solvers.methods import Dopri5, solver_status

__all__ = ["PairSimulation", "simulate_pair", "static_state", "PairFrequencyResponse", "pair_frequency_response"]


def static_state(pair) -> np.ndarray:
    """The pair at rest on its static deflection: x = B + F_m / k_m (drive flank; B when unloaded),
    q = (x + e(0)) / r_1, qdot = e'(0) / r_1 (the teeth follow the error's rate)."""
    e0 = pair.e_amp * math.sin(pair.e_phase)
    edot0 = pair.e_amp * pair.omega_m * math.cos(pair.e_phase)
    return np.array([(pair.b + pair.static_deflection + e0) / pair.r1, edot0 / pair.r1])


@dataclass(frozen=True)
class PairSimulation:
    """One run of the pair: sample ``time`` [s], the relative rotation ``q`` [rad] and its rate,
    the mesh ``deflection`` x [m], ``force`` [N] (elastic + damping) and ``contact`` (1 drive flank,
    0 apart, -1 back flank), the solver ``status`` and the ``pair`` that made it."""

    pair: object
    time: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    deflection: np.ndarray
    force: np.ndarray
    contact: np.ndarray
    status: object
    final_state: np.ndarray

    @property
    def dynamic_transmission_error(self) -> np.ndarray:
        """r_1 q [m]: the relative displacement along the line of action."""
        return self.pair.r1 * self.q

    @property
    def dynamic_factor(self) -> float:
        """The largest mesh force over the static one (nan unloaded)."""
        fm = self.pair.mesh_force
        return float(np.max(self.force) / fm) if fm > 0 and self.force.size else math.nan

    @property
    def contact_loss_fraction(self) -> float:
        """The share of samples off the drive flank."""
        return float(np.mean(self.contact != 1)) if self.contact.size else math.nan

    def to_dataset(self):
        """The run as an xarray Dataset (time; q, qdot, deflection, force, contact), with the pair's
        ``[pair]`` table, the solver's message and the package version in its attributes."""
        import xarray as xr
        t = {"time": ("time", self.time, {"units": "s"})}
        data = {"q": ("time", self.q, {"units": "rad", "long_name": "relative rotation referred to the pinion"}),
                "qdot": ("time", self.qdot, {"units": "rad/s"}),
                "deflection": ("time", self.deflection, {"units": "m", "long_name": "mesh deflection x = r_1 q - e"}),
                "force": ("time", self.force, {"units": "N", "long_name": "mesh force (elastic + damping)"}),
                "contact": ("time", self.contact, {"long_name": "1 drive flank, 0 apart, -1 back flank"})}
        return xr.Dataset(data, coords=t, attrs=_attributes(self.pair, status=self.status.message))

    def plot(self, ax=None):
        """Mesh deflection over the half backlash against mesh cycles (:func:`epicycle.plotting.plot_pair_time`)."""
        from epicycle.plotting import plot_pair_time
        return plot_pair_time(self, ax=ax)


def simulate_pair(pair, periods: int = 200, keep: int = 20, points_per_period: int = 64, method=None,
                  y0=None, max_steps: int = 20_000_000) -> PairSimulation:
    """Integrate ``pair`` for ``periods`` mesh periods from ``y0`` (default :func:`static_state`) at
    t = 0, sampling the last ``keep`` periods at ``points_per_period``.

    Parameters
    ----------
    pair : GearPair
    periods, keep, points_per_period : int
        Whole mesh periods (so that a run ends at the forcing's phase it began with, and a sweep's
        next speed continues without a phase jump).
    method : Dopri5, optional
        Default ``Dopri5(rtol=1e-8, atol=1e-14)``, contact changes located.

    Returns
    -------
    PairSimulation
        Check ``.status.ok``; its message says when, where and why a run failed.
    """
    check_int("periods", periods, 1, 10 ** 7)
    check_int("keep", keep, 1, periods)
    check_int("points_per_period", points_per_period, 4, 10 ** 5)
    system = pair.system()
    method = method or Dopri5(rtol=1e-8, atol=1e-14)
    T = 2 * math.pi / pair.omega_m
    t_end = periods * T
    t_out = (periods - keep) * T + np.arange(keep * points_per_period + 1) * (T / points_per_period)
    t_out[-1] = t_end                # the final state is the last sample (rounding could put it past t_end)
    y0 = static_state(pair) if y0 is None else np.asarray(y0, dtype=float)
    if y0.shape != (2,) or not np.all(np.isfinite(y0)):
        raise ConfigError(f"y0: a pair's state is 2 finite values (q [rad], qdot [rad/s]), got {y0.tolist()}")
    method.warm_up(system)
    raw = method.integrate(system, y0, t_end, t_out, max_steps=max_steps, divergence_limit=math.inf)
    status = _status(raw, system, max_steps, method)
    ok = np.all(np.isfinite(raw.y), axis=1)
    t, Y = t_out[ok], raw.y[ok]
    x, f_el, f_d, contact = system.element_response(t, Y)
    final = Y[-1].copy() if ok[-1] else np.full(2, np.nan)
    return PairSimulation(pair, t, Y[:, 0], Y[:, 1], x[:, 0], (f_el + f_d)[:, 0], contact[:, 0], status, final)


def _status(raw, system, max_steps, method):
    class _Names:              # solver_status names the state by the system's DOFs
        dof_names = system.dof_names
    return solver_status(raw, _Names, max_steps, math.inf, method.events)


@dataclass(frozen=True)
class PairFrequencyResponse:
    """A sweep of the mesh frequency: per ``direction`` ("up", "down") the frequency ``ratio``
    omega_m / omega_n, the first-harmonic ``amplitude`` and the ``mean`` of x / B (x / x_s without
    backlash), the ``peak_to_peak`` of x / B, the ``contact_loss`` fraction and the solver
    ``messages``; ``jumps`` the largest change of amplitude between neighbouring ratios of each
    direction (ratio before, ratio after, amplitude before, after), ``pair`` and ``options``."""

    pair: object
    ratio: dict
    amplitude: dict
    mean: dict
    peak_to_peak: dict
    contact_loss: dict
    messages: dict
    options: dict = field(default_factory=dict)

    def jump(self, direction: str, threshold: float = 0.25):
        """(ratio before, ratio after, amplitude before, amplitude after) of the largest relative
        change of amplitude between neighbouring ratios of ``direction`` (a jump: above
        ``threshold`` of the larger amplitude), or None."""
        if direction not in self.ratio:
            raise ConfigError(f"direction = {direction!r}: not swept (accepted: {', '.join(self.ratio)})")
        r, a = self.ratio[direction], self.amplitude[direction]
        if r.size < 2:
            return None
        rel = np.abs(np.diff(a)) / np.maximum(np.maximum(a[:-1], a[1:]), 1e-300)
        i = int(np.nanargmax(rel))
        if not rel[i] > threshold:
            return None
        return float(r[i]), float(r[i + 1]), float(a[i]), float(a[i + 1])

    def to_dataset(self):
        """The sweep as an xarray Dataset (direction x ratio; amplitude, mean, peak_to_peak,
        contact_loss), with the pair's ``[pair]`` table, the sweep's options and every run's solver
        message in its attributes."""
        import xarray as xr
        dirs = list(self.ratio)
        ratio = self.ratio[dirs[0]]
        data = {k: (("direction", "ratio"), np.stack([getattr(self, k)[d] for d in dirs]))
                for k in ("amplitude", "mean", "peak_to_peak", "contact_loss")}
        return xr.Dataset(data, coords={"direction": dirs, "ratio": ratio},
                          attrs=_attributes(self.pair, options=self.options, messages=self.messages))

    def plot(self, ax=None, harmonic_balance=None):
        """Amplitude against frequency ratio, both directions (and a
        :class:`~epicycle.analysis.harmonic_balance.HarmonicBalanceCurve` if given), by
        :func:`epicycle.plotting.plot_pair_response`."""
        from epicycle.plotting import plot_pair_response
        return plot_pair_response(self, ax=ax, harmonic_balance=harmonic_balance)


def pair_frequency_response(pair, ratios, directions=("up", "down"), periods: int = 300, keep: int = 40,
                            points_per_period: int = 64, method=None, progress: bool = False) -> PairFrequencyResponse:
    """Sweep the mesh frequency of ``pair`` over ``ratios`` (omega_m / omega_n, increasing) up and/or
    down by continuation: each ratio starts from the previous one's final state (whole mesh periods,
    so the forcing's phase carries over), the first from :func:`static_state`.

    The amplitude is the first harmonic of x over the last ``keep`` periods (|2/n sum x e^(-i omega t)|),
    divided by the half backlash (by the static deflection when there is none).
    """
    ratios = np.asarray(ratios, dtype=float)
    if ratios.ndim != 1 or ratios.size < 2 or not np.all(np.isfinite(ratios)) or np.any(np.diff(ratios) <= 0):
        raise ConfigError("ratios: at least two finite, increasing frequency ratios are needed")
    for r in (ratios[0], ratios[-1]):
        check_range("ratios", float(r), 1e-3, 1e3)
    for d in directions:
        if d not in ("up", "down"):
            raise ConfigError(f"directions: {d!r} not known (accepted: 'up', 'down')")
    scale = pair.b if pair.b > 0 else max(pair.static_deflection, pair.e_amp, 1e-30)
    out = {k: {} for k in ("ratio", "amplitude", "mean", "peak_to_peak", "contact_loss", "messages")}
    from tqdm.auto import tqdm
    bar = tqdm(total=len(directions) * ratios.size, disable=not progress, desc="pair sweep", unit="speed")
    for d in directions:
        seq = ratios if d == "up" else ratios[::-1]
        y = None
        amp, mean, p2p, loss, msgs = [], [], [], [], []
        for r in seq:
            p = pair.replace(speed_rpm=pair.speed_for_frequency_ratio(float(r)))
            sim = simulate_pair(p, periods, keep, points_per_period, method, y0=y)
            msgs.append(sim.status.message)
            bar.update(1)
            if not sim.status.ok:
                amp.append(math.nan), mean.append(math.nan), p2p.append(math.nan), loss.append(math.nan)
                y = None
                continue
            x = sim.deflection[:-1] / scale
            phase = p.omega_m * sim.time[:-1]
            amp.append(float(2 * abs(np.mean(x * np.exp(-1j * phase)))))
            mean.append(float(np.mean(x)))
            p2p.append(float(np.ptp(x)))
            loss.append(sim.contact_loss_fraction)
            y = sim.final_state
        order = slice(None) if d == "up" else slice(None, None, -1)
        out["ratio"][d] = seq[order].copy()
        for key, vals in (("amplitude", amp), ("mean", mean), ("peak_to_peak", p2p), ("contact_loss", loss)):
            out[key][d] = np.asarray(vals)[order]
        out["messages"][d] = tuple(msgs[order])
    bar.close()
    opts = {"periods": periods, "keep": keep, "points_per_period": points_per_period,
            "method": repr(method or Dopri5(rtol=1e-8, atol=1e-14)), "amplitude_scale_m": scale}
    return PairFrequencyResponse(pair, **out, options=opts)


def _attributes(pair, **extra) -> dict:
    """netCDF attributes of a pair's result: its ``[pair]`` table and ``extra`` as strict JSON, the
    package version."""
    from epicycle._version import __version__
    from epicycle.strict_json import dumps
    out = {"model_type": "gear pair", "epicycle_version": __version__, "pair": dumps(pair.to_table())}
    if pair.stiffness_shape:
        out["stiffness_shape"] = dumps(list(pair.stiffness_shape))
    out.update({k: v if isinstance(v, str) else dumps(v) for k, v in extra.items()})
    return out
