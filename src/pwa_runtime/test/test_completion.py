"""The one definition of a complete run (pwa_runtime.completion), every case."""

import math

import pytest

from pwa_runtime.completion import Completion, StepTally, completion, valid_run_id

RUN = 123456789
N = 50
TOPICS = ('/measurement', '/setpoint', '/command')


def status(state, steps, run=RUN, k=None):
    return {'k': float(steps if k is None else k), 't': steps * 5e-4, 'run': float(run),
            'state': float(state), 'steps': float(steps), 'faults': 0.0, 'wall_s': 1.0}


def full(n=N):
    return {t: list(range(n)) for t in TOPICS}


def test_done_with_matching_steps_is_complete():
    c = completion(RUN, N, [status(0, 0), status(1, N)], full())
    assert isinstance(c, Completion)
    assert c.complete is True
    assert c.state == 'DONE' and c.steps == N and c.expected_steps == N and c.run_id == RUN
    assert 'DONE with 50 steps' in c.reason
    assert set(c.topics) == set(TOPICS)
    assert all(s.present == N and s.missing == 0 for s in c.topics.values())
    d = c.as_dict()
    assert d['complete'] is True and d['topics']['/command']['present'] == N


def test_tally_gives_the_same_verdict_as_lists():
    tallies = {t: StepTally(range(N)) for t in TOPICS}
    assert completion(RUN, N, [status(1, N)], tallies).complete


def test_aborted_is_incomplete_even_with_every_step():
    c = completion(RUN, N, [status(2, 20)], full())
    assert not c.complete
    assert c.state == 'ABORTED' and c.steps == 20
    assert 'ABORTED after 20 of 50 steps' in c.reason


def test_aborted_then_done_is_still_incomplete():
    c = completion(RUN, N, [status(2, 20), status(1, N)], full())
    assert not c.complete and c.state == 'ABORTED'


def test_done_from_another_run_is_ignored_and_counted():
    c = completion(RUN, N, [status(1, N, run=RUN + 1), status(1, N, run=7)], full())
    assert not c.complete
    assert c.foreign_status == 2 and c.state is None
    assert 'no DONE run_status of run 123456789' in c.reason
    assert '2 run_status of other runs ignored' in c.reason


@pytest.mark.parametrize('topic', TOPICS)
def test_a_missing_step_is_incomplete(topic):
    ks = full()
    ks[topic] = [k for k in range(N) if k != 17]
    c = completion(RUN, N, [status(1, N)], ks)
    assert not c.complete
    assert c.topics[topic].missing == 1 and c.topics[topic].first_missing == 17
    assert topic in c.reason and '1 steps missing (first: 17)' in c.reason


def test_a_duplicated_step_is_incomplete_though_the_count_matches():
    ks = full()
    ks['/command'] = [k for k in range(N) if k != 30] + [29]   # N messages, 29 twice
    assert len(ks['/command']) == N
    c = completion(RUN, N, [status(1, N)], ks)
    assert not c.complete
    s = c.topics['/command']
    assert s.duplicates == 1 and s.missing == 1 and s.first_missing == 30
    assert '1 duplicated step indices' in c.reason


def test_a_step_beyond_the_expected_count_is_incomplete():
    ks = full()
    ks['/measurement'] = list(range(N + 1))
    c = completion(RUN, N, [status(1, N)], ks)
    assert not c.complete and c.topics['/measurement'].beyond == 1


def test_watchdog_answers_are_not_steps():
    ks = full()
    ks['/command'] = [-1.0, *range(N), -1.0]
    c = completion(RUN, N, [status(1, N)], ks)
    assert c.complete
    assert c.topics['/command'].negative == 2 and c.topics['/command'].received == N + 2


@pytest.mark.parametrize('bad', [math.nan, math.inf, 2.5, 1e300])
def test_unreadable_step_index_is_incomplete(bad):
    ks = full()
    ks['/setpoint'] = [*range(N), bad]
    c = completion(RUN, N, [status(1, N)], ks)
    assert not c.complete and c.topics['/setpoint'].unreadable == 1


def test_no_run_status_at_all_is_incomplete():
    c = completion(RUN, N, [], full())
    assert not c.complete
    assert c.state is None and c.steps is None
    assert c.reason == 'no DONE run_status of run 123456789: the run was cut short'


def test_running_status_only_is_incomplete():
    c = completion(RUN, N, [status(0, 0), status(0, 10)], full())
    assert not c.complete and 'cut short' in c.reason


@pytest.mark.parametrize('done_steps', [N - 1, N + 1, 0])
def test_done_with_steps_other_than_expected_is_incomplete(done_steps):
    c = completion(RUN, N, [status(1, done_steps)], full())
    assert not c.complete
    assert c.reason == f'run {RUN} DONE with {done_steps} steps, expected {N}'


def test_measurement_count_never_stands_in_for_the_step_count():
    # cut short at step 20: every topic holds 0..19, no DONE, expected N unknown
    ks = full(20)
    assert not completion(RUN, None, [], ks).complete
    c = completion(RUN, N, [], ks)
    assert not c.complete and c.topics['/measurement'].missing == N - 20


def test_expected_topic_without_messages_is_incomplete():
    c = completion(RUN, N, [status(1, N)], full(), expected_topics=(*TOPICS, '/extra'))
    assert not c.complete
    assert c.topics['/extra'].missing == N and c.reason.startswith('topic /extra: 50 steps')


@pytest.mark.parametrize('rid', [0, None, -3, 2.5, math.nan, 2**53])
def test_unknown_or_invalid_run_id_is_incomplete(rid):
    c = completion(rid, N, [status(1, N)], full())
    assert not c.complete and c.run_id is None and 'run id unknown or invalid' in c.reason


@pytest.mark.parametrize('n', [None, -1, math.nan, 'x'])
def test_unknown_expected_steps_is_incomplete(n):
    c = completion(RUN, n, [status(1, N)], full())
    assert not c.complete and 'expected step count unknown' in c.reason


@pytest.mark.parametrize('bad', [
    {'run': RUN, 'state': 3.0, 'steps': N},        # state outside RunState
    {'run': RUN, 'state': -1.0, 'steps': N},
    {'run': RUN, 'state': math.nan, 'steps': N},
    {'run': RUN, 'state': 1.0, 'steps': math.inf},
    {'run': math.nan, 'state': 1.0, 'steps': N},
    {'state': 1.0, 'steps': N},                      # no run field
])
def test_invalid_status_is_counted_and_never_completes(bad):
    c = completion(RUN, N, [bad], full())
    assert not c.complete and c.invalid_status == 1
    assert completion(RUN, N, [bad, status(1, N)], full()).complete


def test_zero_step_run():
    assert completion(RUN, 0, [status(1, 0)], {t: [] for t in TOPICS}).complete


def test_tally_counts():
    t = StepTally([0, 1, 1, 3, -1, math.nan, 2**40])
    s = t.summary(4)
    assert (s.received, s.present, s.missing, s.first_missing) == (7, 3, 1, 2)
    assert (s.duplicates, s.negative, s.unreadable, s.beyond) == (1, 1, 2, 0)
    s = StepTally(range(3)).summary(5)
    assert s.missing == 2 and s.first_missing == 3


@pytest.mark.parametrize('v,ok', [(1, True), (1.0, True), (2**53 - 1, True), (0, False),
                                  (2**53, False), (1.5, False), (math.inf, False),
                                  ('7', True), (None, False)])
def test_valid_run_id(v, ok):
    assert valid_run_id(v) is ok
