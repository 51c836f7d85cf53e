"""Fault injection, bag side (issue 12): the real ``recorder`` executable
(install/pwa_bringup/lib/pwa_bringup/recorder) in an isolated ROS domain, fed by a scripted
peer. Whatever it hears -- absurd run_status, huge t, another run's messages, silence, a
signal -- it never crashes, always closes the bag with metadata.yaml, and the bag's
custom_data and ``analyze`` say complete: false with the reason unless the run's own stepper
said DONE with every step.

Needs the workspace built and sourced (``scripts/ws.sh test`` does both).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time

import pytest

from pwa_bringup.analyze import analyze_bag
from pwa_bringup.analyze import main as analyze_main
from pwa_bringup.bagio import bag_metadata, needs_reindex, read_arrays
from pwa_bringup.launcher import find_executable
from pwa_runtime.graph_testing import Peer, ros_context, run
from pwa_runtime.topics import TopicSpec, encode_cdr, lockstep_qos

RUN = 31337
DT = 5e-4
N = 400
# the contract layout (issue 12): k, t, run first
MEAS = TopicSpec('measurement', ('k', 't', 'run', 'x'), ('1', 's', '1', 'm'), '')
CMD = TopicSpec('command', ('k', 't', 'run', 'u'), ('1', 's', '1', '1'), '')
STATUS = TopicSpec('run_status', ('k', 't', 'run', 'state', 'steps', 'faults', 'wall_s'),
                   ('1', 's', '1', '1', '1', '1', 's'), '')


def _recorder(bag, log, *extra):
    try:
        exe = find_executable('pwa_bringup', 'recorder')
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced (scripts/ws.sh build; source '
                    f'install/setup.bash): {exc}')
    cmd = [exe, '--ros-args', '-p', f'bag:={bag}',
           '-p', 'topics:=[measurement,command,run_status,run_info]',
           '-p', 'expect:=[measurement,command]', '-p', 'flush_period:=0.05',
           # a burst of messages can take seconds to arrive on a loaded machine; the recorder
           # leaves as soon as every step is in
           '-p', 'done_grace:=30.0', '-p', 'first_input_timeout:=60.0', *extra]
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=os.environ.copy())


def _info(steps, run_id=RUN):
    from std_msgs.msg import String

    return String(data=json.dumps({'node': 'hydraulic_plant', 'run_id': run_id,
                                   'parameters': {'steps': steps, 'dt': DT},
                                   'topics': {'measurement': {'fields': list(MEAS.fields),
                                                              'units': list(MEAS.units)}}}))


def _feed(ctx, script, linger=1.0, timeout=60.0, proc=None):
    """Once the recorder listens, ``script(send)`` publishes; the peer stays until the
    recorder ``proc`` has exited (all delivered), or ``linger`` s without ``proc``."""
    from std_msgs.msg import String

    def start(p):
        info_pub = p.node.create_publisher(String, 'run_info', lockstep_qos(20))
        p.state['info_pub'] = info_pub

        def send(topic, payload):
            (info_pub if topic == 'run_info' else p.pubs[topic]).publish(payload)
        script(send)
        p.state['t_sent'] = time.monotonic()

    def until(p):
        if 't_sent' not in p.state:
            return False
        if proc is not None:
            return proc.poll() is not None
        return time.monotonic() - p.state['t_sent'] > linger

    peer = Peer(ctx, publish=('measurement', 'command', 'run_status'), start=start,
                until=until)
    run(ctx, [peer], timeout=timeout)
    peer.node.destroy_node()


def _steps(send, ks, run_id=RUN, t_of=lambda k: k * DT):
    for k in ks:
        send('measurement', encode_cdr(MEAS, [k, t_of(k), run_id, 1e-3 * k]))
        send('command', encode_cdr(CMD, [k, t_of(k), run_id, 0.1]))


def _status(state, steps, run_id=RUN, k=None):
    return encode_cdr(STATUS, [steps if k is None else k, steps * DT, run_id, state, steps,
                               0, 1.0])


def _run_recorder(tmp_path, script, *extra, signal_after=None, linger=3.0):
    bag = tmp_path / 'bag'
    log_path = tmp_path / 'recorder.log'
    with ros_context() as ctx, log_path.open('w') as log:
        proc = _recorder(bag, log, *extra)
        try:
            _feed(ctx, script, linger=linger,
                  proc=proc if signal_after is None else None)
            if signal_after is not None:
                proc.send_signal(signal_after)
            code = proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    return bag, code, log_path.read_text()


def _custom(bag):
    return bag_metadata(bag)['custom_data']


def test_a_whole_run_is_complete_in_the_bag_and_in_analyze(tmp_path):
    def script(send):
        send('run_info', _info(N))
        send('run_status', _status(0, 0, k=0))
        _steps(send, range(N))
        send('run_status', _status(1, N))

    bag, code, log = _run_recorder(tmp_path, script)
    assert code == 0, log
    c = _custom(bag)
    assert c['pwa.complete'] == 'true', c
    assert c['pwa.run_id'] == str(RUN) and c['pwa.steps'] == str(N) and c['pwa.state'] == 'DONE'
    res = analyze_bag(bag)
    assert res['complete'] and res['run_id'] == RUN and res['steps'] == N
    # as rosbag2 (Jazzy) writes it (issue 14): distro, type hashes, no empty chunk
    from mcap.reader import make_reader

    from pwa_bringup.bagio import typestore

    assert bag_metadata(bag)['ros_distro'] == 'jazzy'
    with open(bag / 'bag.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary.chunk_indexes
    assert all(c.message_start_time <= c.message_end_time < 2**63 - 1
               for c in summary.chunk_indexes)
    for ch in summary.channels.values():
        name = summary.schemas[ch.schema_id].name
        assert ch.metadata['topic_type_hash'] == typestore().hash_rihs01(name)
    assert sorted(f.name for f in bag.iterdir()) == ['bag.mcap', 'metadata.yaml']


def test_absurd_run_status_and_huge_t_never_crash_the_recorder(tmp_path):
    def script(send):
        send('run_info', _info(N))
        _steps(send, range(N // 2))
        for state, steps in ((math.nan, N), (1.0, math.inf), (3.0, N), (-1.0, N),
                             (1.0, math.nan)):
            send('run_status', encode_cdr(STATUS, [N, N * DT, RUN, state, steps, 0, 0]))
        # huge t (1e10 .. 1e11 s): beyond int64 ns; kept with the last good stamp
        _steps(send, range(N // 2, N), t_of=lambda k: 1e10 if k % 2 else 1e11)
        send('run_status', _status(1, N))

    bag, code, log = _run_recorder(tmp_path, script)
    assert code == 0, log
    assert not needs_reindex(bag)
    c = _custom(bag)
    assert c['pwa.invalid_status'] == '5' and c['pwa.bad_stamp'] == str(N)
    assert c['pwa.complete'] == 'true', c       # every step of the run, its own DONE
    arrays = read_arrays(bag)
    assert len(arrays['/measurement']) == N
    # a huge t is kept with the last good stamp the recorder had taken: that of step N/2 - 1,
    # or, when the run_status queue was drained first, the statuses' t = N dt (the order the
    # queues are drained in; 2 of 5 full-suite runs of session 4 saw the second)
    assert arrays['/measurement'].stamps_ns.max() in (round((N // 2 - 1) * DT * 1e9),
                                                      round(N * DT * 1e9))
    assert analyze_main([str(bag)]) == 0


def test_messages_of_another_run_are_rejected_and_counted(tmp_path):
    def script(send):
        send('run_info', _info(N))
        send('run_status', _status(0, 0, k=0))       # binds the recorder to RUN
        for k in range(N):
            _steps(send, [k])
            if k % 4 == 0:
                _steps(send, [k], run_id=RUN + 1)      # a second run on the same domain
        send('run_status', _status(1, N, run_id=RUN + 1))   # its DONE ends nothing here
        send('run_status', _status(1, N))

    bag, code, log = _run_recorder(tmp_path, script)
    assert code == 0, log
    c = _custom(bag)
    # how many of the other run's messages were taken before the bag closed depends on the
    # order the queues are drained in; none of them is in the bag
    assert 1 <= int(c['pwa.rejected_other_run']) <= 2 * N // 4 + 1
    assert c['pwa.complete'] == 'true', c
    arrays = read_arrays(bag)
    for topic in ('/measurement', '/command'):
        assert len(arrays[topic]) == N and set(arrays[topic]['run']) == {RUN}
    assert set(arrays['/run_status']['run']) == {RUN}


def test_a_foreign_done_alone_leaves_the_run_incomplete(tmp_path):
    def script(send):
        send('run_info', _info(N))
        send('run_status', _status(0, 0, k=0))
        _steps(send, range(N))
        send('run_status', _status(1, N, run_id=RUN + 7))

    bag, code, log = _run_recorder(tmp_path, script, '-p', 'input_timeout:=2.0')
    assert code == 1, log                           # left on input silence, not on that DONE
    c = _custom(bag)
    assert c['pwa.complete'] == 'false'
    assert c['pwa.reason'].startswith(f'no DONE run_status of run {RUN}')
    assert 'input_timeout' in c['pwa.reason']


def test_input_silence_closes_the_bag_incomplete(tmp_path):
    def script(send):
        send('run_info', _info(12000))
        _steps(send, range(N))                       # then the stepper goes silent

    bag, code, log = _run_recorder(tmp_path, script, '-p', 'input_timeout:=2.0')
    assert code == 1, log
    assert 'no input for 2 s (input_timeout)' in log
    assert not needs_reindex(bag)
    c = _custom(bag)
    assert c['pwa.complete'] == 'false' and c['pwa.steps'] == '12000'
    res = analyze_bag(bag)
    assert not res['complete'] and res['steps'] == 12000
    assert 'cut short' in res['reason']


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_signal_mid_run_closes_the_bag_incomplete(tmp_path, sig):
    def script(send):
        send('run_info', _info(12000))
        _steps(send, range(N))

    bag, code, log = _run_recorder(tmp_path, script, signal_after=sig)
    assert code == 130, log
    assert not needs_reindex(bag)
    c = _custom(bag)
    assert c['pwa.complete'] == 'false' and 'recorder stopped: signal' in c['pwa.reason']
    out = tmp_path / 'a.json'
    assert analyze_main([str(bag), '--json', str(out)]) == 0
    d = json.loads(out.read_text())
    assert d['complete'] is False and d['steps'] == 12000 and 'cut short' in d['reason']
    # the steps come from run_info, never from the measurements (those delivered before the
    # signal: all of them on an idle machine)
    assert 1 <= d['messages']['/measurement'] <= N


def test_sigkill_leaves_a_bag_that_analyses_incomplete_and_untouched(tmp_path):
    def script(send):
        send('run_info', _info(12000))
        _steps(send, range(N))

    bag, code, log = _run_recorder(tmp_path, script, signal_after=signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert needs_reindex(bag)
    before = {f.name: f.read_bytes() for f in bag.iterdir()}
    res = analyze_bag(bag)
    assert res['salvaged'] and not res['complete'] and 'cut short' in res['reason']
    assert res['steps'] == 12000 and 0 <= res['messages'].get('/measurement', 0) <= N
    assert {f.name: f.read_bytes() for f in bag.iterdir()} == before
