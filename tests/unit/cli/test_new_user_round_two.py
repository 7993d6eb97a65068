"""Issue 32, items 3-8 as a new user met them: each, re-tried as written, now behaves as the issue
asks (messages name the field and the accepted form; files' columns are recognised; the tach's
angle is an input; a recording without a tach is checked against its mesh lines)."""

import json
import math

import numpy as np
import pytest

import epicycle
from epicycle.cli.main import main
from epicycle.errors import ConfigError, SignalError


def _err(capsys, *argv):
    code = main(list(argv))
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


@pytest.mark.parametrize("argv, words", [
    (["stability-map", "--speeds", "-5000:20000:4"], "speeds_rpm: accepted finite speeds > 0 r/min (command line: --speeds)"),
    (["stability-map", "--speeds", "5000:16000"], "expected FROM:TO:N (e.g. 500:20000:80) or comma-separated numbers"),
    (["simulate", "--torque", "-50%"], "operating.input_torque_percent = '-50': out of range"),
    (["simulate", "--initial-state", "randm"], "neither a kind (accepted: zero, static, random) nor a result file"),
    (["simulate", "--sensor-angle", "400"], "sensor.angle_deg = 400.0: out of range (accepted: [-360, 360] deg)"),
    (["features", "--sensor", "accelerometer", "--lengths", "0"], "sensor.path_mass_kg: needed for the mass-scale path"),
])
def test_bad_values_get_one_line_naming_the_form(capsys, argv, words):
    code, err = _err(capsys, *argv)
    assert code == 2 and len(err) == 1 and words in err[0], err


def test_the_mesh_size_given_is_the_one_named():
    from epicycle.carrier.geometry import carrier_from_config
    fan = epicycle.load_preset("fan2016")
    with pytest.raises(ConfigError, match=r"^carrier.mesh_size_mm = 0.01: smaller than carrier.tip_size_mm = 0.5"):
        carrier_from_config(fan.replace({"carrier.mesh_size_mm": 0.01}))
    with pytest.raises(ConfigError, match=r"^carrier.tip_size_mm = 9: larger than carrier.mesh_size_mm = 6"):
        carrier_from_config(fan.replace({"carrier.tip_size_mm": 9.0}))


def test_one_scale_for_random_initial_states():
    from epicycle.solvers.options import SolverOptions
    o = SolverOptions()
    assert o.initial_scale == o.attractor_scale == 1e-4
    assert epicycle.load_preset("fan2016").solver.initial_scale == 1e-4


def test_csv_columns_with_units_and_a_tach_are_recognised(tmp_path, capsys):
    t = np.arange(40000) / 20000
    x = np.sin(2 * np.pi * 132 * 5.8416 * t)          # the mesh order of the tach's carrier speed
    tach = (np.mod(t * 5.8416, 1.0) < 0.002).astype(float)
    f = tmp_path / "rec.csv"
    np.savetxt(f, np.column_stack([t, x, tach]), delimiter=",", header="time_s,accel_ms2,tach_V", comments="")
    from epicycle.signals.files import read_signal
    sig = read_signal(f)
    assert sig.channel == "accel_ms2" and sig.fs == pytest.approx(20000.0) and len(sig.tach_times) >= 10
    assert main(["indicators", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["units"]["rms"] == "unit of the file" and out["units"]["kurtosis"] == "-"
    assert out["rms"] == pytest.approx(1 / math.sqrt(2), rel=0.03)          # the sine, not the time ramp (1.15)
    g = tmp_path / "bare.csv"
    g.write_text("a,b\n1,2\n3,4\n")
    with pytest.raises(SignalError, match=r"no time column \(recognised names: time or t, alone or with a unit"):
        read_signal(g)


def test_a_wav_tach_left_unread_is_pointed_out(tmp_path, capsys):
    import scipy.io.wavfile
    x = (np.sin(np.arange(48000) * 0.3) * 2e4).astype(np.int16)
    scipy.io.wavfile.write(tmp_path / "s.wav", 48000, np.column_stack([x, x]))
    main(["indicators", str(tmp_path / "s.wav")])
    err = capsys.readouterr().err
    assert "channel 1 not read; if one is a tach, give --tach 1" in err


@pytest.fixture(scope="module")
def cracked_record():
    cfg = epicycle.load_preset("fan2016").replace({"crack.length_mm": 60.0, "crack.post": 2,
                                                   "operating.input_torque_percent": 100.0})
    sim = epicycle.simulate(epicycle.System.from_config(cfg, warn=False), epicycle.SolverOptions(duration=1.5))
    return cfg, sim


def test_the_speed_of_a_record_without_a_tach_is_read_from_its_mesh_lines(cracked_record):
    from epicycle.diagnosis.diagnose import diagnose
    from epicycle.signals.files import Signal
    from epicycle.signals.spectrum import carrier_speed_ratio
    cfg, sim = cracked_record
    sig = sim.sensor()
    x, fs = sig.total.values, sig.attrs["fs_hz"]
    fr = sim.frequencies
    t = np.arange(x.size) / fs
    orders = np.arange(132 - 10, 133 + 10)
    for play in (1.0, 0.97, 1.004):
        slow = np.interp(t * play, t, x)[: int(x.size / max(play, 1.0))]
        assert carrier_speed_ratio(slow, fs, fr.f_c, orders) == pytest.approx(play, abs=2e-4)
    slow = np.interp(t * 0.97, t, x)
    with pytest.raises(SignalError, match=r"no tach, and its mesh lines lie at .* \(-3.00%; accepted within 0.5%\): "
                                          r"give the recording's sun speed \(--sun-speed 1521"):
        diagnose(Signal(slow, fs), cfg.replace({"crack.length_mm": 0.0}))


def test_the_tach_angle_numbers_the_posts(cracked_record):
    from epicycle.diagnosis.diagnose import locate_post
    from epicycle.signals.files import Signal
    cfg, sim = cracked_record
    sig = sim.sensor()
    x, fs = sig.total.values, sig.attrs["fs_hz"]
    T = 1 / sim.frequencies.f_c
    t0 = float(sim.dataset.time.values[0])
    pulses = t0 + np.arange(0, 1.5, T)
    post, _ = locate_post(Signal(x, fs, t0, pulses), 5)
    assert post == 2
    late = pulses + T / 5                        # the tach fires a fifth of a revolution later
    moved, _ = locate_post(Signal(x, fs, t0, late[late < t0 + 1.5]), 5)
    assert moved != 2
    fixed, _ = locate_post(Signal(x, fs, t0, late[late < t0 + 1.5]), 5, sensor_angle=-math.radians(72))
    assert fixed == 2


def test_an_inversion_with_a_tach_says_why_no_post():
    from epicycle.diagnosis.feature_inversion import Inversion
    inv = Inversion(0.0, (0.0, 5.0), "crack-free", None, None, "fc", 1.0, 0.1, 4, tach=True)
    assert "cracked post: unknown (no crack detected)" in inv.text()
    assert "no tach channel" in Inversion(0.0, (0.0, 5.0), "crack-free", None, None, "fc", 1.0, 0.1, 4).text()
