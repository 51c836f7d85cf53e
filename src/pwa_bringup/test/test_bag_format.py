"""Bags as rosbag2 (Jazzy) writes them, read back by the independent ``mcap`` and
``mcap-ros2-support`` readers; bad bags give one line (pwa_bringup.bagio)."""

from __future__ import annotations

import shutil
import sqlite3

import numpy as np
import pytest
import yaml

from pwa_bringup.bagio import (
    INT64_MAX,
    BagError,
    BagWriter,
    bag_counts,
    bag_metadata,
    read_arrays,
    run_dir,
    typestore,
)
from pwa_runtime.topics import RUN_INFO_TOPIC, TopicSpec, encode_cdr

MEAS = TopicSpec('measurement', ('k', 't', 'run', 'x', 'f_l'), ('1', 's', '1', 'm', 'N'), '')
CMD = TopicSpec('command', ('k', 't', 'run', 'u'), ('1', 's', '1', '1'), '')
F64 = 'std_msgs/msg/Float64MultiArray'
STRING = 'std_msgs/msg/String'
N = 300


def _bag(path, storage='mcap', flush_first=True):
    w = BagWriter(path, storage=storage, flush_period=1e9)
    w.add_topic('/measurement', F64)
    w.add_topic('/command', F64)
    w.add_topic('/' + RUN_INFO_TOPIC, STRING)
    if flush_first:
        w.flush()                      # before any message: must not make an empty chunk
    w.write('/' + RUN_INFO_TOPIC, 0, typestore().serialize_cdr(
        typestore().types[STRING](data='{"node": "x", "parameters": {}}'), STRING))
    for k in range(N):
        ns = k * 500_000
        w.write('/measurement', ns, encode_cdr(MEAS, [k, k * 5e-4, 1, 1e-3 * k, 2.0 * k]))
        w.write('/command', ns, encode_cdr(CMD, [k, k * 5e-4, 1, -0.5]))
        if k % 100 == 99:
            w.flush()
    w.set_custom_data('pwa.complete', 'false')
    w.close()
    return path


@pytest.fixture(scope='module')
def mcap_bag(tmp_path_factory):
    return _bag(tmp_path_factory.mktemp('fmt') / 'bag')


def test_ros_distro_is_jazzy_in_metadata_yaml_and_in_the_mcap(mcap_bag):
    from mcap.reader import make_reader

    info = bag_metadata(mcap_bag)
    assert info['ros_distro'] == 'jazzy'
    assert info['custom_data'] == {'pwa.complete': 'false'}
    with open(mcap_bag / 'bag.mcap', 'rb') as f:
        metas = list(make_reader(f).iter_metadata())
    assert [m.name for m in metas] == ['rosbag2']
    embedded = yaml.safe_load(metas[0].metadata['serialized_metadata'])
    assert embedded['ros_distro'] == 'jazzy'


@pytest.mark.parametrize('storage', ['sqlite3'])
def test_ros_distro_is_jazzy_in_sqlite_bags(tmp_path, storage):
    bag = _bag(tmp_path / 'bag', storage)
    assert bag_metadata(bag)['ros_distro'] == 'jazzy'
    con = sqlite3.connect(bag / 'bag.db3')
    (meta,) = con.execute('SELECT metadata FROM metadata').fetchone()
    con.close()
    assert yaml.safe_load(meta)['ros_distro'] == 'jazzy'


def test_no_empty_chunk(mcap_bag):
    from mcap.reader import make_reader

    with open(mcap_bag / 'bag.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    chunks = summary.chunk_indexes
    assert len(chunks) == 3                       # flushed at k = 99, 199, 299
    for c in chunks:
        assert c.message_start_time != 2**63 - 1
        assert c.message_start_time <= c.message_end_time
    assert chunks[0].message_start_time == 0
    assert chunks[-1].message_end_time == (N - 1) * 500_000


def test_channels_carry_topic_type_hash(mcap_bag):
    from mcap.reader import make_reader

    with open(mcap_bag / 'bag.mcap', 'rb') as f:
        summary = make_reader(f).get_summary()
    want = {F64: typestore().hash_rihs01(F64), STRING: typestore().hash_rihs01(STRING)}
    assert want[F64].startswith('RIHS01_') and len(want[F64]) == 7 + 64
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        assert ch.metadata['topic_type_hash'] == want[schema.name]
        assert 'offered_qos_profiles' in ch.metadata
    # and the same hash as metadata.yaml's type_description_hash
    for t in bag_metadata(mcap_bag)['topics_with_message_count']:
        assert t['topic_metadata']['type_description_hash'] == want[t['topic_metadata']['type']]


def test_independent_readers_agree_on_the_summary(mcap_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(mcap_bag / 'bag.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        by_topic = {ch.topic: summary.statistics.channel_message_counts[cid]
                    for cid, ch in summary.channels.items()}
        assert by_topic == {'/measurement': N, '/command': N, '/run_info': 1}
        assert by_topic == bag_counts(mcap_bag)
        assert sorted(s.name for s in summary.schemas.values()) == [F64, STRING]
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        assert summary.statistics.message_count == 2 * N + 1
        f.seek(0)
        ks, xs = [], []
        for _schema, channel, message, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=['/measurement']):
            assert channel.message_encoding == 'cdr'
            assert msg.layout.dim[0].label == MEAS.label
            ks.append(msg.data[0])
            xs.append(msg.data[4])
            assert message.log_time == int(msg.data[0]) * 500_000
    np.testing.assert_array_equal(ks, np.arange(N))
    np.testing.assert_array_equal(xs, read_arrays(mcap_bag)['/measurement']['f_l'])


def test_run_dir_is_a_sibling():
    from pathlib import Path

    assert run_dir('/a/b/bag') == Path('/a/b/bag.run')
    assert run_dir('/a/b/bag/') == Path('/a/b/bag.run')
    assert run_dir('bag') == Path('bag.run')


def test_existing_bag_directory_is_one_line(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagError, match='exists already') as e:
        BagWriter(tmp_path / 'bag')
    assert '\n' not in str(e.value)


@pytest.mark.parametrize('ns', [-1, INT64_MAX + 1, 10**20])
def test_timestamps_outside_int64_are_refused(tmp_path, ns):
    w = BagWriter(tmp_path / 'bag')
    w.add_topic('/measurement', F64)
    with pytest.raises(ValueError, match='outside int64'):
        w.write('/measurement', ns, encode_cdr(MEAS, [0, 0, 1, 0, 0]))
    w.write('/measurement', INT64_MAX, encode_cdr(MEAS, [0, 0, 1, 0, 0]))
    w.close()
    assert read_arrays(tmp_path / 'bag')['/measurement'].stamps_ns[0] == INT64_MAX


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


def test_corrupted_metadata_yaml_is_one_line(mcap_bag, tmp_path):
    bag = _copy(mcap_bag, tmp_path / 'bag')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n  : x')
    for fn in (bag_counts, bag_metadata, read_arrays):
        with pytest.raises(BagError) as e:
            fn(bag)
        assert str(e.value).startswith(f'bag {bag}') and '\n' not in str(e.value)


@pytest.mark.parametrize('keep', [0.3, 0.6, 0.95])
def test_truncated_mcap_with_metadata_is_one_line(mcap_bag, tmp_path, keep):
    bag = _copy(mcap_bag, tmp_path / 'bag')
    data = (bag / 'bag.mcap').read_bytes()
    (bag / 'bag.mcap').write_bytes(data[:int(keep * len(data))])
    before = (bag / 'bag.mcap').read_bytes()
    with pytest.raises(BagError) as e:
        read_arrays(bag)
    assert '\n' not in str(e.value) and str(e.value).startswith(f'bag {bag}')
    assert (bag / 'bag.mcap').read_bytes() == before     # never modified


@pytest.mark.parametrize('keep', [0.1, 0.5, 0.9])
def test_truncated_sqlite_is_one_line_or_salvaged(tmp_path, keep):
    bag = _bag(tmp_path / 'bag', 'sqlite3')
    data = (bag / 'bag.db3').read_bytes()
    (bag / 'bag.db3').write_bytes(data[:int(keep * len(data))])
    try:
        arrays = read_arrays(bag)
    except BagError as e:
        assert '\n' not in str(e) and str(e).startswith(f'bag {bag}')
    else:   # sqlite may still read the pages it has: then never more than was written
        assert all(len(a) <= N for a in arrays.values())
    assert (bag / 'bag.db3').read_bytes() == data[:int(keep * len(data))]


def test_unlabelled_arrays_are_left_out_with_reason(tmp_path):
    ts = typestore()
    msg_t = ts.types[F64]
    layout = ts.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    w = BagWriter(tmp_path / 'bag')
    w.add_topic('/other', F64)
    for i in range(3):
        w.write('/other', i, ts.serialize_cdr(msg_t(layout=layout, data=np.arange(4.0)), F64))
    w.close()
    arr = read_arrays(tmp_path / 'bag')['/other']
    assert len(arr) == 0 and len(arr.rejected) == 3 and 'no field labels' in arr.rejected[0]
