"""Detection studies with a tooth-fault population (issue 33): the study's lengths set the
fault's size, its healthy cases carry no fault in the same stiffness model, the fault lines are
computed, and bad populations are refused in one line."""

import numpy as np
import pytest

import epicycle
from epicycle.diagnosis.detection_study import detect, load_study, open_study
from epicycle.errors import ConfigError

DROP = {f"mesh.{k}": None for k in ("contact_ratio", "single_tooth_stiffness_N_per_mm_um",
                                    "stiffness_amplitude_ratio", "stiffness_harmonics")}
PE = {**DROP, "mesh.stiffness_model": "potential-energy", "mesh.stiffness_table_points": 128,
      "gears.bore_radius_sun_mm": 20.0, "gears.bore_radius_planet_mm": 20.0, "crack.length_mm": 0.0}

SPEC = """
[base]
config = "teeth.toml"
[study]
seed = 5
healthy = 4
cracked = 2
lengths_mm = [1.0, 3.0]
posts = [1, 2]
crack_models = [{POPULATION}]
revolutions = 2
[conditions]
torque_percent = [50]
[nuisance]
noise_rms = [20, 40]
error_amplitude_um = [8, 12]
[detect]
bootstrap = 20
"""
SUN = '{name = "sun-root-crack", fault = {gear = "sun", kind = "root-crack", tooth = 3}, size = "depth_mm"}'


def _write(tmp_path, population=SUN):
    cfg = epicycle.load_preset("fan2016_loaded").replace(PE)
    (tmp_path / "teeth.toml").write_text(cfg.to_toml())
    p = tmp_path / "study.toml"
    p.write_text(SPEC.replace("{POPULATION}", population))
    return p


def test_the_lengths_set_the_fault_and_the_healthy_cases_carry_none(tmp_path):
    spec = load_study(_write(tmp_path))
    assert spec.tooth_faults and "fault_line_sun" in spec.detectors
    healthy = [spec.case(i) for i in range(spec.n_cases) if spec.case(i).length_mm == 0]
    cracked = [spec.case(i) for i in range(spec.n_cases) if spec.case(i).length_mm > 0]
    assert len(healthy) == 4 and len(cracked) == 4
    for c in healthy:
        cfg = c.config()
        assert cfg.mesh.fault is None and cfg.mesh.tabulated and cfg.crack.length_mm == 0
    for c in cracked[:1]:                       # a faulted configuration takes a second to tabulate
        cfg = c.config()
        assert cfg.mesh.fault.depth == pytest.approx(c.length_mm * 1e-3) and cfg.mesh.fault.tooth == 3
        assert cfg.crack.length_mm == 0


def test_a_planet_fault_sits_on_the_drawn_planet(tmp_path):
    pop = '{name = "planet-broken", fault = {gear = "planet", kind = "broken"}, size = "face_fraction"}'
    text = SPEC.replace("{POPULATION}", pop).replace("lengths_mm = [1.0, 3.0]", "lengths_mm = [0.25, 0.5]")
    _write(tmp_path)
    (tmp_path / "study.toml").write_text(text)
    spec = load_study(tmp_path / "study.toml")
    cracked = [spec.case(i) for i in range(spec.n_cases) if spec.case(i).length_mm > 0]
    assert {c.post for c in cracked} == {1, 2}
    assert all(c.changes["fault.planet"] == c.post and c.changes["fault.face_fraction"] == c.length_mm for c in cracked)
    c = cracked[-1]                                 # one built configuration (each tabulates a faulty tooth)
    fault = c.config().mesh.fault
    assert fault.planet == c.post and fault.face_fraction == c.length_mm


@pytest.mark.slow
def test_a_small_tooth_fault_study_runs_end_to_end(tmp_path):
    """Slow tier (about 10 s; the docs' study runs the same path in the slow tier's document check)."""
    path = _write(tmp_path)
    path.write_text(path.read_text().replace("lengths_mm = [1.0, 3.0]", "lengths_mm = [3.0]"))
    spec = load_study(path)
    detect(spec, tmp_path / "out", workers=1, progress=False)
    ds = open_study(tmp_path / "out" / "study.zarr")
    assert (ds.done.values == 1).all()
    for name in ("fault_line_sun", "fault_line_planet", "fault_sidebands_sun", "fault_sidebands_planet"):
        assert np.all(np.isfinite(ds[name].values)) and np.all(ds[name].values > 0)
    assert "fault" in ds.attrs["crack_model_changes_json"]


@pytest.mark.parametrize("population, first", [
    ('{name = "x", fault = {gear = "sun"}, size = "depth_mm"}', "study.crack_models[0].fault"),
    ('{name = "x", fault = {gear = "sun", kind = "root-crack"}, size = "teeth"}', "study.crack_models[0].size"),
    ('{name = "x", fault = {gear = "sun", kind = "root-crack", depth_mm = 1}, size = "depth_mm"}',
     "study.crack_models[0].fault.depth_mm"),
    ('{name = "x", fault = {gear = "planet", kind = "broken", planet = 2}, size = "face_fraction"}',
     "study.crack_models[0].fault.planet"),
    ('{name = "x", fault = {gear = "sun", kind = "root-crack"}, size = "depth_mm", model = "imposed-shift"}',
     "study.crack_models[0].model"),
    ('{name = "x", fault = {gear = "sun", kind = "root-crack"}, size = "depth_mm"}', None),
])
def test_bad_tooth_fault_populations_are_refused_in_one_line(tmp_path, population, first):
    path = _write(tmp_path, population)
    if first is None:            # the sizes reach beyond the tooth: refused at the largest, naming it
        path.write_text(path.read_text().replace("lengths_mm = [1.0, 3.0]", "lengths_mm = [1.0, 300.0]"))
        first = "study.crack_models[0] (x) at depth_mm = 300"
    with pytest.raises(ConfigError) as e:
        load_study(path)
    assert str(e.value).startswith(first) and "\n" not in str(e.value), str(e.value)


def test_the_paper_stiffness_base_refuses_a_tooth_fault_population(tmp_path):
    p = _write(tmp_path)
    (tmp_path / "teeth.toml").write_text(epicycle.load_preset("fan2016_loaded").to_toml())
    with pytest.raises(ConfigError, match=r"^study\.crack_models\[0\] \(sun-root-crack\) at depth_mm = 1: fault"):
        load_study(p)


def test_fault_lines_read_their_tones_beside_a_strong_carrier_order():
    """A record of 10 revolutions with a tone of 10 at the sun tooth's meeting order, tones of 3 and 4
    at the mesh order +/- that order, and a carrier-order line of 1000 at order 17 (3.7 bins from the
    meeting order 17.37 of fan2016): the Hann-windowed line reads 10 within 0.15 % of the strong line
    (its sidelobe there), where a rectangular window is off by several per cent of it; the sidebands'
    root-sum-square reads 5 within 1 %."""
    from epicycle.diagnosis.detection_case import fault_lines
    from epicycle.model.train import characteristic_frequencies
    from epicycle.signals.files import Signal
    cfg = epicycle.load_preset("fan2016")
    fr = characteristic_frequencies(cfg.train, cfg.operating.sun_speed_rpm)
    o = 5 * fr.f_s_c / fr.f_c
    fs, K = 20000.0, 10
    t = np.arange(int(round(K * fs / fr.f_c))) / fs
    w = 2 * np.pi * fr.f_c * t
    x = (10 * np.sin(o * w + 0.3) + 3 * np.cos((132 - o) * w) + 4 * np.cos((132 + o) * w + 1.0)
         + 1000 * np.sin(17 * w))
    sig = Signal(x, fs, 0.0, np.arange(K + 1) / fr.f_c, "test", "total", units="N")
    out = fault_lines(sig, cfg)
    assert abs(out["fault_line_sun"] - 10.0) < 1.5
    rect = 2 * abs(np.mean((x - x.mean()) * np.exp(-1j * o * w)))
    assert abs(rect - 10.0) > 40
    assert out["fault_sidebands_sun"] == pytest.approx(5.0, rel=0.01)
    assert out["fault_line_planet"] < 0.5
