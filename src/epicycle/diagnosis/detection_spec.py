"""A detection study's spec: its populations, the scatter each case draws, and the validation of
the TOML that names them (:func:`load_study`).  The cases run in :mod:`epicycle.diagnosis.detection_study`; their
statistics are in :mod:`epicycle.diagnosis.detection_stats`.

**Populations, matched.**  Every crack model of the study (``study.crack_models``: a model's
name, or a table naming a configured crack model, e.g. a post compliance from ``epicycle
carrier-fe``'s shift table) has a healthy population of its own, drawn in that crack model at
0 mm (a compliant-post crack is scored against trains with compliant posts, an imposed shift
against rigid posts), and cracked populations at each length; only the crack differs.

**Scatter, blind to the label.**  A case is one record of one gearbox.  A gearbox draws its
manufacturing (transmission-error amplitudes and phases, half backlashes per mesh, pin position
errors, the cracked post, the sensor gain of its mounting and path) from the generator seeded by
(study seed, 1, gearbox); each record draws what changes from run to run (torque about the
condition, sun speed, a speed fluctuation within the record, the initial state, the sensor's noise
floor and another tone) from (study seed, 0, case).  ``nuisance.repeat_records`` records of each
gearbox are taken.  The noise floor is white noise of an rms drawn in the sensor's unit, whatever
the record; noise relative to each record's own power exists only as ``noise_snr_relative_db``,
named as such.

**Splits.**  The gearboxes of each population alternate between a training part (thresholds,
detector choice) and a test part (false alarms, POD), so that no error rate is measured on the
cases that set it, and no gearbox is in both.

**Phasing.**  Unless the base configuration sets ``mesh.phasing`` (or ``study.phasing`` does),
the cases run with the mesh phasing that the tooth counts imply (``parker-lin``, Parker & Lin
2004); the paper's in-phase planets are impossible on its own 132-tooth ring with 5 planets.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from epicycle.diagnosis.detection_case import DETECTORS, EXTRAS, FAULT_LINES, DetectionCase
from epicycle.errors import ConfigError

__all__ = ["StudySpec", "CrackPopulation", "load_study", "DETECTORS", "EXTRAS", "FAULT_LINES", "FAULT_SIZES",
           "PERIODICITY", "default_lengths", "NUISANCE_SOURCES"]

PERIODICITY = ("unknown", "not periodic") + tuple(f"period-{n}" for n in range(1, 9))

_NUISANCE_RANGES = {      # key -> (low, high, unit) accepted for each end of a [low, high] range
    "noise_rms": (0.0, 1e9, "the sensor's unit (N or m/s^2)"),
    "noise_snr_relative_db": (-20.0, 120.0, "dB"), "sun_speed_rpm": (1.0, 1e5, "r/min"),
    "speed_fluctuation_hz": (0.01, 100.0, "Hz"),
    "error_amplitude_um": (0.0, 1e3, "um"), "error_phase_deg": (-3600.0, 3600.0, "deg"),
    "half_backlash_um": (0.0, 1e3, "um"), "pin_position_error_um": (-1e3, 1e3, "um"),
    "revolutions": (2.0, 10000.0, "carrier revolutions"), "sensor_gain_db": (-40.0, 40.0, "dB"),
    "tone_hz": (0.01, 1e6, "Hz"), "tone_amplitude": (0.0, 1e9, "the sensor's unit")}
_NUISANCE_SCALARS = {"torque_scatter_percent": (0.0, 50.0, "%"), "speed_fluctuation_percent": (0.0, 20.0, "%"),
                     "initial_state_scale_rad": (0.0, 1.0, "rad")}
_NUISANCE_INTS = {"repeat_records": (1, 1000)}
#: what the nuisance keys mean and where their ranges come from (docs/detection.md)
NUISANCE_SOURCES = {
    "noise_rms": "sensor noise floor, white, rms in the channel's unit (ASSUMED: no measured floor of a ring sensor)",
    "noise_snr_relative_db": "noise relative to each record's own power (knows the record: for comparison only)",
    "sensor_gain_db": "gain of the gearbox's sensor mounting and transmission path (ASSUMED)",
    "tone_hz": "frequency of another tone in the record (e.g. an input shaft or a neighbouring gear; ASSUMED)",
    "tone_amplitude": "amplitude of that tone in the channel's unit (ASSUMED)",
    "repeat_records": "records per gearbox (run-to-run repeats of one manufacturing draw)",
}
_CRACK_KEYS = ("shift_table", "shift_table_post", "coefficients_deg", "post_force_N", "post_shift0_deg",
               "post_damping_ratio", "post_stiffness_N_per_m", "post_inertia")
_PHASINGS = ("parker-lin", "in-phase")


def default_lengths() -> tuple:
    """The default crack-length grid: 12 lengths spaced geometrically from 0.5 to 145 mm."""
    return tuple(float(v) for v in np.round(np.geomspace(0.5, 145.0, 12), 3))


@dataclass(frozen=True)
class CrackPopulation:
    """A crack model of a study: its ``name`` and the configuration ``changes`` that make it (the
    crack model and, for a configured one, its shift table or law); its healthy population is the
    same changes at 0 mm."""

    name: str
    changes: tuple          # ((dotted key, value), ...)
    files: tuple = ()       # (path, sha256) of the files the changes name
    #: a tooth-fault population: the [fault] table's entries but its size ((key, value), ...), and
    #: the fault key the study's lengths set (``fault_size``); its healthy cases carry no fault
    fault: tuple = ()
    fault_size: str = ""

    def as_dict(self) -> dict:
        out = dict(self.changes)
        if self.fault_size:
            out.update({"fault": dict(self.fault), "fault_size": self.fault_size})
        return out


@dataclass(frozen=True)
class StudySpec:
    """A validated detection study (see :mod:`epicycle.diagnosis.detection_study` for the TOML form)."""

    base: object
    seed: int
    healthy: int
    cracked: int
    lengths: tuple
    posts: tuple
    populations_: tuple
    torques: tuple
    nuisance: dict
    revolutions: int = 10
    fs: float = 20000.0
    false_alarm_rates: tuple = (0.01, 0.001)
    bootstrap: int = 200
    text: str = field(default="", compare=False)
    phasing: str = "parker-lin"
    #: user detectors: (name, callable(signal: epicycle.signals.files.Signal, config: Config) -> float) pairs
    user_detectors: tuple = ()
    #: cases per store chunk (0: by size); not in the digest, it changes no result
    chunk_cases: int = 0

    @property
    def crack_models(self) -> tuple:
        """The populations' names."""
        return tuple(p.name for p in self.populations_)

    @property
    def tooth_faults(self) -> bool:
        """True when a population is a tooth fault: its cases compute the fault lines too."""
        return any(p.fault_size for p in self.populations_)

    @property
    def detectors(self) -> tuple:
        """Every detector of the study: the package's (:data:`DETECTORS`, and :data:`FAULT_LINES`
        when a population is a tooth fault) and the user's."""
        return (DETECTORS + (FAULT_LINES if self.tooth_faults else ())
                + tuple(name for name, _ in self.user_detectors))

    @property
    def repeats(self) -> int:
        return int(self.nuisance.get("repeat_records", 1))

    def with_detectors(self, detectors: dict) -> "StudySpec":
        """This study with user detectors ``{name: callable(signal, config) -> float}`` added."""
        for name, fn in detectors.items():
            if not (isinstance(name, str) and name.isidentifier() and name not in DETECTORS + FAULT_LINES + EXTRAS and callable(fn)):
                raise ConfigError(f"detectors: {name!r} must be a new identifier with a callable "
                                  f"(signal, config) -> float (taken: {', '.join(DETECTORS + FAULT_LINES + EXTRAS)})")
        return replace(self, user_detectors=self.user_detectors + tuple(detectors.items()))

    def digest_content(self) -> dict:
        """Everything that decides the study's cases (for the store's ``spec_sha256``), the content
        hash of every file a population names included."""
        return {"base": self.base.to_toml(), "seed": self.seed, "healthy": self.healthy, "cracked": self.cracked,
                "lengths": list(self.lengths), "posts": list(self.posts),
                "populations": [[p.name, [[k, v] for k, v in p.changes], [list(f) for f in p.files]]
                                + ([[[k, v] for k, v in p.fault], p.fault_size] if p.fault_size else [])
                                for p in self.populations_],
                "torques": list(self.torques), "nuisance": {k: list(v) if isinstance(v, tuple) else v
                                                            for k, v in sorted(self.nuisance.items())},
                "revolutions": self.revolutions, "fs_hz": self.fs, "detectors": list(self.detectors),
                "phasing": self.phasing, "layout": 2}

    @property
    def per_population(self) -> int:
        return self.healthy + self.cracked * len(self.lengths)

    @property
    def n_cases(self) -> int:
        return len(self.torques) * len(self.populations_) * self.per_population

    def locate(self, i: int) -> tuple:
        """(condition, population index, length [mm], gearbox id, split) of case ``i``: split 0 the
        training part, 1 the test part; the gearbox id is the case number of its first record."""
        if not 0 <= i < self.n_cases:
            raise IndexError(f"case {i}: the study has {self.n_cases} cases")
        c, rem = divmod(i, len(self.populations_) * self.per_population)
        m, k = divmod(rem, self.per_population)
        if k < self.healthy:
            length, b = 0.0, k
        else:
            j, b = divmod(k - self.healthy, self.cracked)
            length = float(self.lengths[j])
        r = self.repeats
        return c, m, length, i - b % r, (b // r) % 2

    def case(self, i: int):
        """Case ``i``: its population and its draw of the scatter (:class:`epicycle.diagnosis.detection_case.DetectionCase`)."""
        c, m, length, gearbox, split = self.locate(i)
        pop = self.populations_[m]
        nz, N = self.nuisance, self.base.train.n_planets
        make = np.random.default_rng([self.seed, 1, gearbox])      # the gearbox: manufacturing and mounting
        rec = np.random.default_rng([self.seed, 0, i])             # this record: run to run

        def draw(rng, key, size=None, default=None):
            if key not in nz:
                return default
            lo, hi = nz[key]
            return rng.uniform(lo, hi, size)
        ch = dict(pop.changes)
        post = int(make.choice(self.posts))
        ch.update({"crack.length_mm": 0.0 if pop.fault_size else length, "crack.post": post,
                   "mesh.phasing": self.phasing})
        if pop.fault_size and length > 0:          # a tooth fault of this size (on the drawn planet)
            ch.update({f"fault.{k}": v for k, v in pop.fault})
            ch[f"fault.{pop.fault_size}"] = length
            if dict(pop.fault)["gear"] == "planet":
                ch["fault.planet"] = post
        for key, sp, rp in (("error_amplitude_um", "mesh.error_amplitude_sun_planet_um", "mesh.error_amplitude_ring_planet_um"),
                            ("error_phase_deg", "mesh.error_phase_sun_planet_deg", "mesh.error_phase_ring_planet_deg"),
                            ("half_backlash_um", "mesh.half_backlash_sun_planet_um", "mesh.half_backlash_ring_planet_um")):
            if key in nz:
                ch[sp], ch[rp] = [float(v) for v in draw(make, key, N)], [float(v) for v in draw(make, key, N)]
        if "pin_position_error_um" in nz:
            ch["mesh.pin_position_error_um"] = [float(v) for v in draw(make, "pin_position_error_um", N)]
        gain = 10 ** (float(draw(make, "sensor_gain_db", default=0.0)) / 20)
        tq = self.torques[c] * (1 + nz["torque_scatter_percent"] / 100 * rec.uniform(-1, 1))
        ch.update({"operating.input_torque_percent": float(tq), "operating.input_torque_Nm": None,
                   "solver.initial_state": "random", "solver.initial_state_seed": int(rec.integers(2 ** 31)),
                   "solver.initial_state_scale_rad": nz["initial_state_scale_rad"]})
        if "sun_speed_rpm" in nz:
            ch["operating.sun_speed_rpm"] = float(draw(rec, "sun_speed_rpm"))
        revs = int(rec.integers(int(nz["revolutions"][0]), int(nz["revolutions"][1]) + 1)) if "revolutions" in nz \
            else self.revolutions
        noise = {"rms": float(draw(rec, "noise_rms", default=0.0)),
                 "snr_relative_db": draw(rec, "noise_snr_relative_db"),
                 "seed": int(rec.integers(2 ** 31))}
        if noise["snr_relative_db"] is not None:
            noise["snr_relative_db"] = float(noise["snr_relative_db"])
        tone = (float(draw(rec, "tone_hz", default=0.0)), float(draw(rec, "tone_amplitude", default=0.0)),
                float(rec.uniform(0, 2 * np.pi)))
        fl = nz["speed_fluctuation_percent"] / 100
        f_p = float(draw(rec, "speed_fluctuation_hz", default=1.0))
        phase = float(rec.uniform(0, 2 * np.pi))
        return DetectionCase(self.base.data, self.base.source, ch, revs, self.fs, noise, gain, tone,
                             fl, f_p, phase, c, pop.name, length, ch["crack.post"], gearbox, split, self.user_detectors,
                             self.tooth_faults)


# ---------------------------------------------------------------------------- validation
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
    if not isinstance(table, dict):
        raise ConfigError(f"{section}: expected a table of keys (accepted: {', '.join(sorted(accepted))})")
    unknown = set(table) - set(accepted)
    if unknown:
        raise ConfigError(f"{section}.{sorted(unknown)[0]}: unknown key (accepted: {', '.join(sorted(accepted))})")


def _file_digest(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise ConfigError(f"study.crack_models: {str(path)!r} cannot be read ({exc.strerror})") from None


#: the fault keys a tooth-fault population's ``size`` may name (the study's lengths set it)
FAULT_SIZES = ("depth_mm", "length_mm", "width_mm", "face_fraction")


def _fault_population(entry, base, index, lengths) -> CrackPopulation:
    """A tooth-fault population ``{name, fault = {gear, kind, ...}, size}``: its cracked cases carry
    the fault with ``fault.<size>`` = the case's length, its healthy ones none."""
    where = f"study.crack_models[{index}]"
    _known(where, entry, ("name", "fault", "size"))
    name, fault, size = entry.get("name"), entry.get("fault"), entry.get("size")
    if not (isinstance(name, str) and name.replace("-", "_").isidentifier()):
        raise ConfigError(f"{where}.name = {name!r}: expected a name of letters, digits, '-' and '_'")
    if not isinstance(fault, dict) or not {"gear", "kind"} <= set(fault):
        raise ConfigError(f"{where}.fault: expected a table with gear and kind (the [fault] keys, docs/model.md "
                          "section 14)")
    if size not in FAULT_SIZES:
        raise ConfigError(f"{where}.size = {size!r}: not known (accepted: {', '.join(map(repr, FAULT_SIZES))}: "
                          "the fault key the study's lengths set)")
    if size in fault:
        raise ConfigError(f"{where}.fault.{size}: set by the study's lengths (size = {size!r}); leave it out")
    if "planet" in fault:
        raise ConfigError(f"{where}.fault.planet: drawn per gearbox from study.posts; leave it out")
    changes = {f"fault.{k}": v for k, v in fault.items()}
    for length in (min(lengths), max(lengths)):
        try:
            base.replace({**changes, f"fault.{size}": length, "crack.length_mm": 0.0})
        except ConfigError as exc:
            raise ConfigError(f"{where} ({name}) at {size} = {length:g}: {exc}") from None
    return CrackPopulation(name, (), (), tuple(sorted(fault.items())), size)


def _population(entry, folder: Path, base, index, lengths=(1.0,)) -> CrackPopulation:
    from epicycle.model.crack import CRACK_MODELS
    where = f"study.crack_models[{index}]"
    if isinstance(entry, dict) and "fault" in entry:
        return _fault_population(entry, base, index, lengths)
    if isinstance(entry, str):
        if entry not in CRACK_MODELS:
            raise ConfigError(f"{where} = {entry!r}: not a crack model (accepted: {', '.join(map(repr, CRACK_MODELS))}, "
                              "or a table {name, model, ...crack keys})")
        return CrackPopulation(entry, (("crack.model", entry),))
    if not isinstance(entry, dict):
        raise ConfigError(f"{where}: expected a crack model's name or a table {{name, model, ...}}")
    _known(where, entry, ("name", "model") + _CRACK_KEYS)
    name, model = entry.get("name"), entry.get("model")
    if not (isinstance(name, str) and name.replace("-", "_").isidentifier()):
        raise ConfigError(f"{where}.name = {name!r}: expected a name of letters, digits, '-' and '_'")
    if model not in CRACK_MODELS:
        raise ConfigError(f"{where}.model = {model!r}: not known (accepted: {', '.join(map(repr, CRACK_MODELS))})")
    changes = {"crack.model": model}
    files = []
    for k in _CRACK_KEYS:
        if k in entry:
            changes[f"crack.{k}"] = entry[k]
    if "shift_table" in entry:
        if not isinstance(entry["shift_table"], str):
            raise ConfigError(f"{where}.shift_table: expected a path")
        p = Path(entry["shift_table"])
        p = p if p.is_absolute() else folder / p
        changes["crack.shift_table"] = str(p.resolve())
        files.append((str(p.resolve()), _file_digest(p)))
        for k in ("coefficients_deg", "post_force_N", "post_shift0_deg"):   # the table's own law and load case
            changes.setdefault(f"crack.{k}", None)
    try:
        base.replace(changes)
    except ConfigError as exc:
        raise ConfigError(f"{where} ({name}): {exc}") from None
    return CrackPopulation(name, tuple(changes.items()), tuple(files))


def load_study(path) -> StudySpec:
    """Read and validate a study spec: one-line :class:`ConfigError` naming ``section.key`` and the
    accepted range for anything out of place, before any case runs."""
    from epicycle.config import spec_base_config
    from epicycle.toml_files import read_toml_text
    p = Path(path)
    text, d = read_toml_text(path, "study spec")
    _known("study spec", d, ("base", "study", "conditions", "nuisance", "detect"))
    base = spec_base_config(d.get("base", {}), p.parent)
    if base.operating.rated_torque is None:
        raise ConfigError("base: the configuration needs operating.rated_torque_Nm (conditions are % of rated torque)")
    s = d.get("study", {})
    _known("study", s, ("seed", "healthy", "cracked", "lengths_mm", "posts", "crack_models", "revolutions", "fs_hz",
                        "phasing", "chunk_cases"))
    chunk_cases = _number("study", "chunk_cases", s.get("chunk_cases", 0), 0, 10 ** 7, whole=True)
    seed = _number("study", "seed", s.get("seed", 0), 0, 2 ** 32 - 1, whole=True)
    healthy = _number("study", "healthy", s.get("healthy", 100), 4, 10 ** 6, whole=True)
    cracked = _number("study", "cracked", s.get("cracked", 20), 2, 10 ** 6, whole=True)
    lengths = s.get("lengths_mm", list(default_lengths()))
    if not (isinstance(lengths, list) and lengths):
        raise ConfigError("study.lengths_mm: expected a non-empty list of crack lengths [mm]")
    lengths = tuple(float(_number("study", "lengths_mm", v, 0, 1000, "mm")) for v in lengths)
    if min(lengths) <= 0 or len(set(lengths)) != len(lengths):
        raise ConfigError(f"study.lengths_mm = {list(lengths)}: expected distinct lengths > 0 mm")
    lengths = tuple(sorted(lengths))
    N = base.train.n_planets
    posts = s.get("posts", [1])
    if not (isinstance(posts, list) and posts):
        raise ConfigError("study.posts: expected a non-empty list of posts")
    posts = tuple(int(_number("study", "posts", v, 1, N, whole=True)) for v in posts)
    models = s.get("crack_models", ["imposed-shift"])
    if not (isinstance(models, list) and models):
        raise ConfigError("study.crack_models: expected a non-empty list of crack models")
    populations = tuple(_population(e, p.parent, base, i, lengths) for i, e in enumerate(models))
    names = [q.name for q in populations]
    if len(set(names)) != len(names):
        raise ConfigError(f"study.crack_models: names {names} repeat (each population needs its own name)")
    rev = _number("study", "revolutions", s.get("revolutions", 10), 2, 10000, whole=True)
    fs = float(_number("study", "fs_hz", s.get("fs_hz", 20000.0), 100, 1e7, "Hz"))
    own_phasing = base.data.get("mesh", {}).get("phasing")
    phasing = s.get("phasing", own_phasing or "parker-lin")
    if phasing not in _PHASINGS:
        raise ConfigError(f"study.phasing = {phasing!r}: not known (accepted: {', '.join(map(repr, _PHASINGS))})")
    c = d.get("conditions", {})
    _known("conditions", c, ("torque_percent",))
    torques = c.get("torque_percent", [50])
    if not (isinstance(torques, list) and torques):
        raise ConfigError("conditions.torque_percent: expected a non-empty list of torques [% of rated]")
    torques = tuple(float(_number("conditions", "torque_percent", v, 0.1, 1000, "%")) for v in torques)
    n = d.get("nuisance", {})
    if "snr_db" in n:
        raise ConfigError("nuisance.snr_db: noise relative to each record's power knows the crack; give a noise floor "
                          "nuisance.noise_rms = [low, high] in the sensor's unit (or, for comparison only, "
                          "nuisance.noise_snr_relative_db)")
    _known("nuisance", n, tuple(_NUISANCE_RANGES) + tuple(_NUISANCE_SCALARS) + tuple(_NUISANCE_INTS))
    nuisance = {k: _range("nuisance", k, n[k], *_NUISANCE_RANGES[k]) for k in _NUISANCE_RANGES if k in n}
    if "noise_rms" in nuisance and "noise_snr_relative_db" in nuisance:
        raise ConfigError("nuisance: give noise_rms (a floor) or noise_snr_relative_db, not both")
    if ("tone_hz" in nuisance) != ("tone_amplitude" in nuisance):
        raise ConfigError("nuisance: tone_hz and tone_amplitude go together")
    defaults = {"torque_scatter_percent": 0.0, "speed_fluctuation_percent": 0.0, "initial_state_scale_rad": 1e-4}
    for k, (lo, hi, unit) in _NUISANCE_SCALARS.items():
        nuisance[k] = float(_number("nuisance", k, n.get(k, defaults[k]), lo, hi, unit))
    for k, (lo, hi) in _NUISANCE_INTS.items():
        nuisance[k] = int(_number("nuisance", k, n.get(k, 1), lo, hi, whole=True))
    r = nuisance["repeat_records"]
    for key, count in (("study.healthy", healthy), ("study.cracked", cracked)):
        if count % (2 * r):
            raise ConfigError(f"{key} = {count}: expected a multiple of 2 x nuisance.repeat_records = {2 * r} (whole "
                              "gearboxes, split evenly between the training and the test part)")
    det = d.get("detect", {})
    _known("detect", det, ("false_alarm_rates", "bootstrap"))
    far = det.get("false_alarm_rates", [0.01, 0.001])
    if not (isinstance(far, list) and far):
        raise ConfigError("detect.false_alarm_rates: expected a non-empty list of rates in (0, 0.5]")
    far = tuple(float(_number("detect", "false_alarm_rates", v, 1e-9, 0.5)) for v in far)
    boot = _number("detect", "bootstrap", det.get("bootstrap", 200), 10, 100000, whole=True)
    spec = StudySpec(base, int(seed), int(healthy), int(cracked), lengths, posts, populations, torques, nuisance,
                     int(rev), fs, far, int(boot), text, phasing, chunk_cases=int(chunk_cases))
    spec.case(spec.n_cases - 1).config()          # a drawn case validates against the schema
    return spec
