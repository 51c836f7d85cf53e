"""Bookkeeping of the lockstep protocol (see :mod:`pwa_runtime.topics`), without ROS.

The node callbacks only convert messages and call these objects, so the protocol's rules
(which step is expected, what a stale or early message is, when a step may be taken,
which inputs a controller answers together) are tested with plain pytest:

* :class:`StepGate` -- the step index a receiver expects next; classifies a received ``k``.
* :class:`Stepper` -- the stepper's loop: measurement ``k`` out, command ``k`` in,
  integrate, until ``steps`` steps are done. Generic over the plant (two callables), so the
  hydraulic plant and the diode rig use the same code.
* :class:`StepJoin` -- an answerer that needs several inputs of one step (the controller:
  measurement ``k`` and setpoint ``k - lag``), in either arrival order.
* :func:`salvage_step` -- the ``k`` of a message that failed its checks, when it can still
  be read (so the answer to a bad message goes to the right step).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .topics import (
    WATCHDOG_STEP,
    TopicError,
    TopicSpec,
    cdr_layout,
    labels_of,
    step_index,
)

__all__ = ['OK', 'STALE', 'AHEAD', 'StepGate', 'Stepper', 'StepJoin', 'Joined',
           'salvage_step']

OK = 'ok'
STALE = 'stale'
AHEAD = 'ahead'


class StepGate:
    """The step index one receiver expects next.

    Parameters
    ----------
    start : int
        First expected step (0).
    """

    def __init__(self, start: int = 0) -> None:
        self.expected = int(start)
        self.stale = 0
        self.ahead = 0

    def check(self, k: int) -> str:
        """``OK`` if ``k`` is expected, ``STALE`` if already handled, ``AHEAD`` if early."""
        if k == self.expected:
            return OK
        if k < self.expected:
            self.stale += 1
            return STALE
        self.ahead += 1
        return AHEAD

    def advance(self) -> None:
        """The expected step has been handled."""
        self.expected += 1


def salvage_step(spec: TopicSpec, msg: Any) -> int | None:
    """``k`` of a lockstep message whose labels and length match but whose values may not.

    ``msg`` is a message or its serialised bytes. Returns ``None`` if even ``k`` cannot be
    trusted.
    """
    try:
        if isinstance(msg, (bytes, bytearray, memoryview)):
            labels, count, pos = cdr_layout(msg)
            if labels != spec.fields or count != spec.size:
                return None
            return step_index(spec, np.frombuffer(msg, dtype='<f8', count=1, offset=pos))
        if labels_of(msg) != spec.fields or len(msg.data) != spec.size:
            return None
        return step_index(spec, [float(msg.data[0])])
    except (TopicError, AttributeError, TypeError, ValueError):
        return None


class Stepper:
    """The stepper's side of the lockstep: publish ``k``, wait for command ``k``, integrate.

    Parameters
    ----------
    step : callable
        ``step(u, dt)`` integrates the plant over one period holding input ``u``.
    measure : callable
        ``measure() -> sequence of float``: the measurement of the current step.
    dt : float
        Period [s], > 0.
    steps : int
        Run length ``N`` >= 1: measurements ``0 .. N-1`` are published and answered.

    Notes
    -----
    ``t_k = k * dt`` exactly (no accumulated rounding), so a run is repeatable bit for bit.
    """

    def __init__(self, step: Callable[[float, float], Any], measure: Callable[[], Any],
                 dt: float, steps: int) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f'Stepper: dt must be finite and > 0 s, got {dt!r}')
        if int(steps) != steps or steps < 1:
            raise ValueError(f'Stepper: steps must be an integer >= 1, got {steps!r}')
        self._step = step
        self._measure = measure
        self.dt = float(dt)
        self.steps = int(steps)
        self.gate = StepGate()
        self.watchdog_commands = 0
        self.u_last = float('nan')

    @property
    def k(self) -> int:
        """The current step (its measurement is the one out, its command awaited)."""
        return self.gate.expected

    @property
    def t(self) -> float:
        """Simulated time of the current step [s]."""
        return self.gate.expected * self.dt

    @property
    def done(self) -> bool:
        """True once the command of step ``N - 1`` has been integrated."""
        return self.gate.expected >= self.steps

    def measurement(self) -> np.ndarray:
        """``(k, t, *measure())`` of the current step."""
        y = np.asarray(self._measure(), dtype=np.float64).reshape(-1)
        return np.concatenate(([float(self.k), self.t], y))

    def on_command(self, k: int, u: float) -> str:
        """Take the (checked) command ``u`` of step ``k``; integrate if ``k`` is current.

        Returns
        -------
        str
            ``OK`` (stepped to ``k + 1``), ``STALE``, ``AHEAD``, or ``'watchdog'`` for a
            controller watchdog's zero command (``k = -1``), which is never integrated.
        """
        if self.done:
            return STALE
        if k == WATCHDOG_STEP:
            self.watchdog_commands += 1
            return 'watchdog'
        verdict = self.gate.check(k)
        if verdict == OK:
            self.u_last = float(u)
            self._step(float(u), self.dt)
            self.gate.advance()
        return verdict


@dataclass(frozen=True)
class Joined:
    """The inputs of one step, ready to be answered."""

    k: int
    measurement: np.ndarray | None   # None: the measurement of step k was rejected
    setpoint: np.ndarray | None      # None: rejected, or no setpoint topic in this loop
    setpoint_ok: bool = True         # False: the setpoint needed was rejected or missing

    @property
    def valid(self) -> bool:
        """True if every input needed is there and passed its checks."""
        return self.measurement is not None and self.setpoint_ok


class StepJoin:
    """Answer measurement ``k`` once setpoint ``max(k - lag, 0)`` is there too.

    Parameters
    ----------
    with_setpoint : bool
        False for a loop without supervisor: each measurement is answered at once.
    lag : int
        0: setpoint k answers measurement k (strict lockstep). 1: the supervisor runs one
        step behind, setpoint ``k - 1`` (setpoint 0 for ``k = 0``).
    """

    def __init__(self, with_setpoint: bool = True, lag: int = 0) -> None:
        if lag not in (0, 1):
            raise ValueError(f'StepJoin: lag must be 0 or 1, got {lag!r}')
        self.with_setpoint = bool(with_setpoint)
        self.lag = int(lag)
        self.gate = StepGate()            # measurements
        self.setpoint_gate = StepGate()   # setpoints
        self._meas: tuple[int, np.ndarray | None] | None = None
        self._setpoints: dict[int, np.ndarray | None] = {}

    def _need(self, k: int) -> int:
        return max(k - self.lag, 0)

    def on_measurement(self, k: int, data: np.ndarray | None) -> tuple[str, Joined | None]:
        """A measurement (``data`` None if it was rejected) -> (verdict, inputs if ready)."""
        verdict = self.gate.check(k)
        if verdict != OK:
            return verdict, None
        self._meas = (k, data)
        return OK, self._ready()

    def on_setpoint(self, k: int, data: np.ndarray | None) -> tuple[str, Joined | None]:
        """A setpoint (``data`` None if it was rejected) -> (verdict, inputs if ready)."""
        verdict = self.setpoint_gate.check(k)
        if verdict != OK:
            return verdict, None
        self.setpoint_gate.advance()
        self._setpoints[k] = data
        return OK, self._ready()

    def pending(self) -> int | None:
        """Step of a measurement held but not answered yet (waiting for its setpoint)."""
        return None if self._meas is None else self._meas[0]

    def force(self) -> Joined | None:
        """Give up waiting (watchdog): the held measurement with no setpoint, or None."""
        if self._meas is None:
            return None
        k, meas = self._meas
        self._meas = None
        self.gate.advance()
        return Joined(k, meas, None, setpoint_ok=False)

    def _ready(self) -> Joined | None:
        if self._meas is None:
            return None
        k, meas = self._meas
        if not self.with_setpoint:
            self._meas = None
            self.gate.advance()
            return Joined(k, meas, None)
        need = self._need(k)
        if need not in self._setpoints:
            return None
        sp = self._setpoints[need]
        for old in [j for j in self._setpoints if j < need]:
            del self._setpoints[old]
        self._meas = None
        self.gate.advance()
        return Joined(k, meas, sp, setpoint_ok=sp is not None)
