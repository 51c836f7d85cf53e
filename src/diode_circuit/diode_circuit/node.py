"""Node ``diode_rig``: the simulated tunnel-diode rig, stepper of the lockstep protocol.

Topics (relative names; protocol in :mod:`pwa_runtime.topics`, fields in
:mod:`diode_circuit.topics`):

* ``measurement`` (output) [std_msgs/msg/Float64MultiArray] — ``k, t, run, x1, x2, r, u_src``
* ``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of each step
* ``run_status`` (output) — end-of-run signal (DONE / ABORTED)
* ``run_info`` (output) [std_msgs/msg/String] — this node's parameters, once
* ``command`` (input, ``source: command``) — the controller's command, ``u`` [V]
  (:data:`diode_circuit.topics.COMMAND`)

With ``source: command`` the rig waits for command k before integrating step k, exactly as
``hydraulic_plant`` (the controller node runs ``law: state_feedback`` on ``x1, x2`` with
``reference_field: r``). With ``source: pulse`` or ``sine`` there is no controller: the rig
steps itself from its source, still one measurement per step, so the recorder gets the
same bag layout. Parameters: :data:`PARAMS`. The circuit is :class:`diode_circuit.rig.
DiodeRig`; the protocol's bookkeeping is ``pwa_runtime.lockstep.Stepper`` and the message
handling that of ``pwa_runtime.stepper.StepperNode``, which this node extends.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from pwa_runtime.params import Param, ParamTable
from pwa_runtime.stepper import MODEL_ERRORS, STEPPER_PARAMS, StepperNode, missing_text
from pwa_runtime.topics import RunState

from .diode import DIODE_MODELS
from .rig import RIG_SOURCES, DiodeRig, RigSettings
from .topics import COMMAND, MEASUREMENT

__all__ = ['PARAMS', 'DiodeRigNode', 'main', 'settings_from']

_D = RigSettings()

PARAMS = ParamTable('diode_rig', (
    Param('circuit', _D.circuit, '', 'component set (data/components.yaml)',
          choices=('reference', 'experimental', 'V.1', 'V.2', 'V.3'),
          source='Tables A.1, A.4'),
    Param('model', _D.model, '', 'diode model: identified polynomial (2.7), PWA Table B.6 '
          '(pwa), or its exactly continuous variant (pwa_continuous)', choices=DIODE_MODELS),
    Param('source', _D.source, '', "input: 'command' (closed loop with the controller node), "
          "'pulse' or 'sine' (open loop)", choices=RIG_SOURCES),
    Param('reference', _D.reference, 'V', 'closed loop: pulse amplitude of r',
          range=(0.0, 0.5), source='Table B.5: 0.025, 0.2, 0.5 V'),
    Param('reference_width', _D.reference_width, '1', 'closed loop: pulse width of r',
          range=(0.01, 1.0), source='Table B.5'),
    Param('reference_period', _D.reference_period, 's', 'closed loop: pulse period of r '
          '(not printed)', range=(1e-3, 1e4)),
    Param('offset', _D.offset, 'V', 'open loop: offset of the pulse or sine source',
          range=(-10.0, 10.0), source='A.5, Table A.5'),
    Param('amplitude', _D.amplitude, 'V', 'open loop: pulse or sine amplitude',
          range=(0.0, 10.0), source='A.5, Table A.5'),
    Param('width', _D.width, '1', 'pulse source: width as a fraction of the period',
          range=(0.001, 0.5), source='Table A.5: 32 %, 18 %'),
    Param('period', _D.period, 's', 'pulse source: period (not printed)', range=(1e-3, 1e4)),
    Param('frequency', _D.frequency, 'Hz', 'sine source: frequency', range=(1e-3, 1e3),
          source='A.5: 10 Hz'),
    Param('u_min', _D.u_min, 'V', 'lower clip of the applied command (0 = positive-only rig '
          'output, B.6.3)', range=(-1000.0, 1000.0)),
    Param('u_max', _D.u_max, 'V', 'upper clip of the applied command', range=(-1000.0, 1000.0)),
    Param('noise', list(_D.noise), 'SI', 'measurement noise std of x1 [V], x2 [A]',
          range=(0.0, 1.0)),
    Param('seed', _D.seed, '1', 'seed of the measurement-noise generator', range=(0, 2**31 - 1)),
    Param('t_end', 0.2, 's', 'run length; steps = round(t_end / dt)', range=(1e-3, 1e5)),
    Param('dt', 5e-4, 's', 'sampling period', range=(1e-5, 1e-1), source='B.3: 2 kHz'),
    Param('min_subscribers', 2, '1', 'matched subscribers of measurement before step 0 '
          '(controller, recorder)', range=(0, 64)),
    Param('open_loop_burst', 50, '1', 'open loop: steps taken per wake-up (bounds the '
          'backlog a slow recorder sees)', range=(1, 100000)),
    *STEPPER_PARAMS,
))

_RIG_KEYS = tuple(f for f in RigSettings.__dataclass_fields__)


def settings_from(p: dict[str, Any]) -> RigSettings:
    """:class:`RigSettings` from the node's parameter values (``ValueError`` if bad)."""
    kw = {k: p[k] for k in _RIG_KEYS if k in p}
    if 'noise' in kw:
        if len(kw['noise']) != 2:
            raise ValueError(f"node 'diode_rig': parameter 'noise' needs 2 entries (x1 [V], "
                             f"x2 [A]), got {len(kw['noise'])}")
        kw['noise'] = tuple(kw['noise'])
    return RigSettings(**kw)


class DiodeRigNode(StepperNode):
    """The stepper participant of the diode graph (see :func:`pwa_runtime.node.spin`)."""

    PARAMS_TABLE = PARAMS
    MEASUREMENT_SPEC = MEASUREMENT
    COMMAND_SPEC = COMMAND

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'diode_rig') -> None:
        super().__init__(context, cli_args, name)

    def build_plant(self, p: dict) -> Any:
        self.rig = DiodeRig(settings_from(p))
        return self.rig

    def describe(self, steps: int) -> str:
        p = self.p
        loop = 'closed loop (command)' if self.rig.closed_loop else f'open loop ({p["source"]})'
        return (f'diode rig {p["circuit"]}, {p["model"]} diode, {loop}, {steps} steps of '
                f'{self.dt * 1e3:g} ms; waiting for {p["min_subscribers"]} subscribers on '
                'measurement')

    def on_command(self, msg: bytes) -> None:
        """Command of step k (closed loop only; open loop has no command input)."""
        if not self.rig.closed_loop:
            if self.state == 'running':
                self.faults('unexpected', 'command received while running open loop')
            return
        super().on_command(msg)   # a model failure (solver, PWA sliding) ends it ABORTED

    def _open_loop_burst(self, now: float) -> None:
        s = self.stepper
        for _ in range(self.p['open_loop_burst']):
            try:
                s.on_command(s.k, 0.0)   # the rig applies its own source, u is ignored
            except MODEL_ERRORS as exc:
                self._model_failed(exc)
                return
            self._t_progress = now
            if s.done:
                self._finish(RunState.DONE, '')
                return
            self._publish_step()
            if self.state != 'running':   # the measurement left its range: ABORTED
                return

    def tick(self, now: float) -> None:
        """Start (no command publisher needed open loop), open-loop stepping, the rest as
        ``hydraulic_plant``."""
        if self.rig.closed_loop:
            super().tick(now)
            return
        if self.state == 'running':
            self._open_loop_burst(now)
        elif self.state == 'waiting':
            n_sub, missing = self.subscribers()
            if not missing:
                reason = self._graph_fault()
                if reason is not None:
                    self._finish(RunState.ABORTED, reason)
                    return
                self.state = 'running'
                self._wall0 = self._t_progress = now
                self.log.info(f'{n_sub} subscribers: step 0 (open loop)')
                self._publish_step()
            elif now - self._t_created > self.p['start_timeout']:
                self._finish(RunState.ABORTED,
                             f'gave up after {self.p["start_timeout"]:g} s: measurement has '
                             f'{n_sub} of {self.p["min_subscribers"]} subscribers'
                             f'{missing_text(missing)}')
        else:
            super().tick(now)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``diode_rig``."""
    from pwa_runtime.node import main_wrapper

    def build(ctx, _stop):
        return [DiodeRigNode(ctx)]

    return main_wrapper(build, args, lambda parts: parts[0].p['spin'], table=PARAMS,
                        about=__doc__)


if __name__ == '__main__':
    sys.exit(main())
