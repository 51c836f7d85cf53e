"""The closed loop of B.6: integral-state feedback (B.9)-(B.12) on circuit V.3, Table B.5.

The law is ``pwa_controller.controller.IntegralStateFeedback`` with ``k = (k1, k2)`` on
``(x1, x2)``, ``ki`` on the integral error ``x3`` (``x3_dot = x1 - r``, (B.12)) and no
feed-forward: ``u = -k1 x1 - k2 x2 - ki x3`` (B.9). It runs sampled at 2 kHz (the Speedgoat
rate of B.3) with the circuit integrated between samples (the polynomial model with a stiff
solver, or the PWA model exactly per cell with ``pwa_plant.pwa``).

The reference is a pulse train of 50 % width (Table B.5); its period is not printed, and
:data:`REF_PERIOD` is the project's choice (0.2 s: ten limit-cycle periods at 0.2 V).
:func:`classify` tells *converged*, *limit_cycle* and *diverged* apart on the last part of a
constant-reference stretch and measures a limit cycle's amplitude (peak to peak) and period.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from pwa_controller.controller import IntegralStateFeedback

from .circuit import CircuitParams, CircuitPlant
from .diode import DIODE_RANGE

__all__ = ['DT', 'LoopGains', 'LoopResult', 'OUTCOMES', 'REF_PERIOD', 'TABLE_B5', 'Verdict',
           'check_reference', 'classify', 'continuous_rhs', 'make_controller',
           'reference_pulse', 'run_closed_loop', 'simulate_continuous_loop']

DT = 5e-4            # s, 2 kHz (B.3, B.6.3)
REF_PERIOD = 0.2     # s, period of the reference pulse train (not printed; project's choice)
OUTCOMES = ('converged', 'limit_cycle', 'diverged')
DIVERGED_V = 2.0     # V: |x1| beyond this (four times the identified range) is divergence
DIVERGED_U = 100.0   # V: a command beyond this (the rig's op-amp gives ~15 V) is divergence


@dataclass(frozen=True)
class LoopGains:
    """Gains of (B.9): ``u = -(k1 x1 + k2 x2 + ki x3)``."""

    k1: float = 10.0       # V/V     Table B.5
    k2: float = 5.0        # V/A     Table B.5
    ki: float = 30000.0    # V/(V s) Table B.5; B.8 uses -30000 for the unstable case

    def __post_init__(self) -> None:
        for name in ('k1', 'k2', 'ki'):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise ValueError(f'LoopGains: {name} = {v!r} is not finite')


TABLE_B5 = LoopGains()


def check_reference(r: float) -> float:
    """Refuse a reference outside the diode's identified range ``[0, 0.5]`` V."""
    r = float(r)
    if not (DIODE_RANGE[0] <= r <= DIODE_RANGE[1]):
        raise ValueError(f'reference r = {r!r} V lies outside the diode range '
                         f'{DIODE_RANGE[0]}..{DIODE_RANGE[1]} V the characteristic was '
                         'identified on')
    return r


def reference_pulse(amplitude: float, width: float = 0.5,
                    period: float = REF_PERIOD) -> Callable[[float], float]:
    """``r(t)``: ``amplitude`` for the first ``width`` of every period, 0 otherwise."""
    amplitude = check_reference(amplitude)
    if not 0 < width <= 1:
        raise ValueError(f'reference_pulse: width = {width!r} must lie in (0, 1]')
    if not period > 0:
        raise ValueError(f'reference_pulse: period = {period!r} s must be positive')

    def r(t: float) -> float:
        return amplitude if (t % period) < width * period - 1e-12 else 0.0

    return r


def make_controller(gains: LoopGains = TABLE_B5) -> IntegralStateFeedback:
    """(B.9) as the generic law of ``pwa_controller``: ``k = (k1, k2)``, ``ki``, no FF."""
    return IntegralStateFeedback((gains.k1, gains.k2), gains.ki, ff=0.0)


@dataclass
class LoopResult:
    """A closed-loop run sampled at ``DT``: ``x = (x1, x2, x3)`` at every sample."""

    t: np.ndarray
    x: np.ndarray      # (N, 3): V, A, V s
    u: np.ndarray      # (N,): command applied over [t_k, t_k + dt) [V]
    r: np.ndarray      # (N,) [V]
    diverged: bool = False
    meta: dict = field(default_factory=dict)


def run_closed_loop(circuit: CircuitParams, diode, amplitude: float,
                    gains: LoopGains = TABLE_B5, t_end: float = REF_PERIOD,
                    dt: float = DT, width: float = 0.5, period: float = REF_PERIOD,
                    positive_only: bool = False, u_max: float = np.inf,
                    x0: Sequence[float] = (0.0, 0.0), plant=None) -> LoopResult:
    """Sampled closed loop: controller at ``dt``, circuit integrated between samples.

    Parameters
    ----------
    circuit, diode
        The plant (``CircuitParams`` and a characteristic with ``slope``).
    amplitude : float
        Pulse amplitude of the reference [V], within the diode range.
    positive_only : bool
        Clip the command at 0 V as the rig of B.6.3 (unipolar output).
    u_max : float
        Upper clip of the command [V] (the rig's op-amp reaches about 15 V).
    plant : object with ``step(u, dt) -> x`` and ``state``, optional
        Another plant model of the same circuit (the PWA one); default ``CircuitPlant``.
    """
    r_of_t = reference_pulse(amplitude, width, period)
    if not t_end > 0 or not dt > 0:
        raise ValueError(f'run_closed_loop: t_end = {t_end!r} s and dt = {dt!r} s must be '
                         'positive')
    if plant is None:
        plant = CircuitPlant(circuit, diode, x0)
    ctl = make_controller(gains)
    n = int(round(t_end / dt))
    t = dt * np.arange(n + 1)
    X = np.full((n + 1, 3), np.nan)
    U = np.full(n + 1, np.nan)
    R = np.array([r_of_t(tk) for tk in t])
    X[0, :2] = plant.state
    X[0, 2] = 0.0
    diverged = False
    u_lo = 0.0 if positive_only else -np.inf
    for k in range(n):
        x1, x2 = X[k, 0], X[k, 1]
        u = ctl.step((x1, x2), x1, R[k], dt)
        X[k, 2] = ctl.e
        u = min(max(u, u_lo), u_max)
        U[k] = u
        state = plant.step(u, dt)
        X[k + 1, :2] = state
        if (not np.all(np.isfinite(state)) or abs(state[0]) > DIVERGED_V
                or abs(u) > DIVERGED_U):
            diverged = True
            X[k + 1, 2] = ctl.e + dt * (state[0] - R[k + 1])
            t, X, U, R = t[:k + 2], X[:k + 2], U[:k + 2], R[:k + 2]
            break
    else:
        X[n, 2] = ctl.e + dt * (X[n, 0] - R[n])
    return LoopResult(t, X, U, R, diverged,
                      {'amplitude': amplitude, 'gains': gains, 'dt': dt,
                       'positive_only': positive_only, 't_on': min(width * period, t_end)})


@dataclass(frozen=True)
class Verdict:
    """Outcome of :func:`classify` on one constant-reference stretch."""

    outcome: str          # one of OUTCOMES
    amplitude: float      # peak to peak of x1 over the window [V]
    period: float         # limit-cycle period [s] (nan unless limit_cycle)
    mean: float           # mean of x1 over the window [V]
    overshoot: float      # max(x1) - r over the whole stretch [V]


def classify(res: LoopResult, t0: float = 0.0, t1: float | None = None,
             window: float = 0.4, tol: float = 2e-3) -> Verdict:
    """Converged, limit cycle or diverged on the stretch ``[t0, t1)`` of constant reference
    (default: the first pulse, ``[0, width * period)``).

    The last ``window`` fraction of the stretch is examined: peak-to-peak of ``x1`` and its
    distance from ``r`` below ``tol`` is *converged*; a run that left ``|x1| <= 2 V`` or
    needed ``|u| > 100 V`` is *diverged*; otherwise a sustained oscillation,
    *limit_cycle*, whose period is the mean spacing of the upward crossings of its mean.
    """
    t1 = res.meta.get('t_on', None) if t1 is None else t1
    if t1 is None:
        t1 = res.t[-1]
    on = (res.t >= t0) & (res.t < t1)
    if res.diverged:
        return Verdict('diverged', float('inf'), float('nan'), float('nan'), float('inf'))
    x1, r = res.x[on, 0], res.r[on]
    if x1.size < 10 or np.ptp(r) > 0:
        raise ValueError(f'classify: [{t0}, {t1}) s is not a stretch of constant reference '
                         f'with enough samples ({x1.size})')
    tail = res.t[on] >= t0 + (1 - window) * (t1 - t0)
    xt, tt = x1[tail], res.t[on][tail]
    p2p = float(np.ptp(xt))
    mean = float(np.mean(xt))
    overshoot = float(np.max(x1) - r[0])
    if p2p < tol and abs(xt[-1] - r[0]) < tol:
        return Verdict('converged', p2p, float('nan'), mean, overshoot)
    c = xt - mean
    ups = np.flatnonzero((c[:-1] < 0) & (c[1:] >= 0))
    if ups.size >= 3:
        tc = tt[ups] - c[ups] * (tt[ups + 1] - tt[ups]) / (c[ups + 1] - c[ups])
        period = float(np.mean(np.diff(tc)))
    else:
        period = float('nan')
    return Verdict('limit_cycle', p2p, period, mean, overshoot)


def continuous_rhs(t: float, x: np.ndarray, r: float, p: CircuitParams, h,
                   gains: LoopGains = TABLE_B5) -> np.ndarray:
    """(B.10)-(B.12): the loop in continuous time (the thesis' Simulink model)."""
    g = gains
    return np.array([(-h(x[0]) + x[1]) / p.C,
                     (-(1.0 + g.k1) * x[0] - (p.R + g.k2) * x[1] - g.ki * x[2]) / p.L,
                     x[0] - r])


def simulate_continuous_loop(p: CircuitParams, h, reference: float,
                             gains: LoopGains = TABLE_B5, t_end: float = 0.1,
                             dt: float = DT, x0: Sequence[float] = (0.0, 0.0, 0.0),
                             rtol: float = 1e-9, atol: Sequence[float] = (1e-10, 1e-13, 1e-13)
                             ) -> LoopResult:
    """(B.10)-(B.12) at constant ``reference`` from ``x0``, sampled every ``dt`` (LSODA).

    Stops early (``diverged``) if ``|x1|`` exceeds 2 V or ``|u|`` 100 V.
    """
    r = check_reference(reference)
    g = gains

    def jac(t, x, *_):
        return np.array([[-h.slope(x[0]) / p.C, 1.0 / p.C, 0.0],
                         [-(1.0 + g.k1) / p.L, -(p.R + g.k2) / p.L, -g.ki / p.L],
                         [1.0, 0.0, 0.0]])

    def out(t, x, *_):
        u = g.k1 * x[0] + g.k2 * x[1] + g.ki * x[2]
        return min(DIVERGED_V - abs(x[0]), DIVERGED_U - abs(u))
    out.terminal = True

    n = int(round(t_end / dt))
    te = dt * np.arange(n + 1)
    sol = solve_ivp(continuous_rhs, (0.0, te[-1]), np.asarray(x0, float), method='LSODA',
                    jac=jac, t_eval=te, args=(r, p, h, g), rtol=rtol, atol=np.asarray(atol),
                    events=out, max_step=dt)
    if sol.status == -1:
        raise RuntimeError(f'simulate_continuous_loop: {sol.message}')
    x = sol.y.T
    u = -(g.k1 * x[:, 0] + g.k2 * x[:, 1] + g.ki * x[:, 2])
    return LoopResult(sol.t, x, u, np.full(sol.t.size, r), sol.status == 1,
                      {'amplitude': r, 'gains': g, 'dt': dt, 't_on': float(sol.t[-1]) + dt})
