"""The generic StepperNode in a private ROS domain: a plant model that fails mid-run ends
the run ABORTED with the reason (it never crashes the node), and the run id is on every
message (issue 12)."""

from __future__ import annotations

import time

import pytest

from pwa_runtime.graph_testing import Peer, ros_context, run
from pwa_runtime.params import Param, ParamTable
from pwa_runtime.stepper import STEPPER_PARAMS, StepperNode
from pwa_runtime.topics import RunState, command_topic, encode_cdr, lockstep_topic

DT = 1e-3
MEAS = lockstep_topic('measurement', ('x',), ('m',), 'x of an integrator', ranges=((-1, 1),))
CMD = command_topic((-1.0, 1.0))


class Integrator:
    """x_dot = u; its model 'fails' (FloatingPointError) at step ``fail_at``."""

    def __init__(self, fail_at):
        self.x, self.k, self.fail_at = 0.0, 0, fail_at

    def step(self, u, dt):
        if self.k == self.fail_at:
            raise FloatingPointError(f'state x overflowed at step {self.k}')
        self.x += u * dt
        self.k += 1

    def measure(self):
        return [self.x]


class IntegratorNode(StepperNode):
    PARAMS_TABLE = ParamTable('integrator', (
        Param('t_end', 0.02, 's', 'run length', range=(1e-3, 10.0)),
        Param('dt', DT, 's', 'period', range=(1e-5, 0.1)),
        Param('min_subscribers', 1, '1', 'subscribers', range=(0, 8)),
        *STEPPER_PARAMS))
    MEASUREMENT_SPEC = MEAS
    COMMAND_SPEC = CMD

    def build_plant(self, p):
        return Integrator(fail_at=7)


def test_a_failing_model_ends_the_run_aborted_with_the_reason():
    def react(p, topic, labels, data):
        if topic == 'measurement':
            p.send('command', encode_cdr(CMD, [data[0], data[1], data[2], 0.5, 0.5, 0]))

    with ros_context() as ctx:
        node = IntegratorNode(ctx, ['--ros-args', '-p', 'linger:=0.2', '-p', 'run_id:=31'])
        peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    react=react)
        run(ctx, [node, peer], timeout=60)
        status = peer.heard['run_status'][-1]
        meas = peer.heard['measurement']
        code = node.exit_code
        node.node.destroy_node()
        peer.node.destroy_node()
    assert code == 1
    assert status[2] == 31 and status[3] == RunState.ABORTED and status[4] == 7
    assert [m[2] for m in meas] == [31.0] * 8          # the given run id, on every message
    assert [m[0] for m in meas] == list(range(8))


class Runaway(Integrator):
    """A model whose state leaves the measurement's range (|x| <= 1) at step 4."""

    def measure(self):
        return [1e308 if self.k >= 4 else self.x]


class RunawayNode(IntegratorNode):
    def build_plant(self, p):
        return Runaway(fail_at=10 ** 9)


@pytest.mark.parametrize('rtf', [0.0, 0.5])
def test_a_measurement_outside_its_range_is_never_published(rtf):
    """Unpaced and paced (where the step is made ahead of its due time, when its command
    is in): the run ends ABORTED at step 4 and the absurd value never goes out."""
    def react(p, topic, labels, data):
        if topic == 'measurement':
            p.send('command', encode_cdr(CMD, [data[0], data[1], data[2], 0.5, 0.5, 0]))

    with ros_context() as ctx:
        node = RunawayNode(ctx, ['--ros-args', '-p', 'linger:=0.2',
                                 '-p', f'real_time_factor:={rtf}'])
        peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    react=react)
        run(ctx, [node, peer], timeout=60)
        status = peer.heard['run_status'][-1]
        meas = peer.heard['measurement']
        code = node.exit_code
        node.node.destroy_node()
        peer.node.destroy_node()
    assert code == 1 and status[3] == RunState.ABORTED and status[4] == 4
    assert len(meas) == 4 and all(abs(m[3]) <= 1 for m in meas)


def test_start_gate_counts_named_participants_not_any_subscriber():
    """participants: [controller]: a subscriber named otherwise (a `ros2 topic echo`) does
    not start the run; the start timeout names the missing participant."""
    with ros_context() as ctx:
        node = IntegratorNode(ctx, ['--ros-args', '-p', 'participants:=[controller]',
                                    '-p', 'start_timeout:=1.5', '-p', 'linger:=0.2'])
        echo = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    name='echo')
        run(ctx, [node, echo], timeout=60)
        status = echo.heard['run_status'][-1]
        n_meas = len(echo.heard['measurement'])
        node.node.destroy_node()
        echo.node.destroy_node()
    assert node.exit_code == 1 and status[3] == RunState.ABORTED and n_meas == 0


def test_use_sim_time_is_an_ordinary_parameter():
    with ros_context() as ctx:
        a = IntegratorNode(ctx, ['--ros-args'])
        b = IntegratorNode(ctx, ['--ros-args', '-p', 'use_sim_time:=true'], name='b')
        assert a.node.get_parameter('use_sim_time').value is False
        assert b.node.get_parameter('use_sim_time').value is True
        a.node.destroy_node()
        b.node.destroy_node()


def test_qos_of_every_lockstep_endpoint_can_be_overridden():
    from rclpy.qos import DurabilityPolicy

    with ros_context() as ctx:
        n = IntegratorNode(ctx, ['--ros-args', '-p',
                                 'qos_overrides./measurement.publisher.durability:=volatile',
                                 '-p', 'qos_overrides./command.subscription.depth:=10'])
        assert n.pub_meas.qos_profile.durability == DurabilityPolicy.VOLATILE
        assert n.sub_cmd.qos_profile.depth == 10
        assert n.pub_status.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        n.node.destroy_node()


def test_a_paced_run_keeps_to_the_factor_and_reports_its_lateness():
    """real_time_factor 0.5 at dt = 1 ms: step k never goes out before 2k ms after step 0
    (pacing waits for the due time, and the spin loop wakes at it), its measurement is made
    when its command is in (ahead of the due time: at the due time only the publish is
    left), and the stepper's end-of-run run_info carries the lateness record of every step."""
    import time

    sent, made = {}, []

    def react(p, topic, labels, data):
        if topic == 'measurement':
            sent[int(data[0])] = time.monotonic()
            p.send('command', encode_cdr(CMD, [data[0], data[1], data[2], 0.0, 0.0, 0]))

    class Timed(Integrator):
        def measure(self):
            made.append(time.monotonic())
            return super().measure()

    class Steady(IntegratorNode):
        def build_plant(self, p):
            return Timed(fail_at=-1)

    from std_msgs.msg import String

    with ros_context() as ctx:
        node = Steady(ctx, ['--ros-args', '-p', 't_end:=0.05', '-p', 'real_time_factor:=0.5',
                            '-p', 'linger:=0.2', '-p', 'run_id:=32'])
        peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    react=react)
        infos = []
        sub = peer.node.create_subscription(String, 'run_info', lambda m: infos.append(m.data),
                                            10)
        run(ctx, [node, peer], timeout=60)
        timing = node.timing()
        wall0, code = node._wall0, node.exit_code
        node.node.destroy_node()
        peer.node.destroy_node()
        del sub
    assert code == 0 and sorted(sent) == list(range(50))
    # never early: step k is heard (after it went out) no sooner than its due time, 2 k ms
    # after step 0 (one monotonic clock: the peer runs in this process)
    late = [sent[k] - (wall0 + 2e-3 * k) for k in range(50)]
    assert min(late) >= 0.0, min(late)
    # one measurement per step, in order; the peer answers within the same millisecond, so
    # (on any but a stalled machine) most steps are made before they are due
    assert len(made) == 50
    ahead = [made[k] < wall0 + 2e-3 * k for k in range(1, 50)]
    assert sum(ahead) >= 25, sum(ahead)
    pace = timing['pacing']
    assert pace['steps'] == 50 and pace['period_us'] == 2000.0
    assert 0 <= pace['misses'] <= 50 and pace['median_us'] >= 0.0
    assert pace['worst_us'] >= pace['p99_us'] >= pace['median_us']
    # step 49 is due 98 ms after step 0; the run ends when its command is in
    assert timing['start_s'] >= 0 and timing['run_s'] >= 49 * 2e-3


def test_clock_first_publishes_clock_k_before_measurement_k():
    """``clock_first`` (for ``ros2 bag record --use-sim-time``): /clock k goes out before
    measurement k; by default after it, off the lockstep chain; not at all while no reader
    is matched to /clock (volatile: nobody would ever get that sample)."""
    order = []

    class Spy:
        def __init__(self, name, readers=1):
            self.name = name
            self.readers = readers

        def publish(self, raw):
            order.append(self.name)

        def get_subscription_count(self):
            return self.readers

    with ros_context() as ctx:
        for first, readers, want in ((False, 1, ['measurement', 'clock']),
                                     (True, 1, ['clock', 'measurement']),
                                     (False, 0, ['measurement']), (True, 0, ['measurement'])):
            n = IntegratorNode(ctx, ['--ros-args', '-p', f'clock_first:={str(first).lower()}'])
            n.pub_meas, n.pub_clock = Spy('measurement'), Spy('clock', readers)
            order.clear()
            n._publish_step()
            assert order == want, (first, readers)
            n.node.destroy_node()


def _spin_counted(ctx, parts, **spin_kw):
    """Spin ``parts`` to their end with one executor pass only (at the start: it would take
    messages the counts below expect the loop to take), destroy their nodes, return the
    loop's SpinStats."""
    from pwa_runtime.node import SpinStats

    st = SpinStats()
    try:
        run(ctx, parts, timeout=30, stats=st, service_period=3600, **spin_kw)
    finally:
        for p in parts:
            p.node.destroy_node()
    return st


def test_a_subscription_a_participant_does_not_wait_on_is_still_taken_every_pass():
    """spin() with ``waits()``: the loop wakes only for the subscriptions named, and takes
    the others on every pass (the controller's early input), none lost, in order."""

    def send_all(p):
        for i in range(5):
            p.send('a', encode_cdr(MEAS, [float(i), i * DT, 1.0, 0.0]))
        p.send('b', encode_cdr(MEAS, [0.0, 0.0, 1.0, 0.0]))

    with ros_context() as ctx:
        listener = Peer(ctx, listen=('a', 'b'), name='listener',
                        until=lambda p: len(p.heard['a']) >= 5 and len(p.heard['b']) >= 1)
        sub_b = listener.fast[1][0]
        listener.waits = lambda: {sub_b}
        t0 = time.monotonic()   # after the executor's one pass (service_period below)
        sender = Peer(ctx, publish=('a', 'b'), start=send_all, name='sender',
                      ready=lambda p: time.monotonic() > t0 + 0.2,
                      until=lambda p: listener.finished)
        st = _spin_counted(ctx, [listener, sender])
    heard = [int(m[0]) for m in listener.heard['a']]
    assert heard == [0, 1, 2, 3, 4] and len(listener.heard['b']) == 1
    assert st.messages == 6 and st.wakeups == 1   # woken by b alone; a taken on passes


@pytest.mark.parametrize('intra_process', [False, True])
def test_a_composed_loop_takes_an_output_of_one_participant_in_the_same_pass(intra_process):
    """Two participants in one loop answering each other (a chain, as composed runs it).
    Through DDS: what the first publishes in a pass is taken by the second in that pass, so
    a round trip costs one wait, not two. Intra-process (pwa_runtime.intra): the chain runs
    on its own messages, no DDS write at all, and the loop waits only every few ms (every
    message still heard once, in order)."""

    n = 50

    def answer(topic):
        def react(p, _topic, _labels, data):
            if int(data[0]) < n:
                p.send(topic, encode_cdr(MEAS, [data[0] + (topic == 'b'), 0.0, 1.0, 0.0]))
        return react

    with ros_context() as ctx:
        t0 = time.monotonic()   # after the executor's one pass (service_period below)
        first = Peer(ctx, listen=('b',), publish=('a',), react=answer('a'), name='first',
                     until=lambda p: len(p.heard['b']) > n)
        second = Peer(ctx, listen=('a',), publish=('b',), react=answer('b'), name='second',
                      ready=lambda p: time.monotonic() > t0 + 0.2,
                      start=lambda p: p.send('b', encode_cdr(MEAS, [0.0, 0.0, 1.0, 0.0])),
                      until=lambda p: first.finished)
        st = _spin_counted(ctx, [first, second], intra_process=intra_process)
    got = [int(m[0]) for m in first.heard['b']]
    assert got == list(range(n + 1))
    assert [int(m[0]) for m in second.heard['a']] == list(range(n))
    assert st.messages == 2 * n + 1, st.messages
    if intra_process:
        assert st.intra_process == {'local_messages': 2 * n + 1, 'dds_copies_sent': 0,
                                    'dds_copies_dropped': 0}, st.intra_process
        assert st.wakeups <= 3, st.wakeups
    else:
        assert st.intra_process is None and st.wakeups <= n + 2, st.wakeups


def test_a_teardown_that_hangs_holding_the_gil_still_ends_with_the_stacks():
    """A destroy_node that blocks in a C call holding the GIL (libc sleep through
    ctypes.PyDLL): the Python guard cannot run, faulthandler's watchdog can; the process
    leaves with exit code 1 soon after, its stack in stderr, instead of waiting for the
    launcher's SIGKILL."""
    import subprocess
    import sys

    script = ('import ctypes, types\n'
              'from pwa_runtime.node import teardown\n'
              'libc = ctypes.PyDLL(None)\n'
              'node = types.SimpleNamespace(destroy_node=lambda: libc.sleep(60))\n'
              'teardown([types.SimpleNamespace(node=node)], None, 0, timeout=0.5)\n'
              'print("returned")\n')
    t0 = time.monotonic()
    hung = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                          timeout=30)
    took = time.monotonic() - t0
    assert hung.returncode == 1 and 'returned' not in hung.stdout, hung
    assert 0.5 < took < 15, took
    assert 'Timeout' in hung.stderr and 'in <lambda>' in hung.stderr, hung.stderr


def test_a_teardown_that_hangs_leaves_with_the_exit_code_and_the_stacks():
    """pwa_runtime.node.teardown in a real process whose destroy_node never returns: the
    process leaves after the timeout with the run's exit code (not a launcher SIGKILL) and
    says where its threads were; a teardown that returns leaves nothing behind."""
    import subprocess
    import sys

    script = ('import time, types\n'
              'from pwa_runtime.node import teardown\n'
              'node = types.SimpleNamespace(destroy_node=lambda: time.sleep({s}))\n'
              'teardown([types.SimpleNamespace(node=node)], None, 3, timeout=0.5)\n'
              'print("returned")\n')
    t0 = time.monotonic()
    hung = subprocess.run([sys.executable, '-c', script.format(s=60)], capture_output=True,
                          text=True, timeout=30)
    took = time.monotonic() - t0
    assert hung.returncode == 3 and 'returned' not in hung.stdout and took < 20
    assert 'the DDS teardown (destroy_node, shutdown) took more than 0.5 s' in hung.stderr
    assert 'in <lambda>' in hung.stderr   # the stack of the hanging call
    quick = subprocess.run([sys.executable, '-c', script.format(s=0)], capture_output=True,
                           text=True, timeout=30)
    assert quick.returncode == 0 and quick.stdout.strip() == 'returned', quick.stderr


def test_the_busy_wait_holds_only_while_the_run_goes_unpaced():
    """``spin_wait`` is what the spin loop polls for: the parameter during an unpaced run,
    0 before it, after it and while paced (a paced stepper waits for the wall clock)."""
    with ros_context() as ctx:
        node = IntegratorNode(ctx, ['--ros-args', '-p', 'spin_wait:=0.002'])
        try:
            assert node.spin_wait == 0.0              # waiting for the other nodes
            node.state = 'running'
            assert node.spin_wait == 0.002
            node.pacer = object()                     # real_time_factor > 0
            assert node.spin_wait == 0.0
            node.pacer = None
            node.state = 'linger'
            assert node.spin_wait == 0.0
        finally:
            node.node.destroy_node()


def test_the_teardown_puts_every_thread_of_the_process_on_one_cpu():
    """teardown moves each thread of the process, not only the calling one, onto the lowest
    CPU of the process's set before the DDS participant goes (``_one_cpu``)."""
    import os
    import subprocess
    import sys

    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip('one CPU: nothing to move')
    script = ('import os, threading, types\n'
              'from pwa_runtime.node import teardown\n'
              'stop = threading.Event()\n'
              'ts = [threading.Thread(target=stop.wait) for _ in range(3)]\n'
              '[t.start() for t in ts]\n'
              'seen = []\n'
              'def destroy():\n'
              '    seen.extend(os.sched_getaffinity(int(t))\n'
              '                for t in os.listdir("/proc/self/task"))\n'
              'node = types.SimpleNamespace(destroy_node=destroy)\n'
              'teardown([types.SimpleNamespace(node=node)], None, 0, timeout=30,\n'
              '         last_resort=False)\n'
              'stop.set()\n'
              'print(len(seen), sorted({min(a) for a in seen}), max(len(a) for a in seen))\n')
    out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split(maxsplit=1)
    assert int(out[0]) >= 4                      # the main thread, the guard, the three
    assert out[1].strip() == f'[{min(os.sched_getaffinity(0))}] 1', out
