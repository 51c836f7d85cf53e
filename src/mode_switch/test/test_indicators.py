"""(D.17) indicators on synthetic series with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mode_switch.indicators import indicators, mode_errors, phases


def series():
    dt = 5e-4
    t = np.arange(4000) * dt            # 2 s
    mode = np.where(t < 1.0, -1, 1)
    ref = np.where(mode == -1, 0.03 * t, 3500.0)
    x = np.where(mode == -1, 0.03 * t - 1e-3, 0.03)
    f = np.where(mode == 1, 3500.0 + 10.0, 0.0)
    f[2000:2010] = 4500.0               # contact peak
    return t, mode, ref, x, f


def test_known_values():
    t, mode, ref, x, f = series()
    ind = indicators(t, mode, ref, x, f)
    assert_allclose(ind['sse_position'], -1e-3)
    assert_allclose(ind['mse_position'], 1e-6)
    assert_allclose(ind['ise_position'], 1e-6 * 1.0, rtol=1e-9)      # 1 s of (1 mm)^2
    assert_allclose(ind['ise_sum_position'], 1e-6 * 2000)
    assert_allclose(ind['sse_force'], 10.0)
    assert_allclose(ind['overshoot_at_contact_n'], 1000.0)
    assert_allclose(ind['overshoot_at_contact_pct'], 100 * 1000 / 3500)
    assert ind['switches_to_force'] == 1 and ind['switches_to_position'] == 0
    assert_allclose(ind['t_switch_force_s'], 1.0)
    assert np.isnan(ind['t_switch_position_s'])
    assert ind['n_position'] == 2000 and ind['n_force'] == 2000


def test_mode_errors_and_phases():
    t, mode, ref, x, f = series()
    ep, ef = mode_errors(t, mode, ref, x, f)
    assert np.isnan(ep[2500]) and np.isnan(ef[10])
    assert phases([-1, -1, 1, 1, -1]) == [(-1, 0, 2), (1, 2, 4), (-1, 4, 5)]


def test_bad_arrays_refused():
    t, mode, ref, x, f = series()
    with pytest.raises(ValueError, match='ref has shape'):
        indicators(t, mode, ref[:-1], x, f)
    with pytest.raises(ValueError, match='mode must be -1 or \\+1, found 0'):
        indicators(t, np.zeros_like(t), ref, x, f)
    with pytest.raises(ValueError, match='strictly increasing'):
        indicators(t[::-1], mode, ref, x, f)
