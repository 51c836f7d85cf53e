import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_plant.pwa import Edge, HybridAutomaton, Mode
from pwa_plant.thesis.examples import (
    bouncing_ball,
    bouncing_ball_zeno_time,
    switched_loop,
    thermostat,
    thermostat_period,
)


def test_thermostat_fig_1_1_limit_cycle_period():
    r = thermostat().simulate('off', [20.0], 40.0)
    assert r.outcome == 'ok'
    t_on = np.array([t for t, a, b in r.jumps if (a, b) == ('off', 'on')])
    t_off = np.array([t for t, a, b in r.jumps if (a, b) == ('on', 'off')])
    # first switch on when 20 degC has cooled to 19: ln(20/19) / a
    assert_allclose(t_on[0], np.log(20 / 19) / 0.1, rtol=1e-7)
    # period (ln(21/19) + ln(11/9)) / a = 3.0075 s; on phase ln(11/9) / a = 2.0067 s
    assert_allclose(np.diff(t_on), thermostat_period(), rtol=1e-7)
    assert_allclose(thermostat_period(), 3.00754, rtol=1e-5)
    assert_allclose(t_off - t_on[:len(t_off)], np.log(11 / 9) / 0.1, rtol=1e-7)
    # the temperature stays within [T_min, T_max] after entering it
    assert np.all((r.x[:, 0] >= 19 - 1e-6) & (r.x[:, 0] <= 21 + 1e-6))


def test_bouncing_ball_fig_1_6_is_zeno():
    r = bouncing_ball(e=0.8).simulate('fly', [1.0, 0.0], 10.0)
    assert r.outcome == 'zeno'
    t_zeno = bouncing_ball_zeno_time(1.0, 0.8)
    assert_allclose(t_zeno, 4.06371, rtol=1e-5)
    # stops just before the analytic Zeno time, well before t_end = 10 s
    assert t_zeno - 1e-4 < r.t_end < t_zeno
    # bounce k ends 2 sqrt(2 h0/g) e^k after the previous: the jump times
    t1 = np.sqrt(2 / 9.81)
    times = np.array([t for t, *_ in r.jumps])
    k = np.arange(len(times))
    assert_allclose(times, t1 + 2 * t1 * 0.8 * (1 - 0.8**k) / (1 - 0.8), rtol=1e-6)
    # interval below 1 us after n jumps: 2 t1 e^n < 1e-6
    assert len(times) == int(np.ceil(np.log(1e-6 / (2 * t1)) / np.log(0.8))) + 1


def test_sampled_output_survives_flights_shorter_than_the_sample_period():
    # with t_eval_dt the late flights hold no sample point (scipy then returns y as a list);
    # the samples that exist follow the parabola between the analytic jump times
    r = bouncing_ball(e=0.8).simulate('fly', [1.0, 0.0], 10.0, t_eval_dt=0.05)
    assert r.outcome == 'zeno'
    t1 = np.sqrt(2 / 9.81)
    early = (r.t > 0) & (r.t < t1 - 1e-9)
    assert early.sum() >= 8
    assert_allclose(r.x[early, 0], 1.0 - 0.5 * 9.81 * r.t[early] ** 2, rtol=0, atol=1e-6)


def test_zeno_window_criterion():
    r = bouncing_ball(e=0.5).simulate('fly', [1.0, 0.0], 10.0, min_dwell=0.0,
                                      zeno_jumps=20, zeno_window=1e-2)
    assert r.outcome == 'zeno' and 'within' in r.message
    assert r.t_end < bouncing_ball_zeno_time(1.0, 0.5)


def test_switched_loop_resets_integral_error_at_every_switch():
    r = switched_loop().simulate(-1, [0.0, 0.0], 10.0)
    assert r.outcome == 'ok'
    assert r.n_jumps >= 10
    modes = [a for _, a, _ in r.jumps]
    assert modes[:4] == [-1, 1, -1, 1]
    for t, a, _ in r.jumps:
        i = np.flatnonzero(r.t == t)
        pre, post = r.x[i[0]], r.x[i[-1]]
        assert post[1] == 0.0                             # e := 0
        assert_allclose(pre[0], 0.9 if a == -1 else 0.3, atol=1e-8)
        assert_allclose(post[0], pre[0])                 # y is not reset


def test_bad_automata_are_refused():
    m = Mode('a', lambda t, x: -x)
    with pytest.raises(ValueError, match="names unknown mode 'b'"):
        HybridAutomaton([m], [Edge('a', 'b', lambda t, x: x[0])])
    with pytest.raises(ValueError, match='direction 2'):
        HybridAutomaton([m], [Edge('a', 'a', lambda t, x: x[0], direction=2)])
    with pytest.raises(ValueError, match="unknown initial mode 'z'"):
        HybridAutomaton([m], []).simulate('z', [1.0], 1.0)
    with pytest.raises(ValueError, match='not finite'):
        HybridAutomaton([m], []).simulate('a', [np.nan], 1.0)


def test_invariant_without_enabled_guard_blocks():
    # heater on, invariant T <= 22, but the off-guard was forgotten: blocked at T = 22
    on = Mode('on', lambda t, x: -0.1 * (x - 30.0), invariant=lambda t, x: 22.0 - x[0])
    r = HybridAutomaton([on], []).simulate('on', [20.0], 100.0)
    assert r.outcome == 'blocked'
    assert_allclose(r.t_end, np.log(10 / 8) / 0.1, rtol=1e-7)
    # with the guard the invariant is never hit
    off = Mode('off', lambda t, x: -0.1 * x, invariant=lambda t, x: x[0] - 18.0)
    h = HybridAutomaton([on, off], [Edge('on', 'off', lambda t, x: x[0] - 21.0, +1),
                                    Edge('off', 'on', lambda t, x: x[0] - 19.0, -1)])
    r = h.simulate('on', [20.0], 30.0)
    assert r.outcome == 'ok' and r.n_jumps >= 8
