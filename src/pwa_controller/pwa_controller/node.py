"""Node ``controller``: answers measurement k (and setpoint k) with the command of step k.

Topics (relative names; protocol in :mod:`pwa_runtime.topics`):

* ``measurement`` (input) — ``pwa_plant.topics.MEASUREMENT`` (hybrid law), or any
  lockstep measurement whose labels hold ``state_fields`` and ``output_field``
  (state-feedback law, e.g. the diode rig)
* ``setpoint`` (input) — ``mode_switch.topics.SETPOINT`` (``mode``, ``ref`` used)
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

Faults: a rejected input (wrong labels or length, NaN/Inf, out of order) is logged and
counted, and the step is answered with ``u = 0``, status 1. Watchdog: a measurement whose
setpoint does not come within ``watchdog_timeout`` s is answered with ``u = 0``, status 2;
when measurements stop for that long, ``u = 0`` is sent with ``k = -1``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from pwa_runtime.params import Param, ParamTable
from pwa_runtime.topics import (
    RUN_STATUS,
    WATCHDOG_STEP,
    FieldReader,
    RunState,
    TopicError,
    decode_cdr,
    encode_cdr,
    lockstep_qos,
    step_index,
)

from .topics import COMMAND, STATUS_FAULT, STATUS_OK, STATUS_WATCHDOG

__all__ = ['PARAMS', 'ControllerNode', 'build_hybrid', 'main']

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
    Param('u_max', 1.0, '1', 'saturation |u| <= u_max (hybrid); upper bound (state '
          'feedback)', range=(-1e6, 1e6), dynamic=True),
    Param('u_min', -1.0, '1', 'state-feedback law: lower bound of u', range=(-1e6, 1e6),
          dynamic=True),
    Param('state_fields', ['x'], '', 'state-feedback law: measurement fields fed back'),
    Param('output_field', 'x', '', 'state-feedback law: controlled measurement field'),
    Param('reference_field', '', '', "state-feedback law: where r comes from: '' = parameter "
          "reference, 'setpoint' = setpoint field ref, else a measurement field"),
    Param('reference', 0.0, 'SI', 'state-feedback law: constant reference', range=(-1e9, 1e9)),
    Param('gains', [0.0], 'SI', 'state-feedback law: k, one per state field',
          range=(-1e12, 1e12)),
    Param('ki', 0.0, 'SI', 'state-feedback law: integrator gain', range=(-1e12, 1e12)),
    Param('ff', 0.0, 'SI', 'state-feedback law: feed-forward gain', range=(-1e12, 1e12)),
    Param('u_offset', 0.0, 'SI', 'state-feedback law: constant added to u (operating point)',
          range=(-1e9, 1e9)),
    Param('with_setpoint', True, '', 'wait for the setpoint of each step (supervisor); '
          'false = answer each measurement at once'),
    Param('supervisor_lag', 0, '1', '0: setpoint k answers measurement k; 1: the supervisor '
          'runs one step behind (setpoint k-1)', range=(0, 1)),
    Param('dt', 5e-4, 's', 'sampling period', range=(1e-5, 1e-1), source='Appendix F: 2 kHz'),
    Param('watchdog_timeout', 1.0, 's', 'wall-clock time without inputs before the valve is '
          'zeroed', range=(0.001, 3600.0), dynamic=True),
    Param('spin', 'fast', '', 'spin loop (pwa_runtime.node.spin)',
          choices=('fast', 'executor')),
))


def _measurement_spec():
    from pwa_plant.topics import MEASUREMENT

    return MEASUREMENT


class _StateFeedbackLaw:
    """Adapter: IntegralStateFeedback on named fields of a measurement (no plant code)."""

    def __init__(self, p: dict, reader: FieldReader, owner: Any) -> None:
        from .controller import IntegralStateFeedback

        if len(p['gains']) != len(p['state_fields']):
            raise ValueError(f"node 'controller': 'gains' has {len(p['gains'])} entries, "
                             f"'state_fields' {len(p['state_fields'])}")
        if p['u_min'] > p['u_max']:
            raise ValueError(f"node 'controller': u_min = {p['u_min']} > u_max = {p['u_max']}")
        self.law = IntegralStateFeedback(p['gains'], p['ki'], p['ff'])
        self.p = p
        self.reader = reader
        self.owner = owner
        self.u_c = 0.0

    def step(self, meas, setpoint, dt: float) -> float:
        p, r_idx = self.p, self.reader.index
        x = [meas[r_idx(f)] for f in p['state_fields']]
        y = meas[r_idx(p['output_field'])]
        src = p['reference_field']
        if src == '':
            r = p['reference']
        elif src == 'setpoint':
            r = setpoint[self.owner.sp_reader.index('ref')]
        else:
            r = meas[r_idx(src)]
        self.u_c = p['u_offset'] + self.law.step(x, y, r, dt)
        return min(max(self.u_c, p['u_min']), p['u_max'])


def build_hybrid(p: dict):
    """The ``HybridController`` the node's parameters ``p`` describe (no ROS)."""
    from pwa_plant.hydraulics import load_params

    from .compensator import DeadZoneCompensator
    from .controller import HybridController
    from .gains import GAIN_PRESETS
    from .lpf import SecondOrderLowPass

    g = GAIN_PRESETS[p['gain_preset']]
    if p['feed_forward'] == 'on':
        g = g.with_paper_e_feed_forward()
    elif p['feed_forward'] == 'off':
        g = g.without_feed_forward()
    comp = DeadZoneCompensator(load_params(p['params_set']).deadzone) \
        if p['compensator'] else None
    lpf = SecondOrderLowPass(p['lpf_cutoff_hz'], 1.0 / p['dt']) \
        if p['lpf_cutoff_hz'] > 0 else None
    if not p['u_max'] > 0:
        raise ValueError(f"node 'controller': u_max must be > 0, got {p['u_max']}")
    return HybridController(g, comp, lpf, u_max=p['u_max'])


class ControllerNode:
    """The controller participant (see :func:`pwa_runtime.node.spin`)."""

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'controller') -> None:
        from std_msgs.msg import Float64MultiArray

        from pwa_runtime.lockstep import StepJoin
        from pwa_runtime.node import FaultLog, create_node, publish_run_info

        self.node = create_node(name, context, cli_args=cli_args)
        self.p = p = PARAMS.declare(self.node, on_change=self._on_change)
        self.log = self.node.get_logger()
        self.faults = FaultLog(self.log)
        self.dt = p['dt']
        self.hybrid = p['law'] == 'hybrid_hydraulic'
        if self.hybrid:
            self.ctl = build_hybrid(p)
            self.meas_spec = _measurement_spec()
            self.reader = None
        else:
            needed = ['k', 't', *p['state_fields'], p['output_field']]
            if p['reference_field'] not in ('', 'setpoint'):
                needed.append(p['reference_field'])
            if p['reference_field'] == 'setpoint' and not p['with_setpoint']:
                raise ValueError("node 'controller': reference_field 'setpoint' needs "
                                 'with_setpoint: true')
            self.reader = FieldReader('measurement', dict.fromkeys(needed))
            self.ctl = _StateFeedbackLaw(p, self.reader, self)
            self.meas_spec = None
        self.sp_reader = self._setpoint_reader() if p['with_setpoint'] else None
        self.join = StepJoin(with_setpoint=p['with_setpoint'], lag=p['supervisor_lag'])
        qos = lockstep_qos()
        # the command publisher appears only once the setpoint link is matched: the plant
        # starts when it sees a command publisher, so it never starts before the graph is
        # connected (see tick)
        self.pub_cmd = None
        self._qos = qos
        self.sub_meas = self.node.create_subscription(Float64MultiArray, 'measurement',
                                                      self.on_measurement, qos, raw=True)
        self.fast = [(self.sub_meas, self.on_measurement)]
        if p['with_setpoint']:
            self.sub_sp = self.node.create_subscription(Float64MultiArray, 'setpoint',
                                                        self.on_setpoint, qos, raw=True)
            self.fast.append((self.sub_sp, self.on_setpoint))
        self.sub_status = self.node.create_subscription(Float64MultiArray, RUN_STATUS.name,
                                                        self.on_status, qos, raw=True)
        self.fast.append((self.sub_status, self.on_status))
        self._info = publish_run_info(self.node, p)
        self.finished = False
        self.exit_code = 0
        self.answered = 0
        self._t_input = time.monotonic()
        self._t_pending: float | None = None
        self._started = False
        self.log.info(f'law {p["law"]}, setpoint {"on" if p["with_setpoint"] else "off"}, '
                      f'supervisor lag {p["supervisor_lag"]}')

    @staticmethod
    def _setpoint_reader():
        # mode_switch is above pwa_controller in the import graph: read its layout by name
        return FieldReader('setpoint', ('k', 't', 'mode', 'ref'))

    def _on_change(self, name: str, value: Any) -> str | None:
        if name == 'u_max' and self.hybrid:
            if not value > 0:
                return f'u_max must be > 0 for the hybrid law, got {value}'
            self.ctl.u_max = value
        self.p[name] = value
        return None

    # ------------------------------------------------------------------ protocol
    def _make_publisher(self) -> None:
        from std_msgs.msg import Float64MultiArray

        self.pub_cmd = self.node.create_publisher(Float64MultiArray, COMMAND.name, self._qos)

    def _answer(self, k: int, u: float, u_c: float, status: int) -> None:
        if self.pub_cmd is None:
            self._make_publisher()
        self.pub_cmd.publish(encode_cdr(COMMAND, (float(k), k * self.dt, u, u_c, float(status))))
        self.answered += 1

    def _serve(self, joined) -> None:
        self._t_pending = None
        if joined is None:
            if self.join.pending() is not None:
                self._t_pending = time.monotonic()
            return
        if not joined.valid:
            self._answer(joined.k, 0.0, 0.0, STATUS_FAULT)
            return
        if self.hybrid:
            sp = joined.setpoint
            mode = int(sp[self.sp_reader.index('mode')])
            if mode not in (-1, 1):
                self.faults('invalid', f'setpoint mode {mode} for step {joined.k}')
                self._answer(joined.k, 0.0, 0.0, STATUS_FAULT)
                return
            u = self.ctl.step(joined.measurement[2:].tolist(), mode,
                              float(sp[self.sp_reader.index('ref')]), self.dt)
        else:
            u = self.ctl.step(joined.measurement, joined.setpoint, self.dt)
        self._answer(joined.k, u, self.ctl.u_c, STATUS_OK)

    def on_measurement(self, msg: Any) -> None:
        """Measurement of step k: check, join with the setpoint, answer when complete."""
        self._t_input = time.monotonic()
        self._started = True
        try:
            if self.reader is None:
                data = decode_cdr(self.meas_spec, msg)
                k = step_index(self.meas_spec, data)
            else:
                data = self.reader.read(msg)
                k = step_index(self.reader.spec, data)
        except TopicError as exc:
            from pwa_runtime.lockstep import salvage_step

            spec = self.meas_spec or self.reader.spec
            k = (salvage_step(spec, msg) if spec is not None else None)
            if k is None:
                k = self.join.gate.expected
            self.faults('invalid', f'{exc} (step {k} answered with u = 0)')
            data = None
        verdict, joined = self.join.on_measurement(k, data)
        if verdict != 'ok':
            self.faults(verdict, f'measurement of step {k}, expected {self.join.gate.expected}')
            return
        self._serve(joined)

    def on_setpoint(self, msg: Any) -> None:
        """Setpoint of step k: check, join with the measurement, answer when complete."""
        self._t_input = time.monotonic()
        try:
            data = self.sp_reader.read(msg)
            k = step_index(self.sp_reader.spec, data)
        except TopicError as exc:
            from pwa_runtime.lockstep import salvage_step

            spec = self.sp_reader.spec
            k = salvage_step(spec, msg) if spec is not None else None
            if k is None:
                k = self.join.setpoint_gate.expected
            self.faults('invalid', f'{exc} (step {k} answered with u = 0)')
            data = None
        verdict, joined = self.join.on_setpoint(k, data)
        if verdict != 'ok':
            self.faults(verdict, f'setpoint of step {k}, expected '
                                 f'{self.join.setpoint_gate.expected}')
            return
        self._serve(joined)

    def on_status(self, msg: Any) -> None:
        """End of run: leave."""
        try:
            data = decode_cdr(RUN_STATUS, msg, allow_nonfinite=True)
        except TopicError as exc:
            self.faults('invalid', str(exc))
            return
        if int(data[2]) != RunState.RUNNING:
            self.log.info(f'run ended (state {int(data[2])}) after {int(data[3])} steps; '
                          f'{self.answered} commands sent, {self.faults.count} inputs rejected')
            self.finished = True

    def tick(self, now: float) -> None:
        """Connection gate, watchdog."""
        if self.pub_cmd is None:
            if not self.p['with_setpoint'] or self.sub_sp.get_publisher_count() >= 1:
                self._make_publisher()
            return
        limit = self.p['watchdog_timeout']
        if self._t_pending is not None and now - self._t_pending > limit:
            forced = self.join.force()
            self._t_pending = None
            if forced is not None:
                self.faults('watchdog', f'no setpoint for step {forced.k} within {limit:g} s: '
                                        'u = 0')
                self._answer(forced.k, 0.0, 0.0, STATUS_WATCHDOG)
            self._t_input = now
        elif self._started and not self.finished and now - self._t_input > limit:
            self.faults('watchdog', f'no measurement for {limit:g} s: u = 0 (k = -1)')
            self._answer(WATCHDOG_STEP, 0.0, 0.0, STATUS_WATCHDOG)
            self._t_input = now


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``controller``."""
    from pwa_runtime.node import main_wrapper

    return main_wrapper(lambda ctx, _s: [ControllerNode(ctx)], args,
                        lambda parts: parts[0].p['spin'])


if __name__ == '__main__':
    sys.exit(main())
