"""The recorder's bookkeeping (pwa_bringup.recorder.RecordBook), without ROS: one run,
rejected messages counted, int64 stamps, the verdict from pwa_runtime.completion."""

from __future__ import annotations

import json
import math
import struct

import pytest

from pwa_bringup.recorder import RecordBook
from pwa_runtime.topics import TopicSpec, encode_cdr

RUN = 777
MEAS = TopicSpec('measurement', ('k', 't', 'run', 'x'), ('1', 's', '1', 'm'), '')
CMD = TopicSpec('command', ('k', 't', 'run', 'u'), ('1', 's', '1', '1'), '')
STATUS = TopicSpec('run_status', ('k', 't', 'run', 'state', 'steps', 'faults', 'wall_s'),
                   ('1', 's', '1', '1', '1', '1', 's'), '')
EXPECT = ['/measurement', '/command']


def cdr_string(text):
    b = text.encode() + b'\x00'
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(b)) + b


def info(steps, run_id=RUN):
    return cdr_string(json.dumps({'node': 'diode_rig', 'parameters': {'steps': steps},
                                  'run_id': run_id}))


def run(book, n, run_id=RUN, done=True, steps=None):
    book.run_info(info(n if steps is None else steps, run_id))
    for k in range(n):
        ns = book.lockstep('/measurement', encode_cdr(MEAS, [k, k * 1e-3, run_id, 0]))
        assert ns == (round(k * 1e6) if book.run == run_id else None)
        book.lockstep('/command', encode_cdr(CMD, [k, k * 1e-3, run_id, 0]))
    if done:
        book.lockstep('/run_status', encode_cdr(STATUS, [n, n * 1e-3, run_id, 1, n, 0, 1]))


def test_a_whole_run_is_complete():
    b = RecordBook(EXPECT)
    run(b, 40)
    assert b.run == RUN and b.expected_steps == 40 and b.all_steps_in()
    c = b.verdict()
    assert c.complete, c.reason
    d = b.custom_data('end of run')
    assert d['pwa.complete'] == 'true' and d['pwa.run_id'] == str(RUN)
    assert d['pwa.steps'] == '40' and d['pwa.state'] == 'DONE'


def test_messages_of_another_run_are_rejected_and_counted():
    b = RecordBook(EXPECT)
    run(b, 10)
    assert b.lockstep('/measurement', encode_cdr(MEAS, [3, 3e-3, RUN + 1, 0])) is None
    assert b.lockstep('/run_status', encode_cdr(STATUS, [9, 0, RUN + 1, 2, 9, 0, 0])) is None
    assert b.foreign == 2 and b.verdict().complete


def test_run_id_parameter_rejects_the_first_run_heard():
    b = RecordBook(EXPECT, run_id=RUN + 5)
    run(b, 10)
    assert b.foreign == 21 and b.run == RUN + 5
    c = b.verdict()
    assert not c.complete and 'expected step count unknown' in c.reason   # N of 777 only


@pytest.mark.parametrize('state', [3.0, -1.0, math.nan, math.inf, 1.5])
def test_absurd_run_status_is_dropped_and_never_ends_the_run(state):
    b = RecordBook(EXPECT)
    run(b, 10, done=False)
    assert b.lockstep('/run_status', encode_cdr(STATUS, [10, 0.01, RUN, state, 10, 0, 0])) \
        is None
    assert b.invalid_status == 1 and b.final is None
    assert b.custom_data('stopped')['pwa.complete'] == 'false'


@pytest.mark.parametrize('steps', [math.nan, math.inf, -3.0, 2.5])
def test_run_status_with_unreadable_steps_is_dropped(steps):
    b = RecordBook(EXPECT)
    assert b.lockstep('/run_status', encode_cdr(STATUS, [0, 0, RUN, 1, steps, 0, 0])) is None
    assert b.invalid_status == 1


@pytest.mark.parametrize('t', [1e10, 1e11, math.inf, -1.0, math.nan, 1e308])
def test_huge_or_bad_time_keeps_the_last_good_stamp(t):
    b = RecordBook(EXPECT)
    assert b.lockstep('/measurement', encode_cdr(MEAS, [0, 2.5, RUN, 0])) == 2_500_000_000
    assert b.lockstep('/measurement', encode_cdr(MEAS, [1, t, RUN, 0])) == 2_500_000_000
    assert b.bad_stamp == 1
    assert b.lockstep('/measurement', encode_cdr(MEAS, [2, 9.2e9, RUN, 0])) == int(9.2e18)


@pytest.mark.parametrize('raw', [b'', b'\x00\x01\x00\x00', b'\x01\x00\x00\x00' + bytes(40),
                                 encode_cdr(MEAS, [0, 0, RUN, 0])[:-3],
                                 encode_cdr(TopicSpec('measurement', ('x', 'y'), ('', ''), ''),
                                            [1, 2]),
                                 encode_cdr(MEAS, [math.nan, 0, RUN, 0]),
                                 encode_cdr(MEAS, [0.5, 0, RUN, 0]),
                                 encode_cdr(MEAS, [0, 0, 0.0, 0]),
                                 encode_cdr(MEAS, [0, 0, 2.0**53, 0])])
def test_unreadable_header_is_dropped_and_counted(raw):
    b = RecordBook(EXPECT)
    assert b.lockstep('/measurement', raw) is None
    assert b.unreadable == 1 and b.run == 0


def test_missing_step_and_silence_are_incomplete_with_the_reason():
    b = RecordBook(EXPECT)
    b.run_info(info(10))
    for k in [0, 1, 2, 4, 5, 6, 7, 8, 9]:
        b.lockstep('/measurement', encode_cdr(MEAS, [k, k * 1e-3, RUN, 0]))
        b.lockstep('/command', encode_cdr(CMD, [k, k * 1e-3, RUN, 0]))
    b.lockstep('/run_status', encode_cdr(STATUS, [10, 0.01, RUN, 1, 10, 0, 0]))
    assert not b.all_steps_in()
    assert b.verdict().reason == ('topic /measurement: 1 steps missing (first: 3) of 10 steps '
                                  'of run 777')
    b2 = RecordBook(EXPECT)
    run(b2, 5, done=False, steps=12000)
    d = b2.custom_data('no input for 10 s (input_timeout): the stepper is gone')
    assert d['pwa.complete'] == 'false'
    assert d['pwa.reason'] == ('no DONE run_status of run 777: the run was cut short; '
                               'recorder stopped: no input for 10 s (input_timeout): the '
                               'stepper is gone')


def test_clock_stamps():
    b = RecordBook(EXPECT)
    assert b.clock(b'\x00\x01\x00\x00' + struct.pack('<iI', 3, 5)) == 3_000_000_005
    assert b.clock(b'\x00\x01\x00\x00' + struct.pack('<iI', -3, 5)) == 3_000_000_005
    assert b.clock(b'\x00\x01') == 3_000_000_005 and b.unreadable == 1


def test_run_info_of_another_run_does_not_set_the_step_count():
    b = RecordBook(EXPECT)
    b.run_info(info(99, RUN + 1))
    b.run_info(cdr_string('not json'))
    b.run_info(cdr_string('{"parameters": {"steps": "12"}}'))
    run(b, 10)
    assert b.expected_steps == 10 and b.verdict().complete


def test_answers_heard_before_the_measurement_are_tallied_once_bound():
    b = RecordBook(EXPECT)
    b.run_info(info(5))
    for k in range(5):                            # the command queue drained first
        b.lockstep('/command', encode_cdr(CMD, [k, k * 1e-3, RUN, 0]))
    b.lockstep('/command', encode_cdr(CMD, [0, 0, RUN + 1, 0]))
    assert b.run == 0 and b.ready == []
    for k in range(5):
        b.lockstep('/measurement', encode_cdr(MEAS, [k, k * 1e-3, RUN, 0]))
        if k == 0:      # bound: the 5 held commands of the run are ready to write
            assert [(t, ns) for t, ns, _ in b.ready] == [('/command', round(i * 1e6))
                                                         for i in range(5)]
    b.lockstep('/run_status', encode_cdr(STATUS, [5, 5e-3, RUN, 1, 5, 0, 0]))
    assert b.run == RUN and b.foreign == 1
    assert b.verdict().complete, b.verdict().reason


def _arrivals(n, order):
    """(topic, raw) of n steps of measurement, /clock and command, arriving ``order``ed."""
    msgs = []
    for k in range(n):
        sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
        msgs += [('/measurement', encode_cdr(MEAS, [k, k * 1e-3, RUN, 0])),
                 ('/clock', b'\x00\x01\x00\x00' + struct.pack('<iI', sec, nsec)),
                 ('/command', encode_cdr(CMD, [k, k * 1e-3, RUN, 0]))]
    if order == 'per topic':      # a recorder draining one queue after the other
        msgs.sort(key=lambda m: ['/command', '/clock', '/measurement'].index(m[0]))
    return msgs


@pytest.mark.parametrize('order', ['published', 'per topic'])
def test_the_bag_order_is_stamp_then_topic_rank_whatever_the_arrival_order(order):
    book = RecordBook(EXPECT, RUN)
    out = []
    for i, (topic, raw) in enumerate(_arrivals(20, order)):
        ns = book.clock(raw) if topic == '/clock' else book.lockstep(topic, raw)
        book.hold(topic, ns, raw)
        if i % 7 == 0:
            out += book.release()
    out += book.release_all()
    assert book.held == 0
    assert [(t, s) for t, s, _ in out] == [
        (t, k * 1_000_000) for k in range(20) for t in ('/measurement', '/clock', '/command')]


def test_release_waits_for_every_expected_topic():
    book = RecordBook(EXPECT, RUN)
    for k in range(5):
        raw = encode_cdr(MEAS, [k, k * 1e-3, RUN, 0])
        book.hold('/measurement', book.lockstep('/measurement', raw), raw)
    assert book.release() == []          # no command yet: anything may still come before
    raw = encode_cdr(CMD, [2, 2e-3, RUN, 0])
    book.hold('/command', book.lockstep('/command', raw), raw)
    got = book.release()                 # both topics passed step 1: steps 0 and 1 go out
    assert [s for _t, s, _r in got] == [0, 1_000_000]
    assert book.held == 4


def test_a_batch_that_does_not_decode_is_counted():
    from pwa_runtime.batch import encode_batch

    book = RecordBook(EXPECT, RUN)
    assert book.batch(b'\x00\x01\x00\x00garbage', EXPECT) is None
    assert book.batch(b'', EXPECT) is None
    raw = encode_cdr(MEAS, [0, 0.0, RUN, 0])
    got = book.batch(encode_batch(('/measurement', '/x'), [(0, 0, raw), (1, 0, raw)]),
                     EXPECT)
    assert got == [('/measurement', raw)]
    assert (book.batch_unreadable, book.batch_unknown_topic, book.batches) == (2, 1, 1)
    c = book.custom_data('end of run')
    assert c['pwa.batch_unreadable'] == '2' and c['pwa.batch_unknown_topic'] == '1'
