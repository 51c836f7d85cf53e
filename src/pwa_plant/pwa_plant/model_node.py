"""Node ``pwa_model_plant``: any PWA model file as the stepper of the lockstep protocol.

Topics (relative names; protocol in :mod:`pwa_runtime.topics`):

* ``measurement`` (output) [std_msgs/msg/Float64MultiArray] — ``k``, ``t``, ``run``, then the
  model's outputs (its states if it declares none), named and with the units of the model
  file; the ranges are the states' domain when the outputs are the states without noise
  (else finite only). The layout goes out in ``run_info`` (``topics``), where the generic
  controller reads it
* ``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of each step
* ``run_status`` (output) — end-of-run signal (DONE / ABORTED)
* ``run_info`` (output) [std_msgs/msg/String] — this node's parameters, once
* ``command`` (input) — :func:`pwa_runtime.topics.command_topic` (``k, t, run, u, u_c,
  status``): ``u`` is held on the model input ``input`` for one step (a model with several
  inputs holds the others at ``held``). ``u`` must be finite (else the command is rejected
  and counted); a finite ``u`` outside the input's domain ends the run ABORTED with outcome
  ``left_domain`` naming the input, the value and the domain (the model has no dynamics
  there; rejecting it instead would leave the run to end on ``command_timeout``, since the
  controller has answered that step)

Parameters: :data:`PARAMS`. The plant is :class:`pwa_plant.model_plant.ModelPlant` (exact
per-cell steps of :class:`pwa_plant.pwa.PWAStepper`); the protocol
:class:`pwa_runtime.stepper.StepperNode`. A step that leaves the model's domain (or slides,
or chatters) aborts the run with the stepper's outcome and message; the plant never runs on
outside its model (:class:`~pwa_plant.model_plant.PlantStopped`, a model error the stepper
turns into ABORTED). With the generic controller: ``law: state_feedback``,
``with_setpoint: false``, ``state_fields``/``output_field`` the model's output names.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from pwa_runtime.params import Param, ParamTable
from pwa_runtime.stepper import STEPPER_PARAMS, StepperNode
from pwa_runtime.topics import UNBOUNDED, command_topic, lockstep_topic

__all__ = ['PARAMS', 'ModelPlantNode', 'build_plant', 'command_spec', 'main',
           'measurement_spec']

PARAMS = ParamTable('pwa_model_plant', (
    Param('model_file', '', '', 'PWA model file (YAML, pwa_plant.pwa.modelfile; `pwa cut` '
          'writes one); a relative path is taken from the working directory'),
    Param('x0', [], 'SI', 'initial state, one value per model state in model order '
          '(empty: zeros)', range=(-1e12, 1e12), kind='float[]'),
    Param('input', '', '', "the model input the command's u drives ('' = the model's only "
          'input)'),
    Param('held', [], 'SI', 'value of every model input, in model order, for the inputs the '
          'command does not drive (empty: zeros)', range=(-1e12, 1e12), kind='float[]'),
    Param('noise', [], 'SI', 'noise standard deviation per measured output (empty: none)',
          range=(0.0, 1e12), kind='float[]'),
    Param('seed', 0, '1', 'seed of the measurement-noise generator', range=(0, 2**31 - 1)),
    Param('t_end', 5.0, 's', 'run length; steps = round(t_end / dt)', range=(1e-3, 1e5)),
    Param('dt', 1e-3, 's', 'sampling period (the input is held for dt)', range=(1e-5, 1e-1)),
    Param('min_subscribers', 2, '1', 'matched subscribers of measurement before step 0 '
          '(controller, recorder)', range=(0, 64)),
    *STEPPER_PARAMS,
))


def _outputs_are_states(plant) -> bool:
    sys_ = plant.model.system
    eye = np.eye(sys_.n_x)
    return all(c.C.shape == eye.shape and np.array_equal(c.C, eye) and not c.g.any()
               for c in sys_.cells)


def measurement_spec(plant) -> Any:
    """The measurement :class:`~pwa_runtime.topics.TopicSpec` of a :class:`ModelPlant`:
    the model's output names and units; ranges from the states' domain when the outputs are
    the states and there is no noise (the stepper stops at the domain's edge), else finite
    only."""
    m = plant.model
    dom = m.system.domain
    if dom is not None and not plant.noise.any() and _outputs_are_states(plant):
        ranges = [(float(lo), float(hi)) for lo, hi in dom[:m.system.n_x]]
    else:
        ranges = [UNBOUNDED] * len(plant.output_names)
    return lockstep_topic('measurement', plant.output_names, plant.output_units,
                          f'Outputs of the PWA model {m.name!r} of step k '
                          f'({m.description or "model file"}).', ranges=ranges)


def command_spec(plant) -> Any:
    """The command layout the node reads: ``u`` finite (its domain is the plant's to enforce,
    with a typed outcome: :meth:`~pwa_plant.model_plant.ModelPlant.step`)."""
    m = plant.model
    var = m.inputs[plant.j]
    dom = m.system.domain
    within = '' if dom is None else \
        ' (domain [{:.6g}, {:.6g}]: outside it the run ends left_domain)'.format(
            *dom[m.system.n_x + plant.j])
    return command_topic(UNBOUNDED, var.unit or '1',
                         f'Command of step k: u drives input {var.name!r}{within} of the PWA '
                         f'model {m.name!r}.')


def build_plant(p: dict) -> Any:
    """The :class:`~pwa_plant.model_plant.ModelPlant` the node's parameters describe (no ROS);
    ``ValueError`` naming the parameter or the model file's error otherwise."""
    from .model_plant import ModelPlant
    from .pwa import load_model

    if not p['model_file']:
        raise ValueError("node 'pwa_model_plant': parameter 'model_file' is empty: give the "
                         'model file to run (-p model_file:=my_model.yaml)')
    model = load_model(p['model_file'])
    return ModelPlant(model, x0=p['x0'], input=p['input'], held=p['held'],
                      noise=p['noise'], seed=p['seed'])


class ModelPlantNode(StepperNode):
    """A PWA model file as the stepper participant (see :func:`pwa_runtime.node.spin`)."""

    PARAMS_TABLE = PARAMS

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'pwa_model_plant') -> None:
        super().__init__(context, cli_args, name)

    def build_plant(self, p: dict) -> Any:
        plant = build_plant(p)
        # the layouts hold the model's names and domain: known only once it is loaded
        self.MEASUREMENT_SPEC = measurement_spec(plant)
        self.COMMAND_SPEC = command_spec(plant)
        return plant

    def describe(self, steps: int) -> str:
        m = self.plant.model
        return (f'PWA model {m.name!r} ({len(m.system.cells)} cells) from '
                f'{self.p["model_file"]}: measurement {list(self.plant.output_names)}, '
                f'command u -> {self.plant.input}, {steps} steps of {self.dt * 1e3:g} ms; '
                f'waiting for {self.p["min_subscribers"]} subscribers on measurement')


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``pwa_model_plant``."""
    from pwa_runtime.node import main_wrapper

    return main_wrapper(lambda ctx, _stop: [ModelPlantNode(ctx)], args,
                        lambda parts: parts[0].p['spin'], table=PARAMS, about=__doc__)


if __name__ == '__main__':
    sys.exit(main())
