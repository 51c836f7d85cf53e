"""Supervisor: the switching event and the references of a scenario (D.3.4, E.3.4).

``Supervisor(relay, position_plan, force_plan).update(t, y) -> (mode, ref)`` once per
sample: it feeds the measured load force to the relay, tells the reference plans about every
change of mode (the force plan starts its clock, the position plan is recomputed from the
measured position), and returns the mode and the reference of the active mode (m in
position, N in force). The references of both modes at the last update are also kept in
``ref_position`` and ``ref_force`` for logging and the setpoint topic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pwa_controller.controller import MEASUREMENT_INDEX

__all__ = ['Supervisor']

_X = MEASUREMENT_INDEX['x']
_F = MEASUREMENT_INDEX['f_l']


class Supervisor:
    """Relay plus reference plans.

    Parameters
    ----------
    relay : Relay, DelayedRelay or HysteresisRelay
        Anything with ``update(signal) -> mode`` and ``reset(signal) -> mode``.
    position_plan : callable
        ``plan(t) -> r(-1)`` [m] with ``restart(t, x)`` and ``reset()``.
    force_plan : callable
        ``plan(t) -> r(1)`` [N] with ``start(t)`` and ``reset()``.

    Notes
    -----
    ``switch_times`` and ``switch_modes`` list every change of mode (time, new mode).
    """

    def __init__(self, relay, position_plan, force_plan) -> None:
        for name, obj, attrs in (('relay', relay, ('update', 'reset')),
                                 ('position_plan', position_plan, ('restart', 'reset')),
                                 ('force_plan', force_plan, ('start', 'reset'))):
            missing = [a for a in attrs if not hasattr(obj, a)]
            if missing:
                raise ValueError(f'Supervisor: {name} lacks {missing}')
        self.relay = relay
        self.position_plan = position_plan
        self.force_plan = force_plan
        self.mode: int | None = None
        self.ref_position = float('nan')
        self.ref_force = float('nan')
        self.switch_times: list[float] = []
        self.switch_modes: list[int] = []

    def reset(self) -> None:
        """Forget the mode; the next :meth:`update` initialises the relay (E.25)."""
        self.mode = None
        self.position_plan.reset()
        self.force_plan.reset()
        self.switch_times = []
        self.switch_modes = []

    def update(self, t: float, y: Sequence[float]) -> tuple[int, float]:
        """Mode and reference of the active mode at time ``t`` for measurement ``y``.

        Parameters
        ----------
        t : float
            Time [s].
        y : sequence of float
            Measurement in ``pwa_plant.hydraulics.MEASUREMENT_FIELDS`` order.

        Raises
        ------
        ValueError
            ``t``, the position or the load force is not finite (nothing is updated), or
            a plan gives a non-finite reference (the mode is kept): no non-finite value is
            ever returned.
        """
        f = y[_F]
        x = y[_X]
        if not (math.isfinite(t) and math.isfinite(f) and math.isfinite(x)):
            raise ValueError(f'Supervisor.update: t = {t!r}, x = {x!r}, f_l = {f!r}: every '
                             'input must be finite')
        if self.mode is None:
            mode = self.relay.reset(f)
            if mode == 1:
                self.force_plan.start(t)
        else:
            mode = self.relay.update(f)
            if mode != self.mode:
                self.switch_times.append(t)
                self.switch_modes.append(mode)
                if mode == 1:
                    self.force_plan.start(t)
                else:
                    self.position_plan.restart(t, y[_X])
        self.mode = mode
        rp = self.position_plan(t)
        rf = self.force_plan(t)
        if mode not in (-1, 1) or not (math.isfinite(rp) and math.isfinite(rf)):
            raise ValueError(f'Supervisor.update: mode {mode!r}, references {rp!r} m, '
                             f'{rf!r} N at t = {t:g} s: not a valid setpoint')
        self.ref_position = rp
        self.ref_force = rf
        return mode, (rp if mode == -1 else rf)
