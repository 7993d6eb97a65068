"""Planetary sideband rules (McFadden & Smith 1985; Inalpolat & Kahraman 2009) in simulated
signals: a healthy train of identical, equally spaced planets in its steady state, the ring-side
channel over one carrier revolution sampled at a whole number of samples per revolution (so DFT
bins are carrier orders).

* The phasing the tooth counts imply (Parker & Lin 2004): lines only at multiples of N f_c, for
  in-phase (z_s = 0 mod N), sequential (z_s = +/-1) and counter-phased (other residues) trains,
  two trains each; the mesh order z_r itself is heard only in the in-phase class.
* Planets forced in phase (the paper's model): lines only at m z_r + j N.
* The same rules through a modal housing path (the rules come from symmetry, not from the window).
"""

from __future__ import annotations

import numpy as np
import pytest

import epicycle
from epicycle.model.mesh import phasing_class
from epicycle.signals.paths import HousingMode, ModalHousingPath
from epicycle.signals.sensor import Sensor, sensor_arrays
from epicycle.signals.sidebands import allowed_orders

TRAINS = {   # z_s, z_p, z_r, N: (z_s + z_r)/N whole
    "fan2016": (38, 47, 132, 5), "alshyyab2007": (34, 18, 70, 4),
    "in-phase-5": (30, 20, 70, 5), "in-phase-4": (32, 20, 72, 4),
    "sequential-5": (31, 19, 69, 5), "sequential-4": (33, 21, 75, 4),
}
M = 4000                  # samples per carrier revolution


def _steady_revolution(name, phasing, sensor, keep=False):
    zs, zp, zr, N = TRAINS[name]
    f_c = 1568 / 60 * zs / (zs + zr)
    cfg = epicycle.load_preset("fan2016").replace({
        "gears.teeth_sun": zs, "gears.teeth_planet": zp, "gears.teeth_ring": zr, "gears.n_planets": N,
        "mesh.phasing": phasing, "mesh.error_amplitude_sun_planet_um": 0.0, "mesh.error_amplitude_ring_planet_um": 0.0,
        "operating.input_torque_percent": 100.0, "solver.lead_time_s": 0.5, "solver.duration_s": 1 / f_c,
        "solver.fs_hz": M * f_c})
    sim = epicycle.simulate(cfg)
    assert sim.status.ok
    sig = sensor_arrays(sim, sensor(N))
    x = sig.values("total")[-M:]
    power = np.abs(np.fft.rfft(x)) ** 2
    power[0] = 0.0
    if keep:
        return power, (zs, zp, zr, N), sim, sig
    return power, (zs, zp, zr, N)


def _window(N):
    return Sensor(width=0.6 * 2 * np.pi / N)            # narrower than a planet spacing: sidebands


@pytest.mark.parametrize("name", list(TRAINS))
def test_lines_only_at_multiples_of_n_fc(name):
    power, (zs, zp, zr, N) = _steady_revolution(name, "parker-lin", _window)
    allowed = allowed_orders(zs, zr, N, "parker-lin", power.size - 1)
    np.testing.assert_array_equal(allowed, np.arange(power.size) % N == 0)
    assert power[~allowed].sum() < 1e-10 * power.sum()
    # the mesh order: heard in the in-phase class only; otherwise the loudest line near it is a sideband
    near = np.arange(zr - N, zr + N + 1)
    loudest = near[np.argmax(power[near])]
    if phasing_class(zs, N, 1) == "in-phase":
        assert loudest == zr
    else:
        assert power[zr] < 1e-10 * power.sum() and loudest % N == 0 and loudest != zr
        assert power[loudest] > 1e-4 * power.sum()


def test_classes_cover_both_trains_each():
    classes = {}
    for name, (zs, zp, zr, N) in TRAINS.items():
        classes.setdefault(phasing_class(zs, N, 1), []).append(name)
    assert {k: len(v) for k, v in classes.items()} == {"in-phase": 2, "sequential": 2, "counter-phase": 2}


@pytest.mark.parametrize("name", ["fan2016", "sequential-4"])
def test_planets_forced_in_phase_put_lines_at_mesh_harmonics_plus_multiples_of_n(name):
    """With every planet's force the same F(t), the channel is F(t) times the summed window, whose
    harmonics are multiples of N, so its lines are m z_r + j N; z_r itself is heard, unlike with the
    implied phasing.  (For gcd(z_r, N) = 1 those lines reach every order through far sidebands of
    the harmonics, so the test checks the product itself.)"""
    power, (zs, zp, zr, N), sim, sig = _steady_revolution(name, "in-phase", _window, keep=True)
    assert power[zr] > 1e-4 * power.sum()           # the mean force's window lines dominate the total
    F = sim.arrays.values("F_rp")
    np.testing.assert_allclose(F, np.repeat(F[:, :1], N, axis=1), rtol=1e-9, atol=1e-9 * np.max(np.abs(F)))
    product = F[:, 0] * sig.values("weight").sum(axis=1)
    np.testing.assert_allclose(sig.values("ring"), product, rtol=1e-9, atol=1e-9 * np.max(np.abs(product)))
    if phasing_class(zs, N, 1) != "in-phase":
        implied, _ = _steady_revolution(name, "parker-lin", _window)
        assert implied[zr] < 1e-10 * implied.sum()
    assert not np.array_equal(allowed_orders(zs, zr, N, "in-phase", 400), allowed_orders(zs, zr, N, "parker-lin", 400))


def test_rules_hold_through_a_modal_housing():
    def housing(N):
        modes = (HousingMode(frequency=2400.0, damping=0.03, modal_mass=4.0, nodal_diameters=2),
                 HousingMode(frequency=3900.0, damping=0.02, modal_mass=2.0, nodal_diameters=3))
        return Sensor(kind="accelerometer", terms=("path",), path=ModalHousingPath(modes, mode="periodic"))
    power, (zs, zp, zr, N) = _steady_revolution("fan2016", "parker-lin", housing)
    assert power[np.arange(power.size) % N != 0].sum() < 1e-10 * power.sum()
    assert power.sum() > 0
