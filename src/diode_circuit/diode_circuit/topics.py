"""Topics of the ``diode_rig`` node (scheme and protocol: :mod:`pwa_runtime.topics`).

``measurement`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], ``run``
[1], ``x1`` [V] diode voltage u_D, ``x2`` [A] inductor current i_L, ``r`` [V] reference of
step k (closed loop; 0 in open loop), ``u_src`` [V] open-loop source input held over step k
(0 in closed loop).

``/clock`` (output) [rosgraph_msgs/msg/Clock] — simulated time of step k.

``run_status`` (output) — :data:`pwa_runtime.topics.RUN_STATUS`, the end-of-run signal.

``command`` (input, closed loop only) — :data:`COMMAND`, the runtime's declared command
layout; the rig reads ``k``, ``t``, ``run`` and ``u`` [V] (the controller's
``state_feedback`` law with ``state_fields: [x1, x2]``, ``output_field: x1``,
``reference_field: r``).

Ranges (reasoning beside each): the rig's input is clipped to ``u_min``/``u_max``, whose
parameter range is +-1000 V (diode_circuit.node); the open-loop source is at most
``|offset| + |amplitude|`` <= 20 V (their parameter ranges); R = 1500 ohm in every
component set (data/components.yaml).
"""

from __future__ import annotations

from pwa_runtime.topics import CLOCK_TOPIC, RUN_STATUS, command_topic, lockstep_topic

__all__ = ['CLOCK_TOPIC', 'COMMAND', 'MEASUREMENT', 'MEASUREMENT_FIELDS',
           'MEASUREMENT_RANGES', 'MEASUREMENT_UNITS', 'RUN_STATUS', 'TOPICS', 'U_RANGE']

MEASUREMENT_FIELDS = ('x1', 'x2', 'r', 'u_src')
MEASUREMENT_UNITS = ('V', 'A', 'V', 'V')

U_RANGE = (-1000.0, 1000.0)   # V: the range of the rig's input clip u_min, u_max

MEASUREMENT_RANGES = (
    # x1: twice the largest input (a passive RLC network's step response overshoots by
    # less than 100 %)
    (-2.0 * U_RANGE[1], 2.0 * U_RANGE[1]),
    # x2: 1000 V / 1500 ohm = 0.67 A steady state; 15x margin for the LC transients
    (-10.0, 10.0),
    # r: the closed-loop pulse amplitude, parameter range [0, 0.5] V (Table B.5), x2
    (-1.0, 1.0),
    # u_src: |offset| + |amplitude| <= 10 + 10 V (parameter ranges, A.5)
    (-20.0, 20.0),
)

MEASUREMENT = lockstep_topic(
    'measurement', MEASUREMENT_FIELDS, MEASUREMENT_UNITS,
    'Tunnel-diode rig of step k: diode voltage x1, inductor current x2 (A.6)-(A.7), the '
    'reference r of the closed loop (B.12), the open-loop source input u_src.',
    ranges=MEASUREMENT_RANGES)

#: the command the rig reads (u in volts, within the clip's parameter range)
COMMAND = command_topic(U_RANGE, 'V', 'Source voltage of step k for the diode rig.')

TOPICS = (MEASUREMENT, RUN_STATUS)
