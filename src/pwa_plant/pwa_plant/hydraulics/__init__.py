"""The hydraulic rig of Papers C-E: full-order, reduced and PWA models, environments, sensors.

ROS-free (numpy/scipy). The contract (docs/ARCHITECTURE.md)::

    from pwa_plant.hydraulics import (DT, HydraulicParams, load_params, DeadZone,
                                      HydraulicPlant, MEASUREMENT_FIELDS, SensorConfig)
"""

from .friction import StribeckParams, stribeck, table_c5
from .params import DT, PARAM_SETS, DeadZone, HydraulicParams, load_params
from .plant import ENVIRONMENTS, MODELS, HydraulicPlant, RangeViolation
from .pwa_model import PWAFlow
from .sensors import MEASUREMENT_FIELDS, MEASUREMENT_UNITS, SensorConfig

__all__ = ['DT', 'PARAM_SETS', 'DeadZone', 'HydraulicParams', 'load_params', 'HydraulicPlant',
           'MODELS', 'ENVIRONMENTS', 'RangeViolation', 'MEASUREMENT_FIELDS', 'MEASUREMENT_UNITS',
           'SensorConfig', 'StribeckParams', 'stribeck', 'table_c5', 'PWAFlow']
