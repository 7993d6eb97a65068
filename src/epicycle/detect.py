"""Detection studies: populations of healthy and cracked trains under nuisance scatter, every
detector the package computes, on the case runner, into a crash-safe Zarr store.

A study spec (TOML) names the base configuration, the operating conditions, the populations (a
healthy one and cracked ones: crack lengths, posts, crack models) and the scatter seen in service
and manufacturing (sensor noise, torque and sun speed about each condition, a speed fluctuation
within the record with the tach following it, transmission-error amplitudes and phases and half
backlashes per mesh, a random initial state).  Every case is drawn from ``numpy``'s generator
seeded by (study seed, case number), so a case is reproducible from the store alone.  The
statistics (ROC, AUC, POD, the 90 % detectable length, the attractor census) are in
:mod:`epicycle.detection_stats`.

Example spec::

    [base]
    preset = "fan2016"
    [study]
    seed = 1
    healthy = 200                 # healthy cases per condition
    cracked = 40                  # cracked cases per condition, crack model and length
    lengths_mm = [11.15, 22.3, 33.45, 44.6]
    posts = [1, 2, 3, 4, 5]       # the cracked post, drawn uniformly
    crack_models = ["imposed-shift", "compliant-post"]
    revolutions = 10
    [conditions]
    torque_percent = [50, 100]
    [nuisance]
    snr_db = [20, 20]             # [low, high], uniform
    torque_scatter_percent = 2    # +/- about the condition's torque (uniform)
    sun_speed_rpm = [1536, 1600]  # uniform
    speed_fluctuation_percent = 2 # amplitude of a sinusoidal speed profile within the record
    speed_fluctuation_hz = [0.5, 2]
    error_amplitude_um = [8, 12]  # per mesh
    error_phase_deg = [0, 360]    # per mesh
    half_backlash_um = [9, 11]    # per mesh
    pin_position_error_um = [-5, 5]   # per planet pin (tangential)
    revolutions = [8, 12]         # record length, whole carrier revolutions (overrides study.revolutions)
    initial_state_scale_rad = 1e-4
    [detect]
    false_alarm_rates = [0.01, 0.001]
    bootstrap = 200
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConfigError

__all__ = ["StudySpec", "load_study", "DetectionCase", "DETECTORS", "run_study", "open_study", "detect"]

#: detectors computed for every case, on the summed sensor channel (a measurable signal)
DETECTORS = ("nfc", "fc", "rms", "crest_factor", "kurtosis", "fm0", "fm4", "m6a", "m8a", "energy_ratio", "na4",
             "nb4", "energy_operator", "sideband_level_factor", "sideband_index", "sideband_ratio_h1",
             "sideband_ratio_h2", "sideband_ratio_h3", "planet_rms_max_over_median")
PERIODICITY = ("unknown", "not periodic") + tuple(f"period-{n}" for n in range(1, 9))
MESSAGE_LEN = 200
#: cases per Zarr chunk: chunk files are written atomically (zarr writes a temporary and renames it)
#: and the cases are committed one after the other by this process, so a chunk holds many cases
#: safely; thousands of one-case chunk files would make the store slow to create and to read
_CHUNK = 256
_NUISANCE_RANGES = {      # key -> (low, high, unit) accepted for each end of a [low, high] range
    "snr_db": (-20.0, 120.0, "dB"), "sun_speed_rpm": (1.0, 1e5, "r/min"), "speed_fluctuation_hz": (0.01, 100.0, "Hz"),
    "error_amplitude_um": (0.0, 1e3, "um"), "error_phase_deg": (-3600.0, 3600.0, "deg"),
    "half_backlash_um": (0.0, 1e3, "um"), "pin_position_error_um": (-1e3, 1e3, "um"),
    "revolutions": (2.0, 10000.0, "carrier revolutions")}
_NUISANCE_SCALARS = {"torque_scatter_percent": (0.0, 50.0, "%"), "speed_fluctuation_percent": (0.0, 20.0, "%"),
                     "initial_state_scale_rad": (0.0, 1.0, "rad")}


@dataclass(frozen=True)
class StudySpec:
    """A validated detection study (see the module docstring for the TOML form)."""

    base: object
    seed: int
    healthy: int
    cracked: int
    lengths: tuple
    posts: tuple
    crack_models: tuple
    torques: tuple
    nuisance: dict
    revolutions: int = 10
    fs: float = 20000.0
    false_alarm_rates: tuple = (0.01, 0.001)
    bootstrap: int = 200
    text: str = field(default="", compare=False)
    #: user detectors: (name, callable(signal: epicycle.io.Signal, config: Config) -> float) pairs
    user_detectors: tuple = ()

    @property
    def detectors(self) -> tuple:
        """Every detector of the study: the package's (:data:`DETECTORS`) and the user's."""
        return DETECTORS + tuple(name for name, _ in self.user_detectors)

    def with_detectors(self, detectors: dict) -> "StudySpec":
        """This study with user detectors ``{name: callable(signal, config) -> float}`` added."""
        from dataclasses import replace
        for name, fn in detectors.items():
            if not (isinstance(name, str) and name.isidentifier() and name not in DETECTORS and callable(fn)):
                raise ConfigError(f"detectors: {name!r} must be a new identifier with a callable "
                                  f"(signal, config) -> float (taken: {', '.join(DETECTORS)})")
        return replace(self, user_detectors=self.user_detectors + tuple(detectors.items()))

    def digest_content(self) -> dict:
        """Everything that decides the study's cases (for the store's ``spec_sha256``)."""
        return {"base": self.base.to_toml(), "seed": self.seed, "healthy": self.healthy, "cracked": self.cracked,
                "lengths": list(self.lengths), "posts": list(self.posts), "crack_models": list(self.crack_models),
                "torques": list(self.torques), "nuisance": {k: list(v) if isinstance(v, tuple) else v
                                                            for k, v in sorted(self.nuisance.items())},
                "revolutions": self.revolutions, "fs_hz": self.fs, "detectors": list(self.detectors)}

    @property
    def populations(self) -> list:
        """(condition index, crack model or None, length [mm]) of every population, in case order."""
        out = []
        for c in range(len(self.torques)):
            out.append((c, None, 0.0))
            out += [(c, m, float(L)) for m in self.crack_models for L in self.lengths]
        return out

    @property
    def n_cases(self) -> int:
        return len(self.torques) * (self.healthy + self.cracked * len(self.crack_models) * len(self.lengths))

    def case(self, i: int) -> "DetectionCase":
        """Case ``i``: its population and its draw of the nuisance scatter (a stream per case)."""
        per_cond = self.n_cases // len(self.torques)
        c, k = divmod(i, per_cond)
        if k < self.healthy:
            model, length = None, 0.0
        else:
            j = (k - self.healthy) // self.cracked
            model, length = self.crack_models[j // len(self.lengths)], float(self.lengths[j % len(self.lengths)])
        rng = np.random.default_rng([self.seed, i])
        nz, N = self.nuisance, self.base.train.n_planets

        def draw(key, size=None):
            lo, hi = nz[key]
            return rng.uniform(lo, hi, size)
        tq = self.torques[c] * (1 + nz["torque_scatter_percent"] / 100 * rng.uniform(-1, 1))
        post = int(rng.choice(self.posts))
        ch = {"operating.input_torque_percent": float(tq), "operating.input_torque_Nm": None,
              "crack.length_mm": length, "crack.post": post,
              "solver.initial_state": "random", "solver.initial_state_seed": int(rng.integers(2 ** 31)),
              "solver.initial_state_scale_rad": nz["initial_state_scale_rad"]}
        if model is not None:
            ch["crack.model"] = model
        if "sun_speed_rpm" in nz:
            ch["operating.sun_speed_rpm"] = float(draw("sun_speed_rpm"))
        for key, sp, rp in (("error_amplitude_um", "mesh.error_amplitude_sun_planet_um", "mesh.error_amplitude_ring_planet_um"),
                            ("error_phase_deg", "mesh.error_phase_sun_planet_deg", "mesh.error_phase_ring_planet_deg"),
                            ("half_backlash_um", "mesh.half_backlash_sun_planet_um", "mesh.half_backlash_ring_planet_um")):
            if key in nz:
                ch[sp], ch[rp] = [float(v) for v in draw(key, N)], [float(v) for v in draw(key, N)]
        if "pin_position_error_um" in nz:
            ch["mesh.pin_position_error_um"] = [float(v) for v in draw("pin_position_error_um", N)]
        revs = int(rng.integers(int(nz["revolutions"][0]), int(nz["revolutions"][1]) + 1)) if "revolutions" in nz \
            else self.revolutions
        snr = float(draw("snr_db")) if "snr_db" in nz else None
        fl = nz["speed_fluctuation_percent"] / 100
        f_p = float(draw("speed_fluctuation_hz")) if "speed_fluctuation_hz" in nz else 1.0
        phase = float(rng.uniform(0, 2 * np.pi))
        noise_seed = int(rng.integers(2 ** 31))
        return DetectionCase(self.base.data, self.base.source, ch, revs, self.fs, snr, noise_seed,
                             fl, f_p, phase, c, model, length, post, self.user_detectors)


@dataclass(frozen=True)
class DetectionCase:
    """One drawn case for the case runner: configuration ``changes`` on the base, the record's
    ``revolutions`` at ``fs``, sensor noise (``snr_db``, ``noise_seed``), the speed fluctuation
    (relative ``fluctuation`` at ``fluctuation_hz`` and ``phase``) and its population labels."""

    config_data: dict
    config_source: str
    changes: dict
    revolutions: int
    fs: float
    snr_db: float | None
    noise_seed: int
    fluctuation: float
    fluctuation_hz: float
    phase: float
    condition: int
    crack_model: str | None
    length_mm: float
    post: int
    user_detectors: tuple = ()

    def config(self):
        from .config import Config
        return Config(self.config_data, self.config_source).replace(self.changes)

    def signal(self):
        """(the measured record as a :class:`epicycle.io.Signal`, the simulation)."""
        from .equations import System
        from .features import feature_options
        from .io import Signal
        from .sensor import Sensor, sensor_unit, speed_fluctuation
        from .solve import simulate
        cfg = self.config()
        sim = simulate(System.from_config(cfg, warn=False), feature_options(cfg, self.revolutions + 1, self.fs))
        if not sim.status.ok or sim.dataset.sizes["time"] < 2:
            return None, sim
        sensor = Sensor(angle=cfg.sensor.angle, kind=cfg.sensor.kind, path_mass=cfg.sensor.path_mass,
                        terms=cfg.sensor.terms)
        sig = sim.sensor(sensor)
        x, t0, tach = sig.total.values, float(sig.time.values[0]), np.asarray(sig.attrs["tach_times_s"])
        if self.fluctuation > 0:
            x, tach = speed_fluctuation(x, self.fs, t0, tach, self.fluctuation, self.fluctuation_hz, self.phase)
        if self.snr_db is not None:
            rng = np.random.default_rng(self.noise_seed)
            x = x + rng.normal(0.0, math.sqrt(np.var(x) / 10 ** (self.snr_db / 10)), x.size)
        return Signal(x, self.fs, t0, tach, "detection case", "total", units=sensor_unit(sensor)), sim

    def run(self) -> dict:
        """The detectors' values (:data:`DETECTORS`), ``status``, ``periodicity``."""
        from .indicators import indicator_table
        from .spectrum import order_amplitudes
        sig, sim = self.signal()
        if sig is None:
            return {"status": sim.status.message, "periodicity": "unknown"}
        cfg = self.config()
        tr = cfg.train
        out = {"status": "success", "periodicity": sim.periodicity.verdict}
        table = indicator_table(sig, tr.teeth_sun, tr.teeth_planet, tr.teeth_ring, tr.n_planets,
                                sensor_angle=cfg.sensor.angle, phasing=cfg.phasing)
        out.update({k: float(table[k]) for k in DETECTORS if k in table})
        f_c = 1.0 / float(np.mean(np.diff(sig.tach_times)))
        start = max(0, int(round((sig.tach_times[0] - sig.t0) * sig.fs)))
        a, _ = order_amplitudes(sig.x[start:], sig.fs, f_c, [tr.n_planets, 1], t0=float(sig.tach_times[0]))
        out["nfc"], out["fc"] = float(a[0]), float(a[1])
        for name, fn in self.user_detectors:
            out[name] = float(fn(sig, cfg))
        return out


def _range(section, key, value, lo, hi, unit):
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                                for v in value)):
        raise ConfigError(f"{section}.{key} = {value!r}: expected [low, high]")
    a, b = float(value[0]), float(value[1])
    if not (math.isfinite(a) and math.isfinite(b) and lo <= a <= b <= hi):
        raise ConfigError(f"{section}.{key} = {value!r}: out of range (accepted: {lo:g} <= low <= high <= {hi:g} {unit})")
    return a, b


def _number(section, key, value, lo, hi, unit="", whole=False):
    ok = isinstance(value, int) if whole else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or not (math.isfinite(value) and lo <= value <= hi):
        kind = "a whole number" if whole else "a number"
        raise ConfigError(f"{section}.{key} = {value!r}: expected {kind} in [{lo:g}, {hi:g}]{(' ' + unit) if unit else ''}")
    return value


def _known(section, table, accepted):
    unknown = set(table) - set(accepted)
    if unknown:
        raise ConfigError(f"{section}.{sorted(unknown)[0]}: unknown key (accepted: {', '.join(sorted(accepted))})")


def load_study(path) -> StudySpec:
    """Read and validate a study spec: one-line :class:`ConfigError` naming ``section.key`` and the
    accepted range for anything out of place, before any case runs."""
    from .config import load_config, load_preset
    from .crack import CRACK_MODELS
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"study spec {str(path)!r}: no such file")
    try:
        text = p.read_text()
        d = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"study spec {str(path)!r}: not valid TOML ({exc})") from None
    _known("study spec", d, ("base", "study", "conditions", "nuisance", "detect"))
    b = d.get("base", {})
    _known("base", b, ("preset", "config"))
    if "config" in b:
        cp = Path(str(b["config"]))
        base = load_config(cp if cp.is_absolute() else p.parent / cp)
    else:
        base = load_preset(str(b.get("preset", "fan2016")))
    if base.operating.rated_torque is None:
        raise ConfigError("base: the configuration needs operating.rated_torque_Nm (conditions are % of rated torque)")
    s = d.get("study", {})
    _known("study", s, ("seed", "healthy", "cracked", "lengths_mm", "posts", "crack_models", "revolutions", "fs_hz"))
    seed = _number("study", "seed", s.get("seed", 0), 0, 2 ** 32 - 1, whole=True)
    healthy = _number("study", "healthy", s.get("healthy", 100), 2, 10 ** 6, whole=True)
    cracked = _number("study", "cracked", s.get("cracked", 20), 1, 10 ** 6, whole=True)
    lengths = s.get("lengths_mm", [11.15, 22.3, 33.45, 44.6, 55.75])
    if not (isinstance(lengths, list) and lengths):
        raise ConfigError("study.lengths_mm: expected a non-empty list of crack lengths [mm]")
    lengths = tuple(float(_number("study", "lengths_mm", v, 0, 1000, "mm")) for v in lengths)
    if min(lengths) <= 0 or len(set(lengths)) != len(lengths):
        raise ConfigError(f"study.lengths_mm = {list(lengths)}: expected distinct lengths > 0 mm")
    N = base.train.n_planets
    posts = s.get("posts", [1])
    if not (isinstance(posts, list) and posts):
        raise ConfigError("study.posts: expected a non-empty list of posts")
    posts = tuple(int(_number("study", "posts", v, 1, N, whole=True)) for v in posts)
    models = s.get("crack_models", ["imposed-shift"])
    if not (isinstance(models, list) and models and all(m in CRACK_MODELS for m in models)):
        raise ConfigError(f"study.crack_models = {models!r}: expected a list of {', '.join(map(repr, CRACK_MODELS))}")
    rev = _number("study", "revolutions", s.get("revolutions", 10), 2, 10000, whole=True)
    fs = float(_number("study", "fs_hz", s.get("fs_hz", 20000.0), 100, 1e7, "Hz"))
    c = d.get("conditions", {})
    _known("conditions", c, ("torque_percent",))
    torques = c.get("torque_percent", [50])
    if not (isinstance(torques, list) and torques):
        raise ConfigError("conditions.torque_percent: expected a non-empty list of torques [% of rated]")
    torques = tuple(float(_number("conditions", "torque_percent", v, 0.1, 1000, "%")) for v in torques)
    n = d.get("nuisance", {})
    _known("nuisance", n, tuple(_NUISANCE_RANGES) + tuple(_NUISANCE_SCALARS))
    nuisance = {k: _range("nuisance", k, n[k], *_NUISANCE_RANGES[k]) for k in _NUISANCE_RANGES if k in n}
    defaults = {"torque_scatter_percent": 0.0, "speed_fluctuation_percent": 0.0, "initial_state_scale_rad": 1e-4}
    for k, (lo, hi, unit) in _NUISANCE_SCALARS.items():
        nuisance[k] = float(_number("nuisance", k, n.get(k, defaults[k]), lo, hi, unit))
    det = d.get("detect", {})
    _known("detect", det, ("false_alarm_rates", "bootstrap"))
    far = det.get("false_alarm_rates", [0.01, 0.001])
    if not (isinstance(far, list) and far):
        raise ConfigError("detect.false_alarm_rates: expected a non-empty list of rates in (0, 0.5]")
    far = tuple(float(_number("detect", "false_alarm_rates", v, 1e-9, 0.5)) for v in far)
    boot = _number("detect", "bootstrap", det.get("bootstrap", 200), 10, 100000, whole=True)
    spec = StudySpec(base, int(seed), int(healthy), int(cracked), lengths, posts, tuple(models), torques, nuisance,
                     int(rev), fs, far, int(boot), text)
    spec.case(spec.n_cases - 1).config()          # a drawn case validates against the schema
    return spec


# ---------------------------------------------------------------------------- the store
def _variables(spec):
    """The variables each finished case writes (its checksum covers them)."""
    return sorted(spec.detectors + ("periodicity", "message", "seconds"))


def _template(spec: StudySpec):
    import xarray as xr

    from . import __version__
    from .strict_json import dumps
    from .sweep_store import checksum_width, spec_digest
    n = spec.n_cases
    cases = [spec.case(i) for i in range(n)]
    models = ("",) + spec.crack_models
    data = {v: (("case",), np.full(n, np.nan)) for v in spec.detectors}
    data.update({
        "done": (("case",), np.zeros(n, dtype=np.int8)),
        "periodicity": (("case",), np.zeros(n, dtype=np.int8)),
        "message": (("case",), np.full(n, b"", dtype=f"S{MESSAGE_LEN}")),
        "seconds": (("case",), np.full(n, np.nan)),
        "checksum": (("case",), np.full(n, b"", dtype=f"S{checksum_width(len(_variables(spec)))}")),
        # the draw of every case, written once at creation (reproducible from the seed as well)
        "condition": (("case",), np.array([c.condition for c in cases], dtype=np.int16)),
        "torque_percent": (("case",), np.array([c.changes["operating.input_torque_percent"] for c in cases])),
        "crack_model": (("case",), np.array([models.index(c.crack_model or "") for c in cases], dtype=np.int8)),
        "length_mm": (("case",), np.array([c.length_mm for c in cases])),
        "post": (("case",), np.array([c.post for c in cases], dtype=np.int8)),
        "snr_db": (("case",), np.array([np.nan if c.snr_db is None else c.snr_db for c in cases])),
        "sun_speed_rpm": (("case",), np.array([c.changes.get("operating.sun_speed_rpm", spec.base.operating.sun_speed_rpm)
                                              for c in cases])),
        "fluctuation_hz": (("case",), np.array([c.fluctuation_hz for c in cases])),
        "revolutions": (("case",), np.array([c.revolutions for c in cases], dtype=np.int32)),
    })
    attrs = {"study_toml": spec.text, "config_toml": spec.base.to_toml(), "spec_sha256": spec_digest(spec),
             "epicycle_version": __version__, "condition_torque_percent": list(spec.torques),
             "crack_model_meaning": ", ".join(f"{i} {m or 'healthy'}" for i, m in enumerate(models)),
             "done_meaning": "0 missing, 1 done, 2 failed",
             "periodicity_meaning": ", ".join(f"{i} {v}" for i, v in enumerate(PERIODICITY)),
             "checksum_variables": ",".join(_variables(spec)), "seed": spec.seed,
             "detectors": ",".join(spec.detectors),
             "false_alarm_rates_json": dumps(list(spec.false_alarm_rates)), "bootstrap": spec.bootstrap}
    return xr.Dataset(data, coords={"case": np.arange(n)}, attrs=attrs)


def _case_values(detectors, out, seconds) -> dict:
    """One detection case's stored values, each in its stored dtype (:class:`~epicycle.sweep_store.CaseWriter`)."""
    vals = {v: np.float64(out.get(v, np.nan)) for v in detectors}
    per = out.get("periodicity", "unknown")
    vals["periodicity"] = np.int8(PERIODICITY.index(per) if per in PERIODICITY else 0)
    vals["message"] = np.array(str(out.get("status", ""))[:MESSAGE_LEN].encode(), dtype=f"S{MESSAGE_LEN}")
    vals["seconds"] = np.float64(seconds)
    return vals


def run_study(spec: StudySpec, store, workers=None, scheduler=None, resume=False, progress=True):
    """Run every case of ``spec`` not yet in ``store`` (created atomically; a resume verifies every
    stored case's checksum and recomputes the damaged ones) on the case runner; returns the store's
    Dataset (:func:`open_study`)."""
    from .runner import run_cases
    from .sweep_store import CaseWriter, StoreLock, clear_damaged_chunks, create_store, open_group, spec_digest, verify
    store = str(store)
    with StoreLock(store):
        if Path(store).exists():
            if not resume:
                raise ConfigError(f"study store {store!r}: exists (resume it with --resume, or write another store)")
            try:                                   # the attributes only: damaged chunks are repaired below
                attrs = dict(open_group(store).attrs)
            except Exception as exc:  # noqa: BLE001 - any reader failure: not a study store
                raise ConfigError(f"study store {store!r}: not readable ({type(exc).__name__}); remove it to start "
                                  "again") from None
            from . import __version__
            if attrs.get("spec_sha256") != spec_digest(spec) or attrs.get("epicycle_version") != __version__:
                raise ConfigError(f"study store {store!r}: made by another study spec or epicycle version, "
                                  "cannot resume it with this one")
        else:
            template = _template(spec)
            create_store(store, template, {v: {"chunks": (min(_CHUNK, spec.n_cases),)} for v in template.data_vars})
        flags, damaged = verify(store, (spec.n_cases,), _variables(spec))
        if damaged:
            clear_damaged_chunks(store, damaged)
        todo = [int(i) for i in np.flatnonzero(flags == 0)]
        cases = [spec.case(i) for i in todo]

        writer = CaseWriter(store)

        def commit(outcome):
            out = outcome.value if outcome.ok else {"status": outcome.error, "error": True}
            writer.commit(todo[outcome.index], _case_values(spec.detectors, out, outcome.seconds),
                          out.get("status") == "success" and not out.get("error"))
        t0 = time.perf_counter()
        run_cases(cases, workers=workers, scheduler=scheduler, progress=progress, desc="detection study",
                  on_result=commit, initial=spec.n_cases - len(todo), total=spec.n_cases)
        ds = open_study(store)
        ds.attrs["last_run_cases"] = len(todo)
        ds.attrs["last_run_seconds"] = time.perf_counter() - t0 if todo else 0.0
        return ds


def open_study(store, check=True):
    """The study store as an xarray Dataset (loaded)."""
    import xarray as xr
    if not Path(store).exists():
        raise ConfigError(f"study store {str(store)!r}: no such store")
    try:
        ds = xr.open_zarr(str(store), consolidated=False).load()
    except Exception as exc:  # noqa: BLE001 - any reader failure: not readable
        raise ConfigError(f"study store {str(store)!r}: not readable ({type(exc).__name__}); resume the study to "
                          "repair damaged cases, or remove it") from None
    if check and "done" not in ds:
        raise ConfigError(f"study store {str(store)!r}: not an epicycle detection study")
    return ds


def detect(spec: StudySpec, out_dir, workers=None, scheduler=None, resume=False, progress=True, detectors=None):
    """Run the study into ``out_dir/study.zarr`` and compute its statistics
    (:class:`epicycle.detection_stats.DetectionResult`).  ``detectors``: user detectors
    ``{name: callable(signal, config) -> float}`` evaluated on every case's measured record beside
    the package's (module-level functions, so that worker processes can import them)."""
    from .detection_stats import detection_statistics
    if detectors:
        spec = spec.with_detectors(detectors)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ds = run_study(spec, out / "study.zarr", workers=workers, scheduler=scheduler, resume=resume, progress=progress)
    return detection_statistics(ds, spec.false_alarm_rates, spec.bootstrap, seed=spec.seed)
