"""Transmission paths (epicycle.signals.paths) against closed forms.

* a stationary source through the frequency-response path of a single-degree-of-freedom system:
  the steady-state response |H| cos(w t + arg H) (periodic mode exactly, causal mode once the
  start-up transient has decayed);
* a rotating source through a separable path H(f, delta) = G(f) w(delta) with a triangular
  planet-pass window: the output's lines at f_m + k f_c are G(f_m + k f_c) c_k / 2, c_k the
  window's Fourier coefficients (W / 4 pi) sinc^2(k W / 4);
* a modal housing of one mode against the same system integrated directly (solve_ivp), 1e-6;
* the modal path against the frequency-response path of its own modal sum, and the mass scale
  against the frequency-flat path w(delta) / m;
* malformed path files refused with one line naming the file and the fault.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from epicycle.errors import ConfigError
from epicycle.signals.paths import (FrequencyResponsePath, HousingMode, MassScalePath, ModalHousingPath,
                                    modal_frf, path_from_table, read_frf, sdof_accelerance, write_frf)
from epicycle.signals.sensor import hann_weight

F_N, ZETA, MASS = 800.0, 0.05, 2.0          # the single-degree-of-freedom system


def _frf_table(f_max, n_f=4001, angles_deg=(0.0,), shape=lambda a: np.ones_like(a)):
    f = np.linspace(0.0, f_max, n_f)
    a = np.radians(np.asarray(angles_deg, dtype=float))
    return f, a, np.outer(sdof_accelerance(f, F_N, ZETA, MASS), shape(a))


def test_stationary_source_periodic_mode_is_the_closed_form_steady_state():
    fs, n = 8000.0, 8000
    t = np.arange(n) / fs
    f0 = 640.0                                  # a whole number of periods in the record
    f, a, h = _frf_table(fs / 2, angles_deg=np.arange(0, 360, 30.0))
    path = FrequencyResponsePath(f, a, h, mode="periodic")
    delta = np.full((n, 1), math.radians(90.0))  # sits on a grid angle
    F = np.cos(2 * np.pi * f0 * t)[:, None]
    y = path.acceleration(t, delta, F)
    H = sdof_accelerance(f0, F_N, ZETA, MASS)
    expected = abs(H) * np.cos(2 * np.pi * f0 * t + np.angle(H))
    assert np.max(np.abs(y - expected)) < 1e-9 * np.max(np.abs(expected))


def test_stationary_source_at_rest_mode_settles_on_the_closed_form():
    fs, n = 8000.0, 6000
    t = np.arange(n) / fs
    f0 = 613.0                                  # not on the FFT grid
    f, a, h = _frf_table(fs / 2, n_f=20001)
    path = FrequencyResponsePath(f, a, h, mode="at-rest")
    y = path.acceleration(t, np.zeros((n, 1)), np.sin(2 * np.pi * f0 * t)[:, None])
    H = sdof_accelerance(f0, F_N, ZETA, MASS)
    expected = abs(H) * np.sin(2 * np.pi * f0 * t + np.angle(H))
    settled = t > 12 / (ZETA * 2 * np.pi * F_N)          # the transient e^(-zeta w_n t) below 1e-5
    body = settled & (t < t[-1] - 0.1)                    # the band-limited filter rings before the end
    err = np.abs(y - expected) / np.max(np.abs(expected))
    assert np.max(err[body]) < 1e-5, np.max(err[body])
    assert np.max(err[settled]) < 1e-2                    # the end effect (docs/model.md section 15)
    # the path is at rest before the record: the first samples are not the steady state
    assert np.max(np.abs(y[:20] - expected[:20])) > 0.1 * np.max(np.abs(expected))


def _triangle(delta, width):
    return np.maximum(0.0, 1.0 - np.abs(delta) / (width / 2))


def test_rotating_source_gives_the_analytic_planet_pass_modulation():
    f_c, z, M, K = 5.0, 40, 4000, 2              # carrier rate, mesh order, samples/rev, revolutions
    fs = f_c * M
    n = M * K
    t = np.arange(n) / fs
    width = 2 * np.pi / 5
    grid = np.radians(np.arange(0, 360, 2.0))    # the triangle's corners (0, +/-36 deg) are grid angles
    wrapped = (grid + np.pi) % (2 * np.pi) - np.pi
    f = np.linspace(0.0, fs / 2, 8001)
    G = sdof_accelerance(f, F_N, ZETA, MASS)
    path = FrequencyResponsePath(f, grid, np.outer(G, _triangle(wrapped, width)), mode="periodic")
    delta = (2 * np.pi * f_c * t)[:, None]
    y = path.acceleration(t, delta, np.cos(2 * np.pi * z * f_c * t)[:, None])
    Y = np.fft.rfft(y) / n
    def c(k):                                    # np.sinc(x) = sin(pi x)/(pi x)
        return width / (4 * np.pi) * (np.sinc(k * width / (4 * np.pi)) ** 2)
    for k in range(-8, 9):
        nu = (z + k) * f_c
        g = np.interp(nu, f, G.real) + 1j * np.interp(nu, f, G.imag)
        # cos = (e^{+i z W t} + e^{-i z W t}) / 2: the line z + k takes c_k from the first and
        # c_{k + 2z} from the second
        expected = g * (c(k) + c(k + 2 * z)) / 2
        got = Y[(z + k) * K]
        # aliasing of the sampled triangle: its coefficients fall as (4/(k W))^2 (W/4pi), so the
        # images k + m M add at most 2 (W/4pi)(4/W)^2 sum 1/(m M)^2 relative to c_0
        alias = 2 * (width / (4 * np.pi)) * (4 / width) ** 2 * (np.pi ** 2 / 6) / M ** 2
        assert abs(got - expected) < 1e-9 * abs(g) + alias * abs(g), (k, got, expected)
    # flat in frequency, the path is the window itself: y = w(delta) F exactly
    flat = FrequencyResponsePath(f, grid, np.outer(np.ones_like(f), _triangle(wrapped, width)), mode="periodic")
    y = flat.acceleration(t, delta, np.cos(2 * np.pi * z * f_c * t)[:, None])
    exact = _triangle((delta[:, 0] + np.pi) % (2 * np.pi) - np.pi, width) * np.cos(2 * np.pi * z * f_c * t)
    assert np.max(np.abs(y - exact)) < 1e-12


def _direct_sdof(t, force):
    from scipy.integrate import solve_ivp
    w = 2 * np.pi * F_N

    def rhs(tt, y):
        return [y[1], force(tt) / MASS - 2 * ZETA * w * y[1] - w * w * y[0]]
    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-12, atol=1e-16)
    return force(t) / MASS - 2 * ZETA * w * sol.y[1] - w * w * sol.y[0]


def _force(tt):
    return 100 * np.sin(2 * np.pi * 310 * tt) + 40 * np.cos(2 * np.pi * 610 * tt) + 30 * tt / 0.1


def test_one_mode_equals_the_system_integrated_directly():
    """The modal path of one mode (at rest at the first sample) against m x'' + c x' + k x = F(t)
    integrated by solve_ivp with the force as a function of time (the path sees only its
    samples, 131 per period of the fastest line; the error falls as dt^4, 1.6e-6 at 66): 1e-6 of
    the response."""
    fs, n = 80000.0, 8000
    t = np.arange(n) / fs
    mode = HousingMode(frequency=F_N, damping=ZETA, modal_mass=MASS, sensor_shape=1.0)
    a_path = ModalHousingPath((mode,)).acceleration(t, np.zeros((n, 1)), _force(t)[:, None])
    a_direct = _direct_sdof(t, _force)
    assert np.max(np.abs(a_path - a_direct)) < 1e-6 * np.max(np.abs(a_direct))


def test_modal_path_converges_at_fourth_order_in_the_sample_interval():
    errors = []
    for fs in (5000.0, 10000.0, 20000.0):
        t = np.arange(int(0.05 * fs)) / fs
        mode = HousingMode(frequency=F_N, damping=ZETA, modal_mass=MASS)
        a = ModalHousingPath((mode,)).acceleration(t, np.zeros((t.size, 1)), _force(t)[:, None])
        errors.append(np.max(np.abs(a - _direct_sdof(t, _force))))
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(order - 4) < 0.5), order


def test_modal_path_equals_the_frf_of_its_modal_sum():
    """The same housing three ways, with three rotating planets: the modal path in periodic mode
    (exact accelerances at the record's harmonics), the frequency-response path of its modal
    sum tabulated on a grid, and the modal path integrated from rest (third revolution)."""
    f_c, M, K = 8.0, 2500, 3
    fs = f_c * M
    n = M * K
    t = np.arange(n) / fs
    modes = (HousingMode(frequency=1500.0, damping=0.04, modal_mass=3.0, nodal_diameters=2),
             HousingMode(frequency=2600.0, damping=0.03, modal_mass=1.5, nodal_diameters=3, sensor_shape=0.8))
    N = 3
    delta = 2 * np.pi * f_c * t[:, None] - 2 * np.pi * np.arange(N)[None, :] / N
    F = 1000 + 300 * np.cos(2 * np.pi * 30 * f_c * t[:, None] + np.arange(N)[None, :])
    periodic = ModalHousingPath(modes, mode="periodic").acceleration(t, delta, F)
    grid = np.radians(np.arange(0, 360, 0.25))
    f = np.linspace(0.0, fs / 2, 20001)
    frf = FrequencyResponsePath(f, grid, modal_frf(modes, f, grid), mode="periodic").acceleration(t, delta, F)
    scale = np.max(np.abs(periodic))
    # the table is linear in angle on a 0.25 deg grid: the shapes err by at most (n d)^2/8 and the
    # error, a comb at the grid-crossing rate, passes at most max |G_r| = 1/(2 zeta_r m_r); plus the
    # table's linear interpolation in frequency (0.5 Hz steps)
    d = np.radians(0.25)
    bound = sum((m.nodal_diameters * d) ** 2 / 8 * abs(m.sensor_shape) / (2 * m.damping * m.modal_mass) for m in modes) \
        * np.max(np.sum(np.abs(F), axis=1))
    err = np.max(np.abs(frf - periodic))
    assert err < bound + 1e-4 * scale, (err, bound)
    at_rest = ModalHousingPath(modes).acceleration(t, delta, F)
    last = slice(2 * M, 3 * M)
    # the cubic hold of the lines near 240 Hz: (w dt)^4 / 24 times (f_n / f)^2, the accelerance's
    # cancellation below resonance (~1e-4)
    assert np.max(np.abs(at_rest[last] - periodic[last])) < 1e-3 * scale


def test_mass_scale_is_the_flat_frf_of_the_window():
    n, fs, f_c, N = 4000, 4000.0, 4.0, 5
    t = np.arange(n) / fs
    delta = (2 * np.pi * f_c * t[:, None] - 2 * np.pi * np.arange(N)[None, :] / N + np.pi) % (2 * np.pi) - np.pi
    F = 500 + 100 * np.sin(2 * np.pi * 70 * t[:, None] + np.arange(N)[None, :])
    width, m = 2 * np.pi / N, 6.0
    w = hann_weight(delta, width)
    mass = MassScalePath(m).acceleration(t, delta, F, w)
    grid = np.radians(np.arange(0, 360, 0.1))
    f = np.array([0.0, fs])
    wrapped = (grid + np.pi) % (2 * np.pi) - np.pi
    frf = FrequencyResponsePath(f, grid, np.outer(np.ones(2), hann_weight(wrapped, width) / m), mode="periodic")
    y = frf.acceleration(t, delta, F)
    # linear interpolation of cos^2 on a 0.1 deg grid: (pi d / W)^2 / 4 relative
    tol = (np.pi * np.radians(0.1) / width) ** 2 / 2
    assert np.max(np.abs(mass - y)) <= tol * np.max(np.abs(mass))


# --------------------------------------------------------------------------------------- files
def _good_table():
    f = np.array([0.0, 100.0, 200.0])
    a = np.array([0.0, 120.0, 240.0])
    h = np.arange(9).reshape(3, 3) * (1 + 0.5j)
    return f, a, h


@pytest.mark.parametrize("suffix", [".csv", ".nc"])
def test_frf_files_round_trip(tmp_path, suffix):
    f, a, h = _good_table()
    p = write_frf(tmp_path / f"h{suffix}", f, a, h)
    path = read_frf(p)
    np.testing.assert_array_equal(path.frequency, f)
    np.testing.assert_allclose(np.degrees(path.angle), a, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(path.response, h)


def _csv(tmp_path, rows, header="frequency_hz,angle_deg,real,imag"):
    p = tmp_path / "bad.csv"
    p.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return p


@pytest.mark.parametrize("rows, words", [
    ([[0, 0, 1, 0], [0, 180, 1, 0], [10, 0, 1, 0]], "not a full grid"),            # wrong shape
    ([[0, 0, 1, 0], [0, 180, "nan", 0], [10, 0, 1, 0], [10, 180, 1, 0]], "non-finite"),
    ([[10, 0, 1, 0], [10, 180, 1, 0], [0, 0, 1, 0], [0, 180, 1, 0]], "frequencies not increasing"),
    ([[0, 0, 1, 0], [0, 90, 1, 0], [10, 0, 1, 0], [10, 90, 1, 0]], "does not cover 360"),
    ([[0, 10, 1, 0], [0, 180, 1, 0], [10, 10, 1, 0], [10, 180, 1, 0]], "strictly increasing from 0"),
    ([[0, 0, 1, 0], [0, 180, 1, 0], [10, 0, 1, 0], [10, 200, 1, 0]], "angles differ"),
    ([[0, 0, 1]], "columns"),
])
def test_bad_frf_files_are_refused_naming_the_fault(tmp_path, rows, words):
    with pytest.raises(ConfigError) as exc:
        read_frf(_csv(tmp_path, rows))
    msg = str(exc.value)
    assert "sensor.path_file" in msg and words in msg and "\n" not in msg


def test_bad_netcdf_frf_is_refused(tmp_path):
    import xarray as xr
    p = tmp_path / "bad.nc"
    xr.Dataset({"real": (("angle_deg", "frequency_hz"), np.ones((2, 3)))},
               coords={"frequency_hz": [0.0, 1.0, 2.0], "angle_deg": [0.0, 180.0]}).to_netcdf(p)
    with pytest.raises(ConfigError, match="no variable 'imag'"):
        read_frf(p)
    xr.Dataset({"real": (("angle_deg", "frequency_hz"), np.ones((2, 3))),
                "imag": (("angle_deg", "frequency_hz"), np.ones((2, 3)))},
               coords={"frequency_hz": [0.0, 1.0, 2.0], "angle_deg": [0.0, 180.0]}).to_netcdf(p)
    with pytest.raises(ConfigError, match="dims"):
        read_frf(p)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=400) | st.text(alphabet="0123456789.,-e\nnaif#", max_size=400))
def test_frf_reader_never_fails_but_with_a_config_error(tmp_path, blob):
    p = tmp_path / "fuzz.csv"
    if isinstance(blob, bytes):
        p.write_bytes(blob)
    else:
        p.write_text("frequency_hz,angle_deg,real,imag\n" + blob)
    try:
        path = read_frf(p)
    except ConfigError as exc:
        assert "\n" not in str(exc)
    else:
        assert np.all(np.isfinite(path.response)) and np.all(np.diff(path.frequency) > 0)


def test_path_tables_from_a_configuration(tmp_path):
    f, a, h = _good_table()
    write_frf(tmp_path / "h.csv", f, a, h)
    assert path_from_table({"path": "frf", "path_file": "h.csv"}, tmp_path).kind == "frf"
    m = path_from_table({"path": "modal", "modes": [{"frequency_hz": 900, "damping_ratio": 0.02, "nodal_diameters": 3}]})
    assert m.modes[0].sensor_shape == 1.0 and m.modes[0].shape(np.pi / 3) == pytest.approx(-1.0)
    for table, words in [({"path": "hose"}, "sensor.path = 'hose'"),
                         ({"path": "frf"}, "sensor.path_file: needed"),
                         ({"path": "frf", "path_file": "h.csv", "path_mode": "loop"}, "sensor.path_mode"),
                         ({"path": "modal", "path_file": "h.csv"}, "sensor.path_file: only with sensor.path = 'frf'"),
                         ({"path": "modal"}, "sensor.modes"),
                         ({"path": "modal", "modes": [{"frequency_hz": 900}]}, "sensor.modes[0].damping_ratio: missing"),
                         ({"path": "modal", "modes": [{"frequency_hz": -1, "damping_ratio": 0.1}]},
                          "sensor.modes[0].frequency_hz"),
                         ({"path": "modal", "modes": [{"frequency_hz": 9, "damping_ratio": 0.1,
                                                       "shape": [[0, 1], [90, 1]]}]}, "does not cover 360"),
                         ({"path": "modal", "modes": [{"frequency_hz": 9, "damping_ratio": 0.1, "colour": 1}]},
                          "sensor.modes[0].colour")]:
        with pytest.raises(ConfigError) as exc:
            path_from_table(table, tmp_path)
        assert words in str(exc.value), (table, str(exc.value))
