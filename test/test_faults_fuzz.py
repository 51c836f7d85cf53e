"""Property-based fuzzing (hypothesis) of every lockstep decoder and reader: whatever bytes,
labels, numbers or YAML arrive, the result is a value or a TopicError (a ValueError with one
line for the parameter files), never another exception (issue 12)."""

from __future__ import annotations

import math
import os
import struct

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pwa_controller.topics import COMMAND, SETPOINT
from pwa_plant.topics import MEASUREMENT
from pwa_runtime.topics import (
    RUN_STATUS,
    FieldReader,
    TopicError,
    TopicSpec,
    cdr_layout,
    decode_cdr,
    encode_cdr,
    from_msg,
    lockstep_header,
    run_state,
    status_of,
    step_index,
    to_msg,
)

SPECS = (MEASUREMENT, SETPOINT, COMMAND, RUN_STATUS)
# CI (CI=true) draws the same examples every run, so a landing never depends on luck;
# elsewhere each run explores new ones
FUZZ = settings(max_examples=300, deadline=None, database=None,
                derandomize=os.environ.get('CI') == 'true',
                suppress_health_check=[HealthCheck.too_slow])
floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
spec_st = st.sampled_from(SPECS)


@st.composite
def raw_messages(draw):
    spec = draw(spec_st)
    kind = draw(st.sampled_from(['random', 'valid', 'flipped', 'cut', 'relabel', 'count']))
    vals = draw(st.lists(floats, min_size=spec.size, max_size=spec.size))
    raw = bytearray(encode_cdr(spec, vals))
    if kind == 'random':
        return spec, draw(st.binary(max_size=300))
    if kind == 'flipped':
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(raw) - 1))
            raw[i] = draw(st.integers(0, 255))
    elif kind == 'cut':
        raw = raw[:draw(st.integers(0, len(raw)))]
    elif kind == 'relabel':
        other = draw(st.sampled_from(SPECS))
        raw = bytearray(encode_cdr(other, draw(st.lists(floats, min_size=other.size,
                                                        max_size=other.size))))
    elif kind == 'count':   # announce another number of values or dimensions
        labels_end = 12 + len(spec.label) + 1
        pos = labels_end + (-(labels_end - 4)) % 4 + 12
        struct.pack_into('<I', raw, draw(st.sampled_from([4, pos])),
                         draw(st.integers(0, 2 ** 32 - 1)))
    return spec, bytes(raw)


@FUZZ
@given(raw_messages())
def test_decode_cdr_gives_a_checked_value_or_topic_error(case):
    spec, raw = case
    try:
        data = decode_cdr(spec, raw)
    except TopicError:
        return
    assert data.shape == (spec.size,)
    for v, (lo, hi) in zip(data, spec.ranges):
        assert lo <= v <= hi and math.isfinite(v)
    assert float(data[0]).is_integer() and float(data[2]).is_integer()
    assert step_index(spec, data) == int(data[0])
    assert lockstep_header(spec, raw) == (int(data[0]), int(data[2]))


@FUZZ
@given(raw_messages())
def test_cdr_layout_lockstep_header_and_allow_nonfinite_never_raise_anything_else(case):
    spec, raw = case
    for f in (cdr_layout, lambda r: lockstep_header(spec, r),
              lambda r: decode_cdr(spec, r, allow_nonfinite=True),
              lambda r: FieldReader(spec, ('k',)).read(r)):
        try:
            f(raw)
        except TopicError:
            pass


@FUZZ
@given(spec_st, st.text(max_size=60), st.lists(floats, max_size=14))
def test_from_msg_on_any_labels_and_data(spec, label, data):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = data
    for f in (lambda: from_msg(spec, msg), lambda: lockstep_header(spec, msg),
              lambda: step_index(spec, data)):
        try:
            f()
        except TopicError:
            pass


@FUZZ
@given(st.lists(floats, min_size=RUN_STATUS.size, max_size=RUN_STATUS.size))
def test_run_status_readers(vals):
    try:
        data = decode_cdr(RUN_STATUS, encode_cdr(RUN_STATUS, vals))
        run, state, steps = status_of(data)
    except TopicError:
        return
    assert state in (0, 1, 2) and steps >= 0 and run >= 1
    assert run_state(float(state)) == state


@FUZZ
@given(st.dictionaries(st.sampled_from(['fields', 'units', 'ranges', 'x']),
                       st.one_of(st.lists(st.text(max_size=5), max_size=4),
                                 st.lists(st.lists(floats, max_size=3), max_size=4),
                                 st.integers(), st.none()), max_size=4))
def test_layout_from_a_run_info_description(d):
    try:
        spec = TopicSpec.from_description('measurement', d)
    except ValueError:
        return
    assert isinstance(spec, TopicSpec) and len(spec.ranges) == spec.size


@FUZZ
@given(st.text(max_size=200))
def test_params_file_reader_gives_a_dict_or_one_line(tmp_path_factory, text):
    from pwa_runtime.params import check_params_files, load_params_file

    f = tmp_path_factory.mktemp('y') / 'p.yaml'
    f.write_text(text)
    try:
        load_params_file(str(f))
        check_params_files(['--ros-args', '--params-file', str(f)], 'hydraulic_plant')
    except ValueError as exc:
        assert '\n' not in str(exc)


def test_round_trip_of_plausible_messages_is_bit_exact():
    rng = np.random.default_rng(3)
    for spec in SPECS:
        lo = np.array([max(a, -1e6) for a, _ in spec.ranges])
        hi = np.array([min(b, 1e6) for _, b in spec.ranges])
        vals = lo + (hi - lo) * rng.random(spec.size)
        vals[0], vals[2] = 5.0, 9.0
        if spec is RUN_STATUS:
            vals[3] = 1.0
        if spec is SETPOINT:
            vals[3] = -1.0
        np.testing.assert_array_equal(decode_cdr(spec, encode_cdr(spec, vals)), vals)
        np.testing.assert_array_equal(from_msg(spec, to_msg(spec, vals)), vals)
