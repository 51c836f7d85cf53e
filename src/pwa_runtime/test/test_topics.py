"""Field-name scheme of the Float64MultiArray topics (pwa_runtime.topics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pwa_runtime.topics import (
    QOS_DEPTH,
    RUN_STATUS,
    RunState,
    TopicError,
    TopicSpec,
    from_msg,
    labels_of,
    lockstep_qos,
    lockstep_topic,
    markdown_table,
    step_index,
    to_msg,
)

SPEC = lockstep_topic('measurement', ('x', 'f_l'), ('m', 'N'), 'test topic',
                      ranges=((-0.05, 0.25), (-40e3, 40e3)))
RUN = 7.0


def test_lockstep_spec_prepends_k_t_run():
    assert SPEC.fields == ('k', 't', 'run', 'x', 'f_l')
    assert SPEC.units == ('1', 's', '1', 'm', 'N')
    assert SPEC.label == 'k,t,run,x,f_l'
    assert SPEC.is_lockstep and SPEC.size == 5
    assert SPEC.index('f_l') == 4 and SPEC.unit('x') == 'm'
    assert SPEC.range('x') == (-0.05, 0.25) and SPEC.range('run') == (1.0, 2.0 ** 53 - 1)
    with pytest.raises(KeyError, match='no field'):
        SPEC.index('p_a')
    d = SPEC.describe()
    assert d['fields'] == list(SPEC.fields) and d['ranges'][3] == [-0.05, 0.25]
    assert TopicSpec.from_description('measurement', d) == SPEC.__class__(
        'measurement', SPEC.fields, SPEC.units, 'layout of measurement announced in run_info',
        ranges=SPEC.ranges)


@pytest.mark.parametrize('fields, units, match', [
    ((), (), 'must not be empty'),
    (('a', 'b'), ('m',), '2 fields but 1 units'),
    (('a,b',), ('m',), 'invalid field name'),
    (('a', 'a'), ('m', 'm'), 'duplicate'),
])
def test_bad_spec_rejected(fields, units, match):
    with pytest.raises(ValueError, match=match):
        TopicSpec('t', fields, units, 'd')


@pytest.mark.parametrize('ranges, match', [
    (((0.0, 1.0),), '2 fields but 1 ranges'),
    (((1.0, 0.0), (0.0, 1.0)), 'is empty'),
    (((math.nan, 1.0), (0.0, 1.0)), 'is empty'),
    ((1.0, 2.0), 'pairs'),
])
def test_bad_ranges_rejected(ranges, match):
    with pytest.raises(ValueError, match=match):
        TopicSpec('t', ('a', 'b'), ('m', 'm'), 'd', ranges=ranges)


@pytest.mark.parametrize('vals, match', [
    ([1, 0.0, RUN, 1e3, 0.0], "field 'x' = 1000.0 is outside its range \\[-0.05, 0.25\\]"),
    ([1, 0.0, RUN, 1e308, 0.0], "field 'x' = 1e\\+308 is outside"),
    ([1, 0.0, RUN, 0.1, -5e4], "field 'f_l' = -50000.0 is outside"),
    ([1, 0.0, RUN, -math.inf, 0.0], "field 'x' is -inf"),
    ([1, 1e10, RUN, 0.1, 0.0], "field 't' = 10000000000.0 is outside"),
    ([1.5, 0.0, RUN, 0.1, 0.0], "field 'k' = 1.5 is not an integer"),
    ([-2, 0.0, RUN, 0.1, 0.0], "field 'k' = -2.0 is outside"),
    ([1, 0.0, 0.0, 0.1, 0.0], "field 'run' = 0.0 is outside"),
    ([1, 0.0, 2.0 ** 53, 0.1, 0.0], "field 'run' = .* is outside"),
    ([1, 0.0, 7.25, 0.1, 0.0], "field 'run' = 7.25 is not an integer"),
])
def test_values_outside_their_range_rejected_like_nan(vals, match):
    from pwa_runtime.topics import decode_cdr, encode_cdr

    with pytest.raises(TopicError, match=match):
        from_msg(SPEC, to_msg(SPEC, vals))
    with pytest.raises(TopicError, match=match):
        decode_cdr(SPEC, encode_cdr(SPEC, vals))
    # bag analysis reads what was recorded
    np.testing.assert_array_equal(decode_cdr(SPEC, encode_cdr(SPEC, vals),
                                             allow_nonfinite=True), vals)


def test_an_unbounded_field_still_rejects_inf_and_nan():
    spec = lockstep_topic('a', ('v',), ('1',), '')
    assert spec.range('v') == (-math.inf, math.inf)
    from_msg(spec, to_msg(spec, [0, 0, 1, 1e308]))
    for v in (math.inf, -math.inf, math.nan):
        with pytest.raises(TopicError, match="field 'v' is"):
            from_msg(spec, to_msg(spec, [0, 0, 1, v]))


def test_run_state_is_exactly_0_1_or_2():
    from pwa_runtime.topics import run_state, status_of

    assert [run_state(v) for v in (0.0, 1.0, 2.0)] == list(RunState)
    for v in (1.5, -1.0, 3.0, math.nan, math.inf):
        with pytest.raises(TopicError, match='is not 0, 1 or 2'):
            run_state(v)
    assert status_of([5, 0.0025, 9, 1, 5, 0, 0.1]) == (9, RunState.DONE, 5)
    with pytest.raises(TopicError, match='steps'):
        status_of([5, 0.0025, 9, 1, 5.5, 0, 0.1])
    with pytest.raises(TopicError, match="field 'state' = 3.0 is outside"):
        from_msg(RUN_STATUS, to_msg(RUN_STATUS, [5, 0.0025, 9, 3, 5, 0, 0.1]))
    with pytest.raises(TopicError, match="field 'steps' is inf"):
        from_msg(RUN_STATUS, to_msg(RUN_STATUS, [5, 0.0025, 9, 1, math.inf, 0, 0.1]))


def test_roundtrip_rclpy_message():
    vals = [7.0, 0.0035, RUN, 0.0123456789, -1.5e3]
    msg = to_msg(SPEC, vals)
    assert msg.layout.dim[0].label == 'k,t,run,x,f_l'
    assert msg.layout.dim[0].size == 5 and msg.layout.dim[0].stride == 5
    assert labels_of(msg) == SPEC.fields
    out = from_msg(SPEC, msg)
    np.testing.assert_array_equal(out, vals)  # bit for bit
    assert step_index(SPEC, out) == 7
    by_name = to_msg(SPEC, {'k': 7, 't': 0.0035, 'run': RUN, 'x': 0.0123456789, 'f_l': -1.5e3})
    np.testing.assert_array_equal(from_msg(SPEC, by_name), vals)
    msg2 = to_msg(SPEC, [8, 0.004, RUN, 0.0, 1.0], msg=msg)
    assert msg2 is msg and from_msg(SPEC, msg)[0] == 8.0


def test_roundtrip_through_rosbags_cdr():
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    raw = serialize_message(to_msg(SPEC, [1, 5e-4, RUN, 0.25, 2.0]))
    msg = ts.deserialize_cdr(raw, 'std_msgs/msg/Float64MultiArray')
    np.testing.assert_array_equal(from_msg(SPEC, msg), [1, 5e-4, RUN, 0.25, 2.0])


@pytest.mark.parametrize('label, data, match', [
    ('k,t,run,x,f_l', [1.0, 0.0, RUN, 0.0], 'expected 5 values'),
    ('k,t,x,f_l', [1.0, 0.0, 0.0, 0.0, 0.0], 'differ from'),
    ('', [1.0, 0.0, RUN, 0.0, 0.0], 'no field labels'),
    ('k,t,run,x,f_l', [1.0, 0.0, RUN, math.nan, 0.0], "field 'x' is nan"),
    ('k,t,run,x,f_l', [1.0, 0.0, RUN, 0.0, math.inf], "field 'f_l' is inf"),
])
def test_bad_messages_rejected_with_reason(label, data, match):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    msg = Float64MultiArray()
    if label:
        msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = data
    with pytest.raises(TopicError, match=match):
        from_msg(SPEC, msg)
    assert isinstance(TopicError('x'), ValueError)


def test_nonfinite_allowed_on_request_and_pack_checks_length():
    msg = to_msg(SPEC, [0, 0, RUN, math.nan, 0])
    assert math.isnan(from_msg(SPEC, msg, allow_nonfinite=True)[3])
    with pytest.raises(TopicError, match='expected 5 values'):
        to_msg(SPEC, [0, 0, 0])
    with pytest.raises(TopicError, match="missing fields \\['f_l'\\]"):
        SPEC.pack({'k': 0, 't': 0, 'run': RUN, 'x': 0})


@pytest.mark.parametrize('k', [0.5, -2.0, math.nan])
def test_step_index_must_be_integer(k):
    with pytest.raises(TopicError, match='step index'):
        step_index(SPEC, [k, 0.0, RUN, 0.0, 0.0])


def test_run_status_and_qos():
    assert RUN_STATUS.fields == ('k', 't', 'run', 'state', 'steps', 'faults', 'wall_s')
    assert [int(s) for s in RunState] == [0, 1, 2]
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    q = lockstep_qos()
    assert q.depth == QOS_DEPTH >= 1000 and q.reliability == ReliabilityPolicy.RELIABLE
    assert q.durability == DurabilityPolicy.TRANSIENT_LOCAL
    with pytest.raises(ValueError, match='depth'):
        lockstep_qos(0)


def test_markdown_table_lists_fields_with_units():
    table = markdown_table([SPEC, RUN_STATUS], direction={'measurement': 'output'})
    assert '| `measurement` (output) | std_msgs/msg/Float64MultiArray | k [1], t [s], run [1], ' \
        'x [m], f_l [N] | x [-0.05, 0.25], f_l [-40000, 40000] | test topic |' in table
    assert table.count('\n') == 4


def test_field_reader_takes_its_layout_from_the_spec_never_from_a_message():
    from pwa_runtime.topics import FieldReader, command_topic

    cmd = command_topic((-1.0, 1.0))
    r = FieldReader(cmd, ('k', 't', 'u'))
    assert r.index('u') == 3
    # a message labelled k,t,u first cannot change the layout later messages must have
    odd = lockstep_topic('command', ('u',), ('1',), '')
    with pytest.raises(TopicError, match='differ from'):
        r.read(to_msg(odd, [0, 0, RUN, 0.5]))
    np.testing.assert_array_equal(r.read(to_msg(cmd, [3, 0.0015, RUN, 0.2, 0.1, 0])),
                                  [3, 0.0015, RUN, 0.2, 0.1, 0])
    with pytest.raises(TopicError, match="'u' = 1.5 is outside"):
        r.read(to_msg(cmd, [3, 0.0015, RUN, 1.5, 0.1, 0]))
    with pytest.raises(ValueError, match=r"fields \['v'\] missing"):
        FieldReader(cmd, ('k', 'v'))


@pytest.mark.parametrize('fields', [('x',), ('x', 'f_l'), ('abc', 'd', 'e'),
                                    ('u', 'u_c', 'status'), ('mode', 'ref', 'ref_x', 'ref_f')])
def test_cdr_fast_path_equals_rclpy_serialisation(fields):
    from rclpy.serialization import serialize_message

    from pwa_runtime.topics import cdr_layout, decode_cdr, encode_cdr

    spec = lockstep_topic('a', fields, ('1',) * len(fields), '')
    vals = [17.0, 0.0085, RUN] + [0.1 * (i + 1) for i in range(len(fields))]
    raw = serialize_message(to_msg(spec, vals))
    mine = encode_cdr(spec, vals)
    assert len(mine) == len(raw)
    # rmw leaves alignment padding uninitialised: compare everything else
    lab = 12 + len(spec.label) + 1
    ints = lab + (-(lab - 4)) % 4
    assert mine[:lab] == raw[:lab] and mine[ints:ints + 16] == raw[ints:ints + 16]
    assert mine[-8 * spec.size:] == raw[-8 * spec.size:]
    np.testing.assert_array_equal(decode_cdr(spec, raw), vals)
    np.testing.assert_array_equal(decode_cdr(spec, mine), vals)
    assert cdr_layout(raw)[:2] == (spec.fields, spec.size)


def test_cdr_decode_rejects_like_from_msg():
    from rclpy.serialization import serialize_message

    from pwa_runtime.topics import decode_cdr, encode_cdr

    other = lockstep_topic('measurement', ('x',), ('m',), '')
    with pytest.raises(TopicError, match='differ from'):
        decode_cdr(SPEC, encode_cdr(other, [0, 0, RUN, 0.1]))
    with pytest.raises(TopicError, match="field 'x' is nan"):
        decode_cdr(SPEC, encode_cdr(SPEC, [0, 0, RUN, math.nan, 1]))
    with pytest.raises(TopicError, match='truncated'):
        decode_cdr(SPEC, encode_cdr(SPEC, [0, 0, RUN, 0.1, 1])[:-3])
    with pytest.raises(TopicError, match='not little-endian CDR'):
        decode_cdr(SPEC, b'\x00\x00\x00\x00')
    raw = serialize_message(to_msg(SPEC, [0, 0, RUN, math.inf, 1]))
    assert math.isinf(decode_cdr(SPEC, raw, allow_nonfinite=True)[3])
