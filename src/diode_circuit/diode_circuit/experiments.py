"""Open-loop experiments of A.5-A.6: the 10 Hz sine sweep (hysteresis, Fig. A.10) and the
biased pulse trains of Table A.5 (Figs. A.12-A.15).

The pulse trains are bipolar around an offset: in every period ``T`` a pulse of
``offset + amplitude`` for ``width * T`` at the start (switch to *high*) and one of
``offset - amplitude`` for ``width * T`` at ``T / 2`` (switch to *low*). The thesis gives
widths in per cent of the period but not the period; :data:`PULSE_PERIOD` is the project's
choice (0.1 s, the period of the 10 Hz sweep) and every function takes another.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .circuit import CircuitParams, equilibria, simulate_open_loop

__all__ = ['HIGH_V', 'LOW_V', 'PULSE_PERIOD', 'PulseResult', 'SweepResult', 'hysteresis_sweep',
           'min_amplitude', 'min_width', 'pulse_switching', 'pulse_train', 'switching_table']

LOW_V = 0.1          # V: below is the *low* state (A.5)
HIGH_V = 0.4         # V: above is the *high* state (A.5)
PULSE_PERIOD = 0.1   # s: not printed in the thesis (project's choice, see module docstring)
_MID_V = 0.25        # V: the level that separates the two states in the detections here
_TOL = {'rtol': 1e-6, 'atol': (1e-7, 1e-10)}   # V, A: ample for switching decisions


@dataclass
class SweepResult:
    """A sine sweep of the input: time series and the hysteresis it traces."""

    t: np.ndarray
    u: np.ndarray
    x: np.ndarray           # (N, 2): x1 [V], x2 [A]
    switch_up_v: float      # input at the steepest rise of the diode voltage [V]
    switch_down_v: float    # input at the steepest fall [V]
    low_v: float            # diode voltage where the up jump starts (last "low") [V]
    high_v: float           # diode voltage where the up jump ends (first "high") [V]


def hysteresis_sweep(p: CircuitParams, h, frequency: float = 10.0, amplitude: float = 5.0,
                     offset: float = 5.0, periods: int = 2,
                     samples_per_period: int = 4000) -> SweepResult:
    """The A.5 sweep ``u = offset - amplitude cos(2 pi f t)`` from rest, over ``periods``.

    The jumps are read on the last period at the steepest rise and fall of the diode
    voltage; a jump spans the samples whose rate exceeds 20 % of that peak, and its two ends
    give the levels of the branches it joins.
    """
    if not frequency > 0 or not amplitude > 0:
        raise ValueError(f'hysteresis_sweep: frequency = {frequency!r} Hz and amplitude = '
                         f'{amplitude!r} V must be positive')
    w = 2 * np.pi * frequency
    t_end = periods / frequency
    t = np.linspace(0.0, t_end, periods * samples_per_period + 1)

    def u(tt):
        return offset - amplitude * np.cos(w * tt)

    t, x = simulate_open_loop(p, h, u, t_end, t_eval=t, max_step=0.01 / frequency, **_TOL)
    last = t >= (periods - 1) / frequency
    tl, xl = t[last], x[last, 0]
    ul = u(tl)
    rate = np.gradient(xl, tl)
    i_up, i_dn = int(np.argmax(rate)), int(np.argmin(rate))
    if rate[i_up] <= 0 or rate[i_dn] >= 0 or not (xl.max() > _MID_V > xl.min()):
        raise ValueError(f'hysteresis_sweep: no switching in the last period (amplitude '
                         f'{amplitude} V, offset {offset} V)')

    def edges(i, sign):   # the jump: where the rate stays above 20 % of its peak
        fast = sign * rate > 0.2 * sign * rate[i]
        a = i
        while a > 0 and fast[a - 1]:
            a -= 1
        b = i
        while b < fast.size - 1 and fast[b + 1]:
            b += 1
        return a, b

    a_up, b_up = edges(i_up, 1.0)
    return SweepResult(t, u(t), x, float(ul[i_up]), float(ul[i_dn]), float(xl[a_up]),
                       float(xl[b_up]))


def pulse_train(offset: float, amplitude: float, width: float, period: float = PULSE_PERIOD):
    """The bipolar pulse train as ``u(t)`` and its edges ``edges(t_end)``.

    Parameters
    ----------
    offset, amplitude : float
        V.
    width : float
        Pulse width as a fraction of the period, in (0, 0.5].
    period : float
        s.
    """
    if not 0 < width <= 0.5:
        raise ValueError(f'pulse_train: width = {width!r} must lie in (0, 0.5] of the period')
    if not period > 0 or not amplitude > 0:
        raise ValueError(f'pulse_train: period = {period!r} s and amplitude = {amplitude!r} V '
                         'must be positive')
    d = width * period

    def u(t):
        ph = np.mod(t, period)
        return np.where(ph < d, offset + amplitude,
                        np.where((ph >= 0.5 * period) & (ph < 0.5 * period + d),
                                 offset - amplitude, offset))

    def edges(t_end):
        out = []
        for k in range(int(np.ceil(t_end / period)) + 1):
            out += [k * period, k * period + d, (k + 0.5) * period, (k + 0.5) * period + d]
        return [e for e in out if 0 < e < t_end]

    return u, edges


@dataclass
class PulseResult:
    """A pulse-train run: did every pulse switch the state it should?"""

    success: bool
    switched: list[bool]     # one per pulse: up, down, up, down...
    t: np.ndarray
    u: np.ndarray
    x: np.ndarray


def pulse_switching(p: CircuitParams, h, offset: float, amplitude: float, width: float,
                    period: float = PULSE_PERIOD, periods: int = 2,
                    samples_per_period: int = 1000) -> PulseResult:
    """Run the pulse train from the *low* equilibrium at ``offset``; check each switch.

    An up pulse succeeds if the diode is above 0.25 V just before the following down pulse,
    a down pulse if it is below just before the next up pulse (or the end).
    """
    eq = equilibria(p, h, offset)
    if eq.size < 3:
        raise ValueError(f'pulse_switching: offset = {offset!r} V is outside the hysteresis '
                         f'(only {eq.size} equilibrium); no bistable state to switch')
    x0 = (eq[0], (offset - eq[0]) / p.R)
    u, edges = pulse_train(offset, amplitude, width, period)
    t_end = periods * period
    t = np.linspace(0.0, t_end, periods * samples_per_period + 1)
    t, x = simulate_open_loop(p, h, u, t_end, x0=x0, t_eval=t, breakpoints=edges(t_end),
                              max_step=period / 50, **_TOL)
    switched = []
    for k in range(periods):
        for half, want_high in ((0.5, True), (1.0, False)):
            i = int(np.searchsorted(t, (k + half) * period - 1e-9)) - 1
            switched.append(bool((x[i, 0] > _MID_V) == want_high))
    return PulseResult(all(switched), switched, t, u(t), x)


def switching_table(p: CircuitParams, h, widths: Sequence[float], amplitudes: Sequence[float],
                    offset: float = 5.0, period: float = PULSE_PERIOD) -> np.ndarray:
    """``ok[i, j]``: whether width ``widths[i]`` with amplitude ``amplitudes[j]`` switches."""
    return np.array([[pulse_switching(p, h, offset, a, w, period).success for a in amplitudes]
                     for w in widths])


def _bisect_grid(ok, grid: np.ndarray) -> float:
    """Smallest grid value for which ``ok`` holds, assuming monotone (fails below)."""
    if not ok(grid[-1]):
        return float('nan')
    lo, hi = -1, grid.size - 1          # ok(grid[hi]) holds; grid[lo] is "fails" (or none)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ok(grid[mid]):
            hi = mid
        else:
            lo = mid
    return float(grid[hi])


def min_width(p: CircuitParams, h, amplitude: float = 5.0, offset: float = 5.0,
              period: float = PULSE_PERIOD, step: float = 0.01) -> float:
    """Smallest pulse width (fraction, ``step`` increments as A.6's 1 %) that still switches
    both ways; NaN if even 50 % fails."""
    grid = np.round(np.arange(step, 0.5 + 1e-12, step), 10)
    return _bisect_grid(lambda w: pulse_switching(p, h, offset, amplitude, w, period).success,
                        grid)


def min_amplitude(p: CircuitParams, h, width: float = 0.32, offset: float = 5.0,
                  period: float = PULSE_PERIOD, step: float = 0.1,
                  max_amplitude: float = 5.0) -> float:
    """Smallest amplitude (``step`` increments as A.6's 0.1 V) that still switches both ways
    at ``width``; NaN if ``max_amplitude`` fails."""
    grid = np.round(np.arange(step, max_amplitude + 1e-12, step), 10)
    return _bisect_grid(lambda a: pulse_switching(p, h, offset, a, width, period).success,
                        grid)
