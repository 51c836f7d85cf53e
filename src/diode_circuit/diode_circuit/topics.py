"""Topics of the ``diode_rig`` node (scheme and protocol: :mod:`pwa_runtime.topics`).

``measurement`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], ``x1`` [V]
diode voltage u_D, ``x2`` [A] inductor current i_L, ``r`` [V] reference of step k (closed
loop; 0 in open loop), ``u_src`` [V] open-loop source input held over step k (0 in closed
loop).

``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of step k.

``run_status`` (output) — :data:`pwa_runtime.topics.RUN_STATUS`, the end-of-run signal.

``command`` (input, closed loop only) — the controller's command; the rig reads ``k``, ``t``
and ``u`` [V] (:data:`COMMAND_FIELDS_READ`; the controller's ``state_feedback`` law with
``state_fields: [x1, x2]``, ``output_field: x1``, ``reference_field: r``).
"""

from __future__ import annotations

from pwa_runtime.topics import CLOCK_TOPIC, RUN_STATUS, lockstep_topic

__all__ = ['CLOCK_TOPIC', 'COMMAND_FIELDS_READ', 'MEASUREMENT', 'MEASUREMENT_FIELDS',
           'MEASUREMENT_UNITS', 'RUN_STATUS', 'TOPICS']

MEASUREMENT_FIELDS = ('x1', 'x2', 'r', 'u_src')
MEASUREMENT_UNITS = ('V', 'A', 'V', 'V')

MEASUREMENT = lockstep_topic(
    'measurement', MEASUREMENT_FIELDS, MEASUREMENT_UNITS,
    'Tunnel-diode rig of step k: diode voltage x1, inductor current x2 (A.6)-(A.7), the '
    'reference r of the closed loop (B.12), the open-loop source input u_src.')

#: Fields of the command topic the rig uses.
COMMAND_FIELDS_READ = ('k', 't', 'u')

TOPICS = (MEASUREMENT, RUN_STATUS)
