"""The switching functions of Chapter 3.4, one class each, one interface.

Each relay maps a measured signal (the load force ``F_L`` in the hydraulic scenarios) to the
mode ``h`` (-1 position, +1 force) through the shifted input ``x_sig = signal - offset``
(``F_H = F_L - xi``, (E.24)):

:class:`Relay`
    ``h = sign(x_sig - threshold)`` (3.3); chatters on a noisy signal (Fig. 3.3).
:class:`DelayedRelay`
    the adapted time-delayed relay automaton of Fig. 3.4: the output follows the plain relay
    only once the relay has kept its value for ``n`` samples since its own last switch
    (Fig. 3.5).
:class:`HysteresisRelay`
    (3.4) / (E.24) ``h = min(sign(F_H - beta), max(h(t-), sign(F_H - alpha)))`` with the
    initial-state rule (E.25); Paper E: alpha = 1500 N, beta = -1500 N, xi = 2000 N.

Interface: ``update(signal) -> mode`` once per sample; ``reset(signal) -> mode`` sets the
initial state from the first sample. Thresholds are checked when the relay is built.
"""

from __future__ import annotations

import math

__all__ = ['Relay', 'DelayedRelay', 'HysteresisRelay', 'POSITION', 'FORCE',
           'PAPER_E_ALPHA', 'PAPER_E_BETA', 'PAPER_E_XI']

POSITION = -1
FORCE = 1

#: (E.24)/(D.12): thresholds [N] and offset xi [N] of the relay input F_H = F_L - xi.
PAPER_E_ALPHA = 1500.0
PAPER_E_BETA = -1500.0
PAPER_E_XI = 2000.0


def _finite(owner: str, name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{owner}: {name} must be a number, got {value!r}') from None
    if not math.isfinite(v):
        raise ValueError(f'{owner}: {name} must be finite, got {v}')
    return v


def _mode(owner: str, value: int) -> int:
    if value not in (POSITION, FORCE):
        raise ValueError(f'{owner}: initial must be -1 (position) or +1 (force), got {value!r}')
    return int(value)


class Relay:
    """Plain relay (3.3): ``h = +1`` if ``signal - offset >= threshold`` else ``-1``.

    Parameters
    ----------
    threshold : float
        Switching level of ``x_sig`` (0 in (3.3)).
    offset : float
        Subtracted from the signal first (``xi`` of (E.24)).
    """

    def __init__(self, threshold: float = 0.0, offset: float = 0.0) -> None:
        self.threshold = _finite('Relay', 'threshold', threshold)
        self.offset = _finite('Relay', 'offset', offset)
        self.mode = POSITION

    def reset(self, signal: float) -> int:
        """Initial state from the first sample (same rule as :meth:`update`)."""
        return self.update(signal)

    def update(self, signal: float) -> int:
        self.mode = FORCE if signal - self.offset >= self.threshold else POSITION
        return self.mode


class DelayedRelay:
    """Adapted time-delayed relay automaton (Fig. 3.4).

    The inner relay ``s(m) = sign(x_sig(m) - threshold)`` is followed by the output ``h(m)``
    only when ``s`` has kept its value for ``delay_samples`` samples since its last change;
    otherwise ``h(m) = h(m-1)``.

    Parameters
    ----------
    delay_samples : int
        ``n`` of Fig. 3.4, the delay ``Delta t`` in samples (>= 1).
    threshold, offset : float
        As for :class:`Relay`.
    initial : int
        Output before the relay has settled for ``n`` samples at the first sample.
    """

    def __init__(self, delay_samples: int, threshold: float = 0.0, offset: float = 0.0,
                 initial: int = POSITION) -> None:
        if isinstance(delay_samples, bool) or not isinstance(delay_samples, int) \
                or delay_samples < 1:
            raise ValueError(f'DelayedRelay: delay_samples must be an integer >= 1, '
                             f'got {delay_samples!r}')
        self.n = delay_samples
        self.threshold = _finite('DelayedRelay', 'threshold', threshold)
        self.offset = _finite('DelayedRelay', 'offset', offset)
        self.initial = _mode('DelayedRelay', initial)
        self.mode = self.initial
        self._s = self.initial
        self._count = 0

    def reset(self, signal: float) -> int:
        """Start the automaton: output ``initial``, inner relay set from ``signal``."""
        self.mode = self.initial
        self._s = FORCE if signal - self.offset >= self.threshold else POSITION
        self._count = 1
        if self._count >= self.n:
            self.mode = self._s
        return self.mode

    def update(self, signal: float) -> int:
        s = FORCE if signal - self.offset >= self.threshold else POSITION
        if s == self._s:
            self._count += 1
        else:
            self._s = s
            self._count = 1
        if self._count >= self.n and self.mode != s:
            self.mode = s
        return self.mode


class HysteresisRelay:
    """Hysteresis relay (3.4), (E.24), initial state (E.25).

    Parameters
    ----------
    alpha, beta : float
        Upper and lower thresholds of ``F_H`` [N]; ``alpha > beta``.
    offset : float
        ``xi`` [N], ``F_H = signal - xi``.
    initial : int
        Mode when the first sample lies between the thresholds (E.25 leaves it open:
        ``h(t0) in [-1, +1]``); -1, as every scenario starts in position control (D.3.4).
    """

    def __init__(self, alpha: float = PAPER_E_ALPHA, beta: float = PAPER_E_BETA,
                 offset: float = PAPER_E_XI, initial: int = POSITION) -> None:
        a = _finite('HysteresisRelay', 'alpha', alpha)
        b = _finite('HysteresisRelay', 'beta', beta)
        if not a > b:
            raise ValueError(f'HysteresisRelay: alpha must be above beta, got alpha = {a}, '
                             f'beta = {b}')
        self.alpha, self.beta = a, b
        self.offset = _finite('HysteresisRelay', 'offset', offset)
        self.initial = _mode('HysteresisRelay', initial)
        self.mode = self.initial

    def reset(self, signal: float) -> int:
        """(E.25): ``sign(F_H)`` outside ``[beta, alpha]``, else ``initial``."""
        fh = signal - self.offset
        if fh >= self.alpha:
            self.mode = FORCE
        elif fh <= self.beta:
            self.mode = POSITION
        else:
            self.mode = self.initial
        return self.mode

    def update(self, signal: float) -> int:
        fh = signal - self.offset
        if fh >= self.alpha:
            self.mode = FORCE
        elif fh <= self.beta:
            self.mode = POSITION
        return self.mode
