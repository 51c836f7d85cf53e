"""Node ``supervisor``: answers measurement k with the mode and references of step k.

Topics (relative names; protocol in :mod:`pwa_runtime.topics`):

* ``measurement`` (input) — ``pwa_plant.topics.MEASUREMENT``
* ``setpoint`` (output) — :data:`mode_switch.topics.SETPOINT`
* ``run_status`` (input) — the node exits when the run ends
* ``run_info`` (output) — this node's parameters and the relay thresholds, once

The switching function and reference plans are the scenario's
(:func:`mode_switch.scenarios.make_supervisor`); ``relay`` replaces the switching function
(hysteresis relay (E.24) by default, plain relay (3.3) or time-delayed relay (Fig. 3.4)).
A rejected measurement is logged and counted, and step k is answered with the last
setpoint (the controller zeroes the valve for that step anyway, its copy being rejected too).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from pwa_runtime.params import Param, ParamTable
from pwa_runtime.topics import (
    RUN_STATUS,
    RunState,
    TopicError,
    decode_cdr,
    encode_cdr,
    lockstep_qos,
    step_index,
)

from .topics import SETPOINT

__all__ = ['PARAMS', 'SupervisorNode', 'main', 'relay_spec_from_params']

PARAMS = ParamTable('supervisor', (
    Param('scenario', 'e41', '', 'scenario whose reference plans and relay are used '
          '(mode_switch.scenarios.SCENARIOS)', choices=('paper-d-003', 'paper-d-007', 'e41',
                                                        'e42')),
    Param('relay', 'scenario', '', "switching function: the scenario's, or replace it",
          choices=('scenario', 'hysteresis', 'relay', 'delayed')),
    Param('alpha', 1500.0, 'N', 'hysteresis relay: switch to force at F_H >= alpha',
          range=(-1e6, 1e6), source='(E.24)'),
    Param('beta', -1500.0, 'N', 'hysteresis relay: back to position at F_H <= beta',
          range=(-1e6, 1e6), source='(E.24)'),
    Param('offset', 2000.0, 'N', 'xi: F_H = F_L - xi', range=(-1e6, 1e6), source='(E.24)'),
    Param('threshold', 0.0, 'N', 'plain / delayed relay: level of F_H', range=(-1e6, 1e6),
          source='(3.3)'),
    Param('delay_samples', 40, '1', 'delayed relay: delay in samples', range=(0, 100000),
          source='Fig. 3.4 (value chosen)'),
    Param('dt', 5e-4, 's', 'sampling period', range=(1e-5, 1e-1), source='Appendix F: 2 kHz'),
    Param('spin', 'fast', '', 'spin loop (pwa_runtime.node.spin)',
          choices=('fast', 'executor')),
))


def relay_spec_from_params(p: dict, spec: Any) -> Any:
    """The scenario's RelaySpec, or the one the ``relay`` parameters describe."""
    from .scenarios import RelaySpec

    if p['relay'] == 'scenario':
        return spec.relay
    return RelaySpec(kind=p['relay'], alpha=p['alpha'], beta=p['beta'], offset=p['offset'],
                     threshold=p['threshold'], delay_samples=p['delay_samples'])


class SupervisorNode:
    """The supervisor participant (see :func:`pwa_runtime.node.spin`)."""

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'supervisor') -> None:
        import dataclasses

        from std_msgs.msg import Float64MultiArray

        from pwa_plant.topics import MEASUREMENT
        from pwa_runtime.lockstep import StepGate
        from pwa_runtime.node import FaultLog, create_node, publish_run_info

        from .scenarios import get_spec, make_supervisor

        self.node = create_node(name, context, cli_args=cli_args)
        self.p = p = PARAMS.declare(self.node)
        spec = get_spec(p['scenario'])
        relay = relay_spec_from_params(p, spec)
        self.sup = make_supervisor(spec.replace(relay=relay))
        self.meas_spec = MEASUREMENT
        self.dt = p['dt']
        self.log = self.node.get_logger()
        self.faults = FaultLog(self.log)
        self.gate = StepGate()
        qos = lockstep_qos()
        self.pub_sp = self.node.create_publisher(Float64MultiArray, SETPOINT.name, qos)
        self.sub_meas = self.node.create_subscription(Float64MultiArray, 'measurement',
                                                      self.on_measurement, qos, raw=True)
        self.sub_status = self.node.create_subscription(Float64MultiArray, RUN_STATUS.name,
                                                        self.on_status, qos, raw=True)
        self.fast = [(self.sub_meas, self.on_measurement), (self.sub_status, self.on_status)]
        self._info = publish_run_info(self.node, dict(p, relay_spec=dataclasses.asdict(relay)))
        self._last = (-1.0, 0.0, 0.0, 0.0)
        self.finished = False
        self.exit_code = 0
        self.log.info(f'scenario {spec.name}: relay {relay.kind}')

    def on_measurement(self, msg: Any) -> None:
        """Measurement of step k -> setpoint of step k."""
        from pwa_runtime.lockstep import salvage_step

        try:
            data = decode_cdr(self.meas_spec, msg)
            k = step_index(self.meas_spec, data)
        except TopicError as exc:
            k = salvage_step(self.meas_spec, msg)
            if k is None:
                k = self.gate.expected
            self.faults('invalid', f'{exc} (step {k} answered with the last setpoint)')
            data = None
        verdict = self.gate.check(k)
        if verdict != 'ok':
            self.faults(verdict, f'measurement of step {k}, expected {self.gate.expected}')
            return
        self.gate.advance()
        if data is not None:
            mode, ref = self.sup.update(k * self.dt, data[2:].tolist())
            self._last = (float(mode), ref, self.sup.ref_position, self.sup.ref_force)
        self.pub_sp.publish(encode_cdr(SETPOINT, (float(k), k * self.dt, *self._last)))

    def on_status(self, msg: Any) -> None:
        """End of run: leave."""
        try:
            data = decode_cdr(RUN_STATUS, msg, allow_nonfinite=True)
        except TopicError as exc:
            self.faults('invalid', str(exc))
            return
        if int(data[2]) != RunState.RUNNING:
            self.log.info(f'run ended after {int(data[3])} steps; switches at '
                          f'{[round(t, 4) for t in self.sup.switch_times]} s')
            self.finished = True

    def tick(self, now: float) -> None:
        """Nothing timed: the supervisor only answers."""


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``supervisor``."""
    from pwa_runtime.node import main_wrapper

    return main_wrapper(lambda ctx, _s: [SupervisorNode(ctx)], args,
                        lambda parts: parts[0].p['spin'])


if __name__ == '__main__':
    sys.exit(main())
