"""Detection studies (issue 15): the statistics against hand counts and limiting cases
(analytic tier), the study spec under attack (property tier), a small study end to end, and a
study store that survives SIGKILLs (fault-injection tier)."""

import math
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from epicycle.detect import DETECTORS, detect, load_study, open_study, run_study
from epicycle.detection_stats import a90, auc, detection_statistics, robust_scores, threshold, wilson
from epicycle.errors import ConfigError

SMALL = """
[base]
preset = "fan2016"
[study]
seed = 3
healthy = 4
cracked = 2
lengths_mm = [11.15, 44.6]
posts = [1, 2]
crack_models = ["imposed-shift"]
revolutions = 2
[conditions]
torque_percent = [50]
[nuisance]
snr_db = [20, 20]
torque_scatter_percent = 2
speed_fluctuation_percent = 2
speed_fluctuation_hz = [0.5, 2]
error_amplitude_um = [8, 12]
error_phase_deg = [0, 360]
half_backlash_um = [9, 11]
[detect]
bootstrap = 20
"""


def _dataset(healthy, cracked, detector="fm4"):
    """A study store's Dataset with one condition: ``healthy`` values and ``cracked``
    ({length: values}) of one detector (the others NaN)."""
    lengths = [0.0] * len(healthy) + [L for L, v in cracked.items() for _ in v]
    values = list(healthy) + [x for v in cracked.values() for x in v]
    n = len(values)
    data = {d: (("case",), np.full(n, np.nan)) for d in DETECTORS}
    data[detector] = (("case",), np.array(values, dtype=float))
    data.update({"done": (("case",), np.ones(n, dtype=np.int8)), "condition": (("case",), np.zeros(n, dtype=np.int16)),
                 "crack_model": (("case",), np.array([0 if L == 0 else 1 for L in lengths], dtype=np.int8)),
                 "length_mm": (("case",), np.array(lengths)), "periodicity": (("case",), np.full(n, 2, dtype=np.int8))})
    attrs = {"condition_torque_percent": [50.0], "crack_model_meaning": "0 healthy, 1 imposed-shift",
             "detectors": ",".join(DETECTORS)}
    return xr.Dataset(data, coords={"case": np.arange(n)}, attrs=attrs)


def test_healthy_against_healthy_gives_auc_one_half_within_its_band():
    rng = np.random.default_rng(5)
    ds = _dataset(rng.normal(size=400), {1.0: rng.normal(size=200), 2.0: rng.normal(size=200)})
    r = detection_statistics(ds, (0.01,), bootstrap=200).dataset.sel(detector="fm4", condition=50.0,
                                                                      crack_model="imposed-shift")
    assert float(r.auc_lo) <= 0.5 <= float(r.auc_hi)
    assert abs(float(r.auc) - 0.5) < 0.05
    assert np.all(r.pod.values < 0.05)                   # at FAR 0.01 a healthy "crack" is rarely flagged


def test_a_detector_equal_to_the_crack_length_gives_auc_one():
    ds = _dataset(np.zeros(200), {L: np.full(20, L) for L in (2.5, 5.0, 10.0)})
    r = detection_statistics(ds, (0.01, 0.001), bootstrap=50).dataset.sel(detector="fm4", condition=50.0,
                                                                           crack_model="imposed-shift")
    assert float(r.auc) == 1.0 and float(r.auc_lo) == 1.0
    assert np.all(r.pod.sel(far=0.01).values == 1.0)                 # empirical threshold: the healthy 0
    assert float(r.a90.sel(far=0.01)) == 2.5 and int(r.a90_bound.sel(far=0.01)) == -1
    # 200 healthy cases cannot set a 0.001 threshold empirically: the normal fit's z = 3.29 on the
    # unit scale of a constant healthy population leaves the 2.5 mm cases below it
    assert str(r.threshold_method.sel(far=0.001).values) == "normal fit"
    assert r.pod.sel(far=0.001).values.tolist() == [0.0, 1.0, 1.0]


def test_pod_at_a_threshold_equals_a_hand_count():
    healthy = np.arange(10.0)                            # median 4.5, MAD 2.5: z = |x - 4.5| / 3.7065
    cracked = {5.0: [4.0, 11.0, 12.0, 20.0], 10.0: [-3.0, 13.0, 14.0, 30.0]}
    ds = _dataset(healthy, cracked)
    res = detection_statistics(ds, (0.1,), bootstrap=20).dataset.sel(detector="fm4", condition=50.0,
                                                                      crack_model="imposed-shift", far=0.1)
    scale = 1.4826 * 2.5
    hz = np.sort(np.abs(healthy - 4.5) / scale)
    thr = hz[9]                                          # 10 cases x 0.1 = 1: empirical, the 'higher' 0.9 quantile
    assert float(res.threshold) == pytest.approx(thr) and str(res.threshold_method.values) == "empirical"
    # by hand: |x - 4.5| / scale > |9 - 4.5| / scale, i.e. x > 9 or x < 0
    assert res.pod.values.tolist() == [3 / 4, 4 / 4]
    lo, hi = wilson(3, 4)
    assert float(res.pod_lo.sel(length_mm=5.0)) == pytest.approx(lo)
    assert float(res.a90) == pytest.approx(5.0 + (0.9 - 0.75) / 0.25 * 5.0)    # linear between 5 and 10 mm


def test_statistics_building_blocks():
    assert auc([0, 1, 2], [3, 4]) == 1.0 and auc([0, 1], [0, 1]) == 0.5
    assert threshold(np.arange(50.0) / 100, 0.001) == (pytest.approx(3.2905, abs=1e-4), "normal fit")
    assert threshold(np.arange(50.0), 0.001) == (49.0, "healthy maximum")
    assert threshold(np.arange(1000.0), 0.001) == (999.0, "empirical")
    assert math.isnan(a90([1, 2], [0.1, 0.5])[0]) and a90([1, 2], [0.1, 0.5])[1] == 1
    assert robust_scores([1.0], [1.0, 1.0]).tolist() == [0.0]        # a constant healthy population


def _spec(tmp_path, text=SMALL, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("change,field", [
    ("healthy = 4", "study.healthy = 1"),
    ("posts = [1, 2]", "study.posts = 9"),
    ('crack_models = ["imposed-shift"]', "study.crack_models"),
    ("snr_db = [20, 20]", "nuisance.snr_db"),
    ("speed_fluctuation_percent = 2", "nuisance.speed_fluctuation_percent = 90"),
    ("bootstrap = 20", "detect.bootstrap = 3"),
    ("torque_percent = [50]", "conditions.torque_percent = -5"),
])
def test_bad_specs_name_the_field_and_exit_2(tmp_path, change, field, capsys):
    bad = {"healthy = 4": "healthy = 1", "posts = [1, 2]": "posts = [1, 9]",
           'crack_models = ["imposed-shift"]': 'crack_models = ["cracked"]', "snr_db = [20, 20]": "snr_db = [30, 10]",
           "speed_fluctuation_percent = 2": "speed_fluctuation_percent = 90", "bootstrap = 20": "bootstrap = 3",
           "torque_percent = [50]": "torque_percent = [-5]"}[change]
    path = _spec(tmp_path, SMALL.replace(change, bad))
    with pytest.raises(ConfigError, match=field.split(" ")[0].replace(".", r"\.")):
        load_study(path)
    from epicycle.cli import main
    assert main(["detect", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("epicycle: error: ") and field.split(" ")[0] in err[0]


_VALUES = st.one_of(st.integers(-5, 10 ** 7), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5),
                    st.booleans(), st.lists(st.floats(-1e4, 1e4), max_size=3))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.sampled_from(["study", "nuisance", "detect", "conditions"]),
       st.sampled_from(["seed", "healthy", "cracked", "lengths_mm", "posts", "revolutions", "fs_hz", "snr_db",
                        "torque_scatter_percent", "speed_fluctuation_hz", "half_backlash_um", "bootstrap",
                        "false_alarm_rates", "torque_percent", "initial_state_scale_rad", "nonsense"]), _VALUES)
def test_any_spec_value_is_accepted_or_refused_in_one_line(tmp_path_factory, section, key, value):
    import tomllib  # noqa: F401 - the spec is written with tomli-w-free formatting below

    def toml(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        if isinstance(v, list):
            return "[" + ", ".join(toml(x) for x in v) + "]"
        return str(v)
    text = SMALL.replace(f"[{section}]", f"[{section}]\n{key} = {toml(value)}", 1)
    path = tmp_path_factory.mktemp("spec") / "s.toml"
    path.write_text(text)
    try:
        spec = load_study(path)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    assert spec.n_cases >= 1


def test_a_small_study_end_to_end_with_a_user_detector(tmp_path):
    spec = load_study(_spec(tmp_path))
    res = detect(spec, tmp_path / "out", workers=1, progress=False, detectors={"peak": _peak})
    ds = open_study(tmp_path / "out" / "study.zarr")
    assert (ds.done.values == 1).all() and ds.sizes["case"] == spec.n_cases == 8
    assert np.all(np.isfinite(ds.peak.values)) and np.all(np.isfinite(ds.fc.values))
    # the stored draw is the spec's: every case reproducible from the store's own study_toml
    again = load_study(_spec(tmp_path, ds.attrs["study_toml"], "again.toml"))
    for i in range(spec.n_cases):
        c = again.case(i)
        assert ds.length_mm.values[i] == c.length_mm and ds.post.values[i] == c.post
        assert ds.torque_percent.values[i] == c.changes["operating.input_torque_percent"]
    r = res.dataset
    assert "peak" in r.detector.values and r.n_healthy.values.tolist() == [4]
    assert int(r.census.sum()) == spec.n_cases


def _peak(sig, config):
    return float(np.max(np.abs(sig.x)))


def _cli(spec_path, out, *extra):
    return subprocess.Popen([sys.executable, "-m", "epicycle.cli", "detect", str(spec_path), "--out", str(out),
                             "--workers", "1", "--no-progress", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_sigkills_lose_no_case_and_repeat_none(tmp_path):
    """12 seeded SIGKILLs at 0-4 s (imports, store creation, the first cases), each followed by a
    resume: at the end every case is there once, bit-identical to an uninterrupted run, and the
    final resume ran exactly the cases its store was missing (none twice)."""
    spec_path = _spec(tmp_path)
    ref = run_study(load_study(spec_path), tmp_path / "ref.zarr", workers=1, progress=False)
    out = tmp_path / "k"
    rng = random.Random(15)
    for _ in range(12):
        p = _cli(spec_path, out, *(["--resume"] if (out / "study.zarr").exists() else []))
        time.sleep(rng.uniform(0.0, 4.0))
        if p.poll() is None:
            os.kill(p.pid, signal.SIGKILL)
        p.wait()
    store = out / "study.zarr"
    before = int((open_study(store).done.values == 1).sum()) if store.exists() else 0
    ds = run_study(load_study(spec_path), store, workers=1, progress=False, resume=store.exists())
    assert ds.attrs["last_run_cases"] == len(ref.case) - before
    assert (ds.done.values == 1).all()
    for v in DETECTORS + ("periodicity",):
        np.testing.assert_array_equal(ds[v].values, ref[v].values, err_msg=v)


def test_a_truncated_chunk_is_found_and_its_cases_recomputed(tmp_path):
    spec = load_study(_spec(tmp_path))
    ref = run_study(spec, tmp_path / "ref.zarr", workers=1, progress=False)
    import shutil
    store = tmp_path / "t.zarr"
    shutil.copytree(tmp_path / "ref.zarr", store)
    (store / "fc" / "0").write_bytes((store / "fc" / "0").read_bytes()[:7])
    from epicycle.sweep_store import verify
    flags, damaged = verify(store, (spec.n_cases,), spec.detectors + ("periodicity", "message", "seconds"))
    assert damaged and {d[1] for d in damaged} == {"fc"} and (flags == 0).all()
    ds = run_study(spec, store, workers=1, progress=False, resume=True)
    assert ds.attrs["last_run_cases"] == spec.n_cases
    for v in DETECTORS:
        np.testing.assert_array_equal(ds[v].values, ref[v].values, err_msg=v)
    other = load_study(_spec(tmp_path, SMALL.replace("seed = 3", "seed = 4"), "other.toml"))
    with pytest.raises(ConfigError, match="another study spec"):
        run_study(other, store, workers=1, progress=False, resume=True)


def test_a_lateral_study_records_the_accelerometer(tmp_path):
    """A study on the lateral model (`preset = "fan2016_lateral"`): every case runs, its records are
    the housing accelerometer's (m/s^2, the user detector sees that unit), pin errors and per-mesh
    scatter included."""
    seen = []

    def unit(sig, config):
        seen.append(sig.units)
        return float(np.std(sig.x))
    text = SMALL.replace('preset = "fan2016"', 'preset = "fan2016_lateral"').replace("healthy = 4", "healthy = 2")
    spec = load_study(_spec(tmp_path, text))
    detect(spec, tmp_path / "out", workers=1, progress=False, detectors={"spread": unit})
    ds = open_study(tmp_path / "out" / "study.zarr")
    assert (ds.done.values == 1).all() and np.all(np.isfinite(ds.spread.values))
    assert set(seen) == {"m/s^2"}
