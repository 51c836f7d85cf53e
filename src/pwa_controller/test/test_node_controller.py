"""Node controller in a private ROS domain, driven by a scripted plant+supervisor peer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pwa_controller.topics import SETPOINT
from pwa_runtime.graph_testing import Peer, ros_context, run
from pwa_runtime.topics import RUN_STATUS, encode_cdr, lockstep_topic

DT = 5e-4
N = 30
RUN = 123.0


def _args(**kw):
    out = ['--ros-args']
    for k, v in kw.items():
        if isinstance(v, bool):
            v = str(v).lower()
        elif isinstance(v, list):
            v = '[' + ','.join(repr(e) if isinstance(e, str) else str(e) for e in v) + ']'
        out += ['-p', f'{k}:={v}']
    return out


def _measurements():
    """A synthetic approach to contact: x rises, f_l jumps, pressures move."""
    rows = []
    for k in range(N):
        x = 1e-4 * k
        f = 0.0 if k < 15 else 4000.0 + 10.0 * k
        rows.append([x, 0.03, 3.7e6 + 1e3 * k, 6.3e6, -2.6e6 + 1e3 * k, f, 0.01])
    return np.array(rows)


def _setpoints():
    return [(-1.0 if k < 20 else 1.0, 1e-4 * k + 1e-5 if k < 20 else 3500.0) for k in range(N)]


def _driver(meas_spec, sp_spec, y, sp, faults=None, setpoint_first=False):
    """Lockstep peer: publishes measurement k (and setpoint k), waits for command k."""
    faults = faults or {}

    def publish(peer, k):
        if k >= N:
            peer.send('run_status', encode_cdr(RUN_STATUS, [k, k * DT, RUN, 1, k, 0, 1.0]))
            return
        m = encode_cdr(meas_spec, [k, k * DT, RUN, *y[k]]) if k not in faults else faults[k]
        msgs = [('measurement', m)]
        if sp_spec is not None:
            mode, ref = sp[k]
            r_x, r_f = (ref, 0.0) if mode == -1 else (0.0, ref)
            msgs.append(('setpoint', encode_cdr(sp_spec, [k, k * DT, RUN, mode, ref, r_x,
                                                          r_f])))
        for topic, msg in (reversed(msgs) if setpoint_first else msgs):
            peer.send(topic, msg)

    def react(peer, topic, labels, data):
        if topic == 'command' and data[0] >= 0:
            publish(peer, int(data[0]) + 1)

    def ready(peer):
        return (peer.fast[0][0].get_publisher_count() >= 1
                and all(p.get_subscription_count() >= 1 for p in peer.pubs.values()))

    return dict(react=react, start=lambda peer: publish(peer, 0), ready=ready,
                until=lambda peer: len(peer.heard['command']) >= N)


@pytest.mark.parametrize('setpoint_first', [False, True])
def test_hybrid_law_through_the_node_equals_the_core(setpoint_first):
    from pwa_controller.compensator import DeadZoneCompensator
    from pwa_controller.controller import HybridController
    from pwa_controller.gains import GAIN_PRESETS
    from pwa_controller.lpf import SecondOrderLowPass
    from pwa_controller.node import ControllerNode
    from pwa_plant.hydraulics import load_params
    from pwa_plant.topics import MEASUREMENT

    y, sp = _measurements(), _setpoints()
    nan_step = 25
    bad = {nan_step: encode_cdr(MEASUREMENT, [nan_step, nan_step * DT, RUN, math.nan,
                                              *y[nan_step][1:]])}
    with ros_context() as ctx:
        ctl = ControllerNode(ctx, _args())
        peer = Peer(ctx, listen=('command',), publish=('measurement', 'setpoint', 'run_status'),
                    **_driver(MEASUREMENT, SETPOINT, y, sp, bad, setpoint_first))
        run(ctx, [peer, ctl], timeout=30)
        cmds = np.array(peer.heard['command'])
        faults = dict(ctl.faults.by_kind)
        ctl.node.destroy_node()
        peer.node.destroy_node()
    assert peer.labels['command'] == ('k', 't', 'run', 'u', 'u_c', 'status')
    ref = HybridController(GAIN_PRESETS['paper_e'],
                           DeadZoneCompensator(load_params('paper_e').deadzone),
                           SecondOrderLowPass(100.0, 2000.0))
    expect = []
    for k in range(N):
        if k == nan_step:
            ref.reset()          # a fault resets the integrator and the filter
            expect.append(0.0)
        else:
            expect.append(ref.step(y[k].tolist(), int(sp[k][0]), sp[k][1], DT))
    np.testing.assert_array_equal(cmds[:, 0], np.arange(N))
    np.testing.assert_array_equal(cmds[:, 2], RUN)
    np.testing.assert_array_equal(cmds[:, 3], expect)          # bit for bit
    assert cmds[nan_step, 5] == 1 and (cmds[np.arange(N) != nan_step, 5] == 0).all()
    assert faults == {'invalid': 1}
    assert np.abs(cmds[:, 3]).max() <= 1.0


def test_state_feedback_law_for_another_plant():
    from pwa_controller.controller import IntegralStateFeedback
    from pwa_controller.node import ControllerNode

    spec = lockstep_topic('measurement', ('v', 'i', 'r'), ('V', 'A', 'V'), 'a circuit')
    y = np.column_stack([0.3 + 0.01 * np.arange(N), 1e-3 * np.arange(N),
                         np.full(N, 0.45)])
    with ros_context() as ctx:
        ctl = ControllerNode(ctx, _args(law='state_feedback', with_setpoint=False,
                                        state_fields=['v', 'i'], output_field='v',
                                        reference_field='r', gains=[2.0, 50.0], ki=-300.0,
                                        u_offset=1.2, u_min=0.0, u_max=2.0,
                                        measurement_fields=['v', 'i', 'r']))
        peer = Peer(ctx, listen=('command',), publish=('measurement', 'run_status'),
                    **_driver(spec, None, y, None))
        run(ctx, [peer, ctl], timeout=30)
        cmds = np.array(peer.heard['command'])
        ctl.node.destroy_node()
        peer.node.destroy_node()
    law = IntegralStateFeedback([2.0, 50.0], -300.0)
    expect = [min(max(1.2 + law.step(y[k, :2], y[k, 0], y[k, 2], DT), 0.0), 2.0)
              for k in range(N)]
    np.testing.assert_array_equal(cmds[:, 3], expect)


def test_watchdog_zeroes_the_valve_when_the_setpoint_is_missing():
    from pwa_controller.node import ControllerNode
    from pwa_plant.topics import MEASUREMENT

    y = _measurements()
    with ros_context() as ctx:
        ctl = ControllerNode(ctx, _args(watchdog_timeout=0.2))
        def until(p):
            if len(p.heard['command']) >= 2:
                p.send('run_status', encode_cdr(RUN_STATUS, [1, DT, RUN, 1, 1, 0, 1.0]))
                return True
            return False

        peer = Peer(ctx, listen=('command',),
                    publish=('measurement', 'setpoint', 'run_status'),
                    start=lambda p: p.send('measurement', encode_cdr(MEASUREMENT,
                                                                     [0, 0.0, RUN, *y[0]])),
                    ready=lambda p: p.fast[0][0].get_publisher_count() >= 1, until=until)
        run(ctx, [peer, ctl], timeout=30)
        cmds = np.array(peer.heard['command'])
        ctl.node.destroy_node()
        peer.node.destroy_node()
    # first the pending step 0 is answered with u = 0, then (no measurements) k = -1
    np.testing.assert_array_equal(cmds[:2, [0, 2, 3, 5]], [[0, RUN, 0.0, 2], [-1, RUN, 0.0, 2]])


def test_parameter_changes_the_node_cannot_honour_are_rejected():
    from rclpy.parameter import Parameter

    from pwa_controller.node import ControllerNode

    with ros_context() as ctx:
        ctl = ControllerNode(ctx, _args())
        assert ctl.node.set_parameters([Parameter('u_max', value=0.5)])[0].successful
        assert ctl.ctl.u_max == 0.5
        bad = ctl.node.set_parameters([Parameter('u_max', value=-0.5)])[0]
        assert not bad.successful and 'u_max must lie in (0, 1]' in bad.reason
        big = ctl.node.set_parameters([Parameter('u_max', value=1e6)])[0]
        assert not big.successful and ctl.ctl.u_max == 0.5
        assert not ctl.node.set_parameters([Parameter('law', value='state_feedback')])[0] \
            .successful
        with pytest.raises(ValueError, match="'gains' has 2 entries, 'state_fields' 1"):
            ControllerNode(ctx, _args(law='state_feedback', gains=[1.0, 2.0]), name='c2')
        ctl.node.destroy_node()
