"""The hydraulic rig of Papers C-E: full-order, reduced and PWA models, environments, sensors.

ROS-free (numpy/scipy). The contract (docs/ARCHITECTURE.md)::

    from pwa_plant.hydraulics import (DT, HydraulicParams, load_params, DeadZone,
                                      HydraulicPlant, MEASUREMENT_FIELDS, SensorConfig)
    params = load_params('paper_e')            # or 'paper_c', 'paper_d', or a YAML path
    plant = HydraulicPlant(params, model='full_order', environment='hard_stop',
                           sensors=SensorConfig.rig(), seed=0)
    plant.step(u, DT)                          # hold u in [-1, 1] for DT
    y = plant.measure()                        # MEASUREMENT_FIELDS order, SI units

Modules: :mod:`params` (parameter sets, :class:`DeadZone`), :mod:`friction` (C.11, Table
C.5), :mod:`fit_stribeck` (the fit behind the YAML Stribeck values), :mod:`pwa_model`
(C_q/C_qp cells, Tables C.6-C.9), :mod:`plant` (:class:`HydraulicPlant`), :mod:`kernels`
(the integrators, generated from one template per model family), :mod:`sensors`,
:mod:`validation` (C.7), :mod:`identification` (C.6), :mod:`bench`, :mod:`studies`
(reproduce entries).

Sensors: ``sensors=None`` is ideal (true values); ``SensorConfig()`` is 16-bit quantised and
noise-free; ``SensorConfig.rig()`` adds the force noise of D.3.4 (std 350 N).
"""

from .friction import StribeckParams, stribeck
from .params import DT, PARAM_SETS, DeadZone, HydraulicParams, load_params
from .plant import ENVIRONMENTS, MODELS, HydraulicPlant, RangeViolation
from .pwa_model import PWAFlow
from .sensors import MEASUREMENT_FIELDS, MEASUREMENT_UNITS, SensorConfig

__all__ = ['DT', 'PARAM_SETS', 'DeadZone', 'HydraulicParams', 'load_params', 'HydraulicPlant',
           'MODELS', 'ENVIRONMENTS', 'RangeViolation', 'MEASUREMENT_FIELDS', 'MEASUREMENT_UNITS',
           'SensorConfig', 'StribeckParams', 'stribeck', 'PWAFlow']
