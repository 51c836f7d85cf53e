"""Parameter files survive namespaces and renames (issue 14): a real controller process
started under ``-r __ns:=/rig1`` with the shipped file, and one renamed ``ctl2`` by a graph
(``-r __node:=ctl2`` and the ``/**/ctl2`` section the launcher writes), read back over the
ROS parameter services. Needs the workspace built and sourced."""

from __future__ import annotations

import os
import subprocess

import pytest

from pwa_bringup.graph import find_package_share, graph_from_doc
from pwa_bringup.launcher import find_executable, node_command, plan_run, write_params_file
from pwa_runtime.testing import isolated_ros_domain


def _exe(pkg, name):
    try:
        return find_executable(pkg, name)
    except FileNotFoundError as exc:
        pytest.fail(f'workspace not built/sourced: {exc}')


def _read_back(node_fqn: str, names: list[str]) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx)
    try:
        probe = rclpy.create_node('param_probe', context=ctx)
        client = AsyncParameterClient(probe, node_fqn)
        assert client.wait_for_services(timeout_sec=60.0), f'{node_fqn}: no parameter services'
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(probe)
        fut = client.get_parameters(names)
        ex.spin_until_future_complete(fut, timeout_sec=60.0)
        assert fut.done(), f'{node_fqn}: get_parameters timed out'
        values = [parameter_value_to_python(v) for v in fut.result().values]
        probe.destroy_node()
        return dict(zip(names, values))
    finally:
        rclpy.try_shutdown(context=ctx)


def _start(cmd, log):
    with log.open('w') as fh:
        return subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                env=os.environ.copy())


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def test_shipped_file_applies_under_a_namespace(tmp_path):
    shipped = find_package_share('pwa_bringup') / 'config' / 'diode-0200.yaml'
    cmd = [_exe('pwa_controller', 'controller'), '--ros-args', '-r', '__ns:=/rig1',
           '--params-file', str(shipped)]
    with isolated_ros_domain():
        proc = _start(cmd, tmp_path / 'ctl.log')
        try:
            got = _read_back('/rig1/controller', ['law', 'u_max', 'ki', 'spin', 'dt'])
        finally:
            _stop(proc)
    # the /**/controller section (defaults: hybrid_hydraulic, 1.0, 0.0) and /** block
    assert got == {'law': 'state_feedback', 'u_max': 1000.0, 'ki': 30000.0, 'spin': 'fast',
                   'dt': 5e-4}, (tmp_path / 'ctl.log').read_text()


def test_a_renamed_node_gets_its_section_from_the_launcher(tmp_path):
    graph = graph_from_doc({
        'format': 1, 'name': 'renamed', 'stepper': 'ctl2',
        'nodes': [{'name': 'ctl2', 'package': 'pwa_controller', 'executable': 'controller',
                   'parameters': {'u_max': 0.5, 'lpf_cutoff_hz': 50.0}}]}, 'G')
    plan = plan_run(graph, run_id=5)
    pfile = write_params_file(plan.params, tmp_path / 'params.yaml', {'spin': 'executor'})
    assert '/**/ctl2:' in pfile.read_text() and '/**:' in pfile.read_text()
    with isolated_ros_domain():
        cmd = node_command(plan, 'ctl2', pfile, tmp_path / 'bag', dict(os.environ))
        assert '__node:=ctl2' in cmd
        proc = _start(cmd, tmp_path / 'ctl2.log')
        try:
            got = _read_back('/ctl2', ['u_max', 'lpf_cutoff_hz', 'spin'])
        finally:
            _stop(proc)
    assert got == {'u_max': 0.5, 'lpf_cutoff_hz': 50.0, 'spin': 'executor'}, \
        (tmp_path / 'ctl2.log').read_text()
