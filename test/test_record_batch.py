"""Batched recording (issue 16, pwa_runtime.batching): the nodes hand the recorder their
messages in batches, the recorder writes back the bag per-message recording writes.

* E.4.1 (0.5 s, same seed and run id) recorded per message, batched, and batched in one
  process (--composed, with intra-process delivery and with every message through DDS):
  the bags hold the same messages byte for byte, with the same
  stamps, in the same order (rosbags' Reader iteration order); the batched recorder took a
  few dozen messages instead of ~4 per step.
* The controller SIGKILLed mid-run of a batched graph: the bag is closed, says complete:
  false with a reason, and holds gap-free prefixes; the commands lost are at most the
  controller's open batch.
* Batches that do not decode (or name a topic the bag does not record) are counted in the
  bag's custom_data, never crash the recorder, and the run is still complete.

Needs the workspace built and sourced (``scripts/ws.sh test`` does both).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from pwa_bringup.bagio import bag_counts, bag_metadata, needs_reindex, read_arrays
from pwa_bringup.launcher import (
    find_executable,
    run_dir_of,
    scenario_parameters,
    write_params_file,
)
from pwa_runtime.batch import encode_batch
from pwa_runtime.batching import BATCH_DEPTH, BATCH_TOPIC
from pwa_runtime.testing import isolated_ros_domain
from pwa_runtime.topics import RUN_STATUS, decode_cdr, encode_cdr, lockstep_qos

RUN_ID = 4242424242
BATCH = 37            # not a divisor of the 1000 steps: the last batch is a partial one
LOCKSTEP = ('/measurement', '/setpoint', '/command', '/clock')


def _exe(pkg, name):
    try:
        return find_executable(pkg, name)
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced (scripts/ws.sh build; source '
                    f'install/setup.bash): {exc}')


def _messages(bag: Path) -> list[tuple[str, int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        return [(c.topic, stamp, bytes(raw)) for c, stamp, raw in r.messages()]


def _without_wall(raw: bytes) -> tuple:
    d = decode_cdr(RUN_STATUS, raw, allow_nonfinite=True)
    return tuple(float(v) for f, v in zip(RUN_STATUS.fields, d) if f != 'wall_s')


def _recorder_messages(run_dir: Path) -> int:
    m = re.search(r'\[recorder\]: spin \(\w+\): .*?, (\d+) messages',
                  (run_dir / 'recorder.log').read_text())
    assert m, (run_dir / 'recorder.log').read_text()[-2000:]
    return int(m.group(1))


def test_batched_bag_equals_the_per_message_bag(tmp_path):
    scenario = _exe('pwa_bringup', 'scenario')
    bags = {}
    for mode, extra in (('per-message', ['--record-batch', '0']),
                        ('batched', ['--record-batch', str(BATCH)]),
                        ('composed', ['--record-batch', str(BATCH), '--composed']),
                        ('composed-dds', ['--record-batch', str(BATCH), '--composed',
                                          '--intra-process', 'off'])):
        bag = tmp_path / mode
        with isolated_ros_domain():
            p = subprocess.run([scenario, 'e41', '--bag', str(bag), '--t-end', '0.5',
                                '--seed', '7', '--run-id', str(RUN_ID), *extra],
                               capture_output=True, text=True, timeout=300,
                               env=os.environ.copy())
        assert p.returncode == 0, p.stderr[-3000:]
        run = json.loads((run_dir_of(bag) / 'run.json').read_text())
        assert run['complete'] is True and run['steps'] == 1000, run
        c = bag_metadata(bag)['custom_data']
        assert c['pwa.complete'] == 'true' and c['pwa.batch_unreadable'] == '0', c
        bags[mode] = bag
    a = _messages(bags['per-message'])
    # one process: the last batches before leaving; intra-process delivery or DDS alike
    for other in ('batched', 'composed', 'composed-dds'):
        b = _messages(bags[other])
        assert [(t, s) for t, s, _ in a] == [(t, s) for t, s, _ in b], other   # and order
        for (topic, _s, ra), (_t, _s2, rb) in zip(a, b):
            if topic in LOCKSTEP:
                assert ra == rb, (other, topic)
            elif topic == '/run_status':
                assert _without_wall(ra) == _without_wall(rb), other
    for topic in LOCKSTEP:
        assert sum(t == topic for t, _, _ in a) == 1000, topic
    # within a step the order is the publication order: measurement, /clock, setpoint,
    # command (RecordBook.RANK), in both bags
    rank = {'/measurement': 0, '/clock': 1, '/setpoint': 2, '/command': 3}
    key = [(s, rank[t]) for t, s, _ in a if t in rank]
    assert key == sorted(key)
    # the per-step deliveries to the recorder are gone: 4 topics x 1000 steps per message
    # (the spin loop counts what it takes itself, not what an executor pass takes), ~3 x
    # 1000 / 37 batches (+ run_info, run_status) batched
    n_per_message = _recorder_messages(run_dir_of(bags['per-message']))
    n_batched = _recorder_messages(run_dir_of(bags['batched']))
    assert n_per_message >= 3500, n_per_message
    assert n_batched <= 3 * (1000 // BATCH + 1) + 10, n_batched


def test_controller_killed_mid_run_loses_at_most_its_open_batch(tmp_path):
    params = scenario_parameters('e41')
    params['hydraulic_plant']['command_timeout'] = 1.0
    for node in ('hydraulic_plant', 'supervisor', 'controller', 'recorder'):
        params[node]['record_batch'] = BATCH
    pfile = write_params_file(params, tmp_path / 'params.yaml')
    bag = tmp_path / 'bag'
    exes = [('pwa_bringup', 'recorder'), ('mode_switch', 'supervisor'),
            ('pwa_controller', 'controller'), ('pwa_plant', 'hydraulic_plant')]
    procs = {}
    with isolated_ros_domain():
        try:
            for p, e in exes:
                cmd = [_exe(p, e), '--ros-args', '--params-file', str(pfile),
                       '-p', f'run_id:={RUN_ID}']
                if e == 'recorder':
                    cmd += ['-p', f'bag:={bag}']
                with (tmp_path / f'{e}.log').open('w') as log:
                    procs[e] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                env=os.environ.copy())
            plant_log = tmp_path / 'hydraulic_plant.log'
            t_end = time.monotonic() + 90
            while time.monotonic() < t_end and 'step 0' not in plant_log.read_text():
                time.sleep(0.1)
            assert 'step 0' in plant_log.read_text(), plant_log.read_text()
            time.sleep(2.0)                               # the run is under way
            procs['controller'].send_signal(signal.SIGKILL)
            assert procs['controller'].wait(10) == -signal.SIGKILL
            codes = {e: procs[e].wait(60) for _, e in exes if e != 'controller'}
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.kill()
    assert codes == {'recorder': 0, 'supervisor': 0, 'hydraulic_plant': 1}, codes
    assert not needs_reindex(bag)                         # closed by the recorder
    c = bag_metadata(bag)['custom_data']
    assert c['pwa.complete'] == 'false' and c['pwa.reason'], c
    assert c['pwa.state'] == 'ABORTED' and c['pwa.batch_unreadable'] == '0', c
    arrays = read_arrays(bag)
    steps = int(arrays['/run_status']['steps'][-1])     # steps integrated (commands 0..-1)
    assert steps > 2 * BATCH, steps
    # the stepper and the supervisor flushed at the end: every step they published
    np.testing.assert_array_equal(arrays['/measurement']['k'], np.arange(steps + 1))
    np.testing.assert_array_equal(arrays['/setpoint']['k'], np.arange(steps + 1))
    assert bag_counts(bag)['/clock'] == steps + 1
    # the controller answered steps 0 .. steps-1; the bag holds a gap-free prefix of those,
    # whole batches only, and misses at most the open one
    k_cmd = np.asarray(arrays['/command']['k'])
    m = len(k_cmd)
    np.testing.assert_array_equal(k_cmd, np.arange(m))
    assert m % BATCH == 0 and m <= steps + 1 and steps - m < BATCH, (steps, m)


def test_batches_that_do_not_decode_are_counted_never_fatal(tmp_path):
    import test_faults_bags as fb
    from std_msgs.msg import UInt8MultiArray

    from pwa_runtime.graph_testing import Peer, ros_context, run

    bag = tmp_path / 'bag'
    log_path = tmp_path / 'recorder.log'
    n = 120
    topics = ('/measurement', '/command', '/nowhere')

    def entries(ks):
        out = []
        for k in ks:
            out.append((0, 0, encode_cdr(fb.MEAS, [k, k * fb.DT, fb.RUN, 1e-3 * k])))
            out.append((1, 0, encode_cdr(fb.CMD, [k, k * fb.DT, fb.RUN, 0.1])))
        return out

    good = encode_batch(topics, entries(range(n)))
    garbage = [b'\x00\x01\x00\x00' + b'\xff' * 40,            # no label, absurd counts
               good[:-7],                                      # cut short
               b'\x01\x00\x00\x00' + good[4:],                 # big-endian header
               encode_batch(topics, [(2, 0, b'\x00' * 12)])]   # a topic not recorded

    def start(p):
        pub = p.state['batch']
        p.state['info'].publish(fb._info(n))
        for raw in garbage:
            pub.publish(raw)
        pub.publish(encode_batch(topics, entries(range(n))[:n]))        # steps 0 .. n/2-1
        pub.publish(encode_batch(topics, entries(range(n // 2, n))))    # the rest
        p.send('run_status', fb._status(1, n))
        p.state['t_sent'] = time.monotonic()

    with ros_context() as ctx, log_path.open('w') as log:
        proc = fb._recorder(bag, log, '-p', 'record_batch:=1')
        try:
            from std_msgs.msg import String

            peer = Peer(ctx, publish=('run_status',), start=start,
                        ready=lambda p: p.state['batch'].get_subscription_count() >= 1,
                        until=lambda p: 't_sent' in p.state and proc.poll() is not None)
            peer.state['batch'] = peer.node.create_publisher(UInt8MultiArray, BATCH_TOPIC,
                                                             lockstep_qos(BATCH_DEPTH))
            peer.state['info'] = peer.node.create_publisher(String, 'run_info',
                                                            lockstep_qos(20))
            run(ctx, [peer], timeout=90)
            peer.node.destroy_node()
            code = proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    log = log_path.read_text()
    assert code == 0, log
    c = bag_metadata(bag)['custom_data']
    assert c['pwa.batch_unreadable'] == '3' and c['pwa.batch_unknown_topic'] == '1', c
    assert c['pwa.complete'] == 'true', c
    arrays = read_arrays(bag)
    np.testing.assert_array_equal(arrays['/measurement']['k'], np.arange(n))
    np.testing.assert_array_equal(arrays['/command']['k'], np.arange(n))
    assert 'Traceback' not in log
