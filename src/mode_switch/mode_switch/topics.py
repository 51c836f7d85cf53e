"""Topics of the ``supervisor`` node: mode and references (scheme: pwa_runtime.topics).

``setpoint`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], ``mode`` [1]
(-1 position, +1 force), ``ref`` [m|N] reference of the active mode, ``ref_x`` [m] position
reference, ``ref_f`` [N] force reference (both plans, for logging and plots).
"""

from __future__ import annotations

from pwa_runtime.topics import lockstep_topic

__all__ = ['SETPOINT', 'TOPICS']

SETPOINT = lockstep_topic(
    'setpoint', ('mode', 'ref', 'ref_x', 'ref_f'), ('1', 'm|N', 'm', 'N'),
    'Mode of step k (-1 position, +1 force) and the reference of the active mode, with '
    'the references of both plans.')

TOPICS = (SETPOINT,)
