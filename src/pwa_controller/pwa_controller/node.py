"""Node ``controller``: answers measurement k (and setpoint k) with the command of step k.

Topics (relative names; protocol in :mod:`pwa_runtime.topics`):

* ``measurement`` (input) — ``pwa_plant.topics.MEASUREMENT`` (hybrid law), or, for the
  state-feedback law (e.g. the diode rig), the layout the stepper announces in its
  ``run_info`` (``topics.measurement``: fields, units, ranges) or, if the parameter
  ``measurement_fields`` is set, that list of fields (ranges then unbounded: finite only);
  it must hold ``state_fields`` and ``output_field``. The command publisher appears only
  once the layout is known, so the stepper never starts before.
* ``setpoint`` (input) — :data:`pwa_controller.topics.SETPOINT` (``mode``, ``ref`` used)
* ``run_info`` (input, state-feedback law) — the stepper's layout of ``measurement``
* ``command`` (output) — :data:`pwa_controller.topics.COMMAND`
* ``run_status`` (input) — the node exits when the run ends
* ``run_info`` (output) — this node's parameters, once

Laws (parameter ``law``):

``hybrid_hydraulic``
    :class:`~pwa_controller.controller.HybridController` with a gain preset, the dead-zone
    compensator of the parameter set's ``deadzone`` and the 100 Hz low-pass (Fig. E.2).
``state_feedback``
    :class:`~pwa_controller.controller.IntegralStateFeedback` on the named measurement
    fields, ``u = clip(u_offset + FF r - k.x - Ki e, u_min, u_max)``; no plant-specific code.

Faults: an input whose header ``k, t, run`` is readable but whose values fail their spec
(NaN/Inf, a value outside its range, a mode other than -1/+1) is logged with the field and
counted, and its step is answered with ``u = 0``, status 1; the law's integrator and
filter are reset. A message whose header cannot be read (labels, length, ``k``) is dropped
and counted and never answered; one of another run is rejected and counted. A non-finite
law output is a fault too (``u = 0``, status 1, states reset): nothing non-finite is ever
published. Watchdog: a measurement whose setpoint does not come within
``watchdog_timeout`` s is answered with ``u = 0``, status 2; when measurements stop for
that long, ``u = 0`` is sent with ``k = -1``. After ``input_timeout`` s without any valid
input (``first_input_timeout`` before the first) the node leaves with exit code 1.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from pwa_runtime.batching import RECORD_BATCH_PARAM, RecordBatcher, bag_stamp, wait_acked
from pwa_runtime.node import LISTENER_PARAMS, lockstep_publisher, lockstep_subscription
from pwa_runtime.params import Param, ParamTable
from pwa_runtime.topics import (
    RUN_STATUS,
    WATCHDOG_STEP,
    FieldReader,
    RunState,
    TopicError,
    TopicSpec,
    decode_cdr,
    encode_cdr,
    lockstep_header,
    lockstep_qos,
    status_of,
)

from .topics import (
    COMMAND,
    REF_F_RANGE,
    REF_X_RANGE,
    SETPOINT,
    STATUS_FAULT,
    STATUS_OK,
    STATUS_WATCHDOG,
)

__all__ = ['PARAMS', 'ControllerNode', 'build_hybrid', 'check_hybrid_u_max', 'main']

PARAMS = ParamTable('controller', (
    Param('law', 'hybrid_hydraulic', '', 'control law',
          choices=('hybrid_hydraulic', 'state_feedback')),
    Param('gain_preset', 'paper_e', '', 'hybrid law: gain preset (pwa_controller.gains)',
          choices=('paper_e', 'paper_d'), source='Tables E.2, D.1'),
    Param('feed_forward', 'preset', '', 'hybrid law: keep the preset FF, or force it on '
          '(FF = K1 / K4) or off', choices=('preset', 'on', 'off'), source='(E.22), (D.6)'),
    Param('params_set', 'paper_e', '', 'hybrid law: hydraulic parameter set whose dead-zone '
          'the compensator inverts', choices=('paper_c', 'paper_d', 'paper_e')),
    Param('compensator', True, '', 'hybrid law: dead-zone compensator (E.23) on'),
    Param('lpf_cutoff_hz', 100.0, 'Hz', 'hybrid law: second-order low-pass cut-off; 0 = off',
          range=(0.0, 999.0), source='E.3.3'),
    Param('u_max', 1.0, '1', 'saturation |u| <= u_max (hybrid: in (0, 1], the normalised '
          'valve opening); upper bound (state feedback)', range=(-1e6, 1e6), dynamic=True),
    Param('u_min', -1.0, '1', 'state-feedback law: lower bound of u', range=(-1e6, 1e6),
          dynamic=True),
    Param('state_fields', ['x'], '', 'state-feedback law: measurement fields fed back'),
    Param('output_field', 'x', '', 'state-feedback law: controlled measurement field'),
    Param('reference_field', '', '', "state-feedback law: where r comes from: '' = parameter "
          "reference, 'setpoint' = setpoint field ref, else a measurement field"),
    Param('measurement_fields', [], '', "state-feedback law: the measurement's payload "
          "fields (after k, t, run); empty = the layout the stepper's run_info announces",
          kind='str[]'),
    Param('reference', 0.0, 'SI', 'state-feedback law: constant reference', range=(-1e9, 1e9)),
    Param('gains', [0.0], 'SI', 'state-feedback law: k, one per state field',
          range=(-1e12, 1e12)),
    Param('ki', 0.0, 'SI', 'state-feedback law: integrator gain', range=(-1e12, 1e12)),
    Param('ff', 0.0, 'SI', 'state-feedback law: feed-forward gain', range=(-1e12, 1e12)),
    Param('u_offset', 0.0, 'SI', 'state-feedback law: constant added to u (operating point)',
          range=(-1e9, 1e9)),
    Param('with_setpoint', True, '', 'wait for the setpoint of each step (supervisor); '
          'false = answer each measurement at once (state-feedback law only)'),
    Param('supervisor_lag', 0, '1', '0: setpoint k answers measurement k; 1: the supervisor '
          'runs one step behind (setpoint k-1)', range=(0, 1)),
    Param('dt', 5e-4, 's', 'sampling period', range=(1e-5, 1e-1), source='Appendix F: 2 kHz'),
    Param('watchdog_timeout', 1.0, 's', 'wall-clock time without inputs before the valve is '
          'zeroed', range=(0.001, 3600.0), dynamic=True),
    RECORD_BATCH_PARAM,
    Param('spin', 'fast', '', 'spin loop (pwa_runtime.node.spin)',
          choices=('fast', 'executor')),
    *LISTENER_PARAMS,
))


def check_hybrid_u_max(value: float) -> str | None:
    """Why ``u_max`` cannot saturate the hybrid law's valve command, or None: it must lie
    in (0, 1] (the command is a normalised valve opening, :data:`COMMAND` ``u``)."""
    if not 0.0 < value <= 1.0:
        return f'u_max must lie in (0, 1] for the hybrid law (normalised valve opening), ' \
               f'got {value}'
    return None


def _measurement_spec():
    from pwa_plant.topics import MEASUREMENT

    return MEASUREMENT


class _StateFeedbackLaw:
    """Adapter: IntegralStateFeedback on named fields of a measurement (no plant code)."""

    def __init__(self, p: dict) -> None:
        from .controller import IntegralStateFeedback

        if len(p['gains']) != len(p['state_fields']):
            raise ValueError(f"node 'controller': 'gains' has {len(p['gains'])} entries, "
                             f"'state_fields' {len(p['state_fields'])}")
        if p['u_min'] > p['u_max']:
            raise ValueError(f"node 'controller': u_min = {p['u_min']} > u_max = {p['u_max']}")
        self.law = IntegralStateFeedback(p['gains'], p['ki'], p['ff'])
        self.p = p
        self.u_c = 0.0
        self._idx: tuple | None = None

    def bind(self, spec: TopicSpec) -> None:
        """Field positions in the measurement layout ``spec`` (ValueError if missing)."""
        p = self.p
        src = p['reference_field']
        FieldReader(spec, (*p['state_fields'], p['output_field'],
                           *((src,) if src not in ('', 'setpoint') else ())))
        self._idx = (tuple(spec.index(f) for f in p['state_fields']),
                     spec.index(p['output_field']),
                     spec.index(src) if src not in ('', 'setpoint') else None)

    def reset(self) -> None:
        self.law.reset()

    def step(self, meas, setpoint, dt: float) -> float:
        p = self.p
        xs, iy, ir = self._idx
        x = [meas[i] for i in xs]
        y = meas[iy]
        if ir is not None:
            r = meas[ir]
        elif p['reference_field'] == 'setpoint':
            r = setpoint[SETPOINT.index('ref')]
        else:
            r = p['reference']
        u_c = p['u_offset'] + self.law.step(x, y, r, dt)
        if not math.isfinite(u_c):
            from .controller import ControlFault

            self.law.reset()
            raise ControlFault(f'state-feedback output {u_c!r} is not finite; integrator '
                               'reset')
        self.u_c = u_c
        return min(max(u_c, p['u_min']), p['u_max'])


def build_hybrid(p: dict):
    """The ``HybridController`` the node's parameters ``p`` describe (no ROS)."""
    from pwa_plant.hydraulics import load_params

    from .compensator import DeadZoneCompensator
    from .controller import HybridController
    from .gains import GAIN_PRESETS
    from .lpf import SecondOrderLowPass

    reason = check_hybrid_u_max(p['u_max'])
    if reason:
        raise ValueError(f"node 'controller': {reason}")
    if not p['with_setpoint']:
        raise ValueError("node 'controller': the hybrid law needs the supervisor's mode and "
                         'reference: with_setpoint must be true (false is for '
                         'law: state_feedback)')
    g = GAIN_PRESETS[p['gain_preset']]
    if p['feed_forward'] == 'on':
        g = g.with_paper_e_feed_forward()
    elif p['feed_forward'] == 'off':
        g = g.without_feed_forward()
    comp = DeadZoneCompensator(load_params(p['params_set']).deadzone) \
        if p['compensator'] else None
    lpf = SecondOrderLowPass(p['lpf_cutoff_hz'], 1.0 / p['dt']) \
        if p['lpf_cutoff_hz'] > 0 else None
    return HybridController(g, comp, lpf, u_max=p['u_max'])


class ControllerNode:
    """The controller participant (see :func:`pwa_runtime.node.spin`)."""

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'controller') -> None:
        from std_msgs.msg import Float64MultiArray, String

        from pwa_runtime.lockstep import RunBinding, Silence, StepJoin
        from pwa_runtime.node import FaultLog, create_node, publish_run_info
        from pwa_runtime.topics import RUN_INFO_TOPIC, lockstep_topic

        self.node = create_node(name, context, cli_args=cli_args)
        self.p = p = PARAMS.declare(self.node, on_change=self._on_change,
                                    on_check=self._on_check)
        self.log = self.node.get_logger()
        self.faults = FaultLog(self.log)
        self.dt = p['dt']
        self.hybrid = p['law'] == 'hybrid_hydraulic'
        self.binding = RunBinding(p['run_id'])
        self.meas_spec: TopicSpec | None = None
        if self.hybrid:
            self.ctl = build_hybrid(p)
            self.meas_spec = _measurement_spec()
        else:
            if p['reference_field'] == 'setpoint' and not p['with_setpoint']:
                raise ValueError("node 'controller': reference_field 'setpoint' needs "
                                 'with_setpoint: true')
            self.ctl = _StateFeedbackLaw(p)
            if p['measurement_fields']:
                spec = lockstep_topic('measurement', p['measurement_fields'],
                                      ('',) * len(p['measurement_fields']),
                                      'layout from the measurement_fields parameter')
                try:
                    self.ctl.bind(spec)
                except ValueError as exc:
                    raise ValueError(f"node 'controller': {exc}") from None
                self.meas_spec = spec
        self.join = StepJoin(with_setpoint=p['with_setpoint'], lag=p['supervisor_lag'])
        self._i_mode = SETPOINT.index('mode')
        self._i_ref = SETPOINT.index('ref')
        # the command publisher appears only once the setpoint link is matched and the
        # measurement layout known: the plant starts when it sees a command publisher, so
        # it never starts before the graph is connected (see tick)
        self.pub_cmd = None
        self.sub_meas = lockstep_subscription(self.node, Float64MultiArray, 'measurement',
                                              self.on_measurement)
        self.fast = [(self.sub_meas, self.on_measurement)]
        if p['with_setpoint']:
            self.sub_sp = lockstep_subscription(self.node, Float64MultiArray, 'setpoint',
                                                self.on_setpoint)
            self.fast.append((self.sub_sp, self.on_setpoint))
        self.sub_status = lockstep_subscription(self.node, Float64MultiArray, RUN_STATUS.name,
                                                self.on_status)
        self.fast.append((self.sub_status, self.on_status))
        if self.meas_spec is None:
            self.sub_info = lockstep_subscription(self.node, String, RUN_INFO_TOPIC,
                                                  self.on_run_info, raw=False,
                                                  qos=lockstep_qos(depth=20))
        self._info = publish_run_info(self.node, p, p['run_id'], (COMMAND,))
        # batched recording (pwa_runtime.batching): the commands to the recorder
        self.batcher = (RecordBatcher(self.node, (COMMAND.name,), p['record_batch'])
                        if p['record_batch'] else None)
        self.finished = False
        self.exit_code = 0
        self.answered = 0
        now = time.monotonic()
        self._t_input = now
        self.silence = Silence(p['first_input_timeout'], p['input_timeout'], now)
        self._t_pending: float | None = None
        self._started = False
        self.log.info(f'law {p["law"]}, setpoint {"on" if p["with_setpoint"] else "off"}, '
                      f'supervisor lag {p["supervisor_lag"]}, run id '
                      f'{p["run_id"] or "bound to the first valid message"}')

    def _on_check(self, batch: dict[str, Any]) -> str | None:
        u_max = batch.get('u_max', self.p['u_max'])
        u_min = batch.get('u_min', self.p['u_min'])
        if self.hybrid and 'u_max' in batch:
            return check_hybrid_u_max(u_max)
        if not self.hybrid and u_min > u_max:
            return f'u_min = {u_min} > u_max = {u_max}'
        return None

    def _on_change(self, name: str, value: Any) -> str | None:
        if name == 'u_max' and self.hybrid:
            self.ctl.u_max = value
        elif name == 'input_timeout':
            self.silence.timeout = value
        self.p[name] = value
        return None

    # ------------------------------------------------------------------ protocol
    def on_run_info(self, msg: Any) -> None:
        """The stepper's announced layout of ``measurement`` (state-feedback law)."""
        if self.meas_spec is not None:
            return
        try:
            info = json.loads(msg.data)
            desc = info['topics']['measurement']
            run = int(info.get('run_id', 0))
        except (ValueError, KeyError, TypeError, AttributeError):
            return   # not a stepper's run_info
        if self.binding.bound and run != self.binding.run:
            self.faults('foreign run', f'run_info of run {run} from {info.get("node")!r}')
            return
        try:
            spec = TopicSpec.from_description('measurement', desc)
            if not spec.is_lockstep:
                raise ValueError('measurement layout has no k, t, run header')
            self.ctl.bind(spec)
        except ValueError as exc:
            self.log.error(f'the stepper {info.get("node")!r} announces a measurement this '
                           f'law cannot use: {exc}; leaving')
            self.finished = True
            self.exit_code = 2
            return
        self.meas_spec = spec
        if run:
            self.binding.accept(run)
        self.log.info(f'measurement layout from {info.get("node")!r} (run {run}): '
                      f'{spec.label}')

    def _make_publisher(self) -> None:
        from std_msgs.msg import Float64MultiArray

        self.pub_cmd = lockstep_publisher(self.node, Float64MultiArray, COMMAND.name)

    def _answer(self, k: int, u: float, u_c: float, status: int) -> None:
        if self.pub_cmd is None:
            self._make_publisher()
        if not (math.isfinite(u) and math.isfinite(u_c)):   # never publish a non-finite value
            self.faults('non-finite', f'command of step {k}: u = {u!r}, u_c = {u_c!r}; u = 0')
            u, u_c, status = 0.0, 0.0, STATUS_FAULT
        raw = encode_cdr(COMMAND, (float(k), k * self.dt, float(self.binding.run), u, u_c,
                                   float(status)))
        self.pub_cmd.publish(raw)
        if self.batcher is not None:
            self.batcher.add(0, bag_stamp(k * self.dt), raw)
            self.batcher.end_step()
        self.answered += 1

    def _fault(self, k: int, text: str) -> None:
        """Answer step k with u = 0, status 1, and reset the law's states."""
        self.faults('invalid', text)
        self._reset_law()
        self._answer(k, 0.0, 0.0, STATUS_FAULT)

    def _reset_law(self) -> None:
        self.ctl.reset()

    def _serve(self, joined) -> None:
        from .controller import ControlFault

        self._t_pending = None
        if joined is None:
            if self.join.pending() is not None:
                self._t_pending = time.monotonic()
            return
        if not joined.valid:
            self._reset_law()
            self._answer(joined.k, 0.0, 0.0, STATUS_FAULT)
            return
        try:
            if self.hybrid:
                sp = joined.setpoint
                mode = sp[self._i_mode]
                if mode != 1.0 and mode != -1.0:
                    self._fault(joined.k, f'setpoint mode {float(mode)!r} of step {joined.k} '
                                          'is not -1 or +1: u = 0')
                    return
                ref = float(sp[self._i_ref])
                lo, hi = REF_X_RANGE if mode == -1.0 else REF_F_RANGE
                if not lo <= ref <= hi:
                    what = 'position' if mode == -1.0 else 'force'
                    self._fault(joined.k, f'setpoint of step {joined.k}: {what} reference '
                                          f'{ref!r} is outside [{lo:g}, {hi:g}]: u = 0')
                    return
                u = self.ctl.step(joined.measurement[3:].tolist(), int(mode), ref, self.dt)
            else:
                u = self.ctl.step(joined.measurement, joined.setpoint, self.dt)
        except (ControlFault, ValueError) as exc:
            self._fault(joined.k, f'step {joined.k}: {exc}: u = 0')
            return
        self._answer(joined.k, u, self.ctl.u_c, STATUS_OK)

    def _read(self, spec: TopicSpec, msg: Any, what: str) -> tuple[int | None, Any]:
        """(k, data) of a message of this run: data None for a rejected payload with a
        readable header; k None for a message dropped (unreadable, or another run's)."""
        try:
            data = decode_cdr(spec, msg)
        except TopicError as exc:
            try:
                k, run = lockstep_header(spec, msg)
            except TopicError:
                self.faults('unreadable', f'{exc} (dropped, no step answered)')
                return None, None
            if not self.binding.accept(run):
                self.faults('foreign run', f'{what} of run {run} (this run is '
                                           f'{self.binding.run})')
                return None, None
            self.faults('invalid', f'{exc} (step {k} answered with u = 0)')
            return k, None
        if not self.binding.accept(data[2]):
            self.faults('foreign run', f'{what} of run {int(data[2])} (this run is '
                                       f'{self.binding.run})')
            return None, None
        return int(data[0]), data

    def on_measurement(self, msg: Any) -> None:
        """Measurement of step k: check, join with the setpoint, answer when complete."""
        if self.meas_spec is None:
            self.faults('early', 'measurement before its layout is known (dropped)')
            return
        k, data = self._read(self.meas_spec, msg, 'measurement')
        if k is None:
            return
        now = time.monotonic()
        self._t_input = now
        self.silence.heard(now)
        self._started = True
        verdict, joined = self.join.on_measurement(k, data)
        if verdict != 'ok':
            self.faults(verdict, f'measurement of step {k}, expected {self.join.gate.expected}')
            return
        self._serve(joined)

    def on_setpoint(self, msg: Any) -> None:
        """Setpoint of step k: check, join with the measurement, answer when complete."""
        k, data = self._read(SETPOINT, msg, 'setpoint')
        if k is None:
            return
        now = time.monotonic()
        self._t_input = now
        self.silence.heard(now)
        verdict, joined = self.join.on_setpoint(k, data)
        if verdict != 'ok':
            self.faults(verdict, f'setpoint of step {k}, expected '
                                 f'{self.join.setpoint_gate.expected}')
            return
        self._serve(joined)

    def waits(self) -> set | None:
        """The subscriptions worth waking for (:func:`pwa_runtime.node.spin`): once the run
        runs, the input of the next step that comes last (:meth:`StepJoin.awaited`) and
        run_status; the other input is taken on every pass without waking the node, at
        the latest after the loop's 20 ms wait bound, which is all it adds to the
        watchdog's ``watchdog_timeout`` (None: wake for every input)."""
        if not self._started or not self.p['with_setpoint'] or self.pub_cmd is None:
            return None
        late = self.sub_sp if self.join.awaited() == 'setpoint' else self.sub_meas
        return {late, self.sub_status}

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
            self.log.info(f'run {run} ended ({state.name}) after {steps} steps; '
                          f'{self.answered} commands sent, {self.faults.count} inputs rejected')
            self.finished = True

    def tick(self, now: float) -> None:
        """Connection gate, watchdog, input silence."""
        if self.batcher is not None:
            if self.finished:   # at once: in one process the recorder waits for it
                self.batcher.flush()
            else:
                self.batcher.tick(now)
        if self.finished:
            return
        if self.pub_cmd is None:
            if self.meas_spec is not None and (
                    not self.p['with_setpoint'] or self.sub_sp.get_publisher_count() >= 1):
                n = self.node.count_publishers(self.node.resolve_topic_name(COMMAND.name))
                if n >= 1:
                    self.log.error(f'{n} node(s) already publish {COMMAND.name} on this ROS '
                                   'domain: a second controller would answer the same run; '
                                   'refusing to start (give each run its own ROS_DOMAIN_ID)')
                    self.finished = True
                    self.exit_code = 1
                    return
                self._make_publisher()
            reason = self.silence.expired(now)
            if reason:
                self._leave(reason)
            return
        limit = self.p['watchdog_timeout']
        if self._t_pending is not None and now - self._t_pending > limit:
            forced = self.join.force()
            self._t_pending = None
            if forced is not None:
                self.faults('watchdog', f'no setpoint for step {forced.k} within {limit:g} s: '
                                        'u = 0')
                self._reset_law()
                self._answer(forced.k, 0.0, 0.0, STATUS_WATCHDOG)
            self._t_input = now
        elif self._started and now - self._t_input > limit and self.binding.bound:
            self.faults('watchdog', f'no measurement for {limit:g} s: u = 0 (k = -1)')
            self._answer(WATCHDOG_STEP, 0.0, 0.0, STATUS_WATCHDOG)
            self._t_input = now
        reason = self.silence.expired(now)
        if reason:
            self._leave(reason)

    def _leave(self, reason: str) -> None:
        self.log.error(reason)
        self.finished = True
        self.exit_code = 1

    def close(self) -> None:
        """At exit (end of run, silence, a signal): the open record batch goes out, and
        what the recorder has not acknowledged yet is delivered before the node leaves."""
        if self.batcher is not None:
            self.batcher.close()
        wait_acked(self.pub_cmd)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``controller``."""
    from pwa_runtime.node import main_wrapper

    return main_wrapper(lambda ctx, _s: [ControllerNode(ctx)], args,
                        lambda parts: parts[0].p['spin'], table=PARAMS, about=__doc__)


if __name__ == '__main__':
    sys.exit(main())
