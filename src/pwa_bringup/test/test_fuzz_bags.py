"""Property-based fuzzing (hypothesis) of every bag reader and decoder: on any bytes they
return or raise one ValueError/BagError line, never anything else, and never modify a bag."""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pwa_bringup.analyze import analyze_bag, load_bag
from pwa_bringup.bagio import (
    BagError,
    BagWriter,
    _salvage_mcap,
    bag_counts,
    decode_f64,
    read_arrays,
)
from pwa_bringup.recorder import RecordBook
from pwa_runtime.completion import completion
from pwa_runtime.topics import TopicSpec, encode_cdr

# CI (CI=true) draws the same examples every run, so a landing never depends on luck;
# elsewhere each run explores new ones
FUZZ = settings(max_examples=60, deadline=None,
                derandomize=os.environ.get('CI') == 'true',
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])
MEAS = TopicSpec('measurement', ('k', 't', 'run', 'x'), ('1', 's', '1', 'm'), '')
STATUS = TopicSpec('run_status', ('k', 't', 'run', 'state', 'steps', 'faults', 'wall_s'),
                   ('1', 's', '1', '1', '1', '1', 's'), '')
RUN = 5
finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.integers(-2**63, 2**64).map(float))


def _cdr_prefix_mutations():
    good = encode_cdr(MEAS, [3, 1.5e-3, RUN, 0.25])
    return st.one_of(
        st.binary(max_size=200),
        st.binary(max_size=len(good)).map(lambda b: b + good[len(b):]),      # damaged head
        st.integers(0, len(good)).map(lambda n: good[:n]),                  # truncated
        st.tuples(st.integers(0, len(good) - 1), st.integers(0, 255)).map(
            lambda p: good[:p[0]] + bytes([p[1]]) + good[p[0] + 1:]))       # one byte


@FUZZ
@given(_cdr_prefix_mutations())
def test_decode_f64_raises_only_value_error(raw):
    try:
        labels, data = decode_f64(raw)
    except ValueError as exc:
        assert '\n' not in str(exc)
    else:
        assert isinstance(labels, tuple) and data.dtype == np.float64


@FUZZ
@given(_cdr_prefix_mutations(), st.sampled_from(['/measurement', '/command', '/run_status']))
def test_record_book_never_raises_on_any_bytes(raw, topic):
    b = RecordBook(['/measurement', '/command'])
    ns = b.lockstep(topic, raw)
    assert ns is None or 0 <= ns <= 2**63 - 1
    b.clock(raw)
    b.run_info(raw)
    b.verdict()
    assert b.custom_data('x')['pwa.complete'] in ('true', 'false')


@FUZZ
@given(st.lists(st.tuples(finite_or_not, finite_or_not, finite_or_not, finite_or_not),
                max_size=6))
def test_record_book_on_any_run_status_values(rows):
    b = RecordBook(['/measurement'])
    for k, run, state, steps in rows:
        b.lockstep('/run_status', encode_cdr(STATUS, [k, 0.0, run, state, steps, 0, 0]))
    for s in b.statuses:                            # only well-formed ones kept
        assert s['state'] in (0.0, 1.0, 2.0) and s['steps'] == int(s['steps']) >= 0
    assert not b.verdict().complete


@FUZZ
@given(st.one_of(st.none(), st.integers(-5, 2**54), finite_or_not, st.text(max_size=5)),
       st.one_of(st.none(), st.integers(-3, 50), finite_or_not),
       st.lists(st.dictionaries(st.sampled_from(['run', 'state', 'steps', 'k']),
                                st.one_of(finite_or_not, st.integers(-3, 60), st.none()),
                                max_size=4), max_size=5),
       st.dictionaries(st.sampled_from(['/m', '/c']),
                       st.lists(st.one_of(finite_or_not, st.integers(-3, 60)), max_size=60),
                       max_size=2))
def test_completion_never_raises_and_complete_means_complete(rid, n, statuses, ks):
    c = completion(rid, n, statuses, ks)
    assert isinstance(c.reason, str) and c.reason
    if c.complete:
        assert c.state == 'DONE' and c.steps == c.expected_steps
        for t in c.topics:
            assert sorted(k for k in ks[t] if not (isinstance(k, float) and math.isnan(k))
                          and k >= 0) == list(range(c.expected_steps))


# --- whole bags: random damage to the storage file and metadata.yaml ---
@pytest.fixture(scope='module')
def good_bags(tmp_path_factory):
    from pwa_bringup.bagio import typestore

    ts = typestore()
    out = {}
    for storage in ('mcap', 'sqlite3'):
        bag = tmp_path_factory.mktemp(storage) / 'bag'
        w = BagWriter(bag, storage=storage, flush_period=1e9)
        w.add_topic('/measurement', MEAS.msg_type)
        w.add_topic('/run_status', MEAS.msg_type)
        w.add_topic('/run_info', 'std_msgs/msg/String')
        w.write('/run_info', 0, ts.serialize_cdr(ts.types['std_msgs/msg/String'](
            data=json.dumps({'node': 'p', 'run_id': RUN, 'parameters': {'steps': 50}})),
            'std_msgs/msg/String'))
        for k in range(50):
            w.write('/measurement', k * 1000, encode_cdr(MEAS, [k, k * 1e-6, RUN, 0.5]))
            if k % 10 == 9:
                w.flush()
        w.write('/run_status', 50_000, encode_cdr(STATUS, [50, 5e-5, RUN, 1, 50, 0, 0]))
        w.close()
        out[storage] = bag
    return out


def _damage(data: bytes, cuts) -> bytes:
    b = bytearray(data)
    for pos, val in cuts:
        b[pos % len(b)] = val
    return bytes(b)


def _check_reads(bag: Path):
    before = {f.name: f.read_bytes() for f in bag.iterdir()}
    for fn in (bag_counts, read_arrays, load_bag, analyze_bag):
        try:
            fn(bag)
        except (BagError, FileNotFoundError) as exc:
            assert '\n' not in str(exc) and str(bag) in str(exc)
    assert {f.name: f.read_bytes() for f in bag.iterdir()} == before


damage = st.tuples(st.sampled_from(['mcap', 'sqlite3']),
                   st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)),
                            max_size=8),
                   st.one_of(st.none(), st.floats(0.0, 1.0)),
                   st.sampled_from(['keep', 'drop', 'garble']))


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck),
          derandomize=os.environ.get('CI') == 'true')
@given(damage)
@example(('sqlite3', [], 0.9375, 'drop'))     # found: NULL timestamp rows in the salvage
def test_damaged_bags_give_one_line_or_a_result(good_bags, dmg):
    storage, cuts, keep, meta = dmg
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bag'
        shutil.copytree(good_bags[storage], bag)
        f = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
        data = _damage(f.read_bytes(), cuts)
        if keep is not None:
            data = data[:int(keep * len(data))]
        f.write_bytes(data)
        if meta == 'drop':
            (bag / 'metadata.yaml').unlink()
        elif meta == 'garble':
            m = (bag / 'metadata.yaml').read_bytes()
            (bag / 'metadata.yaml').write_bytes(_damage(m, cuts) if cuts else m[:len(m) // 2])
        _check_reads(bag)


@FUZZ
@given(st.binary(max_size=400))
def test_salvage_of_any_mcap_bytes_never_raises(data):
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / 'x.mcap'
        f.write_bytes(b'\x89MCAP0\r\n' + data)
        channels, messages = _salvage_mcap(f)
        assert isinstance(channels, dict) and isinstance(messages, list)

