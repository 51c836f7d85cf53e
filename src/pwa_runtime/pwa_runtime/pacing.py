"""Pacing a lockstep run to the wall clock, and how late its steps were (no ROS).

With ``real_time_factor = r > 0`` the stepper publishes step ``k`` at its due time
``wall0 + k * dt / r``, never before. A step is *late* when it goes out after that time; it
misses its deadline when the inputs it needs (the command of step ``k - 1``) were not there by
its due time, as a real-time target counts overruns: the loop could not keep the pace. The
lateness of each step (publish time minus due time, >= 0 up to timer jitter) is kept, and
:meth:`Pacer.summary` reports it the way an overrun monitor does: median, 99th percentile,
worst, and the deadline misses.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['Pacer']


class Pacer:
    """Due times of the steps of one run and the record of their lateness.

    Parameters
    ----------
    dt : float
        Simulated period [s], > 0.
    real_time_factor : float
        Simulated seconds per wall second, > 0.
    steps : int
        Steps of the run (the size of the record).
    """

    def __init__(self, dt: float, real_time_factor: float, steps: int) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f'Pacer: dt must be finite and > 0, got {dt!r}')
        if not (math.isfinite(real_time_factor) and real_time_factor > 0):
            raise ValueError(f'Pacer: real_time_factor must be > 0, got {real_time_factor!r}')
        if int(steps) != steps or steps < 1:
            raise ValueError(f'Pacer: steps must be an integer >= 1, got {steps!r}')
        self.dt = float(dt)
        self.factor = float(real_time_factor)
        self.period = dt / real_time_factor      # wall seconds per step
        self.wall0: float | None = None
        self._late = np.full(int(steps), np.nan)
        self._n = 0
        self.misses = 0

    def start(self, wall0: float) -> None:
        """Step 0 goes out at ``wall0`` (its due time)."""
        self.wall0 = float(wall0)

    def rebase(self, real_time_factor: float, k: int, now: float) -> None:
        """A new factor from step ``k`` on, which is due at ``now`` (a change at run time)."""
        if not (math.isfinite(real_time_factor) and real_time_factor > 0):
            raise ValueError(f'Pacer: real_time_factor must be > 0, got {real_time_factor!r}')
        self.factor = float(real_time_factor)
        self.period = self.dt / self.factor
        self.wall0 = float(now) - k * self.period

    def due(self, k: int) -> float:
        """Wall-clock due time of step ``k``."""
        if self.wall0 is None:
            raise RuntimeError('Pacer: start() first')
        return self.wall0 + k * self.period

    def ready(self, k: int, now: float) -> bool:
        """The inputs of step ``k`` are there at ``now``: may it go out (is it due)?

        Counts a deadline miss when they came after the due time.
        """
        due = self.due(k)
        if now > due:
            self.misses += 1
        return now >= due

    def published(self, k: int, now: float) -> None:
        """Step ``k`` went out at ``now``."""
        if 0 <= k < self._late.size:
            self._late[k] = now - self.due(k)
            self._n = max(self._n, k + 1)

    def summary(self) -> dict[str, float | int]:
        """Lateness of the published steps [us]: median, p99, worst; deadline misses."""
        late = self._late[:self._n]
        late = late[np.isfinite(late)]
        if not late.size:
            return {'steps': 0, 'period_us': self.period * 1e6, 'median_us': float('nan'),
                    'p99_us': float('nan'), 'worst_us': float('nan'), 'misses': self.misses}
        us = late * 1e6
        return {'steps': int(late.size), 'period_us': self.period * 1e6,
                'median_us': float(np.median(us)), 'p99_us': float(np.percentile(us, 99)),
                'worst_us': float(us.max()), 'misses': int(self.misses)}
