"""Topics of the ``hydraulic_plant`` node (scheme and protocol: :mod:`pwa_runtime.topics`).

``measurement`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], then
``pwa_plant.hydraulics.MEASUREMENT_FIELDS`` with their SI units: ``x`` [m], ``x_dot`` [m/s],
``p_a`` [Pa], ``p_b`` [Pa], ``p_l`` [Pa], ``f_l`` [N], ``spool`` [1] (through the sensor
models: quantisation, noise).

``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of step k.

``run_status`` (output) — :data:`pwa_runtime.topics.RUN_STATUS`, the end-of-run signal.

``command`` (input) — :data:`pwa_controller.topics.COMMAND` (the plant reads its ``k`` and
``u``; pwa_plant does not import pwa_controller, so :data:`COMMAND_FIELDS_READ` names what
it needs and the node checks the received labels against it).
"""

from __future__ import annotations

from pwa_runtime.topics import CLOCK_TOPIC, RUN_STATUS, lockstep_topic

from .hydraulics.sensors import MEASUREMENT_FIELDS, MEASUREMENT_UNITS

__all__ = ['CLOCK_TOPIC', 'COMMAND_FIELDS_READ', 'MEASUREMENT', 'RUN_STATUS', 'TOPICS']

MEASUREMENT = lockstep_topic(
    'measurement', MEASUREMENT_FIELDS, MEASUREMENT_UNITS,
    'Rig measurement of step k through the sensor models (SI units; p_l = p_a - p_b).')

#: Fields of the command topic the plant uses (``k``, ``t`` and the valve command ``u``).
COMMAND_FIELDS_READ = ('k', 't', 'u')

TOPICS = (MEASUREMENT, RUN_STATUS)
