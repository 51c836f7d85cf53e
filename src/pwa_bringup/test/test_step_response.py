"""Step-response figures (pwa_bringup.step_response) against closed-form responses."""

import math

import numpy as np
import pytest

from pwa_bringup.step_response import step_metrics, step_responses, step_segments


def second_order(t, zeta, wn):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), 0 < zeta < 1."""
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + phi)


@pytest.mark.parametrize('zeta', [0.2, 0.5, 0.7])
def test_second_order_overshoot_peak_and_settling(zeta):
    wn = 30.0
    dt = 1e-5
    t = np.arange(0, 3.0, dt)
    m = step_metrics(t, second_order(t, zeta, wn), y_final=1.0)
    mp = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m.overshoot_pct == pytest.approx(mp, rel=1e-4)
    wd = wn * math.sqrt(1 - zeta**2)
    assert m.peak_time == pytest.approx(math.pi / wd, abs=2 * dt)
    # 2 % settling: the envelope bound -ln(0.02 sqrt(1 - zeta^2)) / (zeta wn) is an upper
    # bound; the response settles at most half a damped period earlier
    ts_env = -math.log(0.02 * math.sqrt(1 - zeta**2)) / (zeta * wn)
    assert ts_env - math.pi / wd - dt <= m.settling_time <= ts_env + dt
    assert m.step == pytest.approx(1.0) and m.y_start == pytest.approx(0.0, abs=1e-12)


def test_first_order_rise_and_settling_exact():
    tau, dt = 0.05, 1e-6
    t = np.arange(0, 0.5, dt)
    m = step_metrics(t, 1 - np.exp(-t / tau), y_final=1.0)
    assert m.rise_time == pytest.approx(tau * math.log(9), abs=2 * dt)    # 10 % -> 90 %
    assert m.settling_time == pytest.approx(tau * math.log(50), abs=2 * dt)   # 2 %
    assert m.overshoot_pct == 0.0


def test_offset_and_downward_steps_scale():
    zeta, wn, dt = 0.5, 30.0, 1e-5
    t = np.arange(0, 2.0, dt)
    base = step_metrics(t, second_order(t, zeta, wn), y_final=1.0)
    down = step_metrics(t + 4.0, 0.02 - 0.005 * second_order(t, zeta, wn), y_final=0.015)
    assert down.step == pytest.approx(-0.005)
    assert down.t_step == 4.0
    for f in ('overshoot_pct', 'peak_time', 'settling_time', 'rise_time'):
        assert getattr(down, f) == pytest.approx(getattr(base, f), rel=1e-6, abs=1e-9)


def test_segments_of_a_piecewise_constant_reference():
    dt, zeta, wn = 1e-4, 0.5, 50.0
    t = np.arange(0, 3.0, dt)
    ref = np.where(t < 1.0, 0.0, np.where(t < 2.0, 2.0, 0.5))
    y = np.zeros_like(t)
    for t0, r0, r1 in ((1.0, 0.0, 2.0), (2.0, 2.0, 0.5)):
        sel = t >= t0
        y[sel] = r0 + (r1 - r0) * second_order(t[sel] - t0, zeta, wn)
    segs = step_segments(t, ref)
    assert segs == [(0, 10000), (10000, 20000), (20000, 30000)]
    ms = step_responses(t, ref, y)
    assert [m.step for m in ms[1:]] == pytest.approx([2.0, -1.5])
    mp = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    for m in ms[1:]:
        assert m.overshoot_pct == pytest.approx(mp, rel=2e-3)
    assert math.isnan(ms[0].rise_time)           # y == ref == 0: no step


def test_a_ramp_has_no_step_and_bad_input_is_refused():
    t = np.arange(0, 1, 1e-3)
    assert step_segments(t, 0.01 + 0.03 * t) == []
    with pytest.raises(ValueError, match='one length'):
        step_segments(t, t[:-1])
    m = step_metrics(t, np.zeros_like(t), y_final=1.0)
    assert math.isnan(m.rise_time) and math.isnan(m.settling_time)
    assert m.overshoot_pct == 0.0
