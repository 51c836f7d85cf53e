"""Integral-error, feed-forward, state-feedback control (3.1), (D.6), (E.22).

Sign convention (written down once, ARCHITECTURE.md, E.3.1): the integral error obeys
``e_dot = y - r``, so ``e`` has the sign of "output above reference", and the law is

    u_c = FF * r - k . x - Ki * e.

With positive gains, an output above its reference lowers the command. ``e`` is integrated
with the backward-Euler rule ``e_k = e_{k-1} + dt (y_k - r_k)``, so the current sample's error
acts at once.

:class:`IntegralStateFeedback` is the plain law, plant-agnostic (the tunnel-diode loop of
Paper B uses it too). :class:`HybridController` is the hydraulic loop of Fig. E.2: the law with
gains per mode on ``x_e = (x, x_dot, P_L, F_L, e)``, the integrator reset to zero at every
change of mode (E.3.4), then the dead-zone compensator (E.23), the second-order low-pass
(E.3.3) whose state survives the switches, and the saturation of the valve command.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .compensator import DeadZoneCompensator
from .gains import FORCE, POSITION, GainSet, ModeGains
from .lpf import SecondOrderLowPass

__all__ = ['ControlFault', 'IntegralStateFeedback', 'HybridController', 'MEASUREMENT_INDEX']


class ControlFault(ValueError):
    """A control step met a non-finite input or produced a non-finite value; the law's
    states (integrator, filter) were reset, nothing non-finite is kept or returned."""


#: Where the controller finds its states in ``pwa_plant.hydraulics.MEASUREMENT_FIELDS``
#: ``('x', 'x_dot', 'p_a', 'p_b', 'p_l', 'f_l', 'spool')``.
MEASUREMENT_INDEX = {'x': 0, 'x_dot': 1, 'p_l': 4, 'f_l': 5}


def _check_gains(k: Sequence[float], ki: float, ff: float, n: int | None = None
                 ) -> tuple[tuple[float, ...], float, float]:
    try:
        kk = tuple(float(v) for v in k)
    except (TypeError, ValueError):
        raise ValueError(f'IntegralStateFeedback: k must be a sequence of numbers, '
                         f'got {k!r}') from None
    if not kk:
        raise ValueError('IntegralStateFeedback: k must not be empty')
    if n is not None and len(kk) != n:
        raise ValueError(f'IntegralStateFeedback: k must have {n} gains, got {len(kk)}')
    for i, v in enumerate(kk):
        if not math.isfinite(v):
            raise ValueError(f'IntegralStateFeedback: k[{i}] = {v} is not finite')
    ki, ff = float(ki), float(ff)
    if not math.isfinite(ki):
        raise ValueError(f'IntegralStateFeedback: ki = {ki} is not finite')
    if not math.isfinite(ff):
        raise ValueError(f'IntegralStateFeedback: ff = {ff} is not finite')
    return kk, ki, ff


class IntegralStateFeedback:
    """``u = FF r - k . x - Ki e`` with ``e_dot = y - r``.

    Parameters
    ----------
    k : sequence of float
        State-feedback gains, one per entry of the state ``x`` passed to :meth:`step`.
    ki : float
        Integrator gain.
    ff : float
        Feed-forward gain on the reference.
    """

    def __init__(self, k: Sequence[float], ki: float, ff: float = 0.0) -> None:
        self.k, self.ki, self.ff = _check_gains(k, ki, ff)
        self.e = 0.0

    def set_gains(self, k: Sequence[float], ki: float, ff: float = 0.0) -> None:
        """Replace the gains (same state length); the integrator state is kept."""
        self.k, self.ki, self.ff = _check_gains(k, ki, ff, n=len(self.k))

    def reset(self, e: float = 0.0) -> None:
        """Set the integral error (0 by default)."""
        self.e = float(e)

    def step(self, x: Sequence[float], y: float, r: float, dt: float) -> float:
        """Advance the integrator by ``dt`` and return the control value.

        Parameters
        ----------
        x : sequence of float
            State fed back, ``len(x) == len(k)``.
        y : float
            Controlled output.
        r : float
            Reference for ``y``.
        dt : float
            Sampling period [s], > 0.
        """
        if not dt > 0.0:
            raise ValueError(f'IntegralStateFeedback.step: dt must be > 0, got {dt!r}')
        if len(x) != len(self.k):
            raise ValueError(f'IntegralStateFeedback.step: x has {len(x)} entries, '
                             f'k has {len(self.k)}')
        e = self.e + (y - r) * dt
        acc = self.ff * r - self.ki * e
        for kj, xj in zip(self.k, x):
            acc -= kj * xj
        if not (math.isfinite(acc) and math.isfinite(e)):
            self.e = 0.0
            raise ControlFault(f'IntegralStateFeedback: non-finite value (u = {acc!r}, '
                               f'e = {e!r}) from x = {list(x)}, y = {y!r}, r = {r!r}; '
                               'integrator reset')
        self.e = e
        return acc


class HybridController:
    """Hybrid position/force controller of Fig. E.2 (and Fig. D.2 without FF).

    Parameters
    ----------
    gain_set : GainSet
        Gains per mode (``GAIN_PRESETS['paper_e']``...).
    compensator : DeadZoneCompensator or None
        Static dead-zone compensator (E.23); ``None`` passes ``u_c`` through.
    lpf : SecondOrderLowPass or None
        Low-pass on the compensated value (E.3.3); ``None`` for no filter.
    u_max : float
        Saturation of the valve command, ``|u| <= u_max`` (normalised opening).

    Notes
    -----
    After :meth:`step`, ``u_c`` (law output), ``u_f`` (compensated), ``u_lpf`` (filtered)
    and ``e`` (integral error) hold the last values, for logging.
    """

    def __init__(self, gain_set: GainSet, compensator: DeadZoneCompensator | None = None,
                 lpf: SecondOrderLowPass | None = None, u_max: float = 1.0) -> None:
        if not isinstance(gain_set, GainSet):
            raise ValueError(f'HybridController: gain_set must be a GainSet, '
                             f'got {type(gain_set).__name__}')
        u_max = self._check_u_max(u_max)
        if compensator is not None and not callable(compensator):
            raise ValueError('HybridController: compensator must be callable or None')
        self.gain_set = gain_set
        self.compensator = compensator
        self.lpf = lpf
        self.u_max = u_max
        self._g = {POSITION: self._unpack(gain_set.position), FORCE: self._unpack(gain_set.force)}
        self.mode: int | None = None
        self.e = 0.0
        self.u_c = self.u_f = self.u_lpf = self.u = 0.0
        self.switches = 0

    @staticmethod
    def _check_u_max(u_max: float) -> float:
        try:
            u_max = float(u_max)
        except (TypeError, ValueError):
            raise ValueError(f'HybridController: u_max must be a number, got {u_max!r}') \
                from None
        if not (math.isfinite(u_max) and u_max > 0.0):
            raise ValueError(f'HybridController: u_max must be finite and > 0, got {u_max}')
        return u_max

    @property
    def u_max(self) -> float:
        """Saturation of the valve command, finite and > 0 (the controller node limits it
        to (0, 1], the valve's normalised range)."""
        return self._u_max

    @u_max.setter
    def u_max(self, value: float) -> None:
        self._u_max = self._check_u_max(value)

    @staticmethod
    def _unpack(g: ModeGains) -> tuple[float, ...]:
        return (*g.k, g.ki, g.ff)

    def set_gains(self, gain_set: GainSet) -> None:
        """Replace both gain vectors (checked: a GainSet validates itself when built)."""
        if not isinstance(gain_set, GainSet):
            raise ValueError(f'HybridController.set_gains: need a GainSet, '
                             f'got {type(gain_set).__name__}')
        self.gain_set = gain_set
        self._g = {POSITION: self._unpack(gain_set.position), FORCE: self._unpack(gain_set.force)}

    def reset(self, u0: float = 0.0) -> None:
        """Clear the integrator, the mode memory and the filter (filter output ``u0``)."""
        self.mode = None
        self.e = 0.0
        self.switches = 0
        self.u_c = self.u_f = self.u_lpf = self.u = float(u0)
        if self.lpf is not None:
            self.lpf.reset(u0)

    def step(self, y: Sequence[float], mode: int, ref: float, dt: float) -> float:
        """One control step.

        Parameters
        ----------
        y : sequence of float
            Measurement in ``pwa_plant.hydraulics.MEASUREMENT_FIELDS`` order
            ``(x, x_dot, p_a, p_b, p_l, f_l, spool)``.
        mode : int
            ``-1`` position control (``ref`` in m), ``+1`` force control (``ref`` in N).
        ref : float
            Reference of the active mode.
        dt : float
            Sampling period [s].

        Returns
        -------
        float
            Valve command after compensator, low-pass and saturation.
        """
        g = self._g.get(mode)
        if g is None:
            raise ValueError(f'HybridController.step: mode must be -1 (position) or +1 '
                             f'(force), got {mode!r}')
        if not dt > 0.0:
            raise ValueError(f'HybridController.step: dt must be > 0, got {dt!r}')
        if not math.isfinite(ref):
            raise ControlFault(f'HybridController.step: reference is NaN or infinite ({ref!r})')
        if mode != self.mode:
            if self.mode is not None:
                self.switches += 1
            self.mode = mode
            self.e = 0.0  # integrator reset at every change of h (E.3.4)
        x = y[0]
        xd = y[1]
        pl = y[4]
        fl = y[5]
        out = x if mode == POSITION else fl
        e = self.e + (out - ref) * dt
        k1, k2, k3, k4, ki, ff = g
        u_c = ff * ref - (k1 * x + k2 * xd + k3 * pl + k4 * fl) - ki * e
        if not (math.isfinite(u_c) and math.isfinite(e)):
            self.reset()
            raise ControlFault(f'HybridController.step: non-finite law output u_c = {u_c!r} '
                               f'(e = {e!r}) from x = {x!r}, x_dot = {xd!r}, p_l = {pl!r}, '
                               f'f_l = {fl!r}, ref = {ref!r}; integrator and filter reset')
        self.e = e
        self.u_c = u_c
        u_f = self.compensator(u_c) if self.compensator is not None else u_c
        self.u_f = u_f
        try:
            u_l = self.lpf.step(u_f) if self.lpf is not None else u_f
        except ValueError as exc:
            self.reset()
            raise ControlFault(f'HybridController.step: {exc}; integrator and filter reset') \
                from None
        if not math.isfinite(u_l):
            self.reset()
            raise ControlFault(f'HybridController.step: non-finite command {u_l!r}; '
                               'integrator and filter reset')
        self.u_lpf = u_l
        umax = self.u_max
        u = umax if u_l > umax else (-umax if u_l < -umax else u_l)
        self.u = u
        return u
