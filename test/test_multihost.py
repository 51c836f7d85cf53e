"""System test: the graph across hosts (network namespaces as hosts, DDS over a switch).

The plant runs on host ``rig``, controller and supervisor on ``ctl``, the recorder on ``rec``
(:class:`pwa_runtime.netns.Hosts`: one namespace each, joined by a bridge; DDS discovers over
multicast with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, UDPv4 only, as between machines).

* The lockstep makes a run independent of latency: the bag of the three-host run holds the
  same messages, byte for byte and stamp for stamp, as the single-host run of the same seed
  and run id (only ``run_status.wall_s``, the wall-clock time, differs).
* The link of ``ctl`` goes down mid-run (``ip link set down`` on its switch port): the plant
  gets no command, stops after its command timeout and says ABORTED (the recorder, still
  connected, records it and closes the bag: complete false); controller and supervisor,
  cut off, hear nothing and leave after their input-silence timeout with a clear line;
  every process ends, nothing runs on.

Needs root and iproute2 (CI runs as root); the namespaces and links are made and removed by
the test, on a link-local subnet that exists only inside them.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from pwa_runtime.netns import Hosts, available

T_END = 1.0     # s: 2000 steps
RUN_ID = 424242
PLACEMENT = {'hydraulic_plant': 'rig', 'controller': 'ctl', 'supervisor': 'ctl',
             'recorder': 'rec'}
LOCKSTEP = ('/measurement', '/setpoint', '/command', '/clock')


def _need_netns():
    why = available()
    if why:
        pytest.fail(f'the multi-host test needs network namespaces: {why}')


def _scenario():
    from pwa_bringup.launcher import find_executable

    try:
        return find_executable('pwa_bringup', 'scenario')
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')


def _graph(tmp_path: Path, hosts: bool, listeners: dict | None = None, **plant) -> Path:
    """The shipped e41 graph, each node placed on its host (or all local)."""
    from pwa_bringup.graph import resolve_path, shipped_graph

    src = Path(shipped_graph('e41'))
    doc = yaml.safe_load(src.read_text())
    doc['parameter_files'] = [str(resolve_path(p, src.parent))
                              for p in doc.get('parameter_files', [])]
    for n in doc['nodes']:
        if hosts:
            n['host'] = PLACEMENT[n['name']]
        if n['name'] == 'hydraulic_plant':
            n['parameters'] = {'t_end': T_END, **plant}
        elif listeners and n['name'] in ('controller', 'supervisor'):
            n['parameters'] = dict(listeners)
    out = tmp_path / f'e41-{"hosts" if hosts else "local"}.yaml'
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def _env(subnet: bool) -> dict[str, str]:
    env = dict(os.environ)
    if subnet:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'   # as between machines: no shared memory
    return env


def _host_args(h: Hosts) -> list[str]:
    out = []
    for host in sorted(set(PLACEMENT.values())):
        out += ['--host', f'{host}={" ".join(h.prefix(host))}']
    return out


def _messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    from rosbags.rosbag2 import Reader

    out: dict[str, list[tuple[int, bytes]]] = {}
    with Reader(bag) as r:
        for conn, stamp, raw in r.messages():
            out.setdefault(conn.topic, []).append((stamp, bytes(raw)))
    return out


def _status_without_wall(raw: bytes) -> tuple:
    from pwa_runtime.topics import RUN_STATUS, decode_cdr

    d = decode_cdr(RUN_STATUS, raw, allow_nonfinite=True)
    return tuple(float(v) for f, v in zip(RUN_STATUS.fields, d) if f != 'wall_s')


def test_three_hosts_give_the_single_host_bag_byte_for_byte(tmp_path):
    _need_netns()
    scenario = _scenario()
    local, multi = tmp_path / 'local', tmp_path / 'multi'
    common = ['--run-id', str(RUN_ID), '--seed', '7']
    r = subprocess.run([scenario, '--graph', str(_graph(tmp_path, False)), '--bag', str(local),
                        *common], capture_output=True, text=True, timeout=300, env=_env(False))
    assert r.returncode == 0, r.stderr[-3000:]
    with Hosts(list(dict.fromkeys(PLACEMENT.values()))) as h:
        r = subprocess.run([scenario, '--graph', str(_graph(tmp_path, True)), '--bag',
                            str(multi), *common, *_host_args(h)],
                           capture_output=True, text=True, timeout=300, env=_env(True))
    assert r.returncode == 0, r.stderr[-3000:]
    run = json.loads((Path(f'{multi}.run') / 'run.json').read_text())
    assert run['complete'] is True and run['run_id'] == RUN_ID, run
    a, b = _messages(local), _messages(multi)
    steps = int(round(T_END / 5e-4))
    for topic in LOCKSTEP:
        assert len(a[topic]) == len(b[topic]) == steps, topic
        assert a[topic] == b[topic], f'{topic}: the three-host bag differs'
    assert [(s, _status_without_wall(m)) for s, m in a['/run_status']] == \
           [(s, _status_without_wall(m)) for s, m in b['/run_status']]


def test_link_down_mid_run_aborts_and_every_node_leaves(tmp_path):
    _need_netns()
    scenario = _scenario()
    bag = tmp_path / 'cut'
    graph = _graph(tmp_path, True, listeners={'input_timeout': 4.0}, t_end=60.0,
                   command_timeout=2.0)
    with Hosts(list(dict.fromkeys(PLACEMENT.values()))) as h:
        proc = subprocess.Popen([scenario, '--graph', str(graph), '--bag', str(bag),
                                 '--run-id', str(RUN_ID), *_host_args(h)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=_env(True))
        try:
            logs = Path(f'{bag}.run')
            t_end = time.monotonic() + 120
            plant_log = logs / 'hydraulic_plant.log'
            while time.monotonic() < t_end and not (
                    plant_log.exists() and 'step 0' in plant_log.read_text()):
                time.sleep(0.2)
            assert plant_log.exists() and 'step 0' in plant_log.read_text()
            time.sleep(2.0)                       # the run is under way across the hosts
            h.link('ctl', up=False)
            t_cut = time.monotonic()
            out, err = proc.communicate(timeout=120)
            took = time.monotonic() - t_cut
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(30)
    assert proc.returncode != 0, 'a cut-off run must not report success'
    assert took < 90, took
    run = json.loads((Path(f'{bag}.run') / 'run.json').read_text())
    assert run['complete'] is False and run['reason'], run
    assert run['state'] == 'ABORTED', run
    assert 'no valid command for step' in plant_log.read_text()
    for node in ('controller', 'supervisor'):
        text = (logs / f'{node}.log').read_text()
        assert 'silence' in text.lower() or 'no input' in text.lower(), (node, text[-800:])
    from pwa_bringup.bagio import needs_reindex, read_arrays

    assert not needs_reindex(bag)                 # the recorder closed the bag
    arrays = read_arrays(bag)
    status = arrays['/run_status']
    assert status['state'][-1] == 2
    steps = int(status['steps'][-1])
    assert 100 < steps < 120000
    k = arrays['/measurement']['k']
    assert list(k[:steps + 1]) == list(range(steps + 1))   # a gap-free prefix, then it stopped
