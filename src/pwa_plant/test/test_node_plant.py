"""Node hydraulic_plant in a private ROS domain, driven by a scripted controller peer."""

from __future__ import annotations

import numpy as np
import pytest

from pwa_plant.topics import COMMAND as CMD
from pwa_runtime.graph_testing import Peer, ros_context, run
from pwa_runtime.topics import encode_cdr, lockstep_topic

DT = 5e-4


def _args(**kw):
    p = {'t_end': 0.01, 'min_subscribers': 1, 'sensors': False, 'linger': 0.2,
         'command_timeout': 5.0, 'start_timeout': 20.0, **kw}
    out = ['--ros-args']
    for k, v in p.items():
        out += ['-p', f'{k}:={str(v).lower() if isinstance(v, bool) else v}']
    return out


def _answer(u):
    def react(peer, topic, labels, data):
        if topic == 'measurement':
            k, run = int(data[0]), data[2]
            for bad in peer.state.pop(k, []):   # scripted faulty messages first
                peer.send('command', bad(run) if callable(bad) else bad)
            peer.send('command', encode_cdr(CMD, [k, k * DT, run, u, u, 0]))
    return react


def test_lockstep_run_matches_the_plant_core_bit_for_bit():
    from pwa_plant.hydraulics import HydraulicPlant, load_params
    from pwa_plant.node import PlantNode

    with ros_context() as ctx:
        plant = PlantNode(ctx, _args())
        peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    react=_answer(0.1))
        run(ctx, [plant, peer], timeout=30)
        assert plant.exit_code == 0
        meas = np.array(peer.heard['measurement'])
        status = peer.heard['run_status'][-1]
        plant.node.destroy_node()
        peer.node.destroy_node()
    assert peer.labels['measurement'] == ('k', 't', 'run', 'x', 'x_dot', 'p_a', 'p_b', 'p_l',
                                          'f_l', 'spool')
    np.testing.assert_array_equal(meas[:, 0], np.arange(20))
    np.testing.assert_array_equal(meas[:, 1], np.arange(20) * DT)
    np.testing.assert_array_equal(meas[:, 2], plant.run_id)   # one run id, drawn at start
    assert 1 <= plant.run_id < 2 ** 53
    ref = HydraulicPlant(load_params('paper_e'), model='full_order', environment='hard_stop')
    rows = []
    for _ in range(20):
        rows.append(ref.measure())
        ref.step(0.1, DT)
    np.testing.assert_array_equal(meas[:, 3:], np.array(rows))
    # run, DONE, 20 steps, 0 faults
    assert status[2] == plant.run_id and status[3] == 1.0 and status[4] == 20 and status[5] == 0
    assert meas[-1, 3] > meas[0, 3]   # the valve opened: the piston moved out


def test_bad_commands_are_rejected_counted_and_the_run_goes_on():
    from pwa_plant.node import PlantNode

    wrong = lockstep_topic('command', ('v',), ('1',), '')
    with ros_context() as ctx:
        plant = PlantNode(ctx, _args())
        peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    react=_answer(0.0))
        peer.state[3] = [
            lambda r: encode_cdr(CMD, [3, 3 * DT, r, float('nan'), 0, 0]),   # NaN
            lambda r: encode_cdr(wrong, [3, 3 * DT, r, 0.5]),                # wrong labels
            lambda r: encode_cdr(CMD, [5, 5 * DT, r, 0.5, 0, 0]),            # ahead
            lambda r: encode_cdr(CMD, [2, 2 * DT, r, 0.5, 0, 0]),            # stale
            lambda r: encode_cdr(CMD, [3, 3 * DT, r, 1.5, 0, 0]),            # |u| > 1
            lambda r: encode_cdr(CMD, [3, 3 * DT, r + 1, 0.5, 0, 0])]        # another run
        run(ctx, [plant, peer], timeout=30)
        assert plant.exit_code == 0
        assert plant.faults.count == 6
        assert plant.faults.by_kind == {'invalid': 3, 'ahead': 1, 'stale': 1, 'foreign run': 1}
        assert peer.heard['run_status'][-1][5] == 6
        assert len(peer.heard['measurement']) == 20
        plant.node.destroy_node()
        peer.node.destroy_node()


def test_command_timeout_stops_the_run_with_a_clear_message():
    from pwa_plant.node import PlantNode

    def answer_two(peer, topic, labels, data):
        if topic == 'measurement' and data[0] < 2:
            peer.send('command', encode_cdr(CMD, [data[0], data[1], data[2], 0.0, 0, 0]))

    with ros_context() as ctx:
        plant = PlantNode(ctx, _args(command_timeout=0.3))
        peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    react=answer_two)
        run(ctx, [plant, peer], timeout=30)
        assert plant.exit_code == 1
        status = peer.heard['run_status'][-1]
        assert status[3] == 2.0 and status[4] == 2   # ABORTED after 2 steps
        assert len(peer.heard['measurement']) == 3
        plant.node.destroy_node()
        peer.node.destroy_node()


def test_bad_parameter_is_refused():
    from pwa_plant.node import PlantNode

    with ros_context() as ctx, pytest.raises(ValueError, match="'model' = 'linear'"):
        PlantNode(ctx, _args(model='linear'))
