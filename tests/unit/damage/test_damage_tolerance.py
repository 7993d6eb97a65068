"""Damage tolerance: growth against the closed form of Paris' law, rainflow against a hand count,
P(detect before critical) against a hand computation, and bad specs refused in one line."""

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from epicycle.damage.detection import StepPOD, probability_detected, longest_interval
from epicycle.damage.growth import GrowthResult, NasgroLaw, ParisLaw, equivalent_k, grow_crack, mts_angle
from epicycle.damage.spec import parse_spec
from epicycle.damage.spectrum import rainflow_cycles, spectrum_cycles, LoadRegime
from epicycle.errors import ConfigError


def test_paris_life_matches_the_closed_form_within_0p1_percent():
    """K = Y sigma sqrt(pi a) with constant Y: N = (a_f^(1-m/2) - a_0^(1-m/2)) / (C (Y dsigma sqrt(pi))^m (1-m/2))."""
    C, m, Y = 1.36e-10, 2.25, 1.12
    law = ParisLaw(C, m)
    sigma_per_newton = 1e6 / 1e4           # 1e4 N gives 1 MPa
    cycles = (np.array([1e4]), np.array([0.0]), np.array([1000.0]))        # 1000 cycles per hour of 0-1e4 N

    def k(a):
        return np.array([Y * sigma_per_newton * math.sqrt(math.pi * a)]), np.array([0.0])

    a0, af = 0.001, 0.05
    res = grow_crack(k, cycles, law, a0, af, k_ic=1e12)
    dsig = 1.0                                                             # MPa
    n = (af ** (1 - m / 2) - a0 ** (1 - m / 2)) / (C * (Y * dsig * math.sqrt(math.pi)) ** m * (1 - m / 2))
    assert res.stop == "the path's end"
    assert res.life_hours == pytest.approx(n / 1000.0, rel=1e-3)
    # and the whole curve: hours(a) against the closed form at every output point
    nh = (res.length ** (1 - m / 2) - a0 ** (1 - m / 2)) / (C * (Y * math.sqrt(math.pi)) ** m * (1 - m / 2)) / 1000
    np.testing.assert_allclose(res.hours[1:], nh[1:], rtol=1e-3)


def test_growth_stops_where_k_max_reaches_the_toughness():
    law = ParisLaw(1e-10, 3.0)
    k = lambda a: (np.array([1e3 * math.sqrt(a)]), np.array([0.0]))     # per newton
    res = grow_crack(k, (np.array([1e4]), np.array([0.0]), np.array([10.0])), law, 0.001, 0.5, k_ic=2e6)
    a_c = (2e6 / 1e7) ** 2                                                 # 1e7 sqrt(a) = 2e6
    assert res.stop == "K_max reached the fracture toughness"
    assert res.critical_length == pytest.approx(a_c, rel=1e-6)


def test_below_the_threshold_nothing_grows():
    law = ParisLaw(1e-10, 3.0, threshold=50.0)
    k = lambda a: (np.array([1.0]), np.array([0.0]))
    res = grow_crack(k, (np.array([1e4]), np.array([0.0]), np.array([10.0])), law, 0.001, 0.5, k_ic=1e12)
    assert res.stop == "no growth: below the threshold" and math.isinf(res.life_hours)


def test_mixed_mode_limits():
    # pure mode I: K_eq = K_I and no kink; pure mode II: MTS kink -70.53 deg, K_eq = sqrt(3)/2 * 2/sqrt(3)...
    assert equivalent_k(2.0, 0.0) == pytest.approx(2.0)
    assert math.degrees(float(mts_angle(0.0, 1.0))) == pytest.approx(-70.5288, abs=1e-3)
    assert float(equivalent_k(0.0, 1.0, "mts")) == pytest.approx(2 / math.sqrt(3), rel=1e-9)     # Erdogan & Sih
    assert float(equivalent_k(0.0, 1.0, "tanaka")) == pytest.approx(8 ** 0.25)
    assert float(equivalent_k(-3.0, 0.0)) == 0.0                                               # closed faces


def test_nasgro_reduces_to_paris_far_from_threshold_and_toughness():
    law = NasgroLaw(C=1e-10, n=3.0, p=0.0, q=0.0, threshold=0.0, K_c=1e3, alpha=1.0, smax_over_flow=1e-9)
    # alpha = 1, S_max/sigma_0 -> 0: A0 = 0.535, f(R=0) = A0: rate = C ((1 - A0) dK)^n
    A0 = 0.825 - 0.34 + 0.05
    assert float(law.rate(10e6, 0.0)) == pytest.approx(1e-10 * ((1 - A0) * 10) ** 3, rel=1e-9)


def test_rainflow_against_a_hand_count():
    """ASTM E1049-85 Fig. 6 history: -2 1 -3 5 -1 3 -4 4 -2 gives ranges 3 (half), 4 (half), 4 (one),
    8 (half), 9 (half), 8 (half), 6 (half) -- counted by hand from the standard's example."""
    hi, lo, n = rainflow_cycles([-2, 1, -3, 5, -1, 3, -4, 4, -2])
    got = sorted(zip(np.round(hi - lo, 9), n))
    assert got == sorted([(3.0, 0.5), (4.0, 0.5), (4.0, 1.0), (8.0, 0.5), (9.0, 0.5), (8.0, 0.5), (6.0, 0.5)])


def test_spectrum_scales_cycles_to_an_hour_and_adds_the_flight_cycle():
    t = np.linspace(0.0, 1.0, 5)
    F = np.array([0.0, 10.0, 0.0, 10.0, 0.0])
    regs = (LoadRegime("a", (), 0.25), LoadRegime("b", (), 0.75))
    c = spectrum_cycles(regs, [(t, F), (t, 2 * F)], flights_per_hour=0.5)
    # each record: 2 full cycles of 0-10 (or 0-20) per second -> 7200 per hour x share
    assert c.per_hour[c.regime == 0].sum() == pytest.approx(2 * 3600 * 0.25)
    assert c.per_hour[c.regime == 1].sum() == pytest.approx(2 * 3600 * 0.75)
    gag = c.regime == -1
    assert c.fmax[gag][0] == 20.0 and c.fmin[gag][0] == 0.0 and c.per_hour[gag][0] == 0.5
    with pytest.raises(ConfigError, match="sum to 90 %"):
        spectrum_cycles((LoadRegime("a", (), 0.9),), [(t, F)], 0.0)


def _linear(a0, rate, a_c):
    life = (a_c - a0) / rate
    h = np.linspace(0.0, life, 1001)
    return GrowthResult(a0 + rate * h, h, "K_max reached the fracture toughness", a_c, life)


def test_step_pod_with_linear_growth_against_a_hand_computation():
    """a = 10 mm + 1 mm/h to 60 mm (50 h); POD 0.5 from 30 mm: detectable for the last 30 h.
    Checks every 10 h at offset phi in [0, 10): exactly 3 checks fall in [20 h, 50 h) for any phi,
    so P = 1 - 0.5^3 = 0.875.  Every 20 h: 1 or 2 checks (2 when phi < 10): P = (0.75 + 0.5) / 2."""
    g = _linear(0.010, 0.001, 0.060)
    pod = StepPOD(0.030, 0.5)
    assert probability_detected(g, pod, 10.0, phases=400) == pytest.approx(0.875, abs=1e-9)
    assert probability_detected(g, pod, 20.0, phases=400) == pytest.approx(0.625, abs=1e-9)
    # longest interval with P >= 0.875 is 10 h (P falls below once some offsets get only 2 checks)
    iv = longest_interval(g, pod, 0.875, phases=400)
    assert iv.longest == pytest.approx(10.0, rel=2e-3)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.05, 0.99), st.floats(1.0, 40.0))
def test_detection_probability_is_a_probability_and_falls_with_the_interval(p, T):
    g = _linear(0.010, 0.001, 0.060)
    pod = StepPOD(0.030, p)
    a, b = probability_detected(g, pod, T), probability_detected(g, pod, 2 * T)
    assert 0.0 <= b <= a <= 1.0


BASE = {"base": {"preset": "fan2016"}, "pod": {"kind": "step", "size_mm": 30, "probability": 0.9}}


@pytest.mark.parametrize("change,field", [
    ({"growth": {"C": -1.0}}, "growth.C"),
    ({"growth": {"m": 20}}, "growth.m"),
    ({"growth": {"initial_flaw_mm": -1}}, "growth.initial_flaw_mm"),
    ({"growth": {"law": "walker"}}, "growth.law"),
    ({"growth": {"law": "nasgro", "C": 1e-10}}, "growth.n"),
    ({"growth": {"mixed_mode": "sed"}}, "growth.mixed_mode"),
    ({"spectrum": {"regime": [{"share_percent": 60}, {"share_percent": 30}]}}, "sum to 90 %"),
    ({"spectrum": {"regime": [{"share_percent": 100, "input_torque_percent": -5}]}}, "input_torque_percent"),
    ({"pod": {"kind": "logit", "a50_mm": 40, "a90_mm": 20}}, "pod.a90_mm"),
    ({"pod": {"kind": "study"}}, "pod.file"),
    ({"monitor": {"target": 1.0}}, "monitor.target"),
    ({"spectrum": {"post": 9}}, "spectrum.post"),
    ({"growth": {"path": "straight"}}, "growth.path"),
    ({"growth": {"path": "mts", "path_step_mm": 0.1}}, "growth.path_step_mm"),
])
def test_bad_specs_are_refused_naming_the_field(change, field):
    d = {**BASE, **change}
    with pytest.raises(ConfigError, match=field.replace(".", r"\.").replace("%", "%")):
        parse_spec(d)


def test_the_command_refuses_a_flaw_longer_than_the_path_in_one_line(tmp_path):
    spec = tmp_path / "dt.toml"
    spec.write_text('[base]\npreset = "fan2016"\n[growth]\ninitial_flaw_mm = 500\n'
                    '[pod]\nkind = "step"\nsize_mm = 30\nprobability = 0.9\n')
    r = subprocess.run([sys.executable, "-m", "epicycle.cli.main", "damage-tolerance", str(spec), "--out", str(tmp_path / "o"),
                        "--no-progress"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    lines = [l for l in r.stderr.strip().splitlines() if l]
    assert len(lines) == 1 and "growth.initial_flaw_mm = 500" in lines[0] and "accepted: <" in lines[0]
