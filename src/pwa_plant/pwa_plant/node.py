"""Node ``hydraulic_plant``: the simulated rig, stepper of the lockstep protocol.

Topics (relative names; protocol in :mod:`pwa_plant.topics_base`):

* ``measurement`` (output) [std_msgs/msg/Float64MultiArray] — :data:`pwa_plant.topics.MEASUREMENT`
* ``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of each step
* ``run_status`` (output) — end-of-run signal (DONE / ABORTED)
* ``run_info`` (output) [std_msgs/msg/String] — this node's parameters, once
* ``command`` (input) — valve command of step k (fields ``k``, ``t``, ``u`` used)

Parameters: :data:`PARAMS` (``--params-file`` / ``-p``). The node only converts and checks
messages; the physics is :class:`pwa_plant.hydraulics.HydraulicPlant`, the protocol's
bookkeeping :class:`pwa_plant.lockstep.Stepper`.
"""

from __future__ import annotations

import struct
import sys
import time
from collections.abc import Sequence
from typing import Any

from .node_params import Param, ParamTable
from .topics import CLOCK_TOPIC, COMMAND_FIELDS_READ, MEASUREMENT, RUN_STATUS
from .topics_base import (
    FieldReader,
    RunState,
    TopicError,
    clock_qos,
    encode_cdr,
    lockstep_qos,
    step_index,
)

__all__ = ['PARAMS', 'STEPPER_PARAMS', 'PlantNode', 'build_plant', 'main']

_CDR_HEADER = b'\x00\x01\x00\x00'
_CLOCK = struct.Struct('<iI')
_DEFAULT_NOISE = [0.0, 0.0, 0.0, 0.0, 0.0, 500.0, 0.0]

# the lockstep stepper's own parameters (PlantNode's protocol), shared by every stepper node
# (hydraulic_plant, diode_circuit's diode_rig)
STEPPER_PARAMS = (
    Param('start_timeout', 30.0, 's', 'wall-clock wait for the other nodes before giving up',
          range=(0.1, 3600.0)),
    Param('command_timeout', 5.0, 's', 'wall-clock wait for the command of a step before '
          'stopping the run', range=(0.01, 3600.0), dynamic=True),
    Param('real_time_factor', 0.0, '1', 'pace simulated time to the wall clock at this '
          'factor; 0 = as fast as possible', range=(0.0, 100.0), dynamic=True),
    Param('clock_every', 1, '1', 'publish /clock every n-th step', range=(1, 100000)),
    Param('linger', 2.0, 's', 'at the end, wait at most this long for the other nodes to '
          'leave', range=(0.0, 60.0)),
    Param('spin', 'fast', '', 'spin loop (pwa_plant.node_runtime.spin)',
          choices=('fast', 'executor')),
)

PARAMS = ParamTable('hydraulic_plant', (
    Param('params_set', 'paper_e', '', 'hydraulic parameter set (pwa_plant.hydraulics.'
          'load_params)', choices=('paper_c', 'paper_d', 'paper_e')),
    Param('model', 'full_order', '', 'plant model', choices=('full_order', 'reduced', 'pwa')),
    Param('environment', 'hard_stop', '', 'environment of the piston',
          choices=('free', 'hard_stop', 'antagonist')),
    Param('sensors', True, '', 'sample through the sensor models (16-bit A/D, noise); '
          'false = ideal sensors'),
    Param('noise', _DEFAULT_NOISE, 'SI', 'noise standard deviation per measurement channel '
          '(x, x_dot, p_a, p_b, p_l, f_l, spool)', range=(0.0, 1e9),
          source='D.3.4: 500 N on f_l'),
    Param('seed', 0, '1', 'seed of the sensor-noise generator', range=(0, 2**31 - 1)),
    Param('t_end', 13.0, 's', 'run length; steps = round(t_end / dt)', range=(1e-3, 1e5)),
    Param('dt', 5e-4, 's', 'sampling period', range=(1e-5, 1e-1), source='Appendix F: 2 kHz'),
    Param('min_subscribers', 2, '1', 'matched subscribers of measurement before step 0 '
          '(controller, recorder, supervisor)', range=(0, 64)),
    *STEPPER_PARAMS,
))


def build_plant(p: dict) -> Any:
    """The ``HydraulicPlant`` the node's parameters ``p`` describe (no ROS)."""
    from .hydraulics import HydraulicPlant, SensorConfig, load_params

    noise = p['noise']
    if len(noise) != 7:
        raise ValueError(f"node 'hydraulic_plant': parameter 'noise' needs 7 entries "
                         f'(one per measurement channel), got {len(noise)}')
    sensors = SensorConfig(noise=tuple(noise)) if p['sensors'] else None
    return HydraulicPlant(load_params(p['params_set']), model=p['model'],
                          environment=p['environment'], sensors=sensors, seed=p['seed'])


class PlantNode:
    """The stepper participant (see :func:`pwa_plant.node_runtime.spin`).

    Another rig (the tunnel-diode circuit) reuses the whole protocol by subclassing: it sets
    ``PARAMS_TABLE``, ``MEASUREMENT_SPEC`` and ``COMMAND_FIELDS`` and overrides
    :meth:`build_plant` and :meth:`describe`.
    """

    PARAMS_TABLE: ParamTable = PARAMS
    MEASUREMENT_SPEC = MEASUREMENT
    COMMAND_FIELDS: tuple[str, ...] = COMMAND_FIELDS_READ

    def build_plant(self, p: dict) -> Any:
        """The plant (``step(u, dt)``, ``measure()``) the parameters ``p`` describe."""
        return build_plant(p)

    def describe(self, steps: int) -> str:
        """The start-up log line."""
        p = self.p
        return (f'{p["model"]} plant, {p["environment"]}, {steps} steps of '
                f'{self.dt * 1e3:g} ms, seed {p["seed"]}; waiting for '
                f'{p["min_subscribers"]} subscribers on measurement')

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'hydraulic_plant', plant: Any = None) -> None:
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray

        from .lockstep import Stepper
        from .node_runtime import FaultLog, create_node, publish_run_info

        self.node = create_node(name, context, cli_args=cli_args)
        self.p = p = self.PARAMS_TABLE.declare(self.node, on_change=self._on_change)
        self.plant = plant if plant is not None else self.build_plant(p)
        self.dt = p['dt']
        steps = int(round(p['t_end'] / self.dt))
        self.stepper = Stepper(self.plant.step, self.plant.measure, self.dt, steps)
        self.log = self.node.get_logger()
        self.faults = FaultLog(self.log)
        qos = lockstep_qos()
        self.pub_meas = self.node.create_publisher(Float64MultiArray,
                                                   self.MEASUREMENT_SPEC.name, qos)
        self.pub_status = self.node.create_publisher(Float64MultiArray, RUN_STATUS.name, qos)
        self.pub_clock = self.node.create_publisher(Clock, CLOCK_TOPIC, clock_qos())
        self.sub_cmd = self.node.create_subscription(Float64MultiArray, 'command',
                                                     self.on_command, qos, raw=True)
        self.reader = FieldReader('command', self.COMMAND_FIELDS)
        self._info = publish_run_info(self.node, dict(p, steps=steps))
        self.fast = [(self.sub_cmd, self.on_command)]
        self.state = 'waiting'
        self.finished = False
        self.exit_code = 0
        self._t_created = time.monotonic()
        self._t_progress = self._t_created
        self._t_end_linger = 0.0
        self._wall0 = 0.0
        self._due: float | None = None
        self.wall_run = float('nan')
        self.log.info(self.describe(steps))

    def _on_change(self, name: str, value: Any) -> str | None:
        self.p[name] = value
        return None

    # ------------------------------------------------------------------ protocol
    def _publish_step(self) -> None:
        # measurement first: it starts the lockstep chain (supervisor, controller); /clock
        # k goes out while they work. Published before it, /clock's delivery to every
        # node's time source (~190 us wall here) sat on the chain's critical path. The
        # nodes' lockstep logic never reads its ROS clock (in fast spin mode /clock is only
        # taken in the executor passes, every 50 ms), and the bag stamps each message with
        # its own t, so the order changes no result.
        s = self.stepper
        k = s.k
        self.pub_meas.publish(encode_cdr(self.MEASUREMENT_SPEC, s.measurement()))
        if k % self.p['clock_every'] == 0:   # rosgraph_msgs/Clock, serialised by hand
            sec, nsec = divmod(int(round(s.t * 1e9)), 1_000_000_000)
            self.pub_clock.publish(_CDR_HEADER + _CLOCK.pack(sec, nsec))

    def _finish(self, state: RunState, reason: str) -> None:
        from .node_runtime import publish_status

        s = self.stepper
        self.wall_run = time.monotonic() - self._wall0 if self._wall0 else float('nan')
        publish_status(self.pub_status, s.k, self.dt, state, s.k, self.faults.count,
                       self.wall_run)
        if state == RunState.DONE:
            rtf = s.k * self.dt / self.wall_run if self.wall_run > 0 else float('nan')
            self.log.info(f'run done: {s.k} steps, {s.k * self.dt:g} s simulated in '
                          f'{self.wall_run:.2f} s wall (real-time factor {rtf:.3f}), '
                          f'{self.faults.count} messages rejected')
        else:
            self.exit_code = 1
            self.log.error(reason)
        self.state = 'linger'
        self._t_end_linger = time.monotonic() + self.p['linger']

    def on_command(self, msg: bytes) -> None:
        """Command of step k (serialised): check it, integrate, publish the next measurement."""
        if self.state != 'running':
            return
        try:
            data = self.reader.read(msg)
            k = step_index(self.reader.spec, data)
        except TopicError as exc:
            self.faults('invalid', str(exc))
            return
        verdict = self.stepper.on_command(k, data[self.reader.index('u')])
        if verdict != 'ok':
            self.faults(verdict, f'command for step {k} while waiting for step '
                                 f'{self.stepper.k}')
            return
        self._t_progress = time.monotonic()
        if self.stepper.done:
            self._finish(RunState.DONE, '')
            return
        rtf = self.p['real_time_factor']
        if rtf > 0:
            self._due = self._wall0 + self.stepper.t / rtf
            if self._due > self._t_progress:
                return
            self._due = None
        self._publish_step()

    def tick(self, now: float) -> None:
        """Start, pacing, command timeout, linger."""
        if self.state == 'running':
            if self._due is not None:
                if now >= self._due:
                    self._due = None
                    self._t_progress = now
                    self._publish_step()
                return
            if now - self._t_progress > self.p['command_timeout']:
                self._finish(RunState.ABORTED,
                             f'no valid command for step {self.stepper.k} within '
                             f'{self.p["command_timeout"]:g} s: stopping the run after '
                             f'{self.stepper.k} steps (is the controller running?)')
        elif self.state == 'waiting':
            n_sub = self.pub_meas.get_subscription_count()
            n_pub = self.sub_cmd.get_publisher_count()
            if n_sub >= self.p['min_subscribers'] and n_pub >= 1:
                self.state = 'running'
                self._wall0 = self._t_progress = now
                self.log.info(f'{n_sub} subscribers, {n_pub} command publisher: step 0')
                self._publish_step()
            elif now - self._t_created > self.p['start_timeout']:
                self._finish(RunState.ABORTED,
                             f'gave up after {self.p["start_timeout"]:g} s: measurement has '
                             f'{n_sub} of {self.p["min_subscribers"]} subscribers, command '
                             f'has {n_pub} of 1 publishers')
        elif self.state == 'linger':
            if now >= self._t_end_linger or self.pub_status.get_subscription_count() == 0:
                self.finished = True


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``hydraulic_plant``."""
    from .node_runtime import main_wrapper

    def build(ctx, _stop):
        return [PlantNode(ctx)]

    return main_wrapper(build, args, lambda parts: parts[0].p['spin'])


if __name__ == '__main__':
    sys.exit(main())
