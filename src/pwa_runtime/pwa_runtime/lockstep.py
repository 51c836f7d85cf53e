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
* :class:`RunBinding` -- the run a node belongs to: binds to the first plausible message's
  run id (or the ``run_id`` parameter) and rejects, counting, every other run's message.
* :class:`Silence` -- a listener's input-silence timeout (it leaves when its stepper is gone).

A message that fails its checks is dropped and counted; it never takes a step (its ``k``
cannot be trusted, so nothing is answered for it: the stepper's and the controller's
timeouts handle a step that gets no valid input).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .topics import MAX_RUN_ID, WATCHDOG_STEP

__all__ = ['OK', 'STALE', 'AHEAD', 'FOREIGN', 'StepGate', 'Stepper', 'StepJoin', 'Joined',
           'RunBinding', 'Silence']

OK = 'ok'
STALE = 'stale'
AHEAD = 'ahead'
FOREIGN = 'foreign run'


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


class RunBinding:
    """The run one node belongs to (rule 2 of :mod:`pwa_runtime.topics`).

    Parameters
    ----------
    run_id : int
        The ``run_id`` parameter: 0 = bind to the run of the first message accepted; else
        the run id (1 .. 2**53 - 1) every message must carry.
    """

    def __init__(self, run_id: int = 0) -> None:
        run_id = int(run_id)
        if not 0 <= run_id <= MAX_RUN_ID:
            raise ValueError(f'run_id must be in [0, {MAX_RUN_ID}], got {run_id}')
        self.run = run_id
        self.foreign = 0

    @property
    def bound(self) -> bool:
        """True once the run is known."""
        return self.run != 0

    def accept(self, run: float) -> bool:
        """True if a (checked) message of run ``run`` belongs to this node's run; binds on
        the first one if unbound; counts and refuses any other run."""
        if run == self.run:
            return True
        if self.run == 0:
            self.run = int(run)
            return True
        self.foreign += 1
        return False


class Silence:
    """Input-silence timeout of a listener: the stepper is gone if nothing comes.

    Parameters
    ----------
    start_timeout : float
        Wall-clock seconds to wait for the first input (the stepper waits for the graph).
    timeout : float
        Wall-clock seconds without input, once inputs came, before the listener leaves.
    now : float
        Creation time (``time.monotonic()``).
    """

    def __init__(self, start_timeout: float, timeout: float, now: float) -> None:
        self.start_timeout = float(start_timeout)
        self.timeout = float(timeout)
        self.t_created = float(now)
        self.t_last: float | None = None

    def heard(self, now: float) -> None:
        """A valid input arrived."""
        self.t_last = now

    def expired(self, now: float) -> str | None:
        """None while inputs are fresh; else the line the listener logs before leaving."""
        if self.t_last is None:
            if now - self.t_created > self.start_timeout:
                return (f'no input within {self.start_timeout:g} s of start (input_timeout): '
                        'is the stepper running? leaving')
            return None
        if now - self.t_last > self.timeout:
            return (f'no input for {self.timeout:g} s (input_timeout): the stepper is gone; '
                    'leaving')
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
    run : int
        The run id every measurement carries (1 .. 2**53 - 1).

    Notes
    -----
    ``t_k = k * dt`` exactly (no accumulated rounding), so a run is repeatable bit for bit.
    """

    def __init__(self, step: Callable[[float, float], Any], measure: Callable[[], Any],
                 dt: float, steps: int, run: int = 1) -> None:
        if not 1 <= int(run) <= MAX_RUN_ID:
            raise ValueError(f'Stepper: run must be in [1, {MAX_RUN_ID}], got {run!r}')
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f'Stepper: dt must be finite and > 0 s, got {dt!r}')
        if int(steps) != steps or steps < 1:
            raise ValueError(f'Stepper: steps must be an integer >= 1, got {steps!r}')
        self._step = step
        self._measure = measure
        self.dt = float(dt)
        self.steps = int(steps)
        self.run = int(run)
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
        """``(k, t, run, *measure())`` of the current step."""
        y = np.asarray(self._measure(), dtype=np.float64).reshape(-1)
        return np.concatenate(([float(self.k), self.t, float(self.run)], y))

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

    def awaited(self) -> str:
        """The input of the next step worth waking for: ``'setpoint'`` or ``'measurement'``.

        The one still missing; if both are, the one that comes last in a lockstep loop
        (lag 0: the setpoint, which the supervisor computes from measurement k; lag 1: the
        measurement, setpoint ``k - 1`` came during step ``k - 1``). The other is taken
        when it is there, without a wake-up of its own (:func:`pwa_runtime.node.spin`).
        """
        if not self.with_setpoint or (self._meas is None
                                      and self._need(self.gate.expected) in self._setpoints):
            return 'measurement'
        if self._meas is not None:
            return 'setpoint'
        return 'setpoint' if self.lag == 0 else 'measurement'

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
