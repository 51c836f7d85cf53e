"""analyze on bags of cut-short, aborted, mixed and foreign runs, bad bags, and a diode-style
bag (no supervisor): complete/reason from pwa_runtime.completion, one line and exit 2 for a
bad bag, plots of every field with units, step responses; the bag read is never modified."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from test_analyze_replay import RUN, STATUS, N, _info, write_run

from pwa_bringup.analyze import analyze_bag, main, topic_units
from pwa_bringup.bagio import BagWriter, needs_reindex, read_arrays, typestore
from pwa_runtime.topics import TopicSpec, encode_cdr

F64 = 'std_msgs/msg/Float64MultiArray'


def _snapshot(path):
    return {f.name: f.read_bytes() for f in sorted(path.iterdir())}


@pytest.mark.parametrize('done, steps, reason', [
    (None, 1200, 'no DONE run_status of run 4242: the run was cut short'),
    ((2, 1200), 1200, 'run 4242 ABORTED after 1200 of 2000 steps'),
    ((1, 1200), 1200, 'run 4242 DONE with 1200 steps, expected 2000'),
])
def test_cut_short_runs_are_incomplete_with_the_reason(tmp_path, done, steps, reason):
    bag = write_run(tmp_path / 'bag', steps=steps, done=done)
    res = analyze_bag(bag)
    assert res['complete'] is False and res['reason'] == reason
    assert res['steps'] == N                         # from the stepper's run_info, not 1200
    out = tmp_path / 'a.json'
    assert main([str(bag), '--json', str(out)]) == 0
    d = json.loads(out.read_text())
    assert d['complete'] is False and d['reason'] == reason


def test_done_of_another_run_does_not_complete(tmp_path):
    bag = write_run(tmp_path / 'bag', status_run=RUN + 1)
    res = analyze_bag(bag)
    assert not res['complete'] and res['completion']['foreign_status'] == 1
    assert 'cut short' in res['reason']


def test_never_closed_bag_is_salvaged_into_a_copy_and_left_alone(tmp_path):
    bag = write_run(tmp_path / 'bag', steps=700, done=None, close=False)
    assert needs_reindex(bag)
    before = _snapshot(bag)
    res = analyze_bag(bag)
    assert res['salvaged'] and not res['complete'] and 'cut short' in res['reason']
    assert res['messages']['/measurement'] == 700
    assert _snapshot(bag) == before and needs_reindex(bag)
    assert main([str(bag), '--reindex']) == 0          # in place only on request
    assert not needs_reindex(bag)


def test_duplicated_step_is_incomplete(tmp_path):
    bag = tmp_path / 'bag'
    write_run(bag, close=False, done=None)
    shutil.rmtree(bag)
    w = BagWriter(bag, flush_period=1e9)
    spec = TopicSpec('measurement', ('k', 't', 'run', 'x'), ('1', 's', '1', 'm'), '')
    w.add_topic('/measurement', F64)
    w.add_topic('/run_status', F64)
    w.add_topic('/run_info', 'std_msgs/msg/String')
    w.write('/run_info', 0, _info('diode_rig', {'steps': 10}, RUN))
    for k in [*range(10), 4]:
        w.write('/measurement', k, encode_cdr(spec, [k, k * 1e-3, RUN, 0.0]))
    w.write('/run_status', 10, encode_cdr(STATUS, [10, 0.01, RUN, 1, 10, 0, 0]))
    w.close()
    res = analyze_bag(bag)
    assert not res['complete']
    assert res['reason'] == 'topic /measurement: 1 duplicated step indices of 10 steps of run 4242'


# --- a diode-style run: no supervisor, state-feedback controller with a reference step ---
DMEAS = TopicSpec('measurement', ('k', 't', 'run', 'v_c', 'i_l', 'v_ref'),
                  ('1', 's', '1', 'V', 'A', 'V'), '')
DCMD = TopicSpec('command', ('k', 't', 'run', 'u', 'status'), ('1', 's', '1', 'V', '1'), '')
ZETA, WN, DDT, DN = 0.4, 2 * math.pi * 200, 1e-5, 4000


def _diode_bag(path, announce_units=True):
    t = np.arange(DN) * DDT
    ref = np.where(t < 0.01, 0.2, 0.5)
    wd = WN * math.sqrt(1 - ZETA**2)
    y = np.full(DN, 0.2)
    s = t >= 0.01
    tt = t[s] - 0.01
    y[s] = 0.2 + 0.3 * (1 - np.exp(-ZETA * WN * tt) / math.sqrt(1 - ZETA**2)
                        * np.sin(wd * tt + math.acos(ZETA)))
    w = BagWriter(path, flush_period=1e9)
    for top in ('/measurement', '/command', '/run_status'):
        w.add_topic(top, F64)
    w.add_topic('/run_info', 'std_msgs/msg/String')
    w.write('/run_info', 0, _info('diode_rig', {'steps': DN, 'dt': DDT}, RUN,
                                  [DMEAS] if announce_units else []))
    w.write('/run_info', 0, _info('controller', {'law': 'state_feedback', 'output_field': 'v_c',
                                                 'reference_field': 'v_ref'}, 0,
                                  [DCMD] if announce_units else []))
    for k in range(DN):
        w.write('/measurement', k * 10_000, encode_cdr(DMEAS, [k, t[k], RUN, y[k], 1e-3, ref[k]]))
        w.write('/command', k * 10_000, encode_cdr(DCMD, [k, t[k], RUN, 0.1, 0]))
    w.write('/run_status', DN * 10_000, encode_cdr(STATUS, [DN, DN * DDT, RUN, 1, DN, 0, 0]))
    w.close()
    return path


def test_diode_style_bag_analyses_and_plots_every_field(tmp_path):
    bag = _diode_bag(tmp_path / 'bag')
    res = analyze_bag(bag)
    assert res['complete'], res['reason']
    assert res['indicators'] == {} and res['switches'] == []
    assert res['units']['/measurement'] == {'k': '1', 't': 's', 'run': '1', 'v_c': 'V',
                                            'i_l': 'A', 'v_ref': 'V'}
    steps = res['step_responses']['v_c']['steps']
    assert res['step_responses']['v_c']['reference'] == 'v_ref'
    up = [m for m in steps if m['t_step'] > 0]
    assert len(up) == 1 and up[0]['t_step'] == pytest.approx(0.01, abs=DDT)
    mp = 100 * math.exp(-ZETA * math.pi / math.sqrt(1 - ZETA**2))
    assert up[0]['overshoot_pct'] == pytest.approx(mp, rel=2e-3)
    assert up[0]['peak_time'] == pytest.approx(math.pi / (WN * math.sqrt(1 - ZETA**2)),
                                               abs=2 * DDT)
    plots = tmp_path / 'p'
    assert main([str(bag), '--plots', str(plots), '--json', str(tmp_path / 'a.json')]) == 0
    names = sorted(f.name for f in plots.iterdir())
    assert names == ['step_v_c.png', 'topic_command.png', 'topic_measurement.png',
                     'topic_run_status.png']
    assert all((plots / n).read_bytes()[:4] == b'\x89PNG' for n in names)


def test_units_fall_back_to_the_workspace_specs_then_none(tmp_path):
    from pwa_runtime.topics import RUN_STATUS

    bag = _diode_bag(tmp_path / 'bag', announce_units=False)
    arrays = read_arrays(bag)
    units = topic_units(arrays, {})
    assert set(units['/measurement'].values()) == {''}       # no such spec here: unknown
    if RUN_STATUS.fields == STATUS.fields:                     # the contract layout
        assert units['/run_status']['wall_s'] == 's'


def test_hydraulic_bag_plots_per_topic_and_the_mode_figures(tmp_path):
    bag = write_run(tmp_path / 'bag')
    assert main([str(bag), '--plots', str(tmp_path / 'p')]) == 0
    names = {f.name for f in (tmp_path / 'p').iterdir()}
    assert {'topic_measurement.png', 'topic_setpoint.png', 'topic_command.png',
            'position.png', 'force.png', 'mode.png', 'valve.png'} <= names


# --- bad bags: one line, exit 2, the bag untouched ---
def _truncate(f, frac):
    data = f.read_bytes()
    f.write_bytes(data[:int(frac * len(data))])


@pytest.fixture
def closed_bag(tmp_path):
    return write_run(tmp_path / 'bag', steps=300, expected=300, done=(1, 300))


@pytest.mark.parametrize('damage', ['truncated_mcap', 'metadata_yaml', 'metadata_binary',
                                    'no_storage', 'truncated_sqlite', 'unlabelled'])
def test_bad_bag_is_one_line_and_exit_2(tmp_path, closed_bag, capsys, damage):
    bag = closed_bag
    if damage == 'truncated_mcap':
        _truncate(bag / 'bag.mcap', 0.5)
    elif damage == 'metadata_yaml':
        (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  - [\n')
    elif damage == 'metadata_binary':
        (bag / 'metadata.yaml').write_bytes(b'\xff\xfe\x00garbage')
    elif damage == 'no_storage':
        (bag / 'bag.mcap').unlink()
    elif damage == 'truncated_sqlite':
        shutil.rmtree(bag)
        write_run(bag, steps=300, expected=300, done=(1, 300), storage='sqlite3')
        _truncate(bag / 'bag.db3', 0.3)
    elif damage == 'unlabelled':
        shutil.rmtree(bag)
        ts = typestore()
        layout = ts.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
        w = BagWriter(bag)
        w.add_topic('/joint_states_array', F64)
        for i in range(5):
            w.write('/joint_states_array', i, ts.serialize_cdr(
                ts.types[F64](layout=layout, data=np.arange(3.0)), F64))
        w.close()
    before = _snapshot(bag)
    code = main([str(bag), '--json', str(tmp_path / 'a.json'), '--plots', str(tmp_path / 'p')])
    err = capsys.readouterr().err
    if damage == 'truncated_sqlite' and code == 0:
        return    # sqlite kept every page the messages need: a readable bag is no error
    assert code == 2
    assert err.count('\n') == 1 and err.startswith('error: ') and 'Traceback' not in err
    assert _snapshot(bag) == before


def test_huge_stamps_do_not_overflow(tmp_path):
    spec = TopicSpec('measurement', ('k', 't', 'run', 'x'), ('1', 's', '1', 'm'), '')
    w = BagWriter(tmp_path / 'bag')
    w.add_topic('/measurement', F64)
    for k, t in enumerate((1e9, 5e9, 9.2e9)):
        w.write('/measurement', int(t * 1e9), encode_cdr(spec, [k, t, RUN, 0.0]))
    w.close()
    res = analyze_bag(tmp_path / 'bag')
    assert res['messages'] == {'/measurement': 3} and not res['complete']
    arr = read_arrays(tmp_path / 'bag')['/measurement']
    assert arr.stamps_ns.dtype == np.int64 and arr.stamps_ns[-1] == int(9.2e9 * 1e9)


def test_a_real_diode_run_analyses_and_plots_without_key_error(tmp_path):
    """``scenario diode-0200 --bag B && analyze B --plots P`` (issue 13), composed and short."""
    from pwa_bringup.launcher import main as scenario
    from pwa_runtime.testing import isolated_ros_domain

    bag = tmp_path / 'B'
    with isolated_ros_domain():
        assert scenario(['diode-0200', '--bag', str(bag), '--composed', '--t-end', '2e-3']) == 0
    plots = tmp_path / 'P'
    assert main([str(bag), '--plots', str(plots), '--json', str(tmp_path / 'a.json')]) == 0
    d = json.loads((tmp_path / 'a.json').read_text())
    assert d['indicators'] == {} and d['messages']['/measurement'] >= 1
    names = {f.name for f in plots.iterdir()}
    assert {'topic_measurement.png', 'topic_command.png'} <= names
    assert not {'position.png', 'force.png'} & names        # no hydraulic figures
    meas_units = d['units']['/measurement']
    assert meas_units['t'] == 's' and any(u == 'V' for u in meas_units.values())
