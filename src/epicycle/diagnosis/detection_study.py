"""Detection studies: matched populations of healthy and cracked trains under label-blind
nuisance scatter, every detector the package computes, on the case runner, into a crash-safe
Zarr store.

The spec, its populations, the scatter and the training/test split are defined in
:mod:`epicycle.diagnosis.detection_spec` (:func:`load_study`); the statistics (out-of-sample false alarms,
ROC, AUC against its null band, POD after MIL-HDBK-1823A with a50, a90, a90/95, the detector
chosen on the training part) in :mod:`epicycle.diagnosis.detection_stats`.

Example spec::

    [base]
    preset = "fan2016"
    [study]
    seed = 1
    healthy = 200                 # healthy cases per condition and crack model (its own population)
    cracked = 40                  # cracked cases per condition, crack model and length
    lengths_mm = [0.5, 1, 2, 5, 11.15, 22.3, 44.6, 89.2, 145]   # default: 12 lengths, 0.5-145 mm, geometric
    posts = [1, 2, 3, 4, 5]       # the cracked post, drawn per gearbox
    crack_models = ["imposed-shift", "compliant-post",
                    {name = "fe-post", model = "compliant-post", shift_table = "fe/shift_table.csv"}]
    revolutions = 10
    [conditions]
    torque_percent = [50, 100]
    [nuisance]
    noise_rms = [200, 400]        # sensor noise floor [N, or m/s^2 for the accelerometer], uniform
    torque_scatter_percent = 2    # +/- about the condition's torque (uniform)
    sun_speed_rpm = [1536, 1600]  # uniform
    speed_fluctuation_percent = 2 # amplitude of a sinusoidal speed profile within the record
    speed_fluctuation_hz = [0.5, 2]
    error_amplitude_um = [8, 12]  # per mesh
    error_phase_deg = [0, 360]    # per mesh
    half_backlash_um = [9, 11]    # per mesh
    pin_position_error_um = [-5, 5]   # per planet pin (tangential)
    sensor_gain_db = [-1, 1]      # per gearbox: the sensor's mounting and path
    tone_hz = [40, 60]            # another tone in the record ...
    tone_amplitude = [0, 500]     # ... and its amplitude [sensor unit]
    repeat_records = 2            # records per gearbox
    revolutions = [8, 12]         # record length, whole carrier revolutions (overrides study.revolutions)
    initial_state_scale_rad = 1e-4
    [detect]
    false_alarm_rates = [0.01, 0.05]
    bootstrap = 200
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from epicycle.diagnosis.detection_case import DETECTORS, EXTRAS, DetectionCase, record_features, regime
from epicycle.diagnosis.detection_spec import PERIODICITY, StudySpec, load_study
from epicycle.errors import ConfigError

__all__ = ["StudySpec", "load_study", "DetectionCase", "DETECTORS", "EXTRAS", "run_study", "open_study", "detect",
           "record_features", "regime"]

MESSAGE_LEN = 200


# ---------------------------------------------------------------------------- the store
def _variables(spec):
    """The variables each finished case writes (its checksum covers them)."""
    return sorted(spec.detectors + EXTRAS + ("periodicity", "message", "seconds"))


def _template(spec: StudySpec):
    import xarray as xr

    from epicycle._version import __version__
    from epicycle.strict_json import dumps
    from epicycle.studies.store import checksum_width, spec_digest, spec_input_files
    n = spec.n_cases
    cases = [spec.case(i) for i in range(n)]
    models = spec.crack_models
    data = {v: (("case",), np.full(n, np.nan)) for v in spec.detectors + EXTRAS}
    data.update({
        "done": (("case",), np.zeros(n, dtype=np.int8)),
        "periodicity": (("case",), np.zeros(n, dtype=np.int8)),
        "message": (("case",), np.full(n, b"", dtype=f"S{MESSAGE_LEN}")),
        "seconds": (("case",), np.full(n, np.nan)),
        "checksum": (("case",), np.full(n, b"", dtype=f"S{checksum_width(len(_variables(spec)))}")),
        # the draw of every case, written once at creation (reproducible from the seed as well)
        "condition": (("case",), np.array([c.condition for c in cases], dtype=np.int16)),
        "torque_percent": (("case",), np.array([c.changes["operating.input_torque_percent"] for c in cases])),
        "crack_model": (("case",), np.array([models.index(c.crack_model) for c in cases], dtype=np.int8)),
        "length_mm": (("case",), np.array([c.length_mm for c in cases])),
        "post": (("case",), np.array([c.post for c in cases], dtype=np.int8)),
        "gearbox": (("case",), np.array([c.gearbox for c in cases], dtype=np.int64)),
        "split": (("case",), np.array([c.split for c in cases], dtype=np.int8)),
        "noise_rms": (("case",), np.array([c.noise["rms"] for c in cases])),
        "sensor_gain": (("case",), np.array([c.gain for c in cases])),
        "sun_speed_rpm": (("case",), np.array([c.changes.get("operating.sun_speed_rpm", spec.base.operating.sun_speed_rpm)
                                              for c in cases])),
        "fluctuation_hz": (("case",), np.array([c.fluctuation_hz for c in cases])),
        "revolutions": (("case",), np.array([c.revolutions for c in cases], dtype=np.int32)),
    })
    from epicycle.signals.sensor import sensor_unit
    attrs = {"study_toml": spec.text, "config_toml": spec.base.to_toml(), "spec_sha256": spec_digest(spec),
             "epicycle_version": __version__, "condition_torque_percent": list(spec.torques),
             "crack_model_meaning": ", ".join(f"{i} {m}" for i, m in enumerate(models)),
             "crack_model_changes_json": dumps({p.name: p.as_dict() for p in spec.populations_}),
             "input_files_json": dumps(spec_input_files(spec)),
             "healthy_meaning": "length_mm = 0: the crack model's own healthy population",
             "split_meaning": "0 training (thresholds, detector choice), 1 test (false alarms, POD); by gearbox",
             "done_meaning": "0 missing, 1 done, 2 failed",
             "periodicity_meaning": ", ".join(f"{i} {v}" for i, v in enumerate(PERIODICITY)),
             "checksum_variables": ",".join(_variables(spec)), "seed": spec.seed,
             "detectors": ",".join(spec.detectors), "phasing": spec.phasing,
             "units": sensor_unit(spec.base.sensor), "repeat_records": spec.repeats,
             "false_alarm_rates_json": dumps(list(spec.false_alarm_rates)), "bootstrap": spec.bootstrap}
    return xr.Dataset(data, coords={"case": np.arange(n)}, attrs=attrs)


def _case_values(detectors, out, seconds) -> dict:
    """One detection case's stored values, each in its stored dtype (:class:`~epicycle.studies.store.CaseWriter`)."""
    vals = {v: np.float64(out.get(v, np.nan)) for v in detectors + EXTRAS}
    per = out.get("periodicity", "unknown")
    vals["periodicity"] = np.int8(PERIODICITY.index(per) if per in PERIODICITY else 0)
    vals["message"] = np.array(str(out.get("status", ""))[:MESSAGE_LEN].encode(), dtype=f"S{MESSAGE_LEN}")
    vals["seconds"] = np.float64(seconds)
    return vals


def run_study(spec: StudySpec, store, workers=None, scheduler=None, resume=False, progress=True):
    """Run every case of ``spec`` not yet in ``store`` (created atomically; a resume verifies every
    stored case's checksum and recomputes the damaged ones) on the case runner; returns the store's
    Dataset (:func:`open_study`)."""
    from epicycle.analysis.solve import warm_kernels
    from epicycle.studies.runner import run_cases
    from epicycle.studies.location import locate
    from epicycle.studies.lock import store_lock
    from epicycle.studies.store import (CaseWriter, case_chunks, clear_damaged_chunks, create_store, open_group,
                                        spec_digest, verify)
    loc = locate(store)
    store = loc.url
    with store_lock(loc) as lock:
        if loc.exists():
            if not resume:
                raise ConfigError(f"study store {store!r}: exists (resume it with --resume, or write another store)")
            try:                                   # the attributes only: damaged chunks are repaired below
                attrs = dict(open_group(store).attrs)
            except Exception as exc:  # noqa: BLE001 - any reader failure: not a study store
                raise ConfigError(f"study store {store!r}: not readable ({type(exc).__name__}); remove it to start "
                                  "again") from None
            from epicycle._version import __version__
            from epicycle.studies.store import changed_input
            if attrs.get("spec_sha256") != spec_digest(spec) and (changed := changed_input(
                    attrs.get("input_files_json"), spec)):
                raise ConfigError(f"study store {store!r}: the input file {changed!r} changed since the store was "
                                  "made (its content hash differs), so its cases would mix two inputs; not resumed")
            if attrs.get("spec_sha256") != spec_digest(spec) or attrs.get("epicycle_version") != __version__:
                raise ConfigError(f"study store {store!r}: made by another study spec or epicycle version, "
                                  "cannot resume it with this one")
        new = not loc.exists()
        writer = None
        if new:                  # created once the runner has checked its flags and reached its scheduler
            todo = list(range(spec.n_cases))

            def prepare():
                nonlocal writer
                template = _template(spec)
                chunk = spec.chunk_cases or case_chunks((spec.n_cases,), {v: template[v].dtype.itemsize for v in template.data_vars})[0]
                create_store(loc, template, {v: {"chunks": (min(chunk, spec.n_cases),)} for v in template.data_vars})
                writer = CaseWriter(loc, lock)
        else:
            prepare = None
            from epicycle.studies.store import repair_static, verify_static
            static_bad = verify_static(store)
            if static_bad:                    # the draw written at creation gone or altered: rewrite it
                repair_static(store, _template(spec), static_bad)
            flags, damaged = verify(store, (spec.n_cases,), _variables(spec))
            if damaged:
                clear_damaged_chunks(store, damaged)
            todo = [int(i) for i in np.flatnonzero(flags == 0)]
            writer = CaseWriter(loc, lock)
        cases = [spec.case(i) for i in todo]

        def commit(outcomes):
            items = []
            for outcome in outcomes:
                out = outcome.value if outcome.ok else {"status": outcome.error, "error": True}
                items.append((todo[outcome.index], _case_values(spec.detectors, out, outcome.seconds),
                              out.get("status") == "success" and not out.get("error")))
            writer.commit_many(items)
        t0 = time.perf_counter()
        timings = {}
        run_cases(cases, workers=workers, scheduler=scheduler, progress=progress, desc="detection study", warm=warm_kernels,
                  on_batch=commit, initial=spec.n_cases - len(todo), total=spec.n_cases, prepare=prepare,
                  timings=timings)
        ds = open_study(loc)
        ds.attrs["last_run_cases"] = len(todo)
        ds.attrs["last_run_seconds"] = time.perf_counter() - t0 if todo else 0.0
        for key, value in timings.items():       # start-up (cluster, warm kernels, store), cases, shut-down
            ds.attrs[f"last_run_{key}"] = float(value)
        return ds


def open_study(store, check=True):
    """The study store as an xarray Dataset (loaded)."""
    import xarray as xr

    from epicycle.studies.location import locate
    loc = locate(store)
    if not loc.exists():
        raise ConfigError(f"study store {loc.url!r}: no such store")
    try:
        ds = xr.open_zarr(loc.zarr_store(read_only=True), consolidated=False).load()
    except Exception as exc:  # noqa: BLE001 - any reader failure: not readable
        raise ConfigError(f"study store {loc.url!r}: not readable ({type(exc).__name__}); resume the study to "
                          "repair damaged cases, or remove it") from None
    if check and "done" not in ds:
        raise ConfigError(f"study store {loc.url!r}: not an epicycle detection study")
    return ds


def detect(spec: StudySpec, out_dir, workers=None, scheduler=None, resume=False, progress=True, detectors=None,
           store=None):
    """Run the study into ``store`` (a path or fsspec URL; default ``out_dir/study.zarr``) and compute its statistics
    (:class:`epicycle.diagnosis.detection_stats.DetectionResult`).  ``detectors``: user detectors
    ``{name: callable(signal, config) -> float}`` evaluated on every case's measured record beside
    the package's (module-level functions, so that worker processes can import them)."""
    from epicycle.diagnosis.detection_stats import detection_statistics
    if detectors:
        spec = spec.with_detectors(detectors)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ds = run_study(spec, store or out / "study.zarr", workers=workers, scheduler=scheduler, resume=resume, progress=progress)
    return detection_statistics(ds, spec.false_alarm_rates, spec.bootstrap, seed=spec.seed)
