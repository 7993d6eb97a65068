"""Long records (issue 17): working memory bounded by the chunk, not the record; the chunked and
streamed computations equal their whole-record definitions.  Analytic/property tier."""

import tracemalloc

import numpy as np
import pytest
import scipy.fft
from hypothesis import given, settings
from hypothesis import strategies as st

import epicycle
from epicycle.diagnosis.diagnose import locate_post
from epicycle.errors import SignalError
from epicycle.signals.files import Signal, tach_pulses
from epicycle.signals.indicators import indicator_table, tsa
from epicycle.signals.indicators.tsa import revolution_average
from epicycle.signals.spectrum import _whole_revolutions, neighbour_amplitudes, order_amplitudes

FS, FC = 20000.0, 5.8416


def _signal(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    x = 1e3 * np.sin(2 * np.pi * FC * t) + 5e4 * np.sin(2 * np.pi * 132 * FC * t) + rng.normal(0, 500, n)
    return Signal(x, FS, 0.0, np.arange(0, n / FS, 1 / FC), "synthetic", "total")


def test_neighbour_amplitudes_equal_one_fft_of_the_record():
    for n, order in ((300_001, 5), (1_000_000, 1)):
        x = _signal(n, seed=n).x
        A, K = neighbour_amplitudes(x, FS, FC, order)
        xr, _, M = _whole_revolutions(x, FS, FC, 0.0)
        X = scipy.fft.rfft(xr - xr.mean())
        bins = np.array([int(round((order * K + j) * M * FC / (K * FS))) for j in range(-K + 1, K) if j != 0])
        ref = 2 * np.abs(X[bins]) / M
        assert A.shape == ref.shape
        np.testing.assert_allclose(A, ref, rtol=0, atol=1e-11 * ref.max())


def test_revolution_average_equals_interpolation_on_the_whole_time_axis():
    sig = _signal(200_000)
    t = np.arange(sig.x.size) / FS
    p = sig.tach_times
    P = 4096
    revs = np.array([np.interp(a + (b - a) * np.arange(P) / P, t, sig.x) for a, b in zip(p[:-1], p[1:])])
    mean, kept = revolution_average(sig.x, FS, 0.0, p[:-1], p[1:], P, keep=True)
    np.testing.assert_array_equal(kept, revs)
    np.testing.assert_allclose(mean, revs.mean(axis=0), rtol=0, atol=1e-12 * np.abs(revs).max())
    A = tsa(sig.x, FS, pulse_times=p)
    assert A.revolutions is None and A.n_revolutions == p.size - 1


def _pulses_by_loop(tach, fs, t0):
    """The hysteresis rule sample by sample (the definition tach_pulses vectorises)."""
    lo, hi = float(tach.min()), float(tach.max())
    thr = (lo + hi) / 2
    low = thr - 0.1 * (hi - lo)
    times, armed = [], tach[0] < thr
    for n in range(1, tach.size):
        if armed and tach[n] >= thr:
            frac = (thr - tach[n - 1]) / (tach[n] - tach[n - 1]) if tach[n] != tach[n - 1] else 0.0
            times.append(t0 + (n - 1 + frac) / fs)
            armed = False
        elif not armed and tach[n] < low:
            armed = True
    return times


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.lists(st.sampled_from([0.0, 0.45, 0.5, 0.55, 1.0]) | st.floats(0, 1), min_size=3, max_size=80))
def test_vectorised_tach_pulses_follow_the_hysteresis_rule(values):
    tach = np.array(values)
    if np.ptp(tach) == 0:
        return
    ref = _pulses_by_loop(tach, 100.0, 0.25)
    import epicycle.signals.files as io
    try:
        got = list(tach_pulses(tach, 100.0, 0.25))
    except SignalError:
        assert not ref
        return
    saved, io._TACH_CHUNK = io._TACH_CHUNK, 7           # the state carried across chunk boundaries
    try:
        assert list(tach_pulses(tach, 100.0, 0.25)) == got
    finally:
        io._TACH_CHUNK = saved
    if tach[0] >= (tach.min() + tach.max()) / 2 and len(got) == len(ref) + 1:
        assert got[0] == 0.25                   # a channel that starts high: its first sample
        got = got[1:]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def _peak(fn):
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak


def test_working_memory_does_not_grow_with_the_record():
    """Peak traced memory of the analysis (the record excluded) at 2^19 and 2^21 samples."""
    tr = epicycle.load_preset("fan2016").train
    peaks = {}
    for n in (1 << 19, 1 << 21):
        sig = _signal(n)
        peaks[n] = [_peak(lambda: order_amplitudes(sig.x, FS, FC, [1, 5])),
                    _peak(lambda: neighbour_amplitudes(sig.x, FS, FC, 5)),
                    _peak(lambda: tsa(sig.x, FS, pulse_times=sig.tach_times)),
                    _peak(lambda: locate_post(sig, 5)),
                    _peak(lambda: indicator_table(sig, tr.teeth_sun, tr.teeth_planet, tr.teeth_ring, 5, records=2))]
    small, large = peaks[1 << 19], peaks[1 << 21]
    record = (1 << 23) * 8                                  # a 2^23-sample record
    for a, b in zip(small, large):
        assert b <= 1.1 * a + 2 ** 20, (small, large)      # 4x the record, the same working memory
        assert b < 32 * 2 ** 20 < record * 4, (large, record)       # and far below a copy of a long record


def test_speed_fluctuation_retimes_a_tone_and_its_tach_exactly():
    """epicycle.signals.sensor.speed_fluctuation (detection studies' speed profile): a tone at shaft order
    132 of a 5.84 Hz shaft, re-timed by a +/- 2 % profile at 1 Hz, equals sin(2 pi 132 f_c tau(t))
    with tau(t) = t + a / w (cos phi - cos(w t + phi)); the tach pulses move to tau^-1(p_k)."""
    from epicycle.signals.sensor import speed_fluctuation
    fs, fc, a, f_p, phi = 20000.0, 5.84, 0.02, 1.0, 0.3
    t = np.arange(40000) / fs
    x = np.sin(2 * np.pi * 132 * fc * t)
    p = np.arange(0, 2, 1 / fc)
    xn, pn = speed_fluctuation(x, fs, 0.0, p, a, f_p, phi)
    w = 2 * np.pi * f_p
    tt = np.arange(xn.size) / fs
    tau = tt + a / w * (np.cos(phi) - np.cos(w * tt + phi))
    assert xn.size <= x.size and np.max(np.abs(xn - np.sin(2 * np.pi * 132 * fc * tau))) < 1e-4   # cubic interpolation
    tau_p = pn + a / w * (np.cos(phi) - np.cos(w * pn + phi))
    np.testing.assert_allclose(tau_p, p[:pn.size], rtol=0, atol=1e-8)
    same, tach = speed_fluctuation(x, fs, 0.0, p, 0.0, f_p)
    np.testing.assert_allclose(same, x, rtol=0, atol=1e-12)
    with pytest.raises(SignalError, match="amplitude"):
        speed_fluctuation(x, fs, 0.0, p, 0.7, f_p)
