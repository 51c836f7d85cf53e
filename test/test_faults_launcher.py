"""Fault tests of the ``scenario`` launcher with the real processes (issue 12).

* Two ``scenario e41`` started at once never share a bag: each run gets a ROS domain of its
  own, each bag holds only its own run id, both are complete. Two runs pinned to one domain:
  the second refuses with a clear line and exit 2.
* SIGTERM or SIGINT (Ctrl-C) to ``scenario`` mid-run is forwarded to the stepper, which ends
  the run ABORTED (recorded in the bag); the launcher waits for every node (bounded), leaves
  none running and writes run.json with ``complete: false``, the state and the reason.

Needs the workspace built and sourced (``scripts/ws.sh test`` does both).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from pwa_bringup.bagio import read_arrays
from pwa_bringup.launcher import find_executable, hold_domain, run_dir_of

LOCKSTEP = ('/measurement', '/setpoint', '/command', '/run_status')


def _scenario():
    try:
        return find_executable('pwa_bringup', 'scenario')
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')


def _env():
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')


def _alive_with(text: str) -> list[int]:
    """PIDs of processes whose command line mentions ``text``."""
    out = []
    for d in Path('/proc').iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if text in cmd and 'pytest' not in cmd:
            out.append(int(d.name))
    return out


def test_two_concurrent_runs_never_share_a_bag(tmp_path):
    scenario = _scenario()
    bags = [tmp_path / 'a', tmp_path / 'b']
    procs = [subprocess.Popen([scenario, 'e41', '--bag', str(b), '--t-end', '0.5'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              env=_env()) for b in bags]
    outs = [p.communicate(timeout=600)[0] for p in procs]
    runs = []
    for p, b, out in zip(procs, bags, outs):
        assert p.returncode == 0, out[-3000:]
        runs.append(json.loads((run_dir_of(b) / 'run.json').read_text()))
    assert runs[0]['ros_domain_id'] != runs[1]['ros_domain_id']
    assert runs[0]['run_id'] != runs[1]['run_id']
    for run, b in zip(runs, bags):
        assert run['complete'], run['reason']
        assert run['steps'] == 1000 and run['state'] == 'DONE'
        arrays = read_arrays(b, list(LOCKSTEP))
        for topic in LOCKSTEP:
            a = arrays[topic]
            # only this run's messages, every step once
            assert set(np.unique(a['run'])) == {float(run['run_id'])}, topic
        for topic in ('/measurement', '/setpoint', '/command'):
            np.testing.assert_array_equal(np.sort(arrays[topic]['k']), np.arange(1000))


def test_a_second_run_pinned_to_a_held_domain_refuses(tmp_path):
    scenario = _scenario()
    dom, fd = hold_domain()          # another run holds this domain
    try:
        proc = subprocess.run([scenario, 'e41', '--bag', str(tmp_path / 'b'), '--domain',
                               str(dom)], capture_output=True, text=True, timeout=120,
                              env=_env())
    finally:
        os.close(fd)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines == [f'error: ROS domain {dom} is in use by another run on this machine '
                     f'(/tmp/pwa_hybrid_domains/{dom}.lock is locked); leave out --domain to '
                     'get a free one'], proc.stderr
    assert not (tmp_path / 'b').exists() and not (tmp_path / 'b.run').exists()


@pytest.mark.parametrize('sig, container', [(signal.SIGTERM, False), (signal.SIGINT, False),
                                            (signal.SIGINT, True)])
def test_a_signal_to_scenario_stops_every_node_and_writes_run_json(tmp_path, sig, container):
    """Also with the lockstep chain in one container process (the stepper inside it: the
    signal reaches the container, whose loop ends the run ABORTED on the stepper's behalf)."""
    scenario = _scenario()
    bag = tmp_path / 'bag'
    rdir = run_dir_of(bag)
    log = tmp_path / 'scenario.log'
    extra = ['--container', 'hydraulic_plant,supervisor,controller'] if container else []
    with log.open('w') as fh:
        proc = subprocess.Popen([scenario, 'e41', '--bag', str(bag), '--grace', '5', *extra],
                                stdout=fh, stderr=subprocess.STDOUT, env=_env())
    try:
        plant_log = rdir / ('container-0.log' if container else 'hydraulic_plant.log')
        t_end = time.monotonic() + 120
        while time.monotonic() < t_end and not (
                plant_log.is_file() and 'step 0' in plant_log.read_text()):
            assert proc.poll() is None, log.read_text()
            time.sleep(0.1)
        assert 'step 0' in plant_log.read_text(), plant_log.read_text()
        time.sleep(1.0)                               # the run is under way (26000 steps)
        proc.send_signal(sig)
        code = proc.wait(90)                          # 3 signals x 5 s grace at most, + bag
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert code == 1, log.read_text()
    assert _alive_with(str(rdir / 'params.yaml')) == []        # no node left running
    run = json.loads((rdir / 'run.json').read_text())
    name = signal.Signals(sig).name
    assert run['interrupted'] == name
    assert run['complete'] is False
    assert run['reason'].startswith(f'interrupted by {name}: '), run['reason']
    assert run['state'] == 'ABORTED' and 0 < run['steps'] < 26000   # the stepper's own word
    nodes = run['nodes']
    assert nodes['hydraulic_plant']['signals'] == [name]      # forwarded to the stepper
    if container:
        for node in ('hydraulic_plant', 'supervisor', 'controller'):
            assert nodes[node]['container'] == 'container-0', nodes
        assert 'container' not in nodes['recorder']
    for node, st in nodes.items():                            # the others left on ABORTED
        assert st['exit_code'] is not None, node
        assert st['signals'][:1] in ([], [name]), (node, st)
    assert run['completion']['state'] == 'ABORTED'
    assert run['messages']['/measurement'] < 26000
