"""The scenario launcher: node parameters equal the scenario factories, generated files are
current, run ids and domains, one-line errors, short composed runs of a shipped and a user
graph leave a complete bag and run.json beside it."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from pwa_bringup.launcher import check_parameters, main, scenario_parameters

ROOT = Path(__file__).resolve().parents[3]
HYDRAULIC = ('paper-d-003', 'paper-d-007', 'e41', 'e42')


@pytest.mark.parametrize('name', HYDRAULIC)
def test_node_parameters_build_the_scenario_objects(name):
    from mode_switch.node import PARAMS as SUP
    from mode_switch.node import relay_spec_from_params
    from mode_switch.scenarios import get_spec, make_controller, make_plant
    from pwa_controller.node import PARAMS as CTL
    from pwa_controller.node import build_hybrid
    from pwa_plant.node import PARAMS as PLANT
    from pwa_plant.node import build_plant

    params = scenario_parameters(name, seed=3)
    check_parameters(params)
    spec = get_spec(name)
    plant_p = PLANT.check(params['hydraulic_plant'])
    ours, theirs = build_plant(plant_p), make_plant(spec, 'full_order', seed=3)
    ctl_ours, ctl_theirs = build_hybrid(CTL.check(params['controller'])), make_controller(spec)
    assert relay_spec_from_params(SUP.check(params['supervisor']), spec) == spec.relay
    assert plant_p['t_end'] == spec.t_end
    u_seq = 0.2 * np.sin(np.arange(200) / 20.0)
    for u in u_seq:   # same plant, same sensors, same noise draws; same controller
        y1, y2 = ours.measure(), theirs.measure()
        np.testing.assert_array_equal(y1, y2)
        assert ctl_ours.step(y1.tolist(), -1, 0.01, 5e-4) == \
            ctl_theirs.step(y2.tolist(), -1, 0.01, 5e-4)
        ours.step(u, 5e-4)
        theirs.step(u, 5e-4)


def test_bad_parameters_are_named():
    params = scenario_parameters('e41')
    params['controller']['gain_preset'] = 'paper_x'
    with pytest.raises(ValueError, match="node 'controller': parameter 'gain_preset'"):
        check_parameters(params)


def test_generated_configs_and_docs_are_current():
    from pwa_bringup.params import main as params_main

    assert params_main(['--check', str(ROOT)]) == 0, \
        'run: python -m pwa_bringup.params --write'


def test_run_ids_are_drawn_in_range_and_differ():
    import random

    from pwa_bringup.launcher import RUN_ID_MAX, draw_run_id

    assert RUN_ID_MAX == 2**53 - 1 == int(float(RUN_ID_MAX))   # exact as float64
    ids = [draw_run_id() for _ in range(1000)]
    assert all(1 <= i <= RUN_ID_MAX for i in ids) and len(set(ids)) == 1000
    rng = random.Random(3)
    assert draw_run_id(rng) == random.Random(3).randrange(RUN_ID_MAX) + 1
    # bounds: a generator that returns its extremes gives 1 and 2**53 - 1
    assert draw_run_id(type('R', (), {'randrange': lambda self, n: 0})()) == 1
    assert draw_run_id(type('R', (), {'randrange': lambda self, n: n - 1})()) == RUN_ID_MAX


def test_node_command_carries_run_id_name_remaps_and_host_prefix(tmp_path, monkeypatch):
    from pwa_bringup import launcher
    from pwa_bringup.graph import graph_doc, graph_from_doc, load_graph, shipped_graph
    from pwa_bringup.launcher import node_command, plan_run

    monkeypatch.setattr(launcher, 'find_executable', lambda pkg, exe: f'/opt/{pkg}/{exe}')
    doc = graph_doc(load_graph(shipped_graph('e41')))
    doc['nodes'][3].update(host='plant', remaps={'command': '/rig1/command'})
    g = graph_from_doc(doc, 'G', shipped_graph('e41'))
    plan = plan_run(g, run_id=987654321, hosts={'plant': ['ip', 'netns', 'exec', 'h1']})
    env = {'ROS_DOMAIN_ID': '42', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    p = tmp_path / 'params.yaml'
    rec = node_command(plan, 'recorder', p, tmp_path / 'bag', env)
    assert rec == ['/opt/pwa_bringup/recorder', '--ros-args', '-r', '__node:=recorder',
                   '--params-file', str(p), '-p', 'run_id:=987654321',
                   '-p', f'bag:={tmp_path / "bag"}']
    plant = node_command(plan, 'hydraulic_plant', p, tmp_path / 'bag', env)
    assert plant == ['ip', 'netns', 'exec', 'h1', 'env', 'ROS_DOMAIN_ID=42',
                     'ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET', '/opt/pwa_plant/hydraulic_plant',
                     '--ros-args', '-r', '__node:=hydraulic_plant', '--params-file', str(p),
                     '-p', 'run_id:=987654321', '-r', 'command:=/rig1/command']


def test_domains_are_held_one_run_each():
    from pwa_bringup.launcher import DomainBusy, hold_domain

    a, fa = hold_domain()
    try:
        b, fb = hold_domain()
        try:
            assert a != b and 1 <= a <= 100 and 1 <= b <= 100
            with pytest.raises(DomainBusy, match=f'ROS domain {a} is in use by another run'):
                hold_domain(a)
        finally:
            os.close(fb)
    finally:
        os.close(fa)
    c, fc = hold_domain(a)          # released: free again
    os.close(fc)
    assert c == a


def _one_error_line(capsys):
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('error: '), err
    assert 'Traceback' not in err
    return lines[0]


@pytest.mark.parametrize('argv, message', [
    (['e43', '--bag', '{tmp}/b'], "unknown scenario 'e43'"),
    (['--graph', '{tmp}/none.yaml', '--bag', '{tmp}/b'], 'does not exist'),
    (['--graph', '{tmp}/broken.yaml', '--bag', '{tmp}/b'], 'not valid YAML at line'),
    (['e41', '--bag', '{tmp}/b', '--params-file', '{tmp}/broken.yaml'], 'not valid YAML'),
    (['e41', '--bag', '{tmp}/b', '--params-file', '{tmp}/typo.yaml'],
     "section '/**/controler' matches no node of graph 'e41'"),
    (['e41', '--bag', '{tmp}/full'], 'exists and is not empty'),
    (['e41', '--bag', '{tmp}/b', '--t-end', '-1'], "'t_end'"),
    (['e41', '--bag', '{tmp}/b', '--set', 'controller.u_mx=0.5'],
     "unknown parameter 'u_mx'"),
    (['e41', '--bag', '{tmp}/b', '--model', 'polynomial'], "'model'"),
    (['e41', '--bag', '{tmp}/b', '--host', 'plant'], 'expected NAME=PREFIX'),
    (['e41', '--bag', '{tmp}/b', '--seed', 'x'], "invalid int value: 'x'"),
    (['e41', '--bag', '{tmp}/b', '--composed', '--domain', '{busy}'],
     'is in use by another run'),
    (['e41'], '--bag DIR is required'),
    ([], 'give a scenario NAME'),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    from pwa_bringup.launcher import hold_domain

    (tmp_path / 'broken.yaml').write_text('a: [1,\n')
    (tmp_path / 'typo.yaml').write_text('/**/controler:\n  ros__parameters: {u_max: 0.5}\n')
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('')
    busy, fd = hold_domain()
    try:
        argv = [a.format(tmp=tmp_path, busy=busy) for a in argv]
        try:
            code = main(argv)
        except SystemExit as exc:    # argparse's own errors, also one line
            code = exc.code
    finally:
        os.close(fd)
    assert code == 2
    assert message in _one_error_line(capsys)
    assert not (tmp_path / 'b').exists() and not (tmp_path / 'b.run').exists()


def test_list_names_every_shipped_graph(capsys):
    from pwa_bringup.graph import list_shipped_graphs

    assert main(['--list']) == 0
    out = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in out] == list_shipped_graphs()
    assert any(ln.startswith('e41 ') and 'hard stop' in ln for ln in out)


def _run_json(bag: Path) -> dict:
    from pwa_bringup.launcher import run_dir_of

    return json.loads((run_dir_of(bag) / 'run.json').read_text())


def test_short_composed_run_writes_a_complete_bag_and_run_json(tmp_path):
    from pwa_bringup.bagio import read_arrays
    from pwa_bringup.launcher import run_dir_of

    bag = tmp_path / 'bag'
    code = main(['e41', '--bag', str(bag), '--composed', '--t-end', '0.05', '--run-id', '77'])
    assert code == 0
    run = _run_json(bag)
    assert run_dir_of(bag) == tmp_path / 'bag.run' and not (bag / 'run.json').exists()
    assert run['run_id'] == 77 and 1 <= run['ros_domain_id'] <= 100
    assert run['steps'] == 100 and run['state'] == 'DONE' and run['expected_steps'] == 100
    assert run['complete'], run['reason']
    assert run['completion']['topics']['command']['present'] == 100
    assert run['messages']['/measurement'] == 100 and run['messages']['/command'] == 100
    assert all(n['exit_code'] == 0 for n in run['nodes'].values())
    assert run['real_time_factor'] > 0
    # in one process the subscribers never leave before the loop ends: the stepper leaves
    # when its local peers have finished, not at the end of its linger bound
    assert run['linger']['ended_by'] == 'local peers finished', run['linger']
    for topic in ('/measurement', '/setpoint', '/command', '/run_status'):
        a = read_arrays(bag, [topic])[topic]
        assert set(a['run']) == {77.0}, topic
    assert main(['e41', '--bag', str(bag), '--composed']) == 2   # refuses a non-empty DIR


def _diode_graph(tmp_path, container=None, t_end=0.02):
    """The diode loop with its nodes renamed (rec, ctl, rig), its own parameter file; with
    ``container``: ctl and rig carry ``container: <it>``. 0.5 ms steps."""
    import yaml

    (tmp_path / 'p.yaml').write_text(yaml.safe_dump({
        '/**': {'ros__parameters': {'use_sim_time': True}},
        '/**/rig': {'ros__parameters': {'circuit': 'V.3', 'source': 'command', 't_end': t_end,
                                        'min_subscribers': 2, 'reference': 0.2}},
        '/**/ctl': {'ros__parameters': {
            'law': 'state_feedback', 'state_fields': ['x1', 'x2'], 'output_field': 'x1',
            'reference_field': 'r', 'gains': [10.0, 5.0], 'ki': 30000.0, 'ff': 0.0,
            'u_min': -1000.0, 'u_max': 1000.0, 'with_setpoint': False}}}))
    box = {} if container is None else {'container': container}
    (tmp_path / 'g.yaml').write_text(yaml.safe_dump({
        'format': 1, 'name': 'mine', 'stepper': 'rig', 'expect': ['measurement', 'command'],
        'parameter_files': ['p.yaml'],
        'nodes': [{'name': 'rec', 'package': 'pwa_bringup', 'executable': 'recorder'},
                  {'name': 'ctl', 'package': 'pwa_controller', 'executable': 'controller',
                   **box},
                  {'name': 'rig', 'package': 'diode_circuit', 'executable': 'diode_rig',
                   **box}]}))
    return tmp_path / 'g.yaml'


def test_a_user_graph_with_renamed_nodes_runs_composed(tmp_path):
    """Any graph: the diode loop with its nodes renamed, its own parameter file, the
    recorder's expected topics from the graph."""
    bag = tmp_path / 'bag'
    assert main(['--graph', str(_diode_graph(tmp_path)), '--bag', str(bag), '--composed']) == 0
    run = _run_json(bag)
    assert run['scenario'] == 'mine' and run['steps'] == 40 and run['complete'], run['reason']
    assert set(run['nodes']) == {'rec', 'ctl', 'rig'}
    assert run['messages']['/command'] == 40


def test_a_graph_file_names_its_containers(tmp_path, capsys):
    """``container: loop`` on two nodes of a graph file: they share a process, the recorder
    keeps its own (recording every message from outside the container, 2000 steps at many
    times real time); a --container naming one of them again is refused."""
    graph = _diode_graph(tmp_path, container='loop', t_end=1.0)
    bag = tmp_path / 'bag'
    assert main(['--graph', str(graph), '--bag', str(bag), '--cpu-latency', 'none']) == 0
    run = _run_json(bag)
    assert run['complete'], run['reason']
    assert run['containers'] == [['ctl', 'rig']] and run['messages']['/command'] == 2000
    assert {n: s.get('container') for n, s in run['nodes'].items()} == {
        'rec': None, 'ctl': 'container-0', 'rig': 'container-0'}
    code = main(['--graph', str(graph), '--bag', str(tmp_path / 'b2'), '--container', 'rig'])
    assert code == 2 and "'rig' is in two containers" in capsys.readouterr().err


def test_recorder_niceness_out_of_range_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(['e41', '--bag', str(tmp_path / 'bag'), '--recorder-nice', '20'])
    assert exc.value.code == 2
    assert '--recorder-nice' in capsys.readouterr().err
    from pwa_bringup.graph import load_graph, shipped_graph
    from pwa_bringup.launcher import plan_run, run_processes

    with pytest.raises(ValueError, match='recorder_nice'):
        run_processes(plan_run(load_graph(shipped_graph('e41'))), tmp_path / 'p.yaml',
                      tmp_path / 'bag', tmp_path, timeout=1.0, recorder_nice=-1)
    assert not (tmp_path / 'bag').exists()


def test_a_node_behind_a_host_prefix_runs_in_the_graph(tmp_path):
    """Issue 16 groundwork: the plant on host 'plant', started behind the prefix given by
    --host (here `nice -n 1`, a stand-in for `ip netns exec h1`) with the run's ROS settings
    carried by env; the run is complete. Needs the workspace built and sourced."""
    import yaml

    from pwa_bringup.graph import graph_doc, load_graph, shipped_graph
    from pwa_bringup.launcher import find_executable, run_dir_of

    try:
        find_executable('pwa_bringup', 'recorder')
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')
    doc = graph_doc(load_graph(shipped_graph('e41')))
    doc['nodes'][3]['host'] = 'plant'
    (tmp_path / 'g.yaml').write_text(yaml.safe_dump(doc))
    bag = tmp_path / 'bag'
    code = main(['--graph', str(tmp_path / 'g.yaml'), '--bag', str(bag), '--t-end', '0.1',
                 '--host', 'plant=nice -n 1'])
    run = _run_json(bag)
    assert code == 0 and run['complete'], run['reason']
    assert run['hosts'] == {'plant': 'nice -n 1'} and run['steps'] == 200
    first = (run_dir_of(bag) / 'hydraulic_plant.log').read_text().splitlines()[0]
    assert first.startswith(f'# nice -n 1 env ROS_DOMAIN_ID={run["ros_domain_id"]} ')
    assert f'-p run_id:={run["run_id"]}' in first
    other = (run_dir_of(bag) / 'controller.log').read_text().splitlines()[0]
    assert other.startswith('# /') and ' env ' not in other      # no host: no prefix


@pytest.mark.parametrize('arg, words', [
    ('controller', 'expected NODE=CPUS'), ('nobody=0', "no node 'nobody'"),
    ('controller=a', "'a' is not a CPU"), ('controller=3-1', "'3-1' is not a CPU range"),
    ('controller=4096', 'CPU 4096 is not usable here')])
def test_a_bad_cpu_affinity_is_one_line(tmp_path, capsys, arg, words):
    code = main(['e41', '--bag', str(tmp_path / 'bag'), '--cpus', arg])
    err = capsys.readouterr().err
    assert code == 2 and words in err and err.count('\n') == 1, err
    assert not (tmp_path / 'bag').exists()


def test_cpus_and_composed_exclude_each_other(tmp_path, capsys):
    code = main(['e41', '--composed', '--bag', str(tmp_path / 'bag'), '--cpus', 'recorder=0'])
    assert code == 2 and 'no --cpus' in capsys.readouterr().err


@pytest.mark.parametrize('value, words', [('-1', 'got -1'), ('2000000000', 'got 2000000000')])
def test_a_bad_cpu_latency_is_refused(tmp_path, capsys, value, words):
    code = main(['e41', '--bag', str(tmp_path / 'bag'), '--cpu-latency', value])
    err = capsys.readouterr().err
    assert code == 2 and words in err, err
    assert not (tmp_path / 'bag').exists()


def test_a_cpu_latency_device_that_cannot_be_opened_is_refused(tmp_path, capsys, monkeypatch):
    from pwa_runtime import cpu_latency

    monkeypatch.setattr(cpu_latency, 'PM_QOS_DEVICE', tmp_path / 'no' / 'cpu_dma_latency')
    code = main(['e41', '--bag', str(tmp_path / 'bag'), '--cpu-latency', '0'])
    err = capsys.readouterr().err
    assert code == 2 and 'cpu_dma_latency' in err and 'No such file' in err, err


def test_the_affinity_reaches_the_node_process(tmp_path):
    """``_preexec`` in a real child: the affinity set before exec is the child's."""
    import subprocess
    import sys

    from pwa_bringup.launcher import _preexec

    one = min(os.sched_getaffinity(0))
    code = 'import os; print(sorted(os.sched_getaffinity(0)))'
    out = subprocess.run([sys.executable, '-c', code],
                         preexec_fn=_preexec(0, frozenset({one})), capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == f'[{one}]'


def test_a_run_with_cpus_and_a_cpu_latency_request(tmp_path):
    """Every node pinned by --cpus (the plant's process checked through a --host wrapper that
    reports its own affinity before it execs the node) and, where /dev/cpu_dma_latency may be
    written, a 0 us latency request held during the run (the kernel's value in run.json)."""
    import sys

    import yaml

    from pwa_bringup.graph import graph_doc, load_graph, shipped_graph
    from pwa_runtime.cpu_latency import PM_QOS_DEVICE

    one = min(os.sched_getaffinity(0))
    seen = tmp_path / 'affinity.txt'
    wrapper = tmp_path / 'report_affinity.py'
    wrapper.write_text('import os, sys\n'
                       f'open({str(seen)!r}, "w").write(repr(sorted(os.sched_getaffinity(0))))\n'
                       'os.execvp(sys.argv[1], sys.argv[1:])\n')
    doc = graph_doc(load_graph(shipped_graph('e41')))
    doc['nodes'][3]['host'] = 'plant'
    (tmp_path / 'g.yaml').write_text(yaml.safe_dump(doc))
    writable = os.access(PM_QOS_DEVICE, os.W_OK)
    latency = ['--cpu-latency', '0'] if writable else []
    bag = tmp_path / 'bag'
    args = ['--graph', str(tmp_path / 'g.yaml'), '--bag', str(bag), '--t-end', '0.05',
            '--host', f'plant={sys.executable} {wrapper}', *latency]
    for n in ('hydraulic_plant', 'supervisor', 'controller', 'recorder'):
        args += ['--cpus', f'{n}={one}']
    code = main(args)
    run = _run_json(bag)
    assert code == 0 and run['complete'], run['reason']
    assert run['cpus'] == {n: [one] for n in ('hydraulic_plant', 'supervisor', 'controller',
                                              'recorder')}
    assert seen.read_text() == f'[{one}]'
    if latency:
        assert run['cpu_latency'] == '0' and run['cpu_latency_us'] == 0
        assert run['host_idle']['cpu_latency_request_us'] == 0
    else:   # the default, auto, could not open the device: it says so and goes on
        assert run['cpu_latency'] == 'auto' and run['cpu_latency_us'] is None
        assert 'auto: none held' in run['cpu_latency_note']


@pytest.mark.parametrize('extra, reason', [
    ([], None),
    (['--placement', 'none'], '--placement none: left to the scheduler'),
    (['--spin-wait', '0.001'], 'the stepper busy-waits (spin_wait)'),
])
def test_the_graph_placement_pins_each_group_to_its_cpu(tmp_path, extra, reason):
    """E.4.1's placement (plant with supervisor, controller with recorder) where this host
    has fewer CPUs than the four processes: the affinity each process really had, read back
    by the launcher, is its group's CPU; off (every process on every CPU) with --placement
    none, with a busy-waiting stepper, and on a host with four CPUs or more."""
    from pwa_bringup.placement import split_cpus

    usable = sorted(os.sched_getaffinity(0))
    bag = tmp_path / 'bag'
    code = main(['e41', '--bag', str(bag), '--t-end', '0.05', *extra])
    run = _run_json(bag)
    assert code == 0 and run['complete'], run['reason']
    nodes = ('hydraulic_plant', 'supervisor', 'controller', 'recorder')
    if reason is None and 2 <= len(usable) < 4:
        first, second = (sorted(c) for c in split_cpus(usable, 2))
        want = {'hydraulic_plant': first, 'supervisor': first, 'controller': second,
                'recorder': second}
        assert run['placement_cpus'] == want and run['affinity'] == want
        assert run['placement_note'].startswith("graph e41's placement, ")
    else:
        assert run['placement_cpus'] == {}
        assert run['affinity'] == {n: usable for n in nodes}
        assert (reason or f'{len(usable)} CPU') in run['placement_note']
    assert run['placement'] == ('none' if '--placement' in extra else 'auto')


def test_cpu_latency_auto_holds_0_us_where_it_may_and_none_holds_nothing(tmp_path, capsys,
                                                                        monkeypatch):
    """The launcher's default (auto) holds 0 us when the device may be written (a stand-in
    file here: what was written is read back), goes on without where it may not, and
    ``none`` opens nothing; a bad value is one line, exit 2."""
    import argparse
    import struct

    from pwa_bringup.launcher import _cpu_latency
    from pwa_runtime import cpu_latency

    dev = tmp_path / 'cpu_dma_latency'
    dev.write_bytes(b'')
    monkeypatch.setattr(cpu_latency, 'PM_QOS_DEVICE', dev)
    a = argparse.Namespace(cpu_latency='auto')
    req = _cpu_latency(a)
    assert req is not None and req.held and a.cpu_latency_us == 0 and a.cpu_latency_note is None
    req.close()
    assert struct.unpack('=i', dev.read_bytes()) == (0,)
    monkeypatch.setattr(cpu_latency, 'PM_QOS_DEVICE', tmp_path / 'no' / 'cpu_dma_latency')
    a = argparse.Namespace(cpu_latency='auto')
    assert _cpu_latency(a) is None and a.cpu_latency_us is None
    assert 'auto: none held' in a.cpu_latency_note and 'No such file' in a.cpu_latency_note
    a = argparse.Namespace(cpu_latency='none')
    assert _cpu_latency(a) is None and a.cpu_latency_note is None
    code = main(['e41', '--bag', str(tmp_path / 'bag'), '--cpu-latency', 'low'])
    err = capsys.readouterr().err
    assert code == 2 and "auto, none or microseconds, got 'low'" in err, err


def test_a_container_runs_the_chain_in_one_process_and_records_apart(tmp_path):
    """``--container``: the lockstep chain in one process (pwa_bringup.container, its
    messages handed over inside it), the recorder in its own; the bag is complete."""
    import re

    from pwa_bringup.launcher import run_dir_of

    bag = tmp_path / 'bag'
    chain = ['hydraulic_plant', 'supervisor', 'controller']
    code = main(['e41', '--bag', str(bag), '--t-end', '0.05', '--cpu-latency', 'none',
                 '--container', ','.join(chain)])
    assert code == 0
    run = _run_json(bag)
    assert run['complete'], run['reason']
    assert run['steps'] == 100 and run['messages']['/command'] == 100
    assert run['containers'] == [chain] and run['intra_process'] is True
    assert {n: s.get('container') for n, s in run['nodes'].items()} == {
        'recorder': None, **{n: 'container-0' for n in chain}}
    assert all(s['exit_code'] == 0 for s in run['nodes'].values())
    rdir = run_dir_of(bag)
    assert sorted(p.name for p in rdir.glob('*.log')) == ['container-0.log', 'recorder.log']
    log = (rdir / 'container-0.log').read_text()
    assert log.startswith('# ') and 'hydraulic_plant=hydraulic_plant' in log.splitlines()[0]
    # one loop for the three: measurement to 2 readers, setpoint and command to 1 each
    m = re.search(r'spin \(fast\): .*?, (\d+) messages', log)
    assert m and int(m.group(1)) >= 4 * 100, log[-2000:]


@pytest.mark.parametrize('args, words', [
    (['--container', 'hydraulic_plant,nowhere'], "has no node 'nowhere'"),
    (['--container', 'supervisor,controller', '--container', 'controller,recorder'],
     "'controller' is in two containers"),
    (['--container', 'supervisor,supervisor'], 'a node named twice'),
    (['--container', ','], 'expected NODE,NODE'),
    (['--composed', '--container', 'supervisor,controller'], 'no --container'),
    (['--container', 'supervisor,controller', '--cpus', 'controller=0'],
     "'controller' has --cpus"),
    (['--container', 'recorder,supervisor', '--recorder-nice', '10'],
     "the recorder 'recorder' shares a container"),
    (['--container', 'hydraulic_plant,controller', '--spin-wait', '0.001'],
     "the stepper 'hydraulic_plant' shares a container"),
    (['--composed', '--spin-wait', '0.001'], 'no wait to poll through'),
])
def test_a_bad_container_is_refused_with_one_line(tmp_path, capsys, args, words):
    code = main(['e41', '--bag', str(tmp_path / 'bag'), *args])
    err = capsys.readouterr().err
    assert code == 2 and words in err, err
    assert not (tmp_path / 'bag').exists()


def test_the_container_executable_refuses_what_it_cannot_run(tmp_path, capsys):
    from pwa_bringup import container

    with pytest.raises(SystemExit) as exc:
        container.main(['container', '--help'])
    assert exc.value.code == 0 and 'NODE=EXECUTABLE' in capsys.readouterr().out
    for bad, words in ((['x=nope'], "'nope' cannot run in a container"),
                       (['x'], 'expected NODE=EXECUTABLE'),
                       (['x=recorder', 'x=controller'], "node 'x' given twice"),
                       (['x=recorder', '--remap', 'y:a:=b'], "--remap 'y:a:=b'")):
        with pytest.raises(SystemExit) as exc:
            container.main(['container', '--params-file', str(tmp_path / 'p.yaml'),
                            '--run-id', '1', *bad])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and words in err, (bad, err)


def test_every_lockstep_executable_can_share_a_process():
    """--composed and containers build the participants of these executables (a user's
    model file through pwa_model_plant included); anything else is refused by name."""
    from pwa_bringup.container import participant_factory
    from pwa_bringup.launcher import find_executable

    for exe, cls in (('recorder', 'RecorderNode'), ('supervisor', 'SupervisorNode'),
                     ('controller', 'ControllerNode'), ('hydraulic_plant', 'PlantNode'),
                     ('pwa_model_plant', 'ModelPlantNode'), ('diode_rig', 'DiodeRigNode')):
        factory = participant_factory(exe)
        assert factory.__name__ == cls and callable(getattr(factory, 'tick', None)), exe
        pkg = factory.__module__.split('.')[0]
        assert find_executable(pkg, exe)          # the same node as its own executable
    with pytest.raises(KeyError, match="'design' cannot run in a container"):
        participant_factory('design')
