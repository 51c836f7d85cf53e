"""Lockstep protocol bookkeeping (pwa_runtime.lockstep), no ROS."""

from __future__ import annotations

import numpy as np
import pytest

from pwa_runtime.lockstep import (
    AHEAD,
    OK,
    STALE,
    RunBinding,
    Silence,
    StepGate,
    StepJoin,
    Stepper,
)
from pwa_runtime.topics import TopicError, encode_cdr, lockstep_header, lockstep_topic, to_msg

CMD = lockstep_topic('command', ('u',), ('1',), 'test command')


class Integrator:
    """x_dot = u, exact for a held input (a stand-in plant with a known solution)."""

    def __init__(self):
        self.x = 0.0

    def step(self, u, dt):
        self.x += u * dt

    def measure(self):
        return [self.x]


def test_gate_classifies_steps():
    g = StepGate()
    assert g.check(0) == OK
    g.advance()
    assert g.check(0) == STALE and g.check(2) == AHEAD and g.check(1) == OK
    assert (g.stale, g.ahead) == (1, 1)


def test_stepper_integrates_only_the_expected_command():
    p = Integrator()
    s = Stepper(p.step, p.measure, 5e-4, 3, run=42)
    np.testing.assert_array_equal(s.measurement(), [0.0, 0.0, 42.0, 0.0])
    assert s.on_command(1, 2.0) == AHEAD and p.x == 0.0
    assert s.on_command(-1, 9.0) == 'watchdog' and p.x == 0.0
    assert s.on_command(0, 2.0) == OK
    assert s.on_command(0, 2.0) == STALE
    assert p.x == pytest.approx(1e-3, rel=1e-15)
    np.testing.assert_array_equal(s.measurement()[:2], [1.0, 5e-4])
    assert s.on_command(1, 4.0) == OK and s.on_command(2, 0.0) == OK
    assert s.done and s.k == 3 and s.t == 3 * 5e-4
    assert p.x == pytest.approx(3e-3, rel=1e-14)
    assert s.on_command(3, 1.0) == STALE   # nothing after the end


def test_stepper_time_is_k_dt_exactly():
    p = Integrator()
    s = Stepper(p.step, p.measure, 5e-4, 20001)
    s.gate.expected = 20000
    assert s.t == 10.0   # 20000 * 5e-4, not a sum of 20000 rounded increments


@pytest.mark.parametrize('kw, match', [
    ({'dt': 0.0}, 'dt must be'), ({'steps': 0}, 'steps must be'), ({'steps': 2.5}, 'steps'),
    ({'run': 0}, 'run must be'), ({'run': 2 ** 53}, 'run must be'),
])
def test_stepper_bad_arguments(kw, match):
    p = Integrator()
    args = {'dt': 5e-4, 'steps': 3} | kw
    with pytest.raises(ValueError, match=match):
        Stepper(p.step, p.measure, **args)


def test_join_strict_either_order():
    j = StepJoin()
    m0, s0 = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    assert j.on_measurement(0, m0) == (OK, None)
    v, joined = j.on_setpoint(0, s0)
    assert v == OK and joined.k == 0 and joined.valid
    np.testing.assert_array_equal(joined.setpoint, s0)
    # setpoint first this time
    assert j.on_setpoint(1, s0) == (OK, None)
    v, joined = j.on_measurement(1, m0)
    assert joined.k == 1
    assert j.on_measurement(1, m0)[0] == STALE and j.on_setpoint(3, s0)[0] == AHEAD


def test_join_with_lag_uses_the_previous_setpoint():
    j = StepJoin(lag=1)
    j.on_setpoint(0, np.array([0.0, 0, 10.0]))
    v, joined = j.on_measurement(0, np.zeros(3))
    assert joined.k == 0 and joined.setpoint[2] == 10.0
    v, joined = j.on_measurement(1, np.zeros(3))     # needs setpoint 0: already there
    assert joined.k == 1 and joined.setpoint[2] == 10.0
    j.on_setpoint(1, np.array([1.0, 0, 11.0]))
    v, joined = j.on_measurement(2, np.zeros(3))
    assert joined.setpoint[2] == 11.0


def test_join_awaits_the_input_that_is_missing_else_the_one_that_comes_last():
    """The controller wakes only for awaited(): lag 0 the setpoint (computed from measurement
    k, so it comes after it), lag 1 the measurement; whichever input is missing once the
    other is there."""
    m, sp = np.zeros(3), np.zeros(3)
    j = StepJoin()
    assert j.awaited() == 'setpoint'              # neither: the setpoint comes last
    j.on_measurement(0, m)
    assert j.awaited() == 'setpoint'
    j.on_setpoint(0, sp)                          # step 0 answered
    j.on_setpoint(1, sp)                          # setpoint 1 came first
    assert j.awaited() == 'measurement'
    assert j.on_measurement(1, m)[1].k == 1 and j.awaited() == 'setpoint'
    lag = StepJoin(lag=1)
    assert lag.awaited() == 'measurement'
    lag.on_measurement(0, m)                      # needs setpoint 0
    assert lag.awaited() == 'setpoint'
    lag.on_setpoint(0, sp)
    assert lag.awaited() == 'measurement'         # step 1 needs setpoint 0: there
    assert StepJoin(with_setpoint=False).awaited() == 'measurement'


def test_join_rejected_inputs_and_watchdog():
    j = StepJoin()
    j.on_measurement(0, np.zeros(3))
    v, joined = j.on_setpoint(0, None)
    assert joined.k == 0 and not joined.valid
    j.on_measurement(1, np.zeros(3))
    assert j.pending() == 1
    forced = j.force()
    assert forced.k == 1 and not forced.valid and j.pending() is None
    nj = StepJoin(with_setpoint=False)
    assert nj.on_measurement(0, None)[1].valid is False
    assert nj.on_measurement(1, np.zeros(3))[1].valid


def test_lockstep_header_reads_k_and_run_of_a_bad_payload_only():
    msg = to_msg(CMD, [7, 0.0, 3, float('nan')])
    assert lockstep_header(CMD, msg) == (7, 3)
    assert lockstep_header(CMD, encode_cdr(CMD, [7, 0.0, 3, 1e300])) == (7, 3)
    other = lockstep_topic('command', ('v',), ('1',), '')
    bad = [to_msg(other, [7, 0.0, 3, 1.0]),               # another layout: dropped
           to_msg(CMD, [0.5, 0.0, 3, 1.0]),               # k no integer
           to_msg(CMD, [float('nan'), 0.0, 3, 1.0]),      # k unreadable
           to_msg(CMD, [7, 0.0, 0.0, 1.0]),               # run 0
           to_msg(CMD, [7, 0.0, 2.5, 1.0]),               # run no integer
           to_msg(CMD, [-2, 0.0, 3, 1.0]),                # k below the watchdog's -1
           b'\x00\x01\x00\x00garbage']
    for m in bad:
        with pytest.raises(TopicError):
            lockstep_header(CMD, m)


def test_run_binding_binds_to_the_first_run_and_counts_others():
    b = RunBinding()
    assert not b.bound and b.accept(5.0) and b.bound and b.run == 5
    assert not b.accept(6.0) and b.accept(5.0) and b.foreign == 1
    fixed = RunBinding(9)
    assert not fixed.accept(5.0) and fixed.accept(9.0) and fixed.foreign == 1
    with pytest.raises(ValueError, match='run_id'):
        RunBinding(-1)


def test_silence_first_input_then_input_timeout():
    s = Silence(start_timeout=60.0, timeout=2.0, now=100.0)
    assert s.expired(159.0) is None
    assert 'no input within 60 s' in s.expired(160.5)
    s.heard(161.0)
    assert s.expired(162.9) is None
    assert 'no input for 2 s' in s.expired(163.5)
