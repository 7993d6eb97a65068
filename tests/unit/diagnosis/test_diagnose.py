"""Diagnosis as a decision (epicycle.diagnose): false alarms on held-out healthy records with the
fleet's scatter at most at the stated rate (over 200 records), records that are not of this train
refused with the reason, the estimate only when detected, and blind by default."""


import numpy as np
import pytest

from epicycle.config import load_preset
from epicycle.diagnosis.detection_study import load_study
from epicycle.diagnosis.diagnose import blind_config, diagnose, diagnosis_calibration
from epicycle.diagnosis.pod import clopper_pearson
from epicycle.errors import SignalError
from epicycle.signals.files import Signal

FAR = 0.05
LENGTHS = [1.0, 3.0, 10.0, 30.0, 80.0, 145.0]
NUISANCE = """
noise_rms = [200, 400]
sensor_gain_db = [-1, 1]
torque_scatter_percent = 5
error_amplitude_um = [8, 12]
error_phase_deg = [0, 360]
half_backlash_um = [9, 11]
pin_position_error_um = [-5, 5]
sun_speed_rpm = [1536.6, 1599.4]
"""


@pytest.fixture(scope="module")
def calib(tmp_path_factory):
    """A calibration of fan2016 at 50 % torque: 100 healthy records per crack model (half held out),
    6 per crack model and length, 4-revolution records."""
    import tomllib
    cfg = load_preset("fan2016").replace({"operating.input_torque_percent": 50.0})
    nz = tomllib.loads(NUISANCE)
    return diagnosis_calibration(cfg, revolutions=4, healthy=100, cracked=6, lengths=LENGTHS, nuisance=nz, seed=11,
                                 workers=2, progress=False, folder=tmp_path_factory.mktemp("calib")), cfg


def _records(tmp_path, healthy, lengths="[145.0]", cracked=2, seed=29, model='["imposed-shift", "compliant-post"]'):
    spec = tmp_path / "held.toml"
    spec.write_text(f'[base]\npreset = "fan2016"\n[study]\nseed = {seed}\nhealthy = {healthy}\ncracked = {cracked}\n'
                    f'lengths_mm = {lengths}\nposts = [1, 2, 3, 4, 5]\ncrack_models = {model}\nrevolutions = 4\n'
                    f'[conditions]\ntorque_percent = [50]\n[nuisance]\n{NUISANCE}')
    return load_study(spec)


def test_held_out_healthy_records_are_called_cracked_at_most_at_the_stated_rate(calib, tmp_path):
    """200 healthy records (both crack models' healthy trains, a seed no calibration used, the same
    scatter) diagnosed one by one: the share called cracked is not significantly above 0.05 (the
    Clopper-Pearson lower bound of the observed share is at most 0.05), and none gets a length."""
    cal, cfg = calib
    spec = _records(tmp_path, 100)
    calls, n = 0, 0
    for i in range(spec.n_cases):
        case = spec.case(i)
        if case.length_mm:
            continue
        sig, _ = case.signal()
        d = diagnose(sig, cfg, far=FAR, calibration=cal)
        n += 1
        calls += d.detected
        assert d.detected or (d.length_mm is None and d.post is None)
    assert n == 200
    lo, hi = clopper_pearson(calls, n)
    assert lo <= FAR, f"{calls} of {n} healthy records called cracked at a stated false-alarm rate of {FAR}"


def test_a_long_crack_is_detected_and_its_interval_holds_it(calib, tmp_path):
    cal, cfg = calib
    spec = _records(tmp_path, 4, lengths="[80.0]", cracked=4, seed=31, model='["imposed-shift"]')
    for i in range(spec.healthy, spec.n_cases):
        case = spec.case(i)
        sig, _ = case.signal()
        d = diagnose(sig, cfg, far=FAR, calibration=cal)
        assert d.detected and d.interval_mm[0] <= 80.0 <= d.interval_mm[1], d.text()
        assert d.post == case.post, d.text()


def _healthy_record(tmp_path):
    spec = _records(tmp_path, 4, seed=37)
    return spec.case(0).signal()[0]


@pytest.mark.parametrize("make,reason", [
    (lambda s, f_c: Signal(1e5 * np.sin(2 * np.pi * f_c * np.arange(s.x.size) / s.fs), s.fs, s.t0, s.tach_times),
     "no mesh line"),
    (lambda s, f_c: Signal(np.random.default_rng(1).normal(0, 3000, s.x.size), s.fs, s.t0, s.tach_times),
     "no mesh line"),
    (lambda s, f_c: Signal(s.x * 1e-6, s.fs, s.t0, s.tach_times), "outside the"),
])
def test_records_not_of_this_train_are_refused_with_the_reason(calib, tmp_path, make, reason):
    cal, cfg = calib
    from epicycle.model.train import characteristic_frequencies
    f_c = characteristic_frequencies(cfg.train, cfg.operating.sun_speed_rpm).f_c
    sig = make(_healthy_record(tmp_path), f_c)
    with pytest.raises(SignalError, match=reason) as exc:
        diagnose(sig, cfg, far=FAR, calibration=cal)
    assert "\n" not in str(exc.value)


def test_an_accelerometer_record_given_as_newtons_is_refused(calib):
    """The lateral model's housing accelerometer (m/s^2) read from a file without units (taken as N)."""
    cal, cfg = calib
    import epicycle
    lat = load_preset("fan2016_lateral").replace({"operating.input_torque_percent": 50.0, "solver.duration_s": 0.7})
    sim = epicycle.simulate(lat)
    s = sim.sensor()
    assert s.attrs["units"] == "m/s^2"
    sig = Signal(s.total.values, float(s.attrs["fs_hz"]), float(s.time.values[0]), np.asarray(s.attrs["tach_times_s"]),
                 units="N")
    with pytest.raises(SignalError, match="outside the"):
        diagnose(sig, cfg, far=FAR, calibration=cal)


def test_a_rate_the_held_out_records_cannot_measure_is_refused(calib):
    cal, cfg = calib
    from epicycle.errors import ConfigError
    with pytest.raises(ConfigError, match="diagnose.far = 0.01"):
        cal.decision_rule("fc", 0.01)       # 100 training records cannot bound 0.01 (needs 299), nor 100 held-out measure it


def test_blind_config_keeps_the_gearbox_and_drops_the_fault_and_the_scatter():
    cfg = load_preset("fan2016").replace({"crack.length_mm": 60.0, "crack.post": 4, "crack.model": "compliant-post",
                                          "mesh.pin_position_error_um": [1.0, -2.0, 3.0, 0.5, 0.0],
                                          "mesh.error_phase_sun_planet_deg": [10.0, 20.0, 30.0, 40.0, 50.0],
                                          "sensor.noise_snr_db": 20.0, "operating.input_torque_percent": 43.0})
    b = blind_config(cfg)
    assert b.train == cfg.train and b.operating == cfg.operating and b.sensor.angle == cfg.sensor.angle
    assert b.crack.length_mm == 0.0 and b.crack.model == "imposed-shift" and b.crack.post == 1
    assert "pin_position_error_um" not in b.data["mesh"] and "error_phase_sun_planet_deg" not in b.data["mesh"]
    assert "noise_snr_db" not in b.data.get("sensor", {}) and "blind" in b.source
