"""rosbag2 write/read/reindex round trips (pwa_bringup.bagio), a real SIGKILL included."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from pwa_bringup.bagio import (
    BagWriter,
    bag_counts,
    iter_raw,
    needs_reindex,
    read_arrays,
    reindex,
    run_dir,
    storage_of,
)
from pwa_runtime.topics import from_msg, lockstep_topic, to_msg

SPEC = lockstep_topic('measurement', ('x', 'f_l'), ('m', 'N'), 'test')


def _write(path, storage, n, close=True):
    w = BagWriter(path, storage=storage, flush_period=1e9)
    w.add_topic('measurement', SPEC.msg_type)
    for k in range(n):
        w.write('measurement', k * 500_000, serialize_message(
            to_msg(SPEC, [k, k * 5e-4, 1, 1e-3 * k, -2.0 * k])))
    if close:
        w.close()
    return w


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_roundtrip_closed_bag(tmp_path, storage):
    bag = tmp_path / 'bag'
    _write(bag, storage, 50)
    assert storage_of(bag) == storage and not needs_reindex(bag)
    assert bag_counts(bag) == {'measurement': 50}
    arr = read_arrays(bag)['measurement']
    assert arr.fields == SPEC.fields and len(arr) == 50
    np.testing.assert_array_equal(arr['k'], np.arange(50))
    np.testing.assert_array_equal(arr['f_l'], -2.0 * np.arange(50))
    np.testing.assert_array_equal(arr.stamps_ns, np.arange(50) * 500_000)


def test_mcap_opens_with_independent_reader(tmp_path):
    from mcap.reader import make_reader

    bag = tmp_path / 'bag'
    _write(bag, 'mcap', 20)
    with open(bag / 'bag.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count == 20
    assert [c.topic for c in summary.channels.values()] == ['measurement']


_CHILD = textwrap.dedent('''
    import sys, time
    from rclpy.serialization import serialize_message
    from pwa_bringup.bagio import BagWriter
    from pwa_runtime.topics import lockstep_topic, to_msg
    spec = lockstep_topic('measurement', ('x', 'f_l'), ('m', 'N'), 'test')
    w = BagWriter(sys.argv[1], storage=sys.argv[2], flush_period=1e9)
    w.add_topic('measurement', spec.msg_type)
    for k in range(int(sys.argv[3])):
        w.write('measurement', k, serialize_message(to_msg(spec, [k, 0, 1, 0, 0])))
    w.flush()
    for k in range(int(sys.argv[3]), int(sys.argv[3]) + 7):   # written, never flushed
        w.write('measurement', k, serialize_message(to_msg(spec, [k, 0, 1, 0, 0])))
    print('flushed', flush=True)
    time.sleep(60)
''')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_leaves_a_bag_that_reindexes(tmp_path, storage):
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-c', _CHILD, str(bag), storage, '1234'],
                            stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        assert proc.stdout.readline().strip() == 'flushed'
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    assert needs_reindex(bag)
    before = _snapshot(bag)
    # reading salvages into a temporary copy; every flushed message is there, in order
    arr = read_arrays(bag)['measurement']
    assert len(arr) == 1234
    np.testing.assert_array_equal(arr['k'], np.arange(1234))
    assert bag_counts(bag) == {'measurement': 1234}
    assert _snapshot(bag) == before and needs_reindex(bag)   # the bag read is untouched
    # a re-indexed copy, then in place on request (the old file kept in <bag>.run/)
    assert reindex(bag, tmp_path / 'copy') == {'measurement': 1234}
    assert not needs_reindex(tmp_path / 'copy') and _snapshot(bag) == before
    assert reindex(bag, in_place=True) == {'measurement': 1234}
    assert not needs_reindex(bag) and bag_counts(bag) == {'measurement': 1234}
    suffix = '.mcap' if storage == 'mcap' else '.db3'
    assert (run_dir(bag) / f'bag{suffix}.orig').is_file()
    assert sorted(f.name for f in bag.iterdir()) == ['bag' + suffix, 'metadata.yaml']


def _snapshot(path):
    return {f.name: f.read_bytes() for f in sorted(path.iterdir())}


def test_reindex_of_a_closed_bag_keeps_everything(tmp_path):
    bag = tmp_path / 'bag'
    _write(bag, 'mcap', 10)
    assert reindex(bag, tmp_path / 'copy') == {'measurement': 10}
    assert bag_counts(tmp_path / 'copy') == {'measurement': 10}
    with pytest.raises(ValueError, match='give dest'):
        reindex(bag)


def test_bad_storage_and_missing_bag(tmp_path):
    with pytest.raises(ValueError, match='storage must be one of'):
        BagWriter(tmp_path / 'b', storage='rosbag1')
    with pytest.raises(FileNotFoundError, match='does not exist'):
        storage_of(tmp_path / 'nope')


def test_rows_with_other_labels_are_left_out_with_reason(tmp_path):
    other = lockstep_topic('measurement', ('x',), ('m',), 'short')
    bag = tmp_path / 'bag'
    w = BagWriter(bag, flush_period=1e9)
    w.add_topic('measurement', SPEC.msg_type)
    w.write('measurement', 0, serialize_message(to_msg(SPEC, [0, 0, 1, 1e-3, 2])))
    w.write('measurement', 1, serialize_message(to_msg(other, [1, 0, 1, 1e-3])))
    w.close()
    arr = read_arrays(bag)['measurement']
    assert len(arr) == 1 and len(arr.rejected) == 1 and "'k,t,run,x'" in arr.rejected[0]
    assert from_msg(SPEC, to_msg(SPEC, arr.data[0]))[4] == 2.0


def test_the_fast_message_write_gives_the_librarys_file_byte_for_byte(tmp_path):
    """The storage writer's ``write`` (one struct pack) against rosbags' own
    ``McapWriter.write``: the same messages (three topics, stamps out of order, bytes and
    memoryview payloads, chunks closed by size and by flushes) give identical .mcap files."""
    from rosbags.rosbag2.storage_mcap import McapWriter

    rng = np.random.default_rng(5)
    msgs = []
    for i in range(9000):
        topic = ('/measurement', '/command', '/clock')[i % 3]
        ns = int(1_000_000 * i + rng.integers(-3_000_000, 3_000_000))
        payload = rng.bytes(int(rng.integers(8, 600)))
        msgs.append((topic, max(ns, 0), payload if i % 2 else memoryview(payload)))
    files = []
    for name, library in (('fast', False), ('library', True)):
        w = BagWriter(tmp_path / name / 'bag', flush_period=3600)   # the same file name
        for t in ('/measurement', '/command', '/clock'):
            w.add_topic(t, 'std_msgs/msg/Float64MultiArray')
        st = w._writer.storage
        for i, (topic, ns, raw) in enumerate(msgs):
            if library:
                McapWriter.write(st, w._conns[topic], ns, raw)
                w.counts[topic] += 1
                w._writer.counts[w._conns[topic].id] += 1
                w._writer.min_timestamp = min(ns, w._writer.min_timestamp)
                w._writer.max_timestamp = max(ns, w._writer.max_timestamp)
                w._dirty = True
            else:
                w.write(topic, ns, raw)
            if i % 2500 == 2499:
                w.flush()
        w.close()
        files.append((tmp_path / name / 'bag' / 'bag.mcap').read_bytes())
    assert len(files[0]) > 2 * 2**20            # chunks were closed by size too
    assert files[0] == files[1]
    back = sorted((ns, topic, bytes(raw))
                  for topic, _mt, ns, raw in iter_raw(tmp_path / 'fast' / 'bag'))
    assert back == sorted((ns, topic, bytes(raw)) for topic, ns, raw in msgs)
