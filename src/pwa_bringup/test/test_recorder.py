"""The recorder as a real process: every message lands in the bag; SIGTERM closes it cleanly,
SIGKILL leaves a bag that re-indexes with everything flushed before the kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pwa_bringup.bagio import bag_counts, needs_reindex, read_arrays
from pwa_bringup.recorder import f64_head
from pwa_runtime.graph_testing import Peer, ros_context, run
from pwa_runtime.topics import TopicSpec, encode_cdr

DT = 5e-4
N = 500
RUN = 99
# the contract layout (issue 12): k, t, run first
MEASUREMENT = TopicSpec('measurement', ('k', 't', 'run', 'x', 'x_dot', 'p_a', 'p_b', 'p_l',
                                        'f_l', 'spool'), ('1', 's', '1') + ('',) * 7, '')
RUN_STATUS = TopicSpec('run_status', ('k', 't', 'run', 'state', 'steps', 'faults', 'wall_s'),
                       ('1', 's', '1', '1', '1', '1', 's'), '')


def _start_recorder(bag, *extra):
    cmd = [sys.executable, '-m', 'pwa_bringup.recorder', '--ros-args', '-p', f'bag:={bag}',
           '-p', 'expect:=[measurement]', '-p', 'topics:=[measurement,run_status]',
           '-p', 'flush_period:=0.05', *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=os.environ.copy())


def _publish(ctx, n, status=False, timeout=60.0):
    """Publish n measurements once the recorder listens; optionally the end of the run."""
    def start(p):
        for k in range(n):
            p.send('measurement', encode_cdr(MEASUREMENT, [k, k * DT, RUN, 1e-3 * k, 0, 0, 0,
                                                           0, 0, 0]))
        if status:
            p.send('run_status', encode_cdr(RUN_STATUS, [n, n * DT, RUN, 1, n, 0, 0.5]))
        p.state['t_sent'] = time.monotonic()

    peer = Peer(ctx, publish=('measurement', 'run_status'), start=start,
                until=lambda p: 't_sent' in p.state and time.monotonic() - p.state['t_sent'] > 1.0)
    run(ctx, [peer], timeout=timeout)
    peer.node.destroy_node()


def test_cdr_head_reads_k_and_t():
    assert f64_head(encode_cdr(MEASUREMENT, [7, 7 * DT, RUN, 1, 2, 3, 4, 5, 6, 7])) \
        == (7.0, 7 * DT)


def test_end_of_run_closes_the_bag_with_every_message(tmp_path):
    bag = tmp_path / 'bag'
    with ros_context() as ctx:
        proc = _start_recorder(bag)
        try:
            _publish(ctx, N, status=True)
            out, _ = proc.communicate(timeout=30)
        finally:
            proc.kill()
    assert proc.returncode == 0, out
    assert not needs_reindex(bag)
    assert bag_counts(bag) == {'/measurement': N, '/run_status': 1}
    arr = read_arrays(bag)['/measurement']
    np.testing.assert_array_equal(arr['k'], np.arange(N))
    np.testing.assert_array_equal(arr.stamps_ns, np.round(np.arange(N) * DT * 1e9))


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGKILL])
def test_signal_leaves_a_bag_that_opens(tmp_path, sig):
    bag = tmp_path / 'bag'
    with ros_context() as ctx:
        proc = _start_recorder(bag)
        try:
            _publish(ctx, N)          # waits 1 s after sending: flushed (0.05 s period)
            proc.send_signal(sig)
            out, _ = proc.communicate(timeout=30)
        finally:
            proc.kill()
    assert proc.returncode == (130 if sig == signal.SIGTERM else -signal.SIGKILL), out
    assert needs_reindex(bag) == (sig == signal.SIGKILL)   # SIGTERM: closed cleanly
    arr = read_arrays(bag)['/measurement']                 # a salvaged copy after SIGKILL
    np.testing.assert_array_equal(arr['k'], np.arange(N))
    assert needs_reindex(bag) == (sig == signal.SIGKILL)   # reading never modifies it
