"""Fault injection: the real ``pwa_model_plant`` executable against a controller whose command
leaves the model's input domain (issue 13: the run ends with a typed outcome naming the
input, its value and the domain, not on ``command_timeout``).

Starts the executable by hand in its own isolated ROS domain, bounded in time. Needs the
workspace built and sourced.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pwa_bringup.launcher import find_executable
from pwa_runtime.graph_testing import NodeProcess, Peer, ros_context, run
from pwa_runtime.topics import RunState, command_topic, encode_cdr

# the cart of src/pwa_plant/test/data/cart.yaml: force F in [-3, 3] N (its input domain)
CART = (Path(__file__).resolve().parents[1] / 'src/pwa_plant/test/data/cart.yaml').read_text()

DT = 0.01
K_OUT = 5          # the step whose command leaves the domain
COMMAND = command_topic((-10.0, 10.0), 'N')   # the controller's own layout (|u| <= 10 N)


def test_a_command_outside_the_input_domain_ends_the_run_left_domain(tmp_path):
    try:
        exe = find_executable('pwa_plant', 'pwa_model_plant')
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')
    model = tmp_path / 'cart.yaml'
    model.write_text(CART)

    def react(p, topic, labels, data):
        if topic == 'measurement':
            k, r = int(data[0]), data[2]
            u = 4.5 if k == K_OUT else 1.0      # 4.5 N: outside [-3, 3] N
            p.send('command', encode_cdr(COMMAND, [k, data[1], r, u, u, 0]))

    with ros_context() as ctx:
        peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                    react=react)
        # command_timeout 60 s: were the command dropped, the run would hang that long and
        # end with 'no valid command', which the asserts below tell apart
        with NodeProcess(exe, '--ros-args', '-p', f'model_file:={model}', '-p', 't_end:=1.0',
                         '-p', f'dt:={DT}', '-p', 'min_subscribers:=1',
                         '-p', 'start_timeout:=30.0', '-p', 'command_timeout:=60.0',
                         '-p', 'linger:=0.5') as plant:
            run(ctx, [peer], timeout=120)
            code = plant.wait(60)
            out = plant.output()
        meas = np.array(peer.heard['measurement'])
        status = peer.heard['run_status'][-1]
        peer.node.destroy_node()
    assert code == 1, out[-3000:]
    np.testing.assert_array_equal(meas[:, 0], np.arange(K_OUT + 1))  # no step after it
    assert status[3] == RunState.ABORTED
    assert status[4] == K_OUT and status[5] == 0       # steps taken; nothing was rejected
    assert ("left_domain: left_domain at t = 0.05 s: the command F = 4.5 N lies outside the "
            "domain of input 'F' [-3, 3]") in out, out[-3000:]
    assert 'no valid command' not in out
