"""The single gear pair (epicycle.model.gear_pair, epicycle.analysis.gear_pair): the kernel's
pinion-referred form against an independent integration of Kahraman & Singh's deflection form,
the linear pair's closed-form response, and bad input."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from epicycle.analysis.gear_pair import pair_frequency_response, simulate_pair, static_state
from epicycle.errors import ConfigError
from epicycle.model.gear_pair import PAIR_FIELDS, GearPair

K, B = 3e8, 10e-6


def pair(Fm=0.1, Fa=0.02, zeta=0.05, b=B, ratio=0.9, **kw):
    """A 25/30-tooth pair with dimensionless load Fm = F_m / (k B) and error Fa = E / B."""
    base = GearPair(teeth_pinion=25, teeth_gear=30, r1=0.035, r2=0.042, I1=2e-3, I2=4e-3, k_mean=K, speed_rpm=1000,
                    zeta=zeta, b=b, e_amp=Fa * B, T1=0.035 * K * B * Fm, **kw)
    return base.replace(speed_rpm=base.speed_for_frequency_ratio(ratio))


def test_kernel_form_equals_the_deflection_form_integrated_by_scipy():
    """The kernel integrates I_e q'' = T_1 - r_1 [k f(r_1 q - e) + c (r_1 q' - e')]; scipy's
    solve_ivp integrates m_e x'' + c x' + k f(x) = F_m + m_e omega^2 E sin(omega t) in the deflection
    x (Kahraman & Singh's form) with the dead zone written out here: the two agree along a run that
    loses contact, to the solvers' accuracy."""
    from scipy.integrate import solve_ivp
    p = pair(Fa=0.05, ratio=0.95, e_phase=0.3)
    sim = simulate_pair(p, periods=30, keep=30, points_per_period=32)
    assert sim.status.ok and 0.05 < sim.contact_loss_fraction < 0.95       # the run does cross the flanks
    m, c, w, E, ph = p.equivalent_mass, p.damping, p.omega_m, p.e_amp, p.e_phase

    def dead_zone(x):
        return x - B if x > B else (x + B if x < -B else 0.0)

    def f(t, y):
        return [y[1], (p.mesh_force + m * w * w * E * math.sin(w * t + ph) - c * y[1] - K * dead_zone(y[0])) / m]

    y0 = static_state(p)
    x0 = [p.r1 * y0[0] - E * math.sin(ph), p.r1 * y0[1] - E * w * math.cos(ph)]
    ref = solve_ivp(f, (0.0, sim.time[-1]), x0, method="DOP853", t_eval=sim.time, rtol=1e-11, atol=1e-16,
                    max_step=2 * math.pi / w / 200)
    err = np.max(np.abs(ref.y[0] - sim.deflection)) / B
    assert err < 1e-5, err


@pytest.mark.parametrize("ratio", [0.3, 0.8, 1.0, 1.3, 2.5])
def test_linear_pair_first_harmonic_equals_the_closed_form(ratio):
    """Without backlash and with constant stiffness the pair is linear: the first harmonic of x is
    m_e omega^2 E / |k - m_e omega^2 + i c omega|, i.e. F_a Omega^2 / sqrt((1 - Omega^2)^2 + (2 zeta Omega)^2)
    in units of E (closed form of the base-excited oscillator)."""
    p = pair(b=0.0, Fa=0.02, ratio=ratio)
    fr = pair_frequency_response(p, [ratio, ratio * 1.0001], directions=("up",), periods=400, keep=40)
    amp = fr.amplitude["up"][0] * fr.options["amplitude_scale_m"]
    z = p.zeta
    exact = p.e_amp * ratio ** 2 / math.sqrt((1 - ratio ** 2) ** 2 + (2 * z * ratio) ** 2)
    assert amp == pytest.approx(exact, rel=1e-6)


def test_static_state_is_an_equilibrium_of_the_unforced_pair():
    p = pair(Fa=0.0)
    sim = simulate_pair(p, periods=5, keep=5)
    assert sim.status.ok
    assert np.allclose(sim.deflection, B + p.static_deflection, rtol=0, atol=1e-9 * B)
    assert sim.dynamic_factor == pytest.approx(1.0, abs=1e-6)
    assert sim.contact_loss_fraction == 0.0


def test_pair_sweep_is_continuous_in_state_and_reports_jumps():
    """Above the contact-loss threshold the response jumps where the branch ends (hysteresis): the
    upward and the downward sweep differ between the jumps and agree outside them."""
    p = pair()
    r = np.round(np.arange(0.84, 0.97, 0.005), 6)
    fr = pair_frequency_response(p, r, periods=200, keep=30)
    up, down = fr.jump("up"), fr.jump("down")
    assert up is not None and down is not None
    assert down[1] < up[0]                                 # the down sweep leaves its branch at a lower ratio
    a_up, a_dn = fr.amplitude["up"], fr.amplitude["down"]
    between = (r > down[1] + 1e-9) & (r < up[0] - 1e-9)
    assert between.sum() >= 3 and np.all(a_dn[between] > 1.5 * a_up[between])
    outside = (r < down[0] - 1e-9) | (r > up[1] + 1e-9)
    assert np.allclose(a_up[outside], a_dn[outside], rtol=1e-4)
    assert fr.jump("up", threshold=10.0) is None


@pytest.mark.parametrize("table, field", [
    ({"teeth_pinion": 25}, "pair.teeth_gear"),
    ({**GearPair(25, 30, 0.03, 0.04, 1e-3, 2e-3, 3e8, 1000).to_table(), "module_mm": 3}, "pair.module_mm"),
    ({**GearPair(25, 30, 0.03, 0.04, 1e-3, 2e-3, 3e8, 1000).to_table(), "damping_ratio": 2.0}, "pair.damping_ratio"),
    ({**GearPair(25, 30, 0.03, 0.04, 1e-3, 2e-3, 3e8, 1000).to_table(), "teeth_gear": 2.5}, "pair.teeth_gear"),
    ({**GearPair(25, 30, 0.03, 0.04, 1e-3, 2e-3, 3e8, 1000).to_table(), "half_backlash_um": "10"},
     "pair.half_backlash_um"),
    ({**GearPair(25, 30, 0.03, 0.04, 1e-3, 2e-3, 3e8, 1000).to_table(), "stiffness_variation_ratio": 0.2,
      "n_harmonics": 0}, "pair.n_harmonics"),
])
def test_bad_pair_tables_name_the_field(table, field):
    with pytest.raises(ConfigError) as e:
        GearPair.from_table(table)
    msg = str(e.value)
    assert msg.startswith(field) and "\n" not in msg


def test_table_round_trip():
    p = pair(e_phase=0.7)
    q = GearPair.from_table(p.to_table())
    for f in ("r1", "r2", "I1", "I2", "k_mean", "b", "e_amp", "e_phase", "T1", "speed_rpm", "zeta"):
        assert getattr(q, f) == pytest.approx(getattr(p, f), rel=1e-15)


_values = st.one_of(st.integers(-10 ** 6, 10 ** 6), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=4),
                    st.booleans(), st.lists(st.integers(), max_size=2))


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.sampled_from(list(PAIR_FIELDS) + ["other"]), _values, max_size=len(PAIR_FIELDS) + 1))
def test_any_pair_table_builds_or_is_refused_in_one_line(table):
    try:
        p = GearPair.from_table(table)
    except ConfigError as e:
        assert str(e).startswith("pair") and "\n" not in str(e)
        return
    assert math.isfinite(p.natural_frequency) and p.natural_frequency > 0


def test_bad_initial_state_is_refused():
    with pytest.raises(ConfigError, match="^y0"):
        simulate_pair(pair(), y0=[np.nan, 0.0])


def _teeth():
    from epicycle.model.teeth import ToothGeometry
    return (ToothGeometry(25, 3e-3, math.radians(20), 20e-3, bore_radius=10e-3, name="pinion"),
            ToothGeometry(30, 3e-3, math.radians(20), 20e-3, bore_radius=12e-3, name="gear"))


def test_a_pair_from_its_teeth_runs_the_potential_energy_curve():
    """GearPair.from_teeth: base radii m z cos(alpha) / 2, k_m the potential-energy curve's mean, and
    the kernel's k(t) that curve at every mesh position (linear between its points)."""
    from epicycle.model.teeth import mesh_stiffness_curve
    g1, g2 = _teeth()
    p = GearPair.from_teeth(g1, g2, 2e-3, 4e-3, 1000, zeta=0.05, b=B, T1=50.0)
    curve = mesh_stiffness_curve(g1, g2, 256)
    assert p.r1 == pytest.approx(3e-3 * 25 * math.cos(math.radians(20)) / 2, rel=1e-15)
    assert p.k_mean == pytest.approx(curve.mean, rel=1e-15)
    t = np.linspace(0, 3 / p.mesh_frequency, 97)
    Y = np.zeros((t.size, 2))
    Y[:, 0] = (B + 5e-6) / p.r1
    x, f_el, _, _ = p.system().element_response(t, Y)
    u = (t * p.mesh_frequency) % 1.0
    ref = np.interp(u, np.arange(257) / 256, np.append(curve.stiffness, curve.stiffness[0]))
    assert np.max(np.abs(f_el[:, 0] / (x[:, 0] - B) - ref)) < 1e-12 * curve.mean


def test_the_tabulated_pair_equals_the_deflection_form_integrated_by_scipy():
    """The same independent integration as above with k(t) = k_m (1 + shape(u)) interpolated here."""
    from scipy.integrate import solve_ivp
    g1, g2 = _teeth()
    p0 = GearPair.from_teeth(g1, g2, 2e-3, 4e-3, 1000, zeta=0.05, b=B, e_amp=0.5e-6, T1=30.0)
    p = p0.replace(speed_rpm=p0.speed_for_frequency_ratio(0.45))
    sim = simulate_pair(p, periods=20, keep=20, points_per_period=32)
    assert sim.status.ok
    shape = np.append(p.stiffness_shape, p.stiffness_shape[0])
    m, c, w, E, Fm = p.equivalent_mass, p.damping, p.omega_m, p.e_amp, p.mesh_force

    def f(t, y):
        k = p.k_mean * (1 + np.interp((w * t / (2 * math.pi)) % 1.0, np.arange(shape.size) / (shape.size - 1), shape))
        x = y[0]
        fx = x - B if x > B else (x + B if x < -B else 0.0)
        return [y[1], (Fm + m * w * w * E * math.sin(w * t) - c * y[1] - k * fx) / m]

    y0 = static_state(p)
    ref = solve_ivp(f, (0.0, sim.time[-1]), [p.r1 * y0[0], p.r1 * y0[1] - E * w], method="DOP853", t_eval=sim.time,
                    rtol=1e-11, atol=1e-16, max_step=2 * math.pi / w / 512)
    assert np.max(np.abs(ref.y[0] - sim.deflection)) < 1e-5 * B


@pytest.mark.parametrize("shape, field", [((0.1, -0.1), "stiffness_shape"), ((0.1, -1.2, 0.0, 0.3), "stiffness_shape"),
                                          ((0.1, np.nan, 0.0, 0.3), "stiffness_shape")])
def test_bad_stiffness_shapes_are_refused(shape, field):
    with pytest.raises(ConfigError, match=f"^{field}"):
        pair().replace(stiffness_shape=shape)
    with pytest.raises(ConfigError, match="^pair.stiffness_variation_ratio"):
        pair().replace(stiffness_shape=(0.1, -0.1, 0.1, -0.1), k_ratio=0.2, n_harmonics=3)
