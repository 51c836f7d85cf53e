"""Record batches (pwa_runtime.batch): wire format against rclpy and rosbags, round trip."""

from __future__ import annotations

import pytest

from pwa_runtime.batch import BatchBuffer, decode_batch, encode_batch
from pwa_runtime.topics import TopicError, encode_cdr, lockstep_topic

SPEC = lockstep_topic('measurement', ('x',), ('m',), 'test')


def _entries(n):
    return [(k % 2, k * 500_000, encode_cdr(SPEC, [k, k * 5e-4] + [0.0] * (SPEC.size - 2)))
            for k in range(n)]


def test_batch_is_the_uint8multiarray_rclpy_serialises():
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import MultiArrayDimension, UInt8MultiArray

    topics = ('/measurement', '/clock')
    raw = encode_batch(topics, _entries(3))
    msg = deserialize_message(raw, UInt8MultiArray)
    assert msg.layout.dim[0].label == 'pwa_batch/1|/measurement|/clock'
    payload = bytes(msg.data)
    assert msg.layout.dim[0].size == len(payload) == msg.layout.dim[0].stride
    ref = UInt8MultiArray()
    ref.layout.dim = [MultiArrayDimension(label=msg.layout.dim[0].label, size=len(payload),
                                          stride=len(payload))]
    ref.data = payload
    assert serialize_message(ref) == raw


def test_round_trip_keeps_every_message_byte_for_byte():
    topics = ('/measurement', '/clock')
    entries = _entries(7)
    got_topics, got = decode_batch(encode_batch(topics, entries))
    assert got_topics == topics
    assert got == [(topics[i], s, b) for i, s, b in entries]


def test_buffer_hands_out_a_batch_every_n_and_the_rest_on_flush():
    buf = BatchBuffer(('/measurement', '/clock'), every=3)
    out = [buf.add(i, s, b) for i, s, b in _entries(7)]
    batches = [b for b in out if b is not None]
    assert [o is not None for o in out] == [False, False, True, False, False, True, False]
    rest = buf.flush()
    assert buf.flush() is None and len(buf) == 0 and buf.sent == 7
    msgs = [m for b in batches + [rest] for m in decode_batch(b)[1]]
    assert [s for _t, s, _b in msgs] == [k * 500_000 for k in range(7)]


def test_rosbags_reads_a_batch_as_uint8multiarray():
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    raw = encode_batch(('/command',), _entries(2)[:1])
    msg = ts.deserialize_cdr(raw, 'std_msgs/msg/UInt8MultiArray')
    assert msg.layout.dim[0].label == 'pwa_batch/1|/command'


@pytest.mark.parametrize('cut', [1, 5, 20, -1, -9])
def test_cut_short_or_foreign_bytes_are_a_topic_error(cut):
    raw = encode_batch(('/measurement',), [(0, 1, b'abcdefgh')])
    with pytest.raises(TopicError):
        decode_batch(raw[:cut])


def test_wrong_label_and_bad_index_are_a_topic_error():
    from rclpy.serialization import serialize_message
    from std_msgs.msg import MultiArrayDimension, UInt8MultiArray

    m = UInt8MultiArray()
    m.layout.dim = [MultiArrayDimension(label='x,y', size=2, stride=2)]
    m.data = b'\x00\x01'
    with pytest.raises(TopicError, match='is not pwa_batch/1'):
        decode_batch(serialize_message(m))
    raw = bytearray(encode_batch(('/a',), [(0, 1, b'xy')]))
    raw[-2 - 13] = 3   # the entry's topic index
    with pytest.raises(TopicError, match='topic index 3'):
        decode_batch(bytes(raw))


@pytest.mark.parametrize('pad', [1, 2, 3])
def test_dds_alignment_padding_after_the_data_is_ignored(pad):
    """A sample delivered by DDS is padded to a multiple of 4 bytes (seen on Fast DDS: a
    25-byte payload arrives with 3 zero bytes after it)."""
    topics = ('/measurement', '/clock')
    raw = encode_batch(topics, [(1, 7, b'x' * 12)])
    assert decode_batch(raw + b'\x00' * pad) == decode_batch(raw)
    with pytest.raises(TopicError, match='announced'):
        decode_batch(raw + b'\x00' * 4)
