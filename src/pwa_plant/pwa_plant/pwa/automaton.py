"""A small hybrid automaton (1.3): modes with flows, guarded edges with resets.

``H = (Q, X, f, Init, Inv, E, G, R)``: each :class:`Mode` has a flow ``f(t, x) -> x_dot``;
each :class:`Edge` ``source -> target`` has a guard written as an event function
``guard(t, x)`` whose zero crossing in ``direction`` (as ``solve_ivp`` events take it: -1
falling, +1 rising, 0 either) fires the edge, and a reset ``x+ = reset(x-)`` (identity if
omitted). Guards are "must" transitions here: the edge fires when the crossing happens (the
thesis' invariants and guards coincide in all its examples, Sect. 2.4).

:meth:`HybridAutomaton.simulate` integrates the flow of the active mode with ``solve_ivp``,
the outgoing guards being terminal events. It ends with a clear outcome:

- ``'ok'``: reached ``t_end``;
- ``'zeno'``: more than ``zeno_jumps`` jumps within any window of ``zeno_window`` seconds,
  or two jumps closer than ``min_dwell`` (the bouncing ball, Fig. 1.6);
- ``'max_jumps'``: more than ``max_jumps`` jumps in total;
- ``'blocked'``: the flow leaves the mode's invariant with no guard firing.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ['Mode', 'Edge', 'HybridAutomaton', 'HybridResult']


@dataclass(frozen=True)
class Mode:
    """A discrete state ``q`` with its flow ``x_dot = flow(t, x)``.

    ``invariant(t, x) >= 0`` (optional) is ``Inv(q)`` of (1.3): if the flow reaches its
    boundary before any outgoing guard fires, no transition is enabled where one must be
    taken, and the run ends with outcome ``'blocked'``.
    """

    name: Hashable
    flow: Callable[[float, np.ndarray], np.ndarray]
    invariant: Callable[[float, np.ndarray], float] | None = None


@dataclass(frozen=True)
class Edge:
    """Transition ``source -> target`` fired when ``guard(t, x)`` crosses zero.

    ``direction``: -1 (falling), +1 (rising) or 0 (either), as solve_ivp events.
    ``reset``: ``x+ = reset(x-)``; ``None`` keeps the state.
    """

    source: Hashable
    target: Hashable
    guard: Callable[[float, np.ndarray], float]
    direction: int = 0
    reset: Callable[[np.ndarray], np.ndarray] | None = None


@dataclass
class HybridResult:
    """A hybrid trajectory.

    ``t``, ``x`` (N, n), ``mode`` (N,): the dense samples (both the pre- and post-jump
    points appear at a jump time); ``jumps`` lists ``(time, from_mode, to_mode)``;
    ``outcome`` is ``'ok'``, ``'zeno'``, ``'max_jumps'`` or ``'blocked'``; ``t_end`` where
    the run ended.
    """

    t: np.ndarray
    x: np.ndarray
    mode: list
    jumps: list[tuple[float, Hashable, Hashable]] = field(default_factory=list)
    outcome: str = 'ok'
    message: str = ''
    t_end: float = 0.0

    @property
    def n_jumps(self) -> int:
        return len(self.jumps)


class HybridAutomaton:
    """Modes, flows, guards and resets; simulation with Zeno detection.

    Parameters
    ----------
    modes : sequence of Mode
    edges : sequence of Edge
        Their sources and targets must be mode names.
    """

    def __init__(self, modes: Sequence[Mode], edges: Sequence[Edge]) -> None:
        self.modes = {m.name: m for m in modes}
        if len(self.modes) != len(modes):
            raise ValueError('HybridAutomaton: mode names must be unique')
        if not self.modes:
            raise ValueError('HybridAutomaton: need at least one mode')
        for e in edges:
            for end in (e.source, e.target):
                if end not in self.modes:
                    raise ValueError(f'HybridAutomaton: edge {e.source!r} -> {e.target!r} '
                                     f'names unknown mode {end!r}; modes are '
                                     f'{list(self.modes)}')
            if e.direction not in (-1, 0, 1):
                raise ValueError(f'HybridAutomaton: edge {e.source!r} -> {e.target!r} has '
                                 f'direction {e.direction}; use -1, 0 or +1')
        self.edges = tuple(edges)

    def simulate(self, mode0: Hashable, x0, t_end: float, *, max_step: float = np.inf,
                 rtol: float = 1e-9, atol: float = 1e-12, zeno_jumps: int = 100,
                 zeno_window: float = 1e-3, min_dwell: float = 1e-6,
                 max_jumps: int = 100000, t_eval_dt: float | None = None) -> HybridResult:
        """Run from ``(mode0, x0)`` to ``t_end``.

        Parameters
        ----------
        zeno_jumps, zeno_window : int, float
            More than ``zeno_jumps`` jumps within ``zeno_window`` seconds ends the run as
            ``'zeno'``.
        min_dwell : float
            Two jumps closer than this also count as Zeno.
        t_eval_dt : float, optional
            Sample the flow on this grid (plus the jump points); default: solver steps.
        """
        if mode0 not in self.modes:
            raise ValueError(f'HybridAutomaton.simulate: unknown initial mode {mode0!r}')
        x = np.array(x0, dtype=float).reshape(-1)
        if not np.all(np.isfinite(x)):
            raise ValueError(f'HybridAutomaton.simulate: x0 = {x.tolist()} is not finite')
        if not t_end > 0:
            raise ValueError(f'HybridAutomaton.simulate: t_end must be > 0, got {t_end}')
        q, t = mode0, 0.0
        T, Xs, M = [t], [x.copy()], [q]
        jumps: list[tuple[float, Hashable, Hashable]] = []
        outcome, message = 'ok', ''
        while t < t_end:
            out = [e for e in self.edges if e.source == q]
            events = []
            for e in out:
                def ev(tt, y, g=e.guard):
                    return g(tt, y)
                ev.terminal = True
                ev.direction = e.direction
                events.append(ev)
            inv = self.modes[q].invariant
            if inv is not None:
                if inv(t, x) < -1e-12:
                    outcome = 'blocked'
                    message = f'the state at t = {t:.9g} s lies outside Inv({q!r})'
                    break

                def ev_inv(tt, y, g=inv):
                    return g(tt, y)
                ev_inv.terminal = True
                ev_inv.direction = -1
                events.append(ev_inv)
            t_eval = None
            if t_eval_dt:
                t_eval = np.arange(np.ceil(t / t_eval_dt) * t_eval_dt, t_end, t_eval_dt)
                t_eval = t_eval[t_eval > t]
            sol = solve_ivp(self.modes[q].flow, (t, t_end), x, rtol=rtol, atol=atol,
                            max_step=max_step, events=events or None, t_eval=t_eval)
            if sol.status == -1:
                outcome, message = 'solver_failed', sol.message
                break
            # with t_eval and no sample before the next event, scipy leaves y a list
            y = sol.y if isinstance(sol.y, np.ndarray) else np.empty((len(x), 0))
            T.extend(sol.t[1:] if t_eval is None else sol.t)
            Xs.extend(y.T[1:] if t_eval is None else y.T)
            M.extend([q] * (len(sol.t) - 1 if t_eval is None else len(sol.t)))
            if sol.status != 1:
                t, x = float(t_end), y[:, -1].copy() if y.shape[1] else x
                break
            hits = [(te[0], ye[0], e) for te, ye, e in zip(sol.t_events, sol.y_events, out)
                    if len(te)]
            if inv is not None and len(sol.t_events[-1]) and \
                    (not hits or sol.t_events[-1][0] < min(h[0] for h in hits)):
                t, x = float(sol.t_events[-1][0]), sol.y_events[-1][0].copy()
                outcome = 'blocked'
                message = (f'the flow of mode {q!r} leaves its invariant at t = {t:.9g} s '
                           'with no enabled transition')
                break
            te, ye, e = min(hits, key=lambda h: h[0])
            xn = np.asarray(e.reset(ye), dtype=float).reshape(-1) if e.reset else ye.copy()
            jumps.append((float(te), q, e.target))
            T.extend([te, te])
            Xs.extend([ye.copy(), xn.copy()])
            M.extend([q, e.target])
            t, x, q = float(te), xn, e.target
            if len(jumps) >= 2 and jumps[-1][0] - jumps[-2][0] < min_dwell:
                outcome = 'zeno'
                message = (f'two jumps {jumps[-1][0] - jumps[-2][0]:.3g} s apart (< min_dwell '
                           f'{min_dwell:g} s) at t = {te:.9g} s after {len(jumps)} jumps')
                break
            if len(jumps) > zeno_jumps and te - jumps[-zeno_jumps - 1][0] < zeno_window:
                outcome = 'zeno'
                message = (f'{zeno_jumps + 1} jumps within {zeno_window:g} s at t = {te:.9g} s')
                break
            if len(jumps) > max_jumps:
                outcome, message = 'max_jumps', f'more than {max_jumps} jumps by t = {te:.9g} s'
                break
        return HybridResult(np.asarray(T), np.asarray(Xs), M, jumps, outcome, message,
                            float(t))
