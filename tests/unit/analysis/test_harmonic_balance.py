"""Harmonic balance of the gear pair with backlash (epicycle.analysis.harmonic_balance): the
describing function against quadrature, its limits, the linear branch against the closed form,
and the folds against the time march (docs/model.md section 16)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from epicycle.analysis.gear_pair import pair_frequency_response
from epicycle.analysis.harmonic_balance import describing_function, harmonic_balance
from epicycle.errors import ConfigError
from epicycle.model.gear_pair import GearPair

K, B = 3e8, 10e-6


def pair(Fm=0.1, Fa=0.02, zeta=0.05, **kw):
    return GearPair(teeth_pinion=25, teeth_gear=30, r1=0.035, r2=0.042, I1=2e-3, I2=4e-3, k_mean=K, speed_rpm=1000,
                    zeta=zeta, b=B, e_amp=Fa * B, T1=0.035 * K * B * Fm, **kw)


@settings(max_examples=100, deadline=None)
@given(st.floats(-4, 4), st.floats(0.01, 5))
def test_describing_function_equals_quadrature(x_mean, amplitude):
    theta = (np.arange(20000) + 0.5) * (2 * np.pi / 20000)
    x = x_mean + amplitude * np.cos(theta)
    f = np.where(x > 1, x - 1, np.where(x < -1, x + 1, 0.0))
    n0, n1 = describing_function(x_mean, amplitude)
    assert n0 == pytest.approx(np.mean(f), abs=1e-6 * (1 + amplitude))
    assert n1 == pytest.approx(2 * np.mean(f * np.cos(theta)) / amplitude, abs=1e-6 * (1 + 1 / amplitude))


def test_describing_function_limits():
    assert describing_function(3.0, 0.5) == pytest.approx((2.0, 1.0))      # always on the drive flank
    assert describing_function(-3.0, 0.5) == pytest.approx((-2.0, 1.0))    # always on the back flank
    assert describing_function(0.2, 0.5) == pytest.approx((0.0, 0.0))      # inside the gap


def test_small_amplitude_branch_is_the_linear_closed_form():
    """Where the motion never leaves the drive flank (A < F_m), N_1 = 1 and the curve is the linear
    base-excited oscillator's F_a Omega^2 / sqrt((1 - Omega^2)^2 + (2 zeta Omega)^2)."""
    p = pair(Fm=0.5, Fa=0.01)
    hb = harmonic_balance(p)
    r = hb.ratio[hb.amplitude < 0.5]
    exact = 0.01 * r ** 2 / np.sqrt((1 - r ** 2) ** 2 + (2 * 0.05 * r) ** 2)
    assert r.size > 1000 and r.min() < 0.3 and r.max() > 3.0
    assert np.allclose(hb.amplitude[hb.amplitude < 0.5], exact, rtol=1e-10, atol=0)
    assert hb.amplitudes_at(1.5) == pytest.approx([0.01 * 2.25 / math.sqrt(1.25 ** 2 + 0.15 ** 2)], rel=1e-5)


def test_folds_against_the_time_march():
    """The upward sweep's jump lies at the balance's fold within the grid step and 0.5 %; the
    downward one above it by the balance's one-harmonic error, 1.4 % for this pair (docs/model.md
    section 16's table: 0.0-0.2 % up, 1.4-3.3 % down over its three pairs)."""
    p = pair()
    hb = harmonic_balance(p)
    (up_fold, _), = hb.jump_up_sweep
    (down_fold, _), = hb.jump_down_sweep
    r = np.round(np.concatenate([np.arange(0.84, 0.95, 0.001)]), 6)
    fr = pair_frequency_response(p, r, periods=300, keep=40)
    up, down = fr.jump("up"), fr.jump("down")
    assert abs(0.5 * (up[0] + up[1]) - up_fold) < 0.001 + 0.005 * up_fold
    assert 0.005 < (0.5 * (down[0] + down[1]) - down_fold) / down_fold < 0.02


@pytest.mark.parametrize("change, field", [({"b": 0.0}, "pair.half_backlash_um"),
                                           ({"k_ratio": 0.2, "n_harmonics": 3}, "pair.stiffness_variation_ratio"),
                                           ({"T1": 0.0}, "pair.input_torque_Nm")])
def test_balance_refuses_what_it_does_not_cover(change, field):
    with pytest.raises(ConfigError, match=f"^{field}"):
        harmonic_balance(pair().replace(**change))
