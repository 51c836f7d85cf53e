"""Reference plans: ramps, return ramp, force hold / cosine / steps, on-the-fly restart."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

from mode_switch.references import ForceHold, ForceSteps, HoldThenCosine, Ramp, RampThenSine


def test_ramp_and_return_home():
    r = Ramp(0.03, return_slope=-0.03, home=0.0)
    assert_allclose(r(2.0), 0.06)
    r.restart(4.0, 0.111)
    assert_allclose(r(5.0), 0.081)
    assert r(100.0) == 0.0
    r.reset()
    assert_allclose(r(1.0), 0.03)


def test_ramp_restart_keeps_slope_by_default_and_cap():
    r = Ramp(0.07, x_max=0.15)
    assert r(10.0) == 0.15
    r.restart(2.0, 0.1)
    assert_allclose(r(3.0), 0.17)


def test_hold_then_cosine_clock_starts_at_first_switch():
    f = HoldThenCosine(3500.0, hold=2.0, fall=4.0)
    f.start(3.7)
    f.start(5.0)                      # a second switch does not restart the profile
    assert f(5.6) == 3500.0
    assert_allclose(f(3.7 + 2.0 + 2.0), 1750.0)
    assert f(3.7 + 6.1) == 0.0
    # the 500 N switch-back level (F_H <= beta) is crossed at hold + 0.7532 fall
    s = math.acos(2 * 500.0 / 3500.0 - 1) / math.pi
    assert_allclose(f(3.7 + 2.0 + s * 4.0), 500.0)


def test_force_steps_and_hold():
    f = ForceSteps((0.0, 1.5, 3.0), (3375.0, 4500.0, 3150.0))
    f.start(4.0)
    assert [f(4.1), f(5.6), f(9.0)] == [3375.0, 4500.0, 3150.0]
    assert ForceHold(7000.0)(1.0) == 7000.0
    with pytest.raises(ValueError, match='start at 0 and increase'):
        ForceSteps((0.0, 2.0, 1.0), (1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match='as many times as levels'):
        ForceSteps((0.0,), (1.0, 2.0))


def test_ramp_then_sine_recomputed_on_the_fly():
    p = RampThenSine(0.1, 1.5, 0.04, 8.0, blend=2.0)
    assert_allclose(p(0.75), 0.05)
    assert_allclose(p(1.5 + 2.0), 0.14)
    p.restart(10.0, 0.05)
    assert_allclose(p(10.0), 0.05)                  # continues from where the rod is
    assert_allclose(p(12.5), p.nominal(12.5))       # back on the nominal path after blend


def test_bad_input():
    with pytest.raises(ValueError, match='slope must be finite'):
        Ramp(math.nan)
    with pytest.raises(ValueError, match='fall must be > 0'):
        HoldThenCosine(3500.0, 1.0, 0.0)
