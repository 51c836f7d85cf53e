"""pwa_plant.model_plant (no ROS) and the pwa_model_plant node against a scripted peer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pwa_plant.model_node import PARAMS, build_plant, command_spec, measurement_spec
from pwa_plant.model_plant import ModelPlant, PlantStopped
from pwa_plant.pwa import load_model, simulate_pwa

# a cart with viscous friction and a piecewise-linear Coulomb friction (3 cells along v),
# written as a user would write it: the shared test model file (the root tests use it too)
CART = (Path(__file__).with_name('data') / 'cart.yaml').read_text()

# two inputs and a measured output with C != I: y = [x, 2 v + 1]
TWO_INPUTS = """\
pwa_model: 1
name: two
states: [{name: x, unit: m}, {name: v, unit: m/s}]
inputs: [{name: F, unit: N}, {name: d, unit: N}]
outputs: [{name: pos, unit: m}, {name: vv, unit: m/s}]
domain: {x: [-10.0, 10.0], v: [-10.0, 10.0], F: [-5.0, 5.0], d: [-5.0, 5.0]}
cells:
  - {name: all, G: [], A: [[0.0, 1.0], [0.0, -1.0]], B: [[0.0, 0.0], [1.0, 1.0]],
     f: [0.0, 0.0], C: [[1.0, 0.0], [0.0, 2.0]], g: [0.0, 1.0]}
"""


@pytest.fixture
def cart_file(tmp_path):
    f = tmp_path / 'cart.yaml'
    f.write_text(CART)
    return f


def test_open_loop_steps_equal_simulate_pwa(cart_file):
    m = load_model(cart_file)
    plant = ModelPlant(m, x0=[0.1, 0.0])
    assert plant.output_names == ('x', 'v') and plant.output_units == ('m', 'm/s')
    us = 1.5 * np.sin(np.arange(200) * 0.05)
    ref = simulate_pwa(m.system, [0.1, 0.0], us.reshape(-1, 1), dt=0.01, n_steps=200,
                       bulk=False)
    got = [plant.measure()]
    for u in us:
        plant.step(u, 0.01)
        got.append(plant.measure())
    assert ref.outcome == 'ok' and len(ref.switches) >= 2     # it crosses the friction cells
    np.testing.assert_allclose(np.array(got), ref.x, rtol=0, atol=1e-12)


def test_leaving_the_domain_stops_and_stays_stopped(cart_file):
    plant = ModelPlant(load_model(cart_file), x0={'x': 0.9})
    with pytest.raises(PlantStopped, match='left_domain') as exc:
        for _ in range(1000):
            plant.step(3.0, 0.01)
    assert exc.value.outcome == 'left_domain'
    assert plant.x[0] == pytest.approx(1.0, abs=1e-9)      # stopped at the edge x = 1
    with pytest.raises(PlantStopped, match='left_domain'):
        plant.step(0.0, 0.01)
    # a command outside the input's domain [-3, 3] N is not extrapolated either
    plant = ModelPlant(load_model(cart_file))
    plant.step(3.0, 0.01)                                    # the edge is inside
    with pytest.raises(PlantStopped) as exc:
        plant.step(3.5, 0.01)
    assert exc.value.outcome == 'left_domain'
    assert str(exc.value) == ("left_domain: left_domain at t = 0.01 s: the command F = 3.5 N "
                              "lies outside the domain of input 'F' [-3, 3] (the model holds "
                              'no dynamics there)')
    assert plant.stepper.t == pytest.approx(0.01, abs=1e-15)   # the step was not taken
    with pytest.raises(PlantStopped, match='F = 3.5 N'):
        plant.step(0.0, 0.01)                                # and the run stays ended


def test_several_inputs_outputs_and_noise(tmp_path):
    f = tmp_path / 'two.yaml'
    f.write_text(TWO_INPUTS)
    m = load_model(f)
    with pytest.raises(ValueError, match=r"2 inputs \['F', 'd'\]: name the one"):
        ModelPlant(m)
    with pytest.raises(ValueError, match="no input named 'G'"):
        ModelPlant(m, input='G')
    plant = ModelPlant(m, input='d', held=[1.0, 0.0])
    np.testing.assert_array_equal(plant.measure(), [0.0, 1.0])
    plant.step(2.0, 0.1)                     # F held at 1, d = 2: v_dot = -v + 3
    v = 3.0 * (1.0 - np.exp(-0.1))
    np.testing.assert_allclose(plant.measure(), [3.0 * (0.1 - (1 - np.exp(-0.1))),
                                                 2.0 * v + 1.0], atol=1e-12)
    noisy = ModelPlant(m, input='F', noise=[0.0, 0.5], seed=3)
    ys = np.array([noisy.measure() for _ in range(4000)])
    assert np.all(ys[:, 0] == 0.0) and abs(ys[:, 1].std() - 0.5) < 0.03
    spec = measurement_spec(plant)
    assert spec.fields == ('k', 't', 'run', 'pos', 'vv')
    assert spec.units == ('1', 's', '1', 'm', 'm/s')
    assert spec.ranges[3:] == ((-np.inf, np.inf),) * 2          # outputs are not the states
    cmd = command_spec(plant)
    assert cmd.fields == ('k', 't', 'run', 'u', 'u_c', 'status') and cmd.units[3] == 'N'
    # u only finite: outside the domain of input d the plant ends the run (left_domain)
    assert cmd.ranges[3] == (-np.inf, np.inf)
    assert "input 'd' (domain [-5, 5]: outside it the run ends left_domain)" in cmd.description


def test_bad_settings_name_what_is_wrong(cart_file, tmp_path):
    m = load_model(cart_file)
    with pytest.raises(ValueError, match=r'x0 x = 1.5 lies outside the domain \[-1, 1\]'):
        ModelPlant(m, x0=[1.5, 0.0])
    with pytest.raises(ValueError, match=r"x0 names unknown states \['y'\]"):
        ModelPlant(m, x0={'y': 0.0})
    with pytest.raises(ValueError, match='x0 needs 2 values'):
        ModelPlant(m, x0=[0.0])
    with pytest.raises(ValueError, match="'noise' needs 2 standard deviations"):
        ModelPlant(m, noise=[0.1])
    with pytest.raises(ValueError, match="'held' needs 1 values"):
        ModelPlant(m, held=[0.0, 1.0])
    fed = tmp_path / 'fed.yaml'
    fed.write_text(TWO_INPUTS.replace('g: [0.0, 1.0]', 'D: [[0.0, 0.0], [1.0, 0.0]], '
                                                       'g: [0.0, 1.0]'))
    with pytest.raises(ValueError, match="output 'vv' has feedthrough D != 0 in cell 'all'"):
        ModelPlant(load_model(fed), input='F')
    p = PARAMS.defaults()
    with pytest.raises(ValueError, match="parameter 'model_file' is empty"):
        build_plant(p)
    with pytest.raises(ValueError, match='cannot read'):
        build_plant(dict(p, model_file=str(tmp_path / 'missing.yaml')))


def test_node_runs_the_model_file_and_aborts_when_it_leaves_the_domain(cart_file):
    """The node with a scripted controller: measurement labelled with the model's names,
    every step equal to the in-process stepping; a push out of the domain aborts the run."""
    from pwa_plant.model_node import ModelPlantNode
    from pwa_runtime.graph_testing import Peer, ros_context, run
    from pwa_runtime.topics import RunState, command_topic, encode_cdr

    command = command_topic((-3.0, 3.0), 'N')

    def answer(force):
        def react(peer, topic, labels, data):
            if topic == 'measurement':
                k = int(data[0])
                peer.send('command', encode_cdr(command, [k, data[1], data[2], force(k),
                                                          force(k), 0.0]))
        return react

    def drive(force, t_end):
        with ros_context() as ctx:
            node = ModelPlantNode(ctx, ['--ros-args', '-p', f'model_file:={cart_file}',
                                        '-p', 'x0:=[0.5, 0.0]', '-p', f't_end:={t_end}',
                                        '-p', 'dt:=0.01', '-p', 'min_subscribers:=1',
                                        '-p', 'linger:=0.2'])
            peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
                        react=answer(force))
            run(ctx, [node, peer], timeout=60.0)
            out = peer.labels, dict(peer.heard), node.exit_code
            node.node.destroy_node()
            peer.node.destroy_node()
        return out

    force = lambda k: 2.0 * np.sin(0.1 * k)     # noqa: E731
    labels, heard, code = drive(force, 1.0)
    assert code == 0
    assert labels['measurement'] == ('k', 't', 'run', 'x', 'v')
    meas = np.array(heard['measurement'])
    assert meas.shape == (100, 5)
    plant = ModelPlant(load_model(cart_file), x0=[0.5, 0.0])
    for k in range(100):
        np.testing.assert_allclose(meas[k, 3:], plant.measure(), rtol=0, atol=1e-12)
        plant.step(force(k), 0.01)
    assert heard['run_status'][-1][3] == RunState.DONE

    labels, heard, code = drive(lambda k: 3.0, 5.0)    # pushed into the wall at x = 1 m
    assert code == 1
    status = heard['run_status'][-1]
    assert status[3] == RunState.ABORTED
    n = len(heard['measurement'])
    assert 10 < n < 500 and status[4] == n - 1          # the step that left is not taken
