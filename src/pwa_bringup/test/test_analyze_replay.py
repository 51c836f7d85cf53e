"""analyze on a bag (indicators equal mode_switch.indicators on the same series, switches,
plots, JSON) and replay of a real run's bag (commands reproduced bit for bit)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pwa_bringup.analyze import analyze_bag, main
from pwa_bringup.bagio import BagWriter
from pwa_runtime.topics import TopicSpec, encode_cdr

DT = 5e-4
N = 2000
RUN = 4242
# the contract layout (issue 12): every lockstep message starts with k, t, run
MEAS = TopicSpec('measurement', ('k', 't', 'run', 'x', 'x_dot', 'p_a', 'p_b', 'p_l', 'f_l',
                                 'spool'),
                 ('1', 's', '1', 'm', 'm/s', 'Pa', 'Pa', 'Pa', 'N', '1'), '')
SETP = TopicSpec('setpoint', ('k', 't', 'run', 'mode', 'ref', 'ref_x', 'ref_f'),
                 ('1', 's', '1', '1', 'm|N', 'm', 'N'), '')
CMD = TopicSpec('command', ('k', 't', 'run', 'u', 'u_c', 'status'),
                ('1', 's', '1', '1', '1', '1'), '')
STATUS = TopicSpec('run_status', ('k', 't', 'run', 'state', 'steps', 'faults', 'wall_s'),
                   ('1', 's', '1', '1', '1', '1', 's'), '')
STRING = 'std_msgs/msg/String'


def _info(node, params, run_id, specs=()):
    from pwa_bringup.bagio import typestore

    text = json.dumps({'node': node, 'parameters': params, 'run_id': run_id,
                       'topics': {sp.name: {'fields': list(sp.fields), 'units': list(sp.units)}
                                  for sp in specs}})
    return typestore().serialize_cdr(typestore().types[STRING](data=text), STRING)


def _series():
    rng = np.random.default_rng(1)
    t = np.arange(N) * DT
    mode = np.where((t >= 0.3) & (t < 0.7), 1.0, -1.0)
    x = 0.01 + 0.03 * t + 1e-4 * rng.standard_normal(N)
    f = np.where(mode > 0, 3500.0 + 50 * rng.standard_normal(N), 20 * rng.standard_normal(N))
    ref = np.where(mode > 0, 3500.0, 0.01 + 0.03 * t)
    return t, mode, ref, x, f


def write_run(bag, steps=N, done=(1, N), status_run=RUN, close=True, storage='mcap',
              expected=N):
    """A hydraulic-style run of ``steps`` steps; ``done`` = (state, steps) of the final
    run_status (None: no final status, as a run cut short)."""
    t, mode, ref, x, f = _series()
    w = BagWriter(bag, storage=storage, flush_period=1e9)
    for top, spec in (('/measurement', MEAS), ('/setpoint', SETP), ('/command', CMD),
                      ('/run_status', STATUS)):
        w.add_topic(top, spec.msg_type)
    w.add_topic('/run_info', STRING)
    w.write('/run_info', 0, _info('hydraulic_plant', {'steps': expected, 'dt': DT}, RUN,
                                  [MEAS]))
    w.write('/run_info', 0, _info('supervisor', {'relay_spec': {'kind': 'threshold',
                                                                'threshold': 1000.0}}, 0,
                                  [SETP]))
    w.write('/run_info', 0, _info('controller', {'law': 'hybrid_hydraulic'}, 0, [CMD]))
    w.write('/run_status', 0, encode_cdr(STATUS, [0, 0, RUN, 0, 0, 0, 0]))
    for k in range(steps):
        ns = int(round(t[k] * 1e9))
        w.write('/measurement', ns, encode_cdr(MEAS, [k, t[k], RUN, x[k], 0, 0, 0, 0, f[k], 0]))
        w.write('/setpoint', ns, encode_cdr(SETP, [k, t[k], RUN, mode[k], ref[k],
                                                   0.01 + 0.03 * t[k], 3500.0]))
        w.write('/command', ns, encode_cdr(CMD, [k, t[k], RUN, 0.1, 0.1, 0]))
    if done is not None:
        w.write('/run_status', steps * 500_000, encode_cdr(
            STATUS, [done[1], done[1] * DT, status_run, done[0], done[1], 0, 1.0]))
    if close:
        w.close()
    else:
        w.flush()
    return bag


@pytest.fixture(scope='module')
def synthetic_bag(tmp_path_factory):
    return write_run(tmp_path_factory.mktemp('a') / 'bag')


def test_indicators_from_the_bag_equal_the_function_on_the_series(synthetic_bag):
    from mode_switch.indicators import indicators

    res = analyze_bag(synthetic_bag)
    t, mode, ref, x, f = _series()
    ind = indicators(t, mode, ref, x, f)
    assert res['steps'] == N and res['complete']
    for h in ('position', 'force'):
        for q in ('sse', 'ise', 'mse'):
            assert res['indicators'][h][q] == ind[f'{q}_{h}']
    assert res['switches'] == [{'t': 600 * DT, 'to': 'force'}, {'t': 1400 * DT, 'to': 'position'}]
    assert res['messages'] == {'/measurement': N, '/setpoint': N, '/command': N,
                               '/run_status': 2, '/run_info': 3}
    assert res['run_id'] == RUN and 'DONE with 2000 steps' in res['reason']
    assert res['indicators']['force']['mse'] == pytest.approx(2500, rel=0.1)   # 50 N noise


def test_cli_writes_json_and_plots(synthetic_bag, tmp_path):
    out = tmp_path / 'a.json'
    assert main([str(synthetic_bag), '--json', str(out), '--plots', str(tmp_path / 'p')]) == 0
    d = json.loads(out.read_text())
    assert {'steps', 'messages', 'switches', 'indicators'} <= set(d)
    assert d['switches'][0] == {'t': 600 * DT, 'to': 'force'}
    for name in ('position.png', 'force.png', 'mode.png', 'valve.png'):
        png = tmp_path / 'p' / name
        assert png.is_file() and png.read_bytes()[:4] == b'\x89PNG'


def test_missing_bag_is_a_clear_error(tmp_path, capsys):
    assert main([str(tmp_path / 'nope')]) == 2
    assert 'does not exist' in capsys.readouterr().err


def test_replay_reproduces_a_runs_commands_bit_for_bit(tmp_path):
    from pwa_bringup.launcher import main as scenario
    from pwa_bringup.replay import replay_bag
    from pwa_runtime.testing import isolated_ros_domain

    bag = tmp_path / 'bag'
    with isolated_ros_domain():
        assert scenario(['e41', '--bag', str(bag), '--composed', '--t-end', '0.05']) == 0
        res = replay_bag(bag)
    assert res['steps_replayed'] == 100 == res['steps_in_bag']
    assert res['identical'] and res['max_abs_diff'] == 0.0 and not res['error']
