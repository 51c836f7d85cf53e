"""Fault injection: the real ``controller`` and ``supervisor`` executables against a hostile
scripted peer (issue 12: absurd but finite inputs, unreadable steps, other runs' messages,
spoofed run_status). Each node runs in its own isolated ROS domain, bounded in time.

Needs the workspace built and sourced (``scripts/ws.sh test`` does both).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pwa_bringup.launcher import find_executable
from pwa_controller.topics import SETPOINT
from pwa_plant.topics import MEASUREMENT
from pwa_runtime.graph_testing import NodeProcess, Peer, ros_context, run
from pwa_runtime.topics import RUN_STATUS, encode_cdr, lockstep_topic

DT = 5e-4
RUN = 4242.0
# a plausible measurement (x, x_dot, p_a, p_b, p_l, f_l, spool) and setpoint (mode, ref)
Y = [0.01, 0.0, 3.7e6, 6.3e6, -2.6e6, 100.0, 0.0]
SP = (-1.0, 0.012, 0.012, 0.0)


def _exe(pkg, name):
    try:
        return find_executable(pkg, name)
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')


def _meas(k, y=Y, run=RUN):
    return encode_cdr(MEASUREMENT, [k, k * DT, run, *y])


def _setp(k, sp=SP, run=RUN):
    return encode_cdr(SETPOINT, [k, k * DT, run, *sp])


def _y(**kw):
    y = list(Y)
    for name, v in kw.items():
        y[MEASUREMENT.index(name) - 3] = v
    return y


def _lockstep_peer(ctx, n, inject, listen='command', with_setpoint=True, status=None):
    """Plant (+ supervisor) peer: step k = inject.get(k) (list of (topic, bytes), the last
    pair taking the step), else the plausible measurement/setpoint; the next step on the
    answer to k; run_status DONE of RUN after n steps (``status``: extra messages first)."""
    def send(p, k):
        if k >= n:
            for raw in (status or []):
                p.send('run_status', raw)
            p.send('run_status', encode_cdr(RUN_STATUS, [k, k * DT, RUN, 1, k, 0, 0.1]))
            p.state['done'] = True
            return
        msgs = inject.get(k)
        if msgs is None:
            msgs = [('measurement', _meas(k))]
            if with_setpoint:
                msgs.append(('setpoint', _setp(k)))
        for topic, raw in msgs:
            p.send(topic, raw)

    def react(p, topic, labels, data):
        if topic == listen and data[0] >= 0:
            p.state.setdefault('answered', []).append(int(data[0]))
            send(p, int(data[0]) + 1)

    publish = ('measurement', 'run_status') + (('setpoint',) if with_setpoint else ())
    return Peer(ctx, listen=(listen,), publish=publish, start=lambda p: send(p, 0),
                react=react,
                ready=lambda p: (p.fast[0][0].get_publisher_count() >= 1
                                 and all(q.get_subscription_count() >= 1
                                         for q in p.pubs.values())),
                until=lambda p: p.state.get('done', False))


def test_controller_rejects_absurd_inputs_answers_u0_and_never_takes_a_step_for_garbage():
    """x = 1e3, x = 1e308, a position ref of 1e3 m, mode 1.7 and 0.5, x = NaN: u = 0 with
    status 1; an unreadable k, another layout, another run: dropped, never answered (the
    log names the first five rejections of each kind)."""
    odd = lockstep_topic('measurement', ('u',), ('1',), '')
    inject = {
        2: [('measurement', _meas(2, _y(x=1e3))), ('setpoint', _setp(2))],
        3: [('measurement', _meas(3, _y(x=1e308))), ('setpoint', _setp(3))],
        4: [('measurement', _meas(4)), ('setpoint', _setp(4, (-1.0, 1e3, 0.012, 0.0)))],
        5: [('measurement', _meas(5)), ('setpoint', _setp(5, (1.7, 3500.0, 0.0, 3500.0)))],
        6: [('measurement', _meas(6)), ('setpoint', _setp(6, (0.5, 3500.0, 0.0, 3500.0)))],
        7: [('measurement', _meas(7, _y(x=math.nan))), ('setpoint', _setp(7))],
        8: [('measurement', encode_cdr(MEASUREMENT, [8.5, 8 * DT, RUN, *Y])),   # k unreadable
            ('measurement', encode_cdr(odd, [8, 8 * DT, RUN, 0.3])),             # other layout
            ('measurement', _meas(8, run=RUN + 1)),                              # other run
            ('measurement', b'\x00\x01\x00\x00\xff\xff'),                        # not CDR
            ('setpoint', _setp(8)), ('measurement', _meas(8))],
        9: [('setpoint', _setp(9, run=RUN + 1)), ('setpoint', _setp(9)),
            ('measurement', _meas(9))],
    }
    n = 14
    with ros_context() as ctx:
        peer = _lockstep_peer(ctx, n, inject)
        with NodeProcess(_exe('pwa_controller', 'controller'), '--ros-args',
                         '-p', 'input_timeout:=20.0') as ctl:
            run(ctx, [peer], timeout=180)
            code = ctl.wait(60)
            out = ctl.output()
        cmds = np.array(peer.heard['command'])
        peer.node.destroy_node()
    assert code == 0, out[-3000:]
    np.testing.assert_array_equal(cmds[:, 0], np.arange(n))     # each step answered once
    np.testing.assert_array_equal(cmds[:, 2], RUN)
    assert np.isfinite(cmds).all() and np.abs(cmds[:, 3]).max() <= 1.0
    faulty = [2, 3, 4, 5, 6, 7]
    np.testing.assert_array_equal(cmds[faulty, 3], 0.0)
    np.testing.assert_array_equal(cmds[faulty, 5], 1.0)
    np.testing.assert_array_equal(np.delete(cmds[:, 5], faulty), 0.0)
    for text in ("field 'x' = 1000.0 is outside its range", "field 'x' = 1e+308 is outside",
                 'position reference', "field 'mode' = 1.7 is outside",
                 'mode 0.5', "field 'k' = 8.5 is not an integer",
                 'measurement of run 4243', 'setpoint of run 4243', 'malformed'):
        assert text in out, text


def test_controller_state_feedback_law_rejects_x1_1e308():
    """The generic law (diode rig layout, announced by the stepper's run_info or the
    measurement_fields parameter): x1 = 1e308 is outside the rig's range, u = 0."""
    from diode_circuit.topics import MEASUREMENT as DIODE

    def meas(k, x1=0.3):
        return encode_cdr(DIODE, [k, k * DT, RUN, x1, 1e-3, 0.2, 0.0])

    inject = {k: [('measurement', meas(k))] for k in range(6)}
    inject[3] = [('measurement', meas(3, 1e308))]
    with ros_context() as ctx:
        peer = _lockstep_peer(ctx, 6, inject, with_setpoint=False)
        args = ['--ros-args', '-p', 'law:=state_feedback', '-p', 'with_setpoint:=false',
                '-p', 'state_fields:=[x1,x2]', '-p', 'output_field:=x1',
                '-p', 'reference_field:=r', '-p', 'gains:=[10.0,5.0]', '-p', 'ki:=30000.0',
                '-p', 'u_min:=-1000.0', '-p', 'u_max:=1000.0',
                '-p', 'measurement_fields:=[x1,x2,r,u_src]']
        with NodeProcess(_exe('pwa_controller', 'controller'), *args) as ctl:
            run(ctx, [peer], timeout=180)
            code = ctl.wait(60)
            out = ctl.output()
        cmds = np.array(peer.heard['command'])
        peer.node.destroy_node()
    assert code == 0, out[-3000:]
    np.testing.assert_array_equal(cmds[:, 0], np.arange(6))
    assert cmds[3, 3] == 0.0 and cmds[3, 5] == 1.0 and np.isfinite(cmds).all()
    assert (np.delete(cmds[:, 5], 3) == 0).all()


@pytest.mark.parametrize('spoof', ['nan_state', 'inf_steps', 'state_3', 'state_-1',
                                   'other_run_done'])
def test_spoofed_run_status_is_rejected_and_does_not_end_the_run(spoof):
    """run_status with NaN state, Inf steps, state 3 / -1, or a DONE of another run: the
    controller rejects it and answers on; only its own run's DONE ends it (exit 0)."""
    bad = {'nan_state': [2, 2 * DT, RUN, math.nan, 2, 0, 0.1],
           'inf_steps': [2, 2 * DT, RUN, 1, math.inf, 0, 0.1],
           'state_3': [2, 2 * DT, RUN, 3, 2, 0, 0.1],
           'state_-1': [2, 2 * DT, RUN, -1, 2, 0, 0.1],
           'other_run_done': [2, 2 * DT, RUN + 1, 1, 2, 0, 0.1]}[spoof]
    inject = {3: [('run_status', encode_cdr(RUN_STATUS, bad)), ('measurement', _meas(3)),
                  ('setpoint', _setp(3))]}
    with ros_context() as ctx:
        peer = _lockstep_peer(ctx, 8, inject)
        with NodeProcess(_exe('pwa_controller', 'controller'), '--ros-args') as ctl:
            run(ctx, [peer], timeout=180)
            code = ctl.wait(60)
            out = ctl.output()
        cmds = np.array(peer.heard['command'])
        peer.node.destroy_node()
    assert code == 0, out[-3000:]
    np.testing.assert_array_equal(cmds[:, 0], np.arange(8))    # answered on after the spoof
    assert 'rejected' in out and 'run_status' in out
    assert f'run {int(RUN)} ended (DONE) after 8 steps' in out


def test_supervisor_never_passes_an_absurd_value_on_as_ref():
    """x = 1e308 or f_l = 1e308 (finite) on measurement: rejected like NaN, the last valid
    setpoint answers the step; every published setpoint is within its ranges, mode +-1."""
    inject = {k: [('measurement', _meas(k))] for k in range(10)}
    inject[3] = [('measurement', _meas(3, _y(x=1e308)))]
    inject[5] = [('measurement', _meas(5, _y(f_l=1e308)))]
    inject[6] = [('measurement', _meas(6, _y(f_l=3e4)))]     # plausible: switch to force
    with ros_context() as ctx:
        peer = _lockstep_peer(ctx, 10, inject, listen='setpoint', with_setpoint=False)
        with NodeProcess(_exe('mode_switch', 'supervisor'), '--ros-args') as sup:
            run(ctx, [peer], timeout=180)
            code = sup.wait(60)
            out = sup.output()
        sps = np.array(peer.heard['setpoint'])
        peer.node.destroy_node()
    assert code == 0, out[-3000:]
    np.testing.assert_array_equal(sps[:, 0], np.arange(10))
    for i, (lo, hi) in enumerate(SETPOINT.ranges):
        assert ((sps[:, i] >= lo) & (sps[:, i] <= hi)).all(), SETPOINT.fields[i]
    assert set(sps[:, 3]) <= {-1.0, 1.0} and sps[6, 3] == 1.0
    np.testing.assert_array_equal(sps[3, 3:], sps[2, 3:])      # the last valid setpoint
    np.testing.assert_array_equal(sps[5, 3:], sps[4, 3:])
    assert "field 'x' = 1e+308 is outside" in out and "field 'f_l' = 1e+308 is outside" in out
