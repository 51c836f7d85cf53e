"""Node ``supervisor``: answers measurement k with the mode and references of step k.

Topics (relative names; protocol in :mod:`pwa_runtime.topics`):

* ``measurement`` (input) — ``pwa_plant.topics.MEASUREMENT``
* ``setpoint`` (output) — :data:`mode_switch.topics.SETPOINT`
* ``run_status`` (input) — the node exits when the run ends
* ``run_info`` (output) — this node's parameters and the relay thresholds, once

The switching function and reference plans are the scenario's
(:func:`mode_switch.scenarios.make_supervisor`); ``relay`` replaces the switching function
(hysteresis relay (E.24) by default, plain relay (3.3) or time-delayed relay (Fig. 3.4)).
A measurement whose header ``k, t, run`` is readable but whose values fail their spec
(NaN/Inf, outside the ranges of :data:`pwa_plant.topics.MEASUREMENT`) is logged and
counted, and step k is answered with the last valid setpoint (the controller zeroes the
valve for that step anyway, its copy being rejected too); a setpoint the supervisor would
compute outside :data:`mode_switch.topics.SETPOINT`'s ranges is never published (the last
valid one is, counted as a fault). A message whose header cannot be read is dropped and
counted (never answered); one of another run is rejected and counted. ``run_status`` is
trusted only from this run. After ``input_timeout`` s without a valid input
(``first_input_timeout`` before the first) the node leaves with exit code 1.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from pwa_runtime.batching import RECORD_BATCH_PARAM, RecordBatcher, bag_stamp, wait_acked
from pwa_runtime.node import LISTENER_PARAMS, lockstep_publisher, lockstep_subscription
from pwa_runtime.params import Param, ParamTable
from pwa_runtime.topics import (
    RUN_STATUS,
    RunState,
    TopicError,
    decode_cdr,
    encode_cdr,
    lockstep_header,
    status_of,
)

from .topics import REF_F_RANGE, REF_X_RANGE, SETPOINT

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
    RECORD_BATCH_PARAM,
    Param('spin', 'fast', '', 'spin loop (pwa_runtime.node.spin)',
          choices=('fast', 'executor')),
    *LISTENER_PARAMS,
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
        from pwa_runtime.lockstep import RunBinding, Silence, StepGate
        from pwa_runtime.node import FaultLog, create_node, publish_run_info

        from .scenarios import get_spec, make_supervisor

        self.node = create_node(name, context, cli_args=cli_args)
        self.p = p = PARAMS.declare(self.node, on_change=self._on_change)
        spec = get_spec(p['scenario'])
        relay = relay_spec_from_params(p, spec)
        self.sup = make_supervisor(spec.replace(relay=relay))
        self.meas_spec = MEASUREMENT
        self.dt = p['dt']
        self.log = self.node.get_logger()
        self.faults = FaultLog(self.log)
        self.gate = StepGate()
        self.binding = RunBinding(p['run_id'])
        self.silence = Silence(p['first_input_timeout'], p['input_timeout'], time.monotonic())
        self.pub_sp = lockstep_publisher(self.node, Float64MultiArray, SETPOINT.name)
        # batched recording (pwa_runtime.batching): the setpoints to the recorder
        self.batcher = (RecordBatcher(self.node, (SETPOINT.name,), p['record_batch'])
                        if p['record_batch'] else None)
        self.sub_meas = lockstep_subscription(self.node, Float64MultiArray, 'measurement',
                                              self.on_measurement)
        self.sub_status = lockstep_subscription(self.node, Float64MultiArray, RUN_STATUS.name,
                                                self.on_status)
        self.fast = [(self.sub_meas, self.on_measurement), (self.sub_status, self.on_status)]
        self._info = publish_run_info(self.node, dict(p, relay_spec=dataclasses.asdict(relay)),
                                      p['run_id'], (SETPOINT,))
        self._last = (-1.0, 0.0, 0.0, 0.0)
        self._out = [0.0] * SETPOINT.size
        self.finished = False
        self.exit_code = 0
        self.log.info(f'scenario {spec.name}: relay {relay.kind}')

    def _on_change(self, name: str, value: Any) -> str | None:
        if name == 'input_timeout':
            self.silence.timeout = value
        self.p[name] = value
        return None

    def on_measurement(self, msg: Any) -> None:
        """Measurement of step k -> setpoint of step k."""
        bad = None
        try:
            data = decode_cdr(self.meas_spec, msg)
            k, run = int(data[0]), data[2]
        except TopicError as exc:
            try:
                k, run = lockstep_header(self.meas_spec, msg)
            except TopicError:
                self.faults('unreadable', f'{exc} (dropped, no step answered)')
                return
            data, bad = None, exc
        if not self.binding.accept(run):
            self.faults('foreign run', f'measurement of run {int(run)} (this run is '
                                       f'{self.binding.run})')
            return
        if bad is not None:
            self.faults('invalid', f'{bad} (step {k} answered with the last setpoint)')
        self.silence.heard(time.monotonic())
        verdict = self.gate.check(k)
        if verdict != 'ok':
            self.faults(verdict, f'measurement of step {k}, expected {self.gate.expected}')
            return
        self.gate.advance()
        t = k * self.dt
        out = self._out
        out[0], out[1], out[2] = float(k), t, float(self.binding.run)
        if data is not None:
            try:
                mode, ref = self.sup.update(t, data[3:].tolist())
                out[3:] = (float(mode), ref, self.sup.ref_position, self.sup.ref_force)
                SETPOINT.check_values(out)
                lo, hi = REF_X_RANGE if mode == -1 else REF_F_RANGE
                if not lo <= ref <= hi:
                    raise ValueError(f'reference {ref!r} of mode {mode} is outside '
                                     f'[{lo:g}, {hi:g}]')
                self._last = tuple(out[3:])
            except (ValueError, TopicError) as exc:
                self.faults('invalid', f'setpoint of step {k} not published: {exc} (the '
                                       'last valid one is)')
        out[3:] = self._last
        raw = encode_cdr(SETPOINT, out)
        self.pub_sp.publish(raw)
        if self.batcher is not None:
            self.batcher.add(0, bag_stamp(t), raw)
            self.batcher.end_step()

    def on_status(self, msg: Any) -> None:
        """End of run (its own stepper's run_status only): leave."""
        try:
            data = decode_cdr(RUN_STATUS, msg)
            run, state, steps = status_of(data)
        except TopicError as exc:
            self.faults('invalid', f'{exc} (ignored)')
            return
        if not self.binding.accept(run):
            self.faults('foreign run', f'run_status of run {run} (this run is '
                                       f'{self.binding.run}; ignored)')
            return
        if state != RunState.RUNNING:
            self.log.info(f'run {run} ended ({state.name}) after {steps} steps; switches at '
                          f'{[round(t, 4) for t in self.sup.switch_times]} s')
            self.finished = True

    def tick(self, now: float) -> None:
        """Input silence: leave when the stepper is gone."""
        if self.batcher is not None:
            if self.finished:   # at once: in one process the recorder waits for it
                self.batcher.flush()
            else:
                self.batcher.tick(now)
        if self.finished:
            return
        reason = self.silence.expired(now)
        if reason:
            self.log.error(reason)
            self.finished = True
            self.exit_code = 1

    def close(self) -> None:
        """At exit (end of run, silence, a signal): the open record batch goes out, and
        what the recorder has not acknowledged yet is delivered before the node leaves."""
        if self.batcher is not None:
            self.batcher.close()
        wait_acked(self.pub_sp)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``supervisor``."""
    from pwa_runtime.node import main_wrapper

    return main_wrapper(lambda ctx, _s: [SupervisorNode(ctx)], args,
                        lambda parts: parts[0].p['spin'], table=PARAMS, about=__doc__)


if __name__ == '__main__':
    sys.exit(main())
