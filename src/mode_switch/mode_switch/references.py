"""Reference generators of the hybrid scenarios (Paper D, D.4; Paper E, E.4.1, E.4.2).

Two kinds of plan, both stateful and driven by the :class:`~mode_switch.supervisor.Supervisor`:

position plans (``r(-1)``, m)
    ``plan(t)`` gives the reference; ``plan.restart(t, x)`` is called when the mode switches
    back to position control at time ``t`` with measured position ``x``: the reference is then
    recomputed on the fly from there (E.4.2), e.g. the -0.03 m/s ramp home of E.4.1.
force plans (``r(1)``, N)
    ``plan(t)`` gives the reference; ``plan.start(t)`` is called at every switch to force
    control. The plan's own clock starts at the first switch (a chattering relay does not
    restart the force profile).

Where the thesis prints no number (durations of the force hold and of the cosine in E.4.1,
the amplitudes and step times of E.4.2) the values are set in
:mod:`mode_switch.scenarios` and documented there.
"""

from __future__ import annotations

import math

__all__ = ['Ramp', 'ReturnRamp', 'RampThenSine', 'ForceHold', 'HoldThenCosine', 'ForceSteps']


def _num(owner: str, name: str, value: float, positive: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f'{owner}: {name} must be finite, got {value!r}')
    if positive and not v > 0.0:
        raise ValueError(f'{owner}: {name} must be > 0, got {v}')
    return v


class Ramp:
    """``r(t) = x0 + slope (t - t0)`` for ``t >= t0`` (``x0`` before), optionally capped.

    After a switch back to position control the ramp restarts from the measured position with
    the same slope (recomputed on the fly), unless ``return_slope`` is given: then it heads
    for ``home`` at ``return_slope`` and stops there (E.4.1: -0.03 m/s to 0).

    Parameters
    ----------
    slope : float
        [m/s]; Paper D: 0.03 and 0.07, E.4.1: 0.03.
    x0, t0 : float
        Start value [m] and time [s].
    x_max : float or None
        Cap of the outbound ramp [m].
    return_slope : float or None
        Slope [m/s] after switching back to position control.
    home : float
        End point of the return ramp [m].
    """

    def __init__(self, slope: float, x0: float = 0.0, t0: float = 0.0,
                 x_max: float | None = None, return_slope: float | None = None,
                 home: float = 0.0) -> None:
        self.slope = _num('Ramp', 'slope', slope)
        self.x0 = _num('Ramp', 'x0', x0)
        self.t0 = _num('Ramp', 't0', t0)
        self.x_max = None if x_max is None else _num('Ramp', 'x_max', x_max)
        self.return_slope = None if return_slope is None else _num('Ramp', 'return_slope',
                                                                   return_slope)
        self.home = _num('Ramp', 'home', home)
        self._ret: tuple[float, float] | None = None

    def reset(self) -> None:
        self._ret = None

    def restart(self, t: float, x: float) -> None:
        """Recompute from position ``x`` at time ``t`` (switch back to position control)."""
        self._ret = (float(t), float(x))

    def __call__(self, t: float) -> float:
        if self._ret is None:
            r = self.x0 + self.slope * max(t - self.t0, 0.0)
            if self.x_max is not None and r > self.x_max:
                r = self.x_max
            return r
        tb, xb = self._ret
        if self.return_slope is None:
            return xb + self.slope * (t - tb)
        r = xb + self.return_slope * (t - tb)
        if (self.return_slope < 0.0 and r < self.home) or \
                (self.return_slope > 0.0 and r > self.home):
            r = self.home
        return r


def ReturnRamp(slope: float, return_slope: float, home: float = 0.0) -> Ramp:
    """E.4.1's position plan: ``slope`` out from 0, then ``return_slope`` back to ``home``."""
    return Ramp(slope, return_slope=return_slope, home=home)


class RampThenSine:
    """E.4.2's position plan: a ramp to ``x1`` within ``t_ramp``, then a slow sinusoid.

    ``r(t) = x1 t / t_ramp`` for ``t < t_ramp``, then
    ``x1 + amplitude sin(2 pi (t - t_ramp) / period)``. After a switch back at ``(t_b, x_b)``
    the reference is recomputed on the fly: the nominal trajectory plus the offset
    ``x_b - r_nom(t_b)``, which fades out linearly over ``blend`` seconds.
    """

    def __init__(self, x1: float, t_ramp: float, amplitude: float, period: float,
                 blend: float = 2.0) -> None:
        self.x1 = _num('RampThenSine', 'x1', x1)
        self.t_ramp = _num('RampThenSine', 't_ramp', t_ramp, positive=True)
        self.amplitude = _num('RampThenSine', 'amplitude', amplitude)
        self.period = _num('RampThenSine', 'period', period, positive=True)
        self.blend = _num('RampThenSine', 'blend', blend, positive=True)
        self._ret: tuple[float, float] | None = None

    def reset(self) -> None:
        self._ret = None

    def nominal(self, t: float) -> float:
        if t < self.t_ramp:
            return self.x1 * max(t, 0.0) / self.t_ramp
        return self.x1 + self.amplitude * math.sin(2.0 * math.pi * (t - self.t_ramp)
                                                   / self.period)

    def restart(self, t: float, x: float) -> None:
        self._ret = (float(t), float(x) - self.nominal(t))

    def __call__(self, t: float) -> float:
        r = self.nominal(t)
        if self._ret is not None:
            tb, off = self._ret
            w = 1.0 - (t - tb) / self.blend
            if w > 0.0:
                r += off * w
        return r


class _ForcePlan:
    def __init__(self) -> None:
        self.t_start: float | None = None

    def reset(self) -> None:
        self.t_start = None

    def start(self, t: float) -> None:
        """Switch to force control at ``t``; the profile's clock starts at the first one."""
        if self.t_start is None:
            self.t_start = float(t)

    def _tau(self, t: float) -> float:
        return 0.0 if self.t_start is None else t - self.t_start


class ForceHold(_ForcePlan):
    """Constant force reference [N] (Paper D: 3500 N and 7000 N)."""

    def __init__(self, level: float) -> None:
        super().__init__()
        self.level = _num('ForceHold', 'level', level)

    def __call__(self, t: float) -> float:
        return self.level


class HoldThenCosine(_ForcePlan):
    """E.4.1: ``level`` for ``hold`` seconds after the switch, then a half cosine to zero.

    ``r = level (1 + cos(pi (tau - hold) / fall)) / 2`` for ``hold <= tau < hold + fall``,
    0 afterwards (``tau`` = time since the first switch to force control).
    """

    def __init__(self, level: float, hold: float, fall: float) -> None:
        super().__init__()
        self.level = _num('HoldThenCosine', 'level', level)
        self.hold = _num('HoldThenCosine', 'hold', hold)
        self.fall = _num('HoldThenCosine', 'fall', fall, positive=True)
        if self.hold < 0.0:
            raise ValueError(f'HoldThenCosine: hold must be >= 0, got {self.hold}')

    def __call__(self, t: float) -> float:
        s = self._tau(t) - self.hold
        if s <= 0.0:
            return self.level
        if s >= self.fall:
            return 0.0
        return 0.5 * self.level * (1.0 + math.cos(math.pi * s / self.fall))


class ForceSteps(_ForcePlan):
    """E.4.2: piecewise constant levels [N]; ``levels[i]`` from ``times[i]`` (s after the
    first switch to force control, ``times[0] == 0``) to ``times[i+1]``."""

    def __init__(self, times: tuple[float, ...], levels: tuple[float, ...]) -> None:
        super().__init__()
        self.times = tuple(_num('ForceSteps', 'times', v) for v in times)
        self.levels = tuple(_num('ForceSteps', 'levels', v) for v in levels)
        if len(self.times) != len(self.levels) or not self.times:
            raise ValueError(f'ForceSteps: need as many times as levels, got '
                             f'{len(self.times)} and {len(self.levels)}')
        if self.times[0] != 0.0 or any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f'ForceSteps: times must start at 0 and increase, got {self.times}')

    def __call__(self, t: float) -> float:
        tau = self._tau(t)
        level = self.levels[0]
        for ti, li in zip(self.times, self.levels):
            if tau >= ti:
                level = li
        return level
