"""Second-order low-pass: cut-off, DC gain, state handling, and refusal of bad settings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_controller.lpf import SecondOrderLowPass


def test_minus_3db_at_100hz_and_unity_dc():
    f = SecondOrderLowPass(100.0, 2000.0)
    h = f.frequency_response([1e-3, 100.0, 500.0])
    assert_allclose(abs(h[0]), 1.0, atol=1e-9)
    assert_allclose(20 * np.log10(abs(h[1])), -3.0103, atol=1e-3)
    # second order: ~ -40 dB/decade well above the cut-off (bilinear: steeper near Nyquist)
    assert 20 * np.log10(abs(h[2])) < -24.0


def test_recursion_matches_scipy_lfilter():
    from scipy import signal
    rng = np.random.default_rng(1)
    u = rng.normal(size=500)
    f = SecondOrderLowPass()
    assert_allclose(f.filter(u), signal.lfilter(f.b, f.a, u), atol=1e-12)


def test_step_response_settles_and_reset_to_steady_state():
    f = SecondOrderLowPass()
    y = f.filter(np.ones(400))
    assert_allclose(y[-1], 1.0, atol=1e-6)
    # Butterworth overshoot is 4.3 % for the continuous filter
    assert 1.03 < y.max() < 1.06
    f.reset(0.37)
    assert_allclose(f.filter(np.full(5, 0.37)), 0.37, atol=1e-12)


def test_sine_at_10hz_passes_and_at_900hz_is_cut():
    t = np.arange(4000) / 2000.0
    f = SecondOrderLowPass()
    y = f.filter(np.sin(2 * np.pi * 10 * t))
    assert_allclose(np.abs(y[2000:]).max(), 1.0, atol=0.01)
    f.reset()
    y = f.filter(np.sin(2 * np.pi * 900 * t))
    assert np.abs(y[2000:]).max() < 0.01


@pytest.mark.parametrize('fc, fs, match', [
    (1000.0, 2000.0, 'Nyquist'),
    (1500.0, 2000.0, 'Nyquist'),
    (0.0, 2000.0, 'cutoff_hz must be finite and > 0'),
    (math.nan, 2000.0, 'cutoff_hz must be finite'),
    (100.0, -1.0, 'sample_rate_hz'),
])
def test_bad_settings_refused_at_construction(fc, fs, match):
    with pytest.raises(ValueError, match=match):
        SecondOrderLowPass(fc, fs)


@pytest.mark.parametrize('fc, fs', [(100.0, 2000.0), (1.0, 2000.0), (50.0, 1000.0),
                                    (300.0, 2000.0), (990.0, 2000.0), (0.01, 1.0)])
def test_butter2_is_scipys_butterworth(fc, fs):
    """The closed form the filter uses (no scipy.signal import at a node's start) against
    scipy.signal.butter: the same biquad to rounding."""
    from scipy import signal

    from pwa_controller.lpf import butter2

    b_ref, a_ref = signal.butter(2, fc, btype='low', fs=fs)
    b, a = butter2(fc, fs)
    np.testing.assert_allclose(b, b_ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(a, a_ref, rtol=1e-13, atol=1e-15)
    assert a[0] == 1.0
    assert sum(b) / sum(a) == pytest.approx(1.0, rel=1e-9)   # unity DC gain (sum(a) ~ K^2)
