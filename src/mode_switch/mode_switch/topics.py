"""Topics of the ``supervisor`` node: mode and references (scheme: pwa_runtime.topics).

``setpoint`` (output) [std_msgs/msg/Float64MultiArray] — ``k`` [1], ``t`` [s], ``run`` [1],
``mode`` [1] (exactly -1 position or +1 force; a receiver rejects every other value),
``ref`` [m|N] reference of the active mode, ``ref_x`` [m] position reference, ``ref_f`` [N]
force reference (both plans, for logging and plots).

The spec (fields, units, ranges with their sources) is declared once in
:mod:`pwa_controller.topics`, beside the hybrid law that reads it (this package may import
pwa_controller, not the other way round); it is re-exported here.
"""

from __future__ import annotations

from pwa_controller.topics import MODES, REF_F_RANGE, REF_X_RANGE, SETPOINT

__all__ = ['MODES', 'REF_F_RANGE', 'REF_X_RANGE', 'SETPOINT', 'TOPICS']

TOPICS = (SETPOINT,)
