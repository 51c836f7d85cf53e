"""Fault injection on the command line and parameter files of the real executables
(issue 12): every bad input stops the node with one line on stderr and exit 2, no
traceback; integer values for double parameters are accepted; atomic sets apply wholly or
not at all. Each process runs in its own isolated ROS domain, bounded in time.
"""

from __future__ import annotations

import pytest

from pwa_bringup.launcher import find_executable
from pwa_runtime.graph_testing import NodeProcess, ros_context
from pwa_runtime.testing import isolated_ros_domain

NODES = {'hydraulic_plant': ('pwa_plant', 'hydraulic_plant'),
         'controller': ('pwa_controller', 'controller'),
         'supervisor': ('mode_switch', 'supervisor'),
         'diode_rig': ('diode_circuit', 'diode_rig')}


def _exe(node):
    try:
        return find_executable(*NODES[node])
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')


def _errors(out):
    return [line for line in out.splitlines() if not line.startswith(('[INFO]', '[WARN]'))]


CASES = [
    ('hydraulic_plant', ['-p', 't_end:=-1.0'],
     "parameter 't_end' = -1.0: outside the range [0.001, 100000.0]"),
    ('hydraulic_plant', ['-p', 't_ned:=2.0'],
     "unknown parameter 't_ned' (did you mean 't_end'?)"),
    ('hydraulic_plant', ['-p', 'model:=3'], "parameter 'model' = 3: must be a string"),
    ('hydraulic_plant', ['-p', 'run_id:=-5'], "parameter 'run_id' = -5: outside the range"),
    ('controller', ['-p', 'with_setpoint:=false'],
     'the hybrid law needs the supervisor\'s mode and reference: with_setpoint must be true'),
    ('controller', ['-p', 'u_max:=2.0'], 'u_max must lie in (0, 1] for the hybrid law'),
    ('controller', ['-p', 'u_max:=1e6'], 'u_max must lie in (0, 1] for the hybrid law'),
    ('supervisor', ['-p', 'alpah:=1.0'], "unknown parameter 'alpah' (did you mean 'alpha'?)"),
    ('diode_rig', ['-p', 'u_mx:=5.0'], "unknown parameter 'u_mx' (did you mean 'u_max'?)"),
]


@pytest.mark.parametrize('node, args, line', CASES)
def test_bad_command_line_one_line_exit_2(node, args, line):
    with isolated_ros_domain(), NodeProcess(_exe(node), '--ros-args', *args) as proc:
        code = proc.wait(60)
        out = proc.output()
    assert code == 2, out
    errs = _errors(out)
    assert len(errs) == 1 and line in errs[0] and errs[0].startswith('error: '), out
    assert 'Traceback' not in out


FILES = [
    ('broken', 'hydraulic_plant:\n  ros__parameters:\n    t_end: [1, 2\n',
     'not valid YAML (line 4, column 1)'),
    ('misspelled section', 'hydrualic_plant:\n  ros__parameters:\n    t_end: 1.0\n',
     "section 'hydrualic_plant' matches no node (did you mean 'hydraulic_plant'?)"),
    ('unknown, plain section', 'hydraulic_plant:\n  ros__parameters:\n    t_ned: 1.0\n',
     "unknown parameter 't_ned' (did you mean 't_end'?)"),
    ('unknown, /name', '/hydraulic_plant:\n  ros__parameters:\n    seeed: 1\n',
     "unknown parameter 'seeed' (did you mean 'seed'?)"),
    ('unknown, /**/name', '/**/hydraulic_plant:\n  ros__parameters:\n    linger_s: 1.0\n',
     "unknown parameter 'linger_s' (did you mean 'linger'?)"),
    ('unknown, namespaced', '/rig/hydraulic_plant:\n  ros__parameters:\n    dtt: 0.001\n',
     "unknown parameter 'dtt' (did you mean 'dt'?)"),
    ('out of range in /**', '/**:\n  ros__parameters:\n    t_end: -3.0\n',
     "parameter 't_end' = -3.0: outside the range"),
    ('no ros__parameters', 'hydraulic_plant:\n  t_end: 1.0\n',
     "section 'hydraulic_plant' needs a mapping 'ros__parameters'"),
    ('not node sections', '- 1\n- 2\n', 'expected node sections'),
]


@pytest.mark.parametrize('what, text, line', FILES, ids=[f[0] for f in FILES])
def test_bad_params_file_one_line_exit_2(tmp_path, what, text, line):
    f = tmp_path / 'p.yaml'
    f.write_text(text)
    args = ['--ros-args', '--params-file', str(f)]
    if what == 'unknown, namespaced':
        args += ['-r', '__ns:=/rig']
    with isolated_ros_domain(), NodeProcess(_exe('hydraulic_plant'), *args) as proc:
        code = proc.wait(60)
        out = proc.output()
    assert code == 2, out
    errs = _errors(out)
    assert len(errs) == 1 and line in errs[0], out
    assert 'Traceback' not in out


def test_an_integer_for_a_double_is_accepted_and_other_nodes_wildcard_names_spared(tmp_path):
    """``-p t_end:=2`` (ROS users type integers for doubles) and a /** section naming a
    parameter of another node: the plant starts (and gives up waiting: exit 1, no exit 2)."""
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    watchdog_timeout: 0.5\n'
                 'hydraulic_plant:\n  ros__parameters:\n    linger: 0\n')
    with isolated_ros_domain(), NodeProcess(
            _exe('hydraulic_plant'), '--ros-args', '--params-file', str(f),
            '-p', 't_end:=2', '-p', 'start_timeout:=1') as proc:
        code = proc.wait(60)
        out = proc.output()
    assert code == 1 and 'gave up after 1 s' in out, out
    assert '4000 steps' in out          # t_end = 2 s at 2 kHz


def test_atomic_parameter_set_applies_wholly_or_not_at_all():
    from rclpy.parameter import Parameter

    from pwa_controller.node import ControllerNode

    with ros_context() as ctx:
        ctl = ControllerNode(ctx, ['--ros-args'])
        node = ctl.node
        res = node.set_parameters_atomically([Parameter('watchdog_timeout', value=2.0),
                                              Parameter('u_max', value=-1.0)])
        assert not res.successful and 'u_max must lie in (0, 1]' in res.reason
        assert ctl.p['watchdog_timeout'] == 1.0 and ctl.p['u_max'] == 1.0
        assert node.get_parameter('watchdog_timeout').value == 1.0
        res = node.set_parameters_atomically([Parameter('watchdog_timeout', value=2.0),
                                              Parameter('u_max', value=0.8)])
        assert res.successful and ctl.p['watchdog_timeout'] == 2.0 and ctl.ctl.u_max == 0.8
        node.destroy_node()


HELP = {'hydraulic_plant': ('pwa_plant', 'hydraulic_plant', 'pwa_plant.node'),
        'pwa_model_plant': ('pwa_plant', 'pwa_model_plant', 'pwa_plant.model_node'),
        'controller': ('pwa_controller', 'controller', 'pwa_controller.node'),
        'supervisor': ('mode_switch', 'supervisor', 'mode_switch.node'),
        'diode_rig': ('diode_circuit', 'diode_rig', 'diode_circuit.node'),
        'recorder': ('pwa_bringup', 'recorder', 'pwa_bringup.recorder')}


@pytest.mark.parametrize('node', sorted(HELP))
def test_help_prints_every_parameter_and_starts_nothing(tmp_path, node):
    """``NODE --help`` (as ``ros2 run PKG NODE --help`` passes it) prints the usage and every
    parameter with its default, exits 0, and creates no node: the recorder used to record a
    bag to ./bag."""
    import importlib
    import os
    import subprocess

    pkg, exe, module = HELP[node]
    table = importlib.import_module(module).PARAMS
    with isolated_ros_domain():
        p = subprocess.run([find_executable(pkg, exe), '--help'], cwd=tmp_path, timeout=60,
                           capture_output=True, text=True, env=os.environ.copy())
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f'usage: {node} [--ros-args'), p.stdout[:200]
    for name in table.names:
        assert f'\n  {name} (default ' in p.stdout, name
    assert list(tmp_path.iterdir()) == [] and 'Traceback' not in p.stderr
