"""The diode graph in one process: diode_rig + controller (state feedback) + a listener,
against the in-process loop (same law, same plant: the same numbers)."""

from __future__ import annotations

import numpy as np
import rclpy

from pwa_runtime.testing import isolated_ros_domain


class _Listener:
    """Collects measurements and leaves at the end of the run once it has every step (a
    minimal recorder: the stepper leaves as soon as its local peers have finished)."""

    def __init__(self, ctx):
        from std_msgs.msg import Float64MultiArray

        from diode_circuit.topics import MEASUREMENT, RUN_STATUS
        from pwa_runtime.node import create_node
        from pwa_runtime.topics import RunState, from_msg, lockstep_qos

        self.node = create_node('listener', ctx)
        self.rows = []
        self.finished = False
        self.exit_code = 0

        def on_meas(msg):
            self.rows.append(from_msg(MEASUREMENT, msg))
            if self._steps is not None:
                self.finished = len(self.rows) >= self._steps

        self._steps = None

        def on_status(msg):
            status = from_msg(RUN_STATUS, msg)
            if status[3] != RunState.RUNNING:
                self._steps = int(status[4])   # leave once every step of the run is in
                self.finished = len(self.rows) >= self._steps

        qos = lockstep_qos()
        s1 = self.node.create_subscription(Float64MultiArray, MEASUREMENT.name, on_meas, qos)
        s2 = self.node.create_subscription(Float64MultiArray, RUN_STATUS.name, on_status, qos)
        self.fast = [(s1, on_meas), (s2, on_status)]

    def tick(self, now):
        pass


def _run(rig_args, ctl_args=None):
    from diode_circuit.node import DiodeRigNode
    from pwa_runtime.node import spin

    with isolated_ros_domain():
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        try:
            parts = [_Listener(ctx)]
            if ctl_args is not None:
                from pwa_controller.node import ControllerNode
                parts.append(ControllerNode(ctx, cli_args=['--ros-args', *ctl_args]))
            rig = DiodeRigNode(ctx, cli_args=['--ros-args', *rig_args])
            parts.append(rig)
            spin(parts, context=ctx)
            rows = np.array(parts[0].rows)
            code = rig.exit_code
            for p in parts:
                p.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
    return rows, code


def _p(**kw):
    out = []
    for k, v in kw.items():
        out += ['-p', f'{k}:={v}']
    return out


def test_closed_loop_graph_matches_in_process_loop():
    from diode_circuit.circuit import load_circuit
    from diode_circuit.closed_loop import run_closed_loop
    from diode_circuit.physical_diode import load_physical_diode

    rows, code = _run(
        _p(t_end=0.03, min_subscribers=2, reference=0.2, start_timeout=20.0),
        _p(law='state_feedback', state_fields='[x1,x2]', output_field='x1',
           reference_field='r', gains='[10.0,5.0]', ki=30000.0, u_min=-1000.0,
           u_max=1000.0, with_setpoint='false'))
    assert code == 0
    assert rows.shape == (60, 7)
    np.testing.assert_array_equal(rows[:, 0], np.arange(60))
    assert len(set(rows[:, 2])) == 1 and rows[0, 2] >= 1     # one run id
    ref = run_closed_loop(load_circuit(), load_physical_diode(), 0.2, t_end=0.03)
    # the controller read the rig's measurement layout from its run_info
    np.testing.assert_allclose(rows[:, 3], ref.x[:60, 0], atol=1e-12)
    assert np.all(rows[:, 5] == 0.2)


def test_open_loop_pulse_graph_runs_without_controller():
    rows, code = _run(_p(source='pulse', t_end=0.05, min_subscribers=1, width=0.32,
                         start_timeout=20.0))
    assert code == 0
    assert rows.shape == (100, 7)
    np.testing.assert_allclose(rows[:5, 6], 10.0)     # u_src: offset + amplitude
    assert rows[-1, 3] > 0.4                           # switched high by the pulse
