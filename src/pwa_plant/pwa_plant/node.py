"""Node ``hydraulic_plant``: the simulated rig, stepper of the lockstep protocol.

Topics (relative names; protocol in :mod:`pwa_runtime.topics`):

* ``measurement`` (output) [std_msgs/msg/Float64MultiArray] — :data:`pwa_plant.topics.MEASUREMENT`
* ``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of each step
* ``run_status`` (output) — end-of-run signal (DONE / ABORTED)
* ``run_info`` (output) [std_msgs/msg/String] — this node's parameters, once
* ``command`` (input) — valve command of step k (:data:`pwa_plant.topics.COMMAND`)

Parameters: :data:`PARAMS` (``--params-file`` / ``-p``). The node only names its plant; the
physics is :class:`pwa_plant.hydraulics.HydraulicPlant`, the protocol
:class:`pwa_runtime.stepper.StepperNode`.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from pwa_runtime.params import Param, ParamTable
from pwa_runtime.stepper import STEPPER_PARAMS, StepperNode

from .topics import COMMAND, MEASUREMENT

__all__ = ['PARAMS', 'PlantNode', 'build_plant', 'main']

_DEFAULT_NOISE = [0.0, 0.0, 0.0, 0.0, 0.0, 500.0, 0.0]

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


class PlantNode(StepperNode):
    """The hydraulic rig as the stepper participant (see :func:`pwa_runtime.node.spin`)."""

    PARAMS_TABLE = PARAMS
    MEASUREMENT_SPEC = MEASUREMENT
    COMMAND_SPEC = COMMAND

    def build_plant(self, p: dict) -> Any:
        return build_plant(p)

    def describe(self, steps: int) -> str:
        p = self.p
        return (f'{p["model"]} plant, {p["environment"]}, {steps} steps of '
                f'{self.dt * 1e3:g} ms, seed {p["seed"]}; waiting for '
                f'{p["min_subscribers"]} subscribers on measurement')


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``hydraulic_plant``."""
    from pwa_runtime.node import main_wrapper

    return main_wrapper(lambda ctx, _stop: [PlantNode(ctx)], args,
                        lambda parts: parts[0].p['spin'], table=PARAMS, about=__doc__)


if __name__ == '__main__':
    sys.exit(main())
