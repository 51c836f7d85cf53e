"""Topics of the ``controller`` node: the valve command (scheme: pwa_runtime.topics).

``command`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], ``run`` [1],
``u`` [1] valve command after compensator, low-pass and saturation, ``u_c`` [1] law output
before the compensator, ``status`` [1]: :data:`STATUS_OK` 0, :data:`STATUS_FAULT` 1 (input
rejected, valve zeroed), :data:`STATUS_WATCHDOG` 2 (inputs missing, valve zeroed). The
layout is the runtime's one declared command layout
(:func:`pwa_runtime.topics.command_topic`); ``u`` lies in [-1, 1], the valve's normalised
range (the hybrid law saturates at ``u_max`` <= 1). The state-feedback law publishes the
same labels with ``u`` in the rig's unit, within ``[u_min, u_max]``.
"""

from __future__ import annotations

from pwa_runtime.topics import (
    STATUS_FAULT,
    STATUS_OK,
    STATUS_WATCHDOG,
    command_topic,
    lockstep_topic,
)

__all__ = ['COMMAND', 'MODES', 'REF_F_RANGE', 'REF_X_RANGE', 'SETPOINT', 'STATUS_FAULT',
           'STATUS_OK', 'STATUS_WATCHDOG', 'TOPICS']

COMMAND = command_topic(
    (-1.0, 1.0), '1',
    'Valve command of step k (normalised opening, saturated), the law output before the '
    'compensator, and status 0 ok / 1 input rejected, zeroed / 2 watchdog, zeroed.')

# ``setpoint``: the controller's input from the supervisor. Declared here, where the
# hybrid law that reads it lives (mode_switch, the publisher, imports it: mode_switch may
# import pwa_controller, not the other way round). Ranges: a position reference ramp may aim
# past the stroke (0.2 m): the hard stop holds the piston while the ramp goes on, up to
# 0.343 m in paper-d-007 (mode_switch.scenarios, the supervisor over the in-process run);
# bound -stroke .. 2.5 x stroke. A force reference lies within the force gauge's range
# (+-20 kN, Table F.2, x2 margin); ``ref`` is one of them (their union). ``mode`` is
# exactly -1 (position) or +1 (force): the range is [-1, 1] and the receiver rejects any
# other value (0, 0.7, 1.7).
MODES = (-1.0, 1.0)              # position, force (E.24)
REF_X_RANGE = (-0.2, 0.5)        # m
REF_F_RANGE = (-40e3, 40e3)      # N

SETPOINT = lockstep_topic(
    'setpoint', ('mode', 'ref', 'ref_x', 'ref_f'), ('1', 'm|N', 'm', 'N'),
    'Mode of step k (-1 position, +1 force) and the reference of the active mode, with '
    'the references of both plans.',
    ranges=((-1.0, 1.0), REF_F_RANGE, REF_X_RANGE, REF_F_RANGE))

TOPICS = (COMMAND,)
