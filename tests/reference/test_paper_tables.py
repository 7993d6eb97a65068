"""Reference tier: values printed in Fan et al. 2016 (tables and equations), at the precision printed.

A printed value with d significant digits is matched within half a unit of its last digit.
"""

import math

import numpy as np
import pytest

import epicycle
from epicycle.analysis.modal import modes
from epicycle.model.crack import PUBLISHED_COEFFICIENTS_DEG, ShiftLaw, fit_shift_law, severity, table4
from epicycle.model.mesh import mean_mesh_stiffness, mesh_damping
from epicycle.model.train import characteristic_frequencies


def test_table7_stiffness_from_eq10(fan):
    """Table 7: k_sp1 = 0.88e9 N/m, k_rp1 = 1.1e9 N/m from Eq. (10) with gamma = 1.58, k' = 14 N/(mm um)."""
    k_sp = mean_mesh_stiffness(1.58, 14e9, 0.044)
    k_rp = mean_mesh_stiffness(1.58, 14e9, 0.055)
    assert abs(k_sp - 0.88e9) <= 0.005e9
    assert abs(k_rp - 1.1e9) <= 0.05e9
    assert fan.mesh.k_sp == pytest.approx(k_sp) and fan.mesh.k_rp == pytest.approx(k_rp)


def test_table7_damping_from_eq13_with_preset_masses(fan):
    """Table 7: c_sp1 = 4.66e3, c_rp1 = 6.978e3 N s/m from Eq. (13), eps = 0.03.

    Consistency check of the preset, not an independent reproduction: the preset's masses were
    derived from these two damping values (docs/model.md, section 6).
    """
    c_sp = mesh_damping(0.03, fan.mesh.k_sp, fan.train.mass_sun, fan.train.mass_planet)
    c_rp = mesh_damping(0.03, fan.mesh.k_rp, fan.train.mass_planet)
    assert abs(c_sp - 4.66e3) <= 5
    assert abs(c_rp - 6.978e3) <= 0.5


def test_table8_speeds_from_eq1_eq2(fan):
    """Table 8: sun 1568 r/min -> carrier 350 r/min (Eq. 1); f_m = z_r f_c (Eq. 3).

    Table 8 prints the planet at 982 r/min; Eq. (1)-(2) give (1568 - 350.494) * 38/47 = 984.37 r/min.
    That is a documented disagreement of 0.24 % (docs/results.md); the test holds our value to the
    closed form, not to the printed 982.
    """
    fr = characteristic_frequencies(fan.train, 1568)
    assert abs(fr.carrier_speed_rpm - 350) <= 0.5
    assert fr.carrier_speed_rpm == pytest.approx(1568 * 38 / 170, rel=1e-14)
    assert fr.planet_speed_rel_carrier_rpm == pytest.approx((1568 - 1568 * 38 / 170) * 38 / 47, rel=1e-14)
    assert fr.f_m == pytest.approx(132 * 1568 / 60 * 38 / 170, rel=1e-14)
    assert abs(fr.f_m - 771) <= 0.5
    assert fr.f_pp == pytest.approx(5 * fr.f_c)


def test_eq14_published_law_against_table4():
    """Eq. (14) vs Table 4 (post 1 minus its uncracked 0.17 deg), the curve of Fig. 8.

    The published cubic is not the least-squares cubic of Table 4 (model-notes section 2): we check
    that its RMS misfit is within 1.5x that of the best cubic, that the best cubic's coefficients
    are (5.0e-7, -4.1e-5, 2.3e-3) to the two digits stated, and the closed-form value at 89.2 mm.
    """
    lengths, shifts = table4()
    extra = shifts[:, 0] - shifts[0, 0]
    published = ShiftLaw()
    refit = fit_shift_law(lengths, shifts, post=1)
    rms_pub = np.sqrt(np.mean((published.amplitude_deg(lengths) - extra) ** 2))
    rms_fit = np.sqrt(np.mean((refit.amplitude_deg(lengths) - extra) ** 2))
    assert rms_fit <= rms_pub <= 1.5 * rms_fit
    for got, want, half_unit in zip(refit.coefficients_deg, (5.0e-7, -4.1e-5, 2.3e-3), (0.05e-7, 0.05e-5, 0.05e-3)):
        assert abs(got - want) <= half_unit
    assert published.amplitude_deg(89.2) == pytest.approx(0.2415, abs=5e-5)
    assert published.amplitude(89.2) == pytest.approx(math.radians(0.2415), abs=1e-6)
    assert PUBLISHED_COEFFICIENTS_DEG == (5.313e-7, -4.906e-5, 2.856e-3)


@pytest.mark.parametrize("length,cls", [(0, "crack-free"), (0.1, "mild"), (40, "mild"), (40.01, "moderate"),
                                        (85, "moderate"), (85.5, "severe"), (145, "severe")])
def test_table2_severity_classes(length, cls):
    """Table 2: crack-free l = 0; mild 0 < l <= 40; moderate 40 < l <= 85; severe 85 < l <= 145 mm."""
    assert severity(length) == cls


def test_planet_mode_closed_form(fan):
    """Planet modes: omega^2 = (k_sp + k_rp) / m_p with I_p = m_p r_bp^2 (Eq. 6), multiplicity N - 1
    (Lin & Parker 1999, for equally spaced identical planets)."""
    res = modes(fan)
    planet = [m for m in res.modes if m.kind == "planet"]
    f = math.sqrt((fan.mesh.k_sp + fan.mesh.k_rp) / fan.train.mass_planet) / (2 * math.pi)
    assert len(planet) == fan.train.n_planets - 1
    for m in planet:
        assert m.frequency == pytest.approx(f, rel=1e-9)
    assert [m.kind for m in res.modes].count("rigid-body") == 1


def test_table6_base_radii_from_teeth(fan):
    """Table 6 prints base radii 49 / 61.2 mm for sun / planet; m z cos(alpha)/2 gives 49.10 / 60.73 mm.

    The ring's printed 180 mm is 5.5 % off its base radius 170.55 mm (and 0.8 % off its pitch radius
    181.5 mm): docs/model.md section 4.
    """
    assert abs(fan.train.r_bs * 1e3 - 49) <= 0.5 * 0.25          # within 0.25 %
    assert abs(fan.train.r_bp * 1e3 - 61.2) / 61.2 < 0.01
    assert fan.train.r_br * 1e3 == pytest.approx(2.75 * 132 * math.cos(math.radians(20)) / 2)
    assert abs(180 - fan.train.r_br * 1e3) / (fan.train.r_br * 1e3) > 0.05


def test_table5_train_assembles():
    """Table 5 / section 4.1: 34/18/70 teeth, N = 4; (34 + 70)/4 = 26, equal spacing possible."""
    cfg = epicycle.load_preset("alshyyab2007")
    assert (cfg.train.teeth_sun + cfg.train.teeth_ring) / cfg.train.n_planets == 26
    assert cfg.train.tip_clearance > 0
