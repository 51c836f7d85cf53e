"""Topics of the ``controller`` node: the valve command (scheme: pwa_runtime.topics).

``command`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], ``u`` [1]
valve command after compensator, low-pass and saturation, ``u_c`` [1] law output before the
compensator, ``status`` [1]: :data:`STATUS_OK` 0, :data:`STATUS_FAULT` 1 (input rejected,
valve zeroed), :data:`STATUS_WATCHDOG` 2 (inputs missing, valve zeroed).
"""

from __future__ import annotations

from pwa_runtime.topics import lockstep_topic

__all__ = ['COMMAND', 'STATUS_FAULT', 'STATUS_OK', 'STATUS_WATCHDOG', 'TOPICS']

STATUS_OK = 0
STATUS_FAULT = 1
STATUS_WATCHDOG = 2

COMMAND = lockstep_topic(
    'command', ('u', 'u_c', 'status'), ('1', '1', '1'),
    'Valve command of step k (normalised opening, saturated), the law output before the '
    'compensator, and status 0 ok / 1 input rejected, zeroed / 2 watchdog, zeroed.')

TOPICS = (COMMAND,)
