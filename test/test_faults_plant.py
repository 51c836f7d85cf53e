"""Fault injection: the real ``hydraulic_plant`` executable (the stepper) against hostile or
dying peers (issue 12): commands it cannot apply, a first command of another layout, other
runs' commands, SIGINT/SIGTERM, a dead supervisor (watchdog answers in a row), a second
stepper or controller on the same domain, listeners whose stepper is killed.

Each test starts the executables by hand (not through ``scenario``) in its own isolated
ROS domain, bounded in time. Needs the workspace built and sourced.
"""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest

from pwa_bringup.launcher import find_executable
from pwa_plant.topics import COMMAND
from pwa_runtime.graph_testing import NodeProcess, Peer, ros_context, run, spin_until
from pwa_runtime.topics import RunState, encode_cdr, lockstep_topic

DT = 5e-4


def _exe(pkg, name):
    try:
        return find_executable(pkg, name)
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')


def _plant(*extra, t_end=0.01):
    return NodeProcess(_exe('pwa_plant', 'hydraulic_plant'), '--ros-args',
                       '-p', f't_end:={t_end}', '-p', 'min_subscribers:=1',
                       '-p', 'start_timeout:=30.0', '-p', 'linger:=0.5', *extra)


def _controller_peer(ctx, inject=None, until=None):
    """Answers measurement k with u = 0.1 (after the scripted messages ``inject[k]``,
    functions of the run id)."""
    inject = inject or {}

    def react(p, topic, labels, data):
        if topic == 'measurement':
            k, r = int(data[0]), data[2]
            for make in inject.get(k, ()):
                p.send('command', make(r))
            p.send('command', encode_cdr(COMMAND, [k, k * DT, r, 0.1, 0.1, 0]))

    return Peer(ctx, listen=('measurement', 'run_status'), publish=('command',), react=react,
                until=until)


def test_plant_rejects_and_counts_commands_it_cannot_apply_and_completes():
    """|u| > 1, u = NaN, a first command labelled k,t,u, another run's command: each is
    rejected and counted; the plant never crashes, the run completes with every step."""
    odd = lockstep_topic('command', ('u',), ('1',), '')
    inject = {0: [lambda r: encode_cdr(odd, [0, 0.0, r, 0.5])],     # the first command
              3: [lambda r: encode_cdr(COMMAND, [3, 3 * DT, r, 1.5, 1.5, 0]),
                  lambda r: encode_cdr(COMMAND, [3, 3 * DT, r, -7.0, -7.0, 0]),
                  lambda r: encode_cdr(COMMAND, [3, 3 * DT, r, math.nan, 0.0, 0]),
                  lambda r: encode_cdr(COMMAND, [3, 3 * DT, r + 1, 0.5, 0.5, 0])]}
    with ros_context() as ctx:
        peer = _controller_peer(ctx, inject)
        with _plant() as plant:
            run(ctx, [peer], timeout=180)
            code = plant.wait(60)
            out = plant.output()
        meas = np.array(peer.heard['measurement'])
        status = peer.heard['run_status'][-1]
        peer.node.destroy_node()
    assert code == 0, out[-3000:]
    np.testing.assert_array_equal(meas[:, 0], np.arange(20))
    assert status[3] == RunState.DONE and status[4] == 20 and status[5] == 5   # 5 rejected
    assert status[2] == meas[0, 2]
    assert "field 'u' = 1.5 is outside its range [-1, 1]" in out
    assert "field labels 'k,t,run,u' differ" in out and 'command of run' in out


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_signal_makes_the_stepper_publish_aborted(signum):
    """Ctrl-C / SIGTERM of a running plant: run_status ABORTED of its run, then exit 130."""
    with ros_context() as ctx:
        peer = _controller_peer(ctx, until=lambda p: bool(p.heard.get('run_status')))
        with _plant('-p', 'real_time_factor:=1.0', t_end=60.0) as plant:
            spin_until(ctx, [peer], lambda: len(peer.heard['measurement']) > 50, timeout=180)
            plant.signal(signum)
            spin_until(ctx, [peer], lambda: bool(peer.heard.get('run_status')), timeout=30)
            code = plant.wait(60)
            out = plant.output()
        status = peer.heard['run_status'][-1]
        n = len(peer.heard['measurement'])
        run_id = peer.heard['measurement'][0][2]
        peer.node.destroy_node()
    assert code == 130, out[-3000:]
    assert status[3] == RunState.ABORTED and status[2] == run_id and 50 <= status[4] <= n
    assert 'stopped by a signal' in out


def test_plant_aborts_after_watchdog_answers_in_a_row():
    """Supervisor killed: the controller's watchdog answers each step with u = 0 after
    watchdog_timeout; the plant stops the run after watchdog_limit of them in a row."""
    with ros_context() as ctx:
        peer = Peer(ctx, listen=('run_status',), until=lambda p: bool(p.heard.get('run_status')))
        plant = _plant('-p', 'watchdog_limit:=3', '-p', 'min_subscribers:=2', t_end=60.0)
        ctl = NodeProcess(_exe('pwa_controller', 'controller'), '--ros-args',
                          '-p', 'watchdog_timeout:=0.2')
        sup = NodeProcess(_exe('mode_switch', 'supervisor'), '--ros-args')
        with plant, ctl, sup:
            # the observer must hear the plant before the fault: the plant waits only for its
            # measurement subscribers, and with quick start-ups the run can end before this
            # process has discovered the plant's run_status writer
            spin_until(ctx, [peer], lambda: 'step 0' in plant.output()
                       and peer.node.count_publishers('/run_status') >= 1, timeout=180)
            time.sleep(0.5)
            sup.kill()
            spin_until(ctx, [peer], lambda: bool(peer.heard.get('run_status')), timeout=180)
            code = plant.wait(60)
            out = plant.output()
            assert ctl.wait(60) == 0   # it leaves on its run's ABORTED
        status = peer.heard['run_status'][-1]
        peer.node.destroy_node()
    assert code == 1, out[-3000:]
    assert status[3] == RunState.ABORTED
    assert '3 watchdog answers in a row' in out


def test_listeners_leave_when_the_stepper_is_killed():
    """SIGKILL of the plant (no ABORTED sent): controller and supervisor notice the input
    silence (input_timeout) and exit 1 with a line that says so."""
    with ros_context():
        plant = _plant('-p', 'min_subscribers:=2', '-p', 'real_time_factor:=1.0', t_end=60.0)
        ctl = NodeProcess(_exe('pwa_controller', 'controller'), '--ros-args',
                          '-p', 'input_timeout:=1.0', '-p', 'watchdog_timeout:=0.2')
        sup = NodeProcess(_exe('mode_switch', 'supervisor'), '--ros-args',
                          '-p', 'input_timeout:=1.0')
        with plant, ctl, sup:
            t0 = time.monotonic()
            while 'step 0' not in plant.output() and time.monotonic() - t0 < 60:
                time.sleep(0.1)
            time.sleep(0.5)
            plant.kill()
            codes = (ctl.wait(60), sup.wait(60))
            outs = (ctl.output(), sup.output())
    assert codes == (1, 1), outs
    for out in outs:
        assert 'no input for 1 s (input_timeout): the stepper is gone' in out


def test_a_second_stepper_on_the_domain_is_refused():
    """Plant A runs; plant B started on the same domain refuses to start a second run and
    says so (exit 1); A completes."""
    with ros_context() as ctx:
        peer = _controller_peer(ctx, until=lambda p: any(s[3] == RunState.DONE
                                                         for s in p.heard['run_status']))
        with _plant('-p', 'real_time_factor:=1.0', '-p', 'command_timeout:=120.0',
                    t_end=3.0) as a:
            spin_until(ctx, [peer], lambda: len(peer.heard['measurement']) > 10, timeout=180)
            with _plant() as b:
                # keep answering A while B starts (and refuses)
                spin_until(ctx, [peer], lambda: b.proc.poll() is not None or peer.finished,
                           timeout=180)
                code_b = b.wait(60)
                out_b = b.output()
            run(ctx, [peer], timeout=120)
            code_a = a.wait(60)
            out_a = a.output()
        meas_runs = {m[2] for m in peer.heard['measurement']}
        done = [s for s in peer.heard['run_status'] if s[3] == RunState.DONE]
        peer.node.destroy_node()
    assert code_b == 1 and 'another stepper (a second run) is on this domain' in out_b, out_b
    assert code_a == 0, out_a[-3000:]
    assert len(meas_runs) == 1 and done[0][2] in meas_runs and done[0][4] == 6000


def test_a_second_controller_on_the_domain_is_refused():
    """Plant, supervisor and controller run; a second controller refuses to answer the
    same run (or the plant stops the run naming the two command publishers)."""
    with ros_context():
        plant = _plant('-p', 'min_subscribers:=2', '-p', 'real_time_factor:=1.0', t_end=4.0)
        ctl = NodeProcess(_exe('pwa_controller', 'controller'), '--ros-args')
        sup = NodeProcess(_exe('mode_switch', 'supervisor'), '--ros-args')
        with plant, ctl, sup:
            t0 = time.monotonic()
            while 'step 0' not in plant.output() and time.monotonic() - t0 < 60:
                time.sleep(0.1)
            with NodeProcess(_exe('pwa_controller', 'controller'), '--ros-args',
                             '-r', '__node:=controller2') as ctl2:
                code2 = ctl2.wait(60)
                out2 = ctl2.output()
            code_p = plant.wait(60)
            out_p = plant.output()
    said = ('a second controller would answer the same run' in out2
            or 'a second controller (or another run) is on this domain' in out_p)
    assert said, (out2[-2000:], out_p[-2000:])
    assert code2 == 1 or code_p == 1
