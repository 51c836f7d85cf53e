"""System tests: the real node processes (installed executables) on E.4.1.

* E.4.1 through the graph (plant, supervisor, controller, recorder as separate processes)
  gives the same (D.17) indicators and switch times as the in-process ``run_scenario``, and
  the bag holds every step of every lockstep topic.
* SIGKILL of the plant and then of the recorder mid-run leaves a bag that opens (re-indexed)
  and holds a contiguous prefix of the run; the controller's watchdog zeroes the valve.
* SIGKILL of the controller, or of the supervisor, stops the plant after its command timeout
  and leaves a cleanly closed bag with every step up to the stop.

Needs the workspace built and sourced (``scripts/ws.sh test`` does both).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from pwa_bringup.analyze import analyze_bag, joined_series
from pwa_bringup.bagio import bag_metadata, needs_reindex, read_arrays
from pwa_bringup.launcher import (
    find_executable,
    run_dir_of,
    scenario_parameters,
    write_params_file,
)
from pwa_runtime.batching import GRAPH_RECORD_BATCH
from pwa_runtime.testing import isolated_ros_domain


def _exe(pkg, name):
    try:
        return find_executable(pkg, name)
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced (run scripts/ws.sh build and source '
                    f'install/setup.bash): {exc}')


def test_e41_through_the_graph_equals_the_in_process_run(tmp_path):
    from mode_switch.scenarios import run_scenario

    scenario = _exe('pwa_bringup', 'scenario')
    bag = tmp_path / 'e41'
    with isolated_ros_domain():
        proc = subprocess.run([scenario, 'e41', '--bag', str(bag)], capture_output=True,
                              text=True, timeout=600, env=os.environ.copy())
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = json.loads((run_dir_of(bag) / 'run.json').read_text())
    steps = 26000   # 13 s at 2 kHz
    assert run['steps'] == steps and run['state'] == 'DONE' and run['complete']
    assert all(n['exit_code'] == 0 for n in run['nodes'].values()), run['nodes']
    for topic in ('/measurement', '/setpoint', '/command', '/clock'):
        assert run['messages'][topic] == steps, topic
    graph = analyze_bag(bag)
    ref = run_scenario('e41')
    for mode in ('position', 'force'):
        for q in ('sse', 'ise', 'mse'):
            np.testing.assert_allclose(graph['indicators'][mode][q],
                                       ref.indicators[f'{q}_{mode}'], rtol=1e-12, atol=0)
    np.testing.assert_allclose([s['t'] for s in graph['switches']],
                               ref.indicators['switch_times_s'], rtol=0, atol=1e-12)
    assert [s['to'] for s in graph['switches']][:2] == ['force', 'position']
    # the same loop, sample for sample: the graph is the in-process loop cut into processes
    s = joined_series(read_arrays(bag))
    np.testing.assert_array_equal(s['u'], ref.loop.u)
    np.testing.assert_array_equal(s['f_l'], ref.loop['f_l'])


def test_a_busy_waiting_stepper_runs_the_same_loop_and_catches_its_commands(tmp_path):
    """``spin_wait``: the plant polls for each command before it sleeps; the loop is the
    in-process loop still, sample for sample, and the polling caught the commands."""
    import re

    from mode_switch.scenarios import run_scenario

    scenario = _exe('pwa_bringup', 'scenario')
    bag = tmp_path / 'e41'
    with isolated_ros_domain():
        proc = subprocess.run([scenario, 'e41', '--bag', str(bag), '--t-end', '1',
                               '--spin-wait', '0.005'],
                              capture_output=True, text=True, timeout=600,
                              env=os.environ.copy())
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = json.loads((run_dir_of(bag) / 'run.json').read_text())
    steps = 2000
    assert run['steps'] == steps and run['state'] == 'DONE' and run['complete']
    log = (run_dir_of(bag) / 'hydraulic_plant.log').read_text()
    caught = re.search(r'busy wait: (\d+) messages caught', log)
    assert caught is not None, log[-2000:]
    assert int(caught.group(1)) >= steps // 2, caught.group(0)
    s = joined_series(read_arrays(bag))
    ref = run_scenario('e41', t_end=1.0)
    np.testing.assert_array_equal(s['u'], ref.loop.u)
    np.testing.assert_array_equal(s['f_l'], ref.loop['f_l'])


def test_sigkill_of_plant_and_recorder_leaves_a_bag_that_opens(tmp_path):
    params = scenario_parameters('e41')
    params['controller']['watchdog_timeout'] = 0.3
    pfile = write_params_file(params, tmp_path / 'params.yaml')
    bag = tmp_path / 'bag'
    exes = [('pwa_bringup', 'recorder'), ('mode_switch', 'supervisor'),
            ('pwa_controller', 'controller'), ('pwa_plant', 'hydraulic_plant')]
    cmds = [[_exe(p, e), '--ros-args', '--params-file', str(pfile)] for p, e in exes]
    cmds[0] += ['-p', f'bag:={bag}', '-p', 'flush_period:=0.1']
    procs = {}
    with isolated_ros_domain():
        try:
            for (_p, e), cmd in zip(exes, cmds):
                with (tmp_path / f'{e}.log').open('w') as log:
                    procs[e] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                env=os.environ.copy())
            plant_log = tmp_path / 'hydraulic_plant.log'
            t_end = time.monotonic() + 90
            while time.monotonic() < t_end and 'step 0' not in plant_log.read_text():
                time.sleep(0.1)
            assert 'step 0' in plant_log.read_text(), plant_log.read_text()
            time.sleep(3.0)                                  # the run is under way
            procs['hydraulic_plant'].send_signal(signal.SIGKILL)
            time.sleep(1.5)                                  # watchdog fires, recorder flushes
            procs['recorder'].send_signal(signal.SIGKILL)
            for e in ('hydraulic_plant', 'recorder'):
                assert procs[e].wait(10) == -signal.SIGKILL
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            for p in procs.values():
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
    assert needs_reindex(bag)
    arrays = read_arrays(bag)                      # re-indexes
    meas = arrays['/measurement']
    m = len(meas)
    assert m > 200, m                              # a few seconds of wall clock, not nothing
    np.testing.assert_array_equal(meas['k'], np.arange(m))   # a gap-free prefix
    cmd = arrays['/command']
    normal = cmd.data[cmd['k'] >= 0]
    assert len(normal) >= m - 1
    # after the plant died the controller's watchdog sent u = 0 with k = -1
    wd = cmd.data[cmd['k'] == -1]
    assert len(wd) >= 1 and (wd[:, cmd.fields.index('u')] == 0).all()
    assert (wd[:, cmd.fields.index('status')] == 2).all()


@pytest.mark.parametrize('victim, batch', [('controller', 0), ('supervisor', 0),
                                           ('controller', GRAPH_RECORD_BATCH)])
def test_sigkill_of_controller_or_supervisor_stops_the_plant_and_closes_the_bag(tmp_path,
                                                                               victim, batch):
    """Without commands (the controller killed, or the supervisor whose setpoint of step k
    the controller waits for), the plant stops after ``command_timeout`` with a clear
    message, the other nodes leave on its ABORTED status, and the bag is closed cleanly.
    Recorded per message (``batch`` 0) the bag holds every integrated step's command;
    batched (the built-in graphs' default), a killed controller takes its open batch with
    it, and the bag says it is incomplete."""
    params = scenario_parameters('e41', record_batch=batch)
    params['hydraulic_plant']['command_timeout'] = 1.0
    pfile = write_params_file(params, tmp_path / 'params.yaml')
    bag = tmp_path / 'bag'
    exes = [('pwa_bringup', 'recorder'), ('mode_switch', 'supervisor'),
            ('pwa_controller', 'controller'), ('pwa_plant', 'hydraulic_plant')]
    procs = {}
    with isolated_ros_domain():
        try:
            for p, e in exes:
                cmd = [_exe(p, e), '--ros-args', '--params-file', str(pfile)]
                if e == 'recorder':
                    cmd += ['-p', f'bag:={bag}']
                with (tmp_path / f'{e}.log').open('w') as log:
                    procs[e] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                env=os.environ.copy())
            plant_log = tmp_path / 'hydraulic_plant.log'
            t_end = time.monotonic() + 90
            while time.monotonic() < t_end and 'step 0' not in plant_log.read_text():
                time.sleep(0.1)
            time.sleep(2.0)
            procs[victim].send_signal(signal.SIGKILL)
            assert procs[victim].wait(10) == -signal.SIGKILL
            others = [e for _, e in exes if e != victim]
            codes = {e: procs[e].wait(30) for e in others}
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.kill()
    # the plant gives up with a clear message, everybody else leaves, the bag is closed
    assert codes == {e: 1 if e == 'hydraulic_plant' else 0 for e in codes}, codes
    assert 'no valid command for step' in plant_log.read_text()
    assert not needs_reindex(bag)
    arrays = read_arrays(bag)
    status = arrays['/run_status']
    assert status['state'][-1] == 2                  # ABORTED
    steps = int(status['steps'][-1])
    assert steps > 100 and len(arrays['/measurement']) == steps + 1   # k = 0 .. steps
    # every integrated step had its command, in order. After them only: the command of the
    # step the plant gave up on, which it never integrated (a controller killed right after
    # publishing it can reach the recorder and not the plant: DDS cannot finish the delivery
    # of a dead writer), and the controller's watchdog zeros (k = -1) sent before the
    # plant's ABORTED reached it
    cmd = arrays['/command']
    k_cmd = np.asarray(cmd['k'])
    u, st = np.asarray(cmd['u']), np.asarray(cmd['status'])
    if batch:   # the commands of the killed controller's open batch (or two, one in flight)
        n_ok = len(k_cmd)
        np.testing.assert_array_equal(k_cmd, np.arange(n_ok))
        assert 0 <= steps - n_ok <= 2 * batch + 1, (steps, n_ok)
        assert bag_metadata(bag)['custom_data']['pwa.complete'] == 'false'
        return
    n_ok = steps
    if victim == 'controller' and steps - 1 not in k_cmd:
        # the same race the other way round: the command of the last integrated step reached
        # the plant, and the controller was killed before DDS had handed it to the recorder
        # (seen in 2 of 4 full-suite runs, never alone); the bag then lacks that one command
        n_ok = steps - 1
    np.testing.assert_array_equal(k_cmd[:n_ok], np.arange(n_ok))
    late = k_cmd[n_ok:]
    assert len(late) <= 3 and set(late) <= {steps, -1}, late
    assert np.sum(late == steps) <= 1
    wd = np.flatnonzero(k_cmd == -1)
    assert np.all(u[wd] == 0.0) and np.all(st[wd] == 2)
    if victim == 'supervisor':   # no setpoint for that step: the controller zeroed it
        last = steps + np.flatnonzero(late == steps)
        assert np.all(u[last] == 0.0) and np.all(st[last] != 0)
