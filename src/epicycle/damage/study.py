"""``damage_tolerance(spec)``: from a usage spectrum and a growth law to the longest monitoring
interval that detects the carrier crack before it is critical (docs/damage_tolerance.md).

1. The carrier plate of the spec's configuration is analysed by the finite-element model
   (:func:`~epicycle.carrier.analysis.analyse_carrier`, frictionless crack faces) from the initial
   flaw to the path's end: K_I, K_II at each tip per newton of post force.  With closed faces of
   zero initial gap the contact problem is homogeneous in a positive load, so K scales with F.
2. Each regime of the spectrum is simulated (one case per regime on the case runner); the cracked
   post's force history is counted by rainflow and scaled to one flight hour.
3. The crack grows by the law from the initial flaw until K_max reaches K_IC or the path ends.
4. The POD curve and the check interval give the probability of a detection before that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epicycle.errors import ConfigError

__all__ = ["SpectrumCase", "DamageToleranceResult", "damage_tolerance", "stress_intensity_per_newton"]


@dataclass(frozen=True)
class SpectrumCase:
    """One regime's simulation for the case runner: (t, F_post) of the cracked post and its load regime."""

    config_data: dict
    config_source: str
    changes: tuple
    post: int
    revolutions: int
    fs: float

    def run(self) -> dict:
        from epicycle.analysis.solve import simulate
        from epicycle.config import Config
        from epicycle.damage.spectrum import post_force_history
        from epicycle.diagnosis.features import feature_options
        from epicycle.model.system import System
        from epicycle.result import load_regime
        cfg = Config(self.config_data, self.config_source).replace(dict(self.changes))
        sim = simulate(System.from_config(cfg, warn=False), feature_options(cfg, self.revolutions, self.fs))
        if not sim.status.ok:
            raise RuntimeError(f"the simulation failed: {sim.status.message}")
        t, F = post_force_history(sim, self.post)
        op = cfg.operating
        return {"t": t, "F": F, "regime": load_regime(sim.arrays),
                "nominal_post_force": op.load_torque / (cfg.train.n_planets * cfg.train.r_c)}


def stress_intensity_per_newton(lengths_m, sif_per_newton):
    """a [m] -> (K_I, K_II) arrays over the free tips [Pa m^0.5 per N]: monotone cubic (PCHIP)
    interpolation over the tabulated lengths > 0 (held constant beyond the table's ends)."""
    from scipy.interpolate import PchipInterpolator
    L = np.asarray(lengths_m, float)
    keep = L > 0
    sif = np.asarray(sif_per_newton, float)[keep]                   # (L, tip, mode)
    L = L[keep]
    tips = [j for j in range(sif.shape[1]) if np.all(np.isfinite(sif[:, j, 0]))]
    if len(L) < 2:
        const = [(sif[0, j, 0], sif[0, j, 1]) for j in tips]
        return lambda a: (np.array([c[0] for c in const]), np.array([c[1] for c in const]))
    fits = [(PchipInterpolator(L, sif[:, j, 0]), PchipInterpolator(L, sif[:, j, 1])) for j in tips]
    lo, hi = float(L.min()), float(L.max())

    def k(a):
        a = min(max(float(a), lo), hi)
        return np.array([f1(a) for f1, _ in fits]), np.array([f2(a) for _, f2 in fits])
    return k


@dataclass
class DamageToleranceResult:
    """What :func:`damage_tolerance` found: ``plate``; ``k_lengths_mm`` and ``k_per_newton`` (L, 2, 2)
    the stress intensity table the growth used; ``fe`` (the carrier FE result on the prescribed
    path) or ``path`` (the MTS-grown :class:`~epicycle.carrier.growth_path.GrownPath`); ``cycles``
    (:class:`~epicycle.damage.spectrum.CycleClasses`), ``growth``
    (:class:`~epicycle.damage.growth.GrowthResult`), ``probabilities`` {interval [h]: P}, ``interval``
    (:class:`~epicycle.damage.detection.IntervalResult`), ``regimes`` (each regime's load numbers)."""

    spec: object
    plate: object
    k_lengths_mm: np.ndarray
    k_per_newton: np.ndarray
    fe: object
    path: object
    cycles: object
    growth: object
    probabilities: dict
    interval: object
    regimes: list

    def summary(self) -> dict:
        s, g = self.spec, self.growth
        return {
            "spec": s.source, "plate": self.plate.digest(), "post": s.post,
            "crack_path": s.path if self.path is None else {"kind": "mts", "stop": self.path.stop,
                                                            "step_mm": s.path_step * 1e3,
                                                            "kink_deg": self.path.kink_deg,
                                                            "points_mm": self.path.points * 1e3},
            "k_table": {"length_mm": self.k_lengths_mm,
                        "K_per_N_start": self.k_per_newton[:, 0], "K_per_N_end": self.k_per_newton[:, 1]},
            "regimes": self.regimes,
            "cycles_per_hour": self.cycles.total_per_hour,
            "law": s.law.describe(), "mixed_mode": s.mixed_mode, "K_IC_MPa_sqrt_m": s.k_ic / 1e6,
            "initial_flaw_mm": s.initial_flaw * 1e3, "critical_length_mm": g.critical_length * 1e3,
            "stop": g.stop, "life_hours": g.life_hours, "pod": s.pod.describe(),
            "target": s.target, "longest_interval_hours": self.interval.longest,
            "probability_by_interval": [{"interval_h": k, "probability": v} for k, v in self.probabilities.items()],
            "assumptions": list(g.notes) + [
                "checks independent given the crack length (optimistic if misses are correlated)",
                "K scales with the post force (frictionless faces with zero initial gap, F > 0)"],
        }

    def text(self) -> str:
        s, g = self.spec, self.growth
        lines = [f"damage tolerance of the crack at post {s.post} ({s.source})"]
        for r in self.regimes:
            lines.append(f"  regime {r['name']!r}: {r['share_percent']:g} % of flight time, post force mean "
                         f"{r['mean_N']:.4g} N (T_L/(N r_c) = {r['nominal_N']:.4g} N), range {r['min_N']:.4g} to "
                         f"{r['max_N']:.4g} N, {r['cycles_per_hour']:.4g} cycles/h, dynamic load factor "
                         f"{r['dynamic_load_factor']:.3g}")
        lines.append(f"  {self.cycles.total_per_hour:.4g} load cycles per flight hour "
                     f"(with {s.flights_per_hour:g} ground-air-ground cycles)")
        lines.append(f"  growth: {s.law.describe()}; mixed mode {s.mixed_mode}; K_IC {s.k_ic / 1e6:g} MPa m^0.5")
        if self.path is not None:
            lines.append(f"  path: grown by maximum tangential stress in {len(self.path.lengths)} steps of "
                         f"{s.path_step * 1e3:g} mm to {self.path.lengths[-1] * 1e3:.4g} mm ({self.path.stop}); "
                         f"kinks {np.abs(self.path.kink_deg).max():.3g} deg at most")
        else:
            lines.append("  path: prescribed (the tangent path of docs/carrier_fe.md)")
        if math.isfinite(g.life_hours):
            lines.append(f"  crack: {s.initial_flaw * 1e3:g} mm -> {g.critical_length * 1e3:.4g} mm in "
                         f"{g.life_hours:.4g} flight hours ({g.stop})")
        else:
            lines.append(f"  crack: {s.initial_flaw * 1e3:g} mm does not grow ({g.stop})")
        lines.append(f"  POD: {s.pod.describe()}")
        if not math.isfinite(g.life_hours):
            lines.append("  the crack never becomes critical under this spectrum: no check interval is needed for it")
            return "\n".join(lines)
        for T, p in self.probabilities.items():
            lines.append(f"  check every {T:g} h: P(detected before critical) = {p:.6f}")
        iv = self.interval
        lines.append(f"  longest check interval with P >= {iv.target:g}: "
                     + (f"{iv.longest:.4g} flight hours" if math.isfinite(iv.longest) else
                        "none (even the shortest interval tried misses the target)"))
        return "\n".join(lines)

    def plot_growth(self, ax=None):
        from epicycle.damage.plotting import plot_growth
        return plot_growth(self, ax=ax)

    def plot_intervals(self, ax=None):
        from epicycle.damage.plotting import plot_intervals
        return plot_intervals(self, ax=ax)


def damage_tolerance(spec, *, workers=None, scheduler=None, progress=True, cache_dir=None,
                     use_cache=True) -> DamageToleranceResult:
    """Run the damage-tolerance analysis of a :class:`~epicycle.damage.spec.DamageToleranceSpec`."""
    from epicycle.carrier.analysis import analyse_carrier
    from epicycle.carrier.geometry import carrier_from_config
    from epicycle.damage.detection import longest_interval, probability_detected
    from epicycle.damage.growth import grow_crack
    from epicycle.damage.spectrum import spectrum_cycles
    from epicycle.studies.runner import run_cases
    cfg = spec.config
    plate = carrier_from_config(cfg).replace(crack_post=spec.post)
    if plate.analysis != "plane-stress":
        raise ConfigError("carrier.analysis = 'solid': the damage tolerance needs stress intensity factors "
                          "(accepted: 'plane-stress')")
    l_max = math.floor(plate.max_crack_length() * 1e5) / 1e2                 # mm, 0.01 mm inside the path
    if not spec.initial_flaw * 1e3 < l_max:
        raise ConfigError(f"growth.initial_flaw_mm = {spec.initial_flaw * 1e3:g}: longer than the crack path "
                          f"(accepted: < {l_max:g} mm)")
    cases = [SpectrumCase(cfg.data, cfg.source, r.changes, spec.post, spec.revolutions, spec.fs) for r in spec.regimes]
    outs = run_cases(cases, workers=workers, scheduler=scheduler, progress=progress, desc="load spectrum")
    for r, o in zip(spec.regimes, outs):
        if not o.ok:
            raise RuntimeError(f"damage-tolerance: regime {r.name!r}: {o.error}")
    fe = path = None
    if spec.path == "mts":
        from epicycle.carrier.growth_path import carrier_mts_path
        path = carrier_mts_path(plate, spec.initial_flaw, spec.path_step, l_max * 1e-3,
                                m=getattr(spec.law, "m", getattr(spec.law, "n", 2.25)))
        k_len, k_sif = path.lengths, path.sif / plate.post_load
        l_end = float(path.lengths[-1])
    else:
        lengths = np.concatenate([[0.0], np.linspace(spec.initial_flaw * 1e3, l_max, spec.n_lengths)])
        fe = analyse_carrier(plate, lengths, workers=workers, scheduler=scheduler, progress=progress,
                             cache_dir=cache_dir, use_cache=use_cache)
        k_len, k_sif = fe.lengths_mm * 1e-3, fe.sif / plate.post_load
        l_end = l_max * 1e-3
    records = [(o.value["t"], o.value["F"]) for o in outs]
    cycles = spectrum_cycles(spec.regimes, records, spec.flights_per_hour)
    regimes = []
    for i, (r, o) in enumerate(zip(spec.regimes, outs)):
        F = o.value["F"]
        regimes.append({"name": r.name, "share_percent": 100 * r.share, "mean_N": float(np.mean(F)),
                        "nominal_N": float(o.value["nominal_post_force"]), "min_N": float(np.min(F)),
                        "max_N": float(np.max(F)), "cycles_per_hour": float(cycles.per_hour[cycles.regime == i].sum()),
                        "dynamic_load_factor": float(o.value["regime"]["dynamic_load_factor"])})
    if path is not None and len(path.lengths) < 2:
        k = path.kink_deg[0]
        raise ConfigError(f"growth.path = 'mts': the path could not take a step from {spec.initial_flaw * 1e3:g} mm "
                          f"(kinks {k[0]:.3g} / {k[1]:.3g} deg: {path.stop}; accepted: a flaw and a step the path can "
                          "grow by, or growth.path = 'prescribed')")
    growth = grow_crack(stress_intensity_per_newton(k_len, k_sif), cycles.as_arrays(), spec.law, spec.initial_flaw,
                        l_end, spec.k_ic, spec.mixed_mode)
    probs = {T: probability_detected(growth, spec.pod, T, spec.phases) for T in spec.intervals}
    iv = longest_interval(growth, spec.pod, spec.target, spec.phases)
    return DamageToleranceResult(spec, plate, np.asarray(k_len) * 1e3, np.asarray(k_sif), fe, path, cycles, growth,
                                 probs, iv, regimes)
