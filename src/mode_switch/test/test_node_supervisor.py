"""Node supervisor in a private ROS domain: setpoints equal the core's, faults hold the last."""

from __future__ import annotations

import math

import numpy as np

from pwa_runtime.graph_testing import Peer, ros_context, run
from pwa_runtime.topics import RUN_STATUS, encode_cdr

DT = 5e-4
N = 60
RUN = 77.0


def test_setpoints_through_the_node_equal_the_supervisor_core():
    from mode_switch.node import SupervisorNode
    from mode_switch.scenarios import make_supervisor
    from pwa_plant.topics import MEASUREMENT

    # contact force ramps through xi + alpha = 3500 N (switch to force) at k = 34
    y = np.zeros((N, 7))
    y[:, 0] = 1e-4 * np.arange(N)
    y[:, 5] = np.where(np.arange(N) < 20, 0.0, 100.0 * (np.arange(N) - 20) + 2100.0)
    bad = 40

    def send(peer, k):
        if k >= N:
            peer.send('run_status', encode_cdr(RUN_STATUS, [k, k * DT, RUN, 1, k, 0, 1.0]))
            return
        row = [math.nan, *y[k][1:]] if k == bad else y[k]
        peer.send('measurement', encode_cdr(MEASUREMENT, [k, k * DT, RUN, *row]))

    with ros_context() as ctx:
        sup = SupervisorNode(ctx, ['--ros-args', '-p', 'scenario:=e41'])
        peer = Peer(ctx, listen=('setpoint',), publish=('measurement', 'run_status'),
                    start=lambda p: send(p, 0),
                    react=lambda p, topic, labels, data: send(p, int(data[0]) + 1),
                    ready=lambda p: (p.fast[0][0].get_publisher_count() >= 1
                                     and p.pubs['measurement'].get_subscription_count() >= 1),
                    until=lambda p: len(p.heard['setpoint']) >= N)
        run(ctx, [peer, sup], timeout=30)
        sp = np.array(peer.heard['setpoint'])
        faults = dict(sup.faults.by_kind)
        sup.node.destroy_node()
        peer.node.destroy_node()
    assert peer.labels['setpoint'] == ('k', 't', 'run', 'mode', 'ref', 'ref_x', 'ref_f')
    core = make_supervisor('e41')
    expect = []
    for k in range(N):
        if k == bad:
            expect.append(expect[-1])
            continue
        mode, ref = core.update(k * DT, y[k].tolist())
        expect.append((mode, ref, core.ref_position, core.ref_force))
    np.testing.assert_array_equal(sp[:, 0], np.arange(N))
    np.testing.assert_array_equal(sp[:, 2], RUN)   # bound to the run of its first input
    np.testing.assert_array_equal(sp[:, 3:], np.array(expect))
    assert sp[33, 3] == -1 and sp[34, 3] == 1      # F_L = 3500 N = xi + alpha at k = 34
    assert faults == {'invalid': 1}
