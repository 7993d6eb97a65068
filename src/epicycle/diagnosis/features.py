"""The carrier-crack feature (paper §4.2, Figs. 13-15) and its curves over crack length and torque.

Estimator (one definition, used everywhere): the amplitude at N f_c of a sensor channel, computed
by :func:`epicycle.signals.spectrum.order_amplitudes` over the largest whole number of carrier revolutions
in the kept window (no window function, the record's mean removed, DFT evaluated exactly at the
order N).  For a signal periodic in the carrier revolution this reads the amplitude of the N-th
carrier order exactly up to the record's sub-sample mismatch with whole revolutions.

* ``A_sun``, ``A_ring``: amplitudes of the sun-side and ring-side channels (Fig. 13, 14);
* ``A_total`` = A_sun + A_ring: "adding the vibration amplitude of sun gear to that of ring gear"
  (Fig. 15, the paper's feature);
* ``A_channel``: the amplitude of the summed channel, which is what a single transducer measures
  (used by :mod:`epicycle.diagnosis.diagnose`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epicycle.errors import ConfigError, check_int
from epicycle.model.crack import table4
from epicycle.signals.sensor import Sensor
from epicycle.signals.spectrum import order_amplitudes
from epicycle.solvers.options import SolverOptions
from epicycle.strict_json import dumps

__all__ = ["CrackFeature", "crack_feature", "FeatureCase", "CASE_OUTPUTS", "FeatureCurves", "feature_curves",
           "rattle_message",
           "TABLE4_LENGTHS", "feature_options", "periodic_crack_feature"]

TABLE4_LENGTHS = tuple(float(v) for v in table4()[0])


@dataclass(frozen=True)
class CrackFeature:
    """Amplitudes at N f_c; ``revolutions`` whole carrier revolutions were used.

    Units and sides follow the sensor: for the mesh-force sensor [N], ``A_sun``/``A_ring`` the
    sun- and ring-side channels; for the accelerometer [m/s^2], ``A_sun`` is the housing-motion
    term (0 for the torsional model, which has none) and ``A_ring`` the transmission-path term
    (``A_sun_planet`` NaN, ``A_ring_planet`` the cracked planet's path term)."""

    A_sun: float
    A_ring: float
    A_total: float
    A_channel: float
    A_fc: float
    A_sun_planet: float
    A_ring_planet: float
    order: int
    revolutions: int

    def to_dict(self):
        return dict(self.__dict__)


def crack_feature(signals, dataset=None, post: int = 1) -> CrackFeature:
    """The N f_c feature of a sensor dataset (:func:`epicycle.signals.sensor.sensor_signals`, an xarray
    Dataset, or :func:`epicycle.signals.sensor.sensor_arrays`, numpy :class:`~epicycle.result_arrays.ResultArrays`;
    ``dataset`` the simulation's, in the same kind).

    With the simulation ``dataset`` also the contribution of planet ``post`` alone is evaluated
    (``A_sun_planet``, ``A_ring_planet``: the amplitude at N f_c of w_k F_spk and w_k F_rpk, "the
    vibration caused by Planet gear 1" of Figs. 13-14); otherwise those are NaN.  ``A_fc`` is the
    amplitude of the summed channel at 1 x f_c.
    """
    signals = _as_arrays(signals)
    dataset = None if dataset is None else _as_arrays(dataset)
    N = int(signals.attrs["n_planets"])
    fs = float(signals.attrs["fs_hz"])
    t0 = float(signals.values("time")[0])
    f_c = float(signals.attrs["f_c_hz"])
    sides = list(signals.attrs.get("side_channels", ["sun", "ring"]))
    amps = {}
    for name in (*sides, "total"):
        a, K = order_amplitudes(signals.values(name), fs, f_c, [N], t0=t0)
        amps[name] = float(a[0])
    a_fc = float(order_amplitudes(signals.values("total"), fs, f_c, [1], t0=t0)[0][0])
    planet = [math.nan, math.nan]
    if dataset is not None and dataset.sizes["time"] == signals.sizes["time"]:
        w = signals.values("weight")[:, post - 1]
        if signals.attrs.get("sensor_kind", "mesh-force") == "accelerometer":    # the path term of the planet
            planet[1] = float(order_amplitudes(signals.values("path_planet")[:, post - 1], fs, f_c, [N], t0=t0)[0][0])
        else:
            for i, var in enumerate(("F_sp", "F_rp")):
                planet[i] = float(order_amplitudes(w * dataset.values(var)[:, post - 1], fs, f_c, [N], t0=t0)[0][0])
    # the torsional model's accelerometer has the path term only (no housing motion: 0)
    a, b = (amps[sides[0]], amps[sides[1]]) if len(sides) == 2 else (0.0, amps[sides[0]])
    return CrackFeature(a, b, a + b, amps["total"], a_fc, planet[0], planet[1], N, K)


def _as_arrays(obj):
    """``obj`` as ResultArrays: as it is, or converted once from an xarray Dataset or an object
    holding one as ``.dataset`` (:class:`~epicycle.signals.sensor.SensorSignals`)."""
    from epicycle.result_arrays import ResultArrays, arrays_from_dataset
    return obj if isinstance(obj, ResultArrays) else arrays_from_dataset(getattr(obj, "dataset", obj))


def feature_options(config, revolutions=10, fs=20000.0) -> SolverOptions:
    """Solver options for feature runs: one revolution of lead time, ``revolutions`` kept, and the
    configuration's initial state (``solver.initial_state``, its seed and scale) honoured."""
    from epicycle.model.train import characteristic_frequencies
    f_c = characteristic_frequencies(config.train, config.operating.sun_speed_rpm).f_c
    base = config.solver
    return SolverOptions(method=base.method, duration=(revolutions + 0.5 / fs * f_c) / f_c, lead_time=1 / f_c,
                         fs=fs, max_steps=base.max_steps, divergence_limit=base.divergence_limit,
                         initial_state=base.initial_state, initial_seed=base.initial_seed,
                         initial_scale=base.initial_scale)


#: the per-case scalar outputs of a feature case (:meth:`FeatureCase.run`), defined once: the feature
#: curves and the sweep store hold exactly these
CASE_OUTPUTS = ("A_sun", "A_ring", "A_total", "A_channel", "A_fc", "A_sun_planet", "A_ring_planet",
                "mean_F_sp_cracked", "mean_F_sp_others", "dynamic_load_factor", "contact_loss_fraction")


@dataclass(frozen=True)
class FeatureCase:
    """One feature run for the case runner (:mod:`epicycle.studies.runner`): the base configuration (its
    data and source), the ``changes`` that make this case, the sensor, the kept ``revolutions`` and
    output rate ``fs`` [Hz]; with ``indicators`` also the condition-indicator table of the summed
    channel, with ``signal_samples`` the first that many samples of that channel."""

    config_data: dict
    config_source: str
    changes: dict
    sensor: Sensor
    revolutions: int = 10
    fs: float = 20000.0
    indicators: bool = False
    signal_samples: int | None = None

    def config(self):
        from epicycle.config import Config
        return Config(self.config_data, self.config_source).replace(self.changes)

    def run(self) -> dict:
        """Simulate, read the sensor and compute the feature: a dict with :data:`CASE_OUTPUTS`,
        ``status`` ("success" or the solver's message), ``periodicity`` and ``warnings``."""
        from epicycle.analysis.solve import simulate
        from epicycle.model.system import System
        cfg = self.config()
        system = System.from_config(cfg, warn=False)          # warnings travel in the result
        sim = simulate(system, feature_options(cfg, self.revolutions, self.fs))
        # numpy results throughout (sim.arrays, sensor_arrays): a worker running cases never
        # imports xarray and pandas (0.5 s of its start)
        from epicycle.signals.sensor import sensor_arrays
        arrays = sim.arrays
        if not sim.status.ok or arrays.sizes["time"] < 2:
            return {"status": sim.status.message, "periodicity": "unknown", "warnings": list(sim.warnings)}
        sig = sensor_arrays(sim, self.sensor)
        f = crack_feature(sig, arrays, cfg.crack.post)
        means = np.nanmean(arrays.values("F_sp"), axis=0)
        out = dict(f.to_dict(), status="success", periodicity=sim.periodicity.verdict, warnings=list(sim.warnings),
                   mean_F_sp_cracked=float(means[cfg.crack.post - 1]),
                   mean_F_sp_others=float(np.delete(means, cfg.crack.post - 1).mean()))
        from epicycle.result import load_regime
        regime = load_regime(arrays)
        out.update({k: regime[k] for k in ("dynamic_load_factor", "contact_loss_fraction")})
        if self.indicators:
            from epicycle.signals.files import Signal
            from epicycle.signals.indicators import indicator_table
            tr = cfg.train
            s = Signal(sig.values("total"), float(sig.attrs["fs_hz"]), float(sig.values("time")[0]),
                       np.asarray(sig.attrs["tach_times_s"]))
            out["indicators"] = indicator_table(s, tr.teeth_sun, tr.teeth_planet, tr.teeth_ring, tr.n_planets,
                                                sensor_angle=self.sensor.angle)
        if self.signal_samples:
            x = np.full(self.signal_samples, np.nan)
            v = sig.values("total")[:self.signal_samples]
            x[:v.size] = v
            out["signal"] = x
        return out


def _linear_fit(x, y):
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return {"slope": math.nan, "intercept": math.nan, "r2": math.nan,
                "reason": f"a line needs at least 2 points with a finite feature, there are {int(ok.sum())}"}
    slope, intercept = np.polyfit(x[ok], y[ok], 1)
    resid = y[ok] - (slope * x[ok] + intercept)
    ss = np.sum((y[ok] - y[ok].mean()) ** 2)
    return {"slope": float(slope), "intercept": float(intercept), "r2": float(1 - np.sum(resid ** 2) / ss) if ss > 0 else 1.0}


class FeatureCurves:
    """Feature amplitudes over crack length x torque: ``.dataset`` (dims ``torque_percent``,
    ``length_mm``), ``.fits`` (linear fits of A_total against length for each torque and against
    torque for each length, with R^2), ``.plot()`` (Figs. 13, 14, 15 analogues)."""

    def __init__(self, dataset: xr.Dataset, fits: dict, config=None, references=()):
        self.dataset = dataset
        self.fits = fits
        self.config = config
        self.references = tuple(references)

    def plot(self):
        """Three figures in the manner of Figs. 13, 14, 15; returns a list of figures."""
        from epicycle.plotting import plot_feature_curves
        return plot_feature_curves(self)

    def to_csv(self, path):
        df = self.dataset[["A_sun", "A_ring", "A_total", "A_channel", "A_fc", "A_sun_planet", "A_ring_planet",
                           "mean_F_sp_cracked", "mean_F_sp_others", "periodicity", "status"]].to_dataframe()
        df.to_csv(path)
        return path

    def to_netcdf(self, path):
        """The dataset with the fits (``fits_json``), configuration and references as attributes."""
        ds = self.dataset.copy()
        ds.attrs["fits_json"] = dumps(self.fits)
        ds.attrs["references"] = "\n".join(r.line() for r in self.references)
        if self.config is not None:
            ds.attrs["config_toml"] = self.config.to_toml()
        ds.to_netcdf(path)
        return path


def rattle_message(curves) -> str | None:
    """The warning for feature curves whose runs rattle (:data:`epicycle.result.RATTLE_CONTACT_LOSS`),
    or None."""
    loss = np.concatenate([c.dataset.contact_loss_fraction.values.ravel() for c in curves])
    dlf = np.concatenate([c.dataset.dynamic_load_factor.values.ravel() for c in curves])
    return rattle_text(loss, dlf)


def rattle_text(contact_loss, dynamic_load_factor, what="the N f_c amplitudes") -> str | None:
    """The rattle warning for runs with these contact-loss shares and dynamic load factors (NaN: a
    run not done), or None when none rattles."""
    from epicycle.result import RATTLE_CONTACT_LOSS
    loss = np.asarray(contact_loss, float).ravel()
    done = np.isfinite(loss)
    rattle = int(np.sum(loss[done] > RATTLE_CONTACT_LOSS))
    if not rattle:
        return None
    dlf = float(np.nanmax(np.asarray(dynamic_load_factor, float)))
    return (f"rattle regime in {rattle} of {int(done.sum())} runs (teeth off the drive flank in more than "
            f"{RATTLE_CONTACT_LOSS:.0%} of mesh samples; dynamic load factor up to {dlf:.3g}): {what} "
            "are those of impacts inside the backlash")


def feature_curves(config, lengths=TABLE4_LENGTHS, torques_percent=(25, 50, 75, 100), sensor=None,
                   revolutions=10, fs=20000.0, workers=None, progress=True, scheduler=None) -> FeatureCurves:
    """Simulate every (torque, crack length) case and compute the N f_c feature.

    Parameters
    ----------
    config : Config
        Base configuration (needs ``operating.rated_torque_Nm``; the crack post is kept).
    lengths : sequence of float
        Crack lengths [mm] (default: Table 4's 14 lengths, 0-145 mm).
    torques_percent : sequence of float or None
        Input torques [% of rated]; ``None`` keeps the configuration's own torque.
    workers : int or None
        Processes of the case runner's local Dask cluster (default: every core); 1 runs in this process.
    scheduler : str or None
        Address of an existing Dask scheduler instead of a local cluster.
    progress : bool
        Show a tqdm progress bar on stderr.
    sensor : Sensor or None
        The sensor (default: the configuration's); the amplitudes are in its unit (N or m/s^2).
    """
    from epicycle.analysis.solve import warm_kernels
    from epicycle.studies.runner import run_cases

    sensor = config.sensor if sensor is None else sensor
    lengths = np.asarray(lengths, dtype=float)
    own_torque = torques_percent is None
    if own_torque:
        pct = config.operating.torque_percent
        torques = np.array([pct if pct is not None else math.nan])
    else:
        torques = np.asarray(torques_percent, dtype=float)
        if config.operating.rated_torque is None:
            raise ConfigError("features: operating.rated_torque_Nm is needed to sweep torque in %")
    if lengths.size < 2 or torques.size < 1:
        raise ConfigError("features: need at least 2 crack lengths and 1 torque")
    check_int("features.revolutions", revolutions, 1, 10000)
    for l in lengths:
        config.replace({"crack.length_mm": float(l)})       # validate before running anything
    cases = []
    for tq in torques:
        for l in lengths:
            changes = {"crack.length_mm": float(l)}
            if not own_torque:
                changes.update({"operating.input_torque_percent": float(tq), "operating.input_torque_Nm": None})
            cases.append(FeatureCase(config.data, config.source, changes, sensor, revolutions, fs))
    outcomes = run_cases(cases, workers=workers, scheduler=scheduler, progress=progress, desc="feature curves", warm=warm_kernels)
    results = [o.value if o.ok else {"status": o.error, "periodicity": "unknown"} for o in outcomes]
    shape = (torques.size, lengths.size)
    from epicycle.signals.sensor import sensor_unit
    unit = sensor_unit(sensor)
    data = {}
    for var in CASE_OUTPUTS:
        data[var] = (("torque_percent", "length_mm"), np.array([r.get(var, math.nan) for r in results]).reshape(shape),
                     {"units": "N" if var.startswith("mean_F") else unit})
    for var in ("status", "periodicity"):
        data[var] = (("torque_percent", "length_mm"), np.array([r[var] for r in results], dtype=object).reshape(shape).astype(str))
    A = data["A_total"][1]
    fits = {"against_length": {f"{tq:g}": _linear_fit(lengths, A[i]) for i, tq in enumerate(torques)},
            "against_torque": {f"{l:g}": _linear_fit(torques, A[:, j]) for j, l in enumerate(lengths)}}
    attrs = {"order": int(config.train.n_planets),
             "estimator": "amplitude at N f_c over whole carrier revolutions (epicycle.diagnosis.features)",
             "revolutions": revolutions, "fs_hz": fs, "sensor_angle_rad": sensor.angle,
             "sensor_width_rad": sensor.width if sensor.width is not None else 2 * math.pi / config.train.n_planets,
             "crack_post": config.crack.post, "crack_model": config.crack.model, "formulation": config.formulation,
             "model_type": config.model_type, "sensor_kind": sensor.kind, "units": unit}
    import xarray as xr
    ds = xr.Dataset(data, coords={"torque_percent": torques, "length_mm": lengths}, attrs=attrs)
    from epicycle.references import references_of_config
    refs = references_of_config(config.replace({"crack.length_mm": float(np.max(lengths))}), sensor=True)
    return FeatureCurves(ds, fits, config, refs)


def periodic_crack_feature(model, n=1, sensor=None, options=None):
    """The crack feature (:class:`CrackFeature`) of the periodic steady state,
    from the orbit's Fourier series
    (:func:`epicycle.analysis.periodic.orbit_order_amplitudes`); None if no orbit is found."""
    from epicycle.analysis.periodic import find_periodic_orbit, orbit_order_amplitudes
    from epicycle.model.system import as_system
    system = as_system(model)
    orbit = find_periodic_orbit(system, n=n, options=options)
    if not orbit.converged:
        return None
    N = system.train.n_planets
    a = orbit_order_amplitudes(system, orbit, [N, 1], sensor or system.config.sensor)
    first, second = [k for k in a if k != "total"]
    return CrackFeature(float(a[first][0]), float(a[second][0]), float(a[first][0] + a[second][0]),
                        float(a["total"][0]), float(a["total"][1]), math.nan, math.nan, N, 0)
