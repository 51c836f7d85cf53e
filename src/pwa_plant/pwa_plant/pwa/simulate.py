"""Simulating a PWA system under a zero-order-hold input, exactly within each cell.

Inside cell ``q`` with the input held at ``u`` the flow is affine, so one step of length
``h`` is exact: ``[x(h); u; 1] = expm(M_q h) [x; u; 1]`` (:func:`expm_small`) with the
augmented matrix ``M_q = [[A_q, B_q, f_q], [0, 0, 0]]``. The blocks ``Phi, Gamma_u,
gamma_f`` of that exponential are cached per cell and step length, so a step that stays in its
cell costs one small matrix-vector product.

A step that would leave the cell is cut at the first face crossing. A step is suspect when
its end point lies outside the cell, or when a face heads out at the start and back in at
the end (an out-and-back excursion; on non-stiff steps, ``||A|| h <= 1`` with ``A``
diagonally balanced so the measure is free of units, a cubic Hermite
model of the face function must also come near zero). A suspect step is searched in closed
form (:meth:`PWAStepper._first_exit`): with ``A_q`` diagonalised once per cell (balanced
eigenvectors, condition <= 1e3), each face along the exact solution is a constant plus a sum
of exponentials (monotone) and damped sinusoids (Lipschitz-bounded). On a grid of the step
(equal intervals plus geometric points where a fast mode decays) the terms' bounds give a
certified lower bound of every face on every interval, all faces at once; intervals that are
not certified are bisected in time order, and the first crossing is the root of the closed
form (``brentq``) on an interval where the face is certified monotone. So no crossing is
missed and a thin cell is never stepped over (leaving the current cell is found first), for
any stiffness. A cell whose ``A`` is defective (a Jordan block) falls back to a walk on a
sub-grid of the exact solution (one cached exponential, ``||A|| s <= 1/2``) with a Taylor
polynomial and ``brentq`` in the first sub-interval where a face goes negative. Steps are
split so that ``omega h <= 1`` for the cell's fastest oscillation. Known limit (of the
suspect test, not of the search): a face function with more than one extremum within one
step (possible only on stiff steps with several fast modes; never with two real modes, whose
face function has at most one extremum) can hide an excursion whose end derivatives look
harmless; use a shorter ``dt`` for such cells.

At a crossing the next cell is the one that holds the point and whose vector field points
into it. When the held input changes and the cell depends on ``u``, the cell is re-selected
(an input-driven switch at the sample instant). If the field of every neighbour points back
(both sides point into the face: sliding, Fig. 1.7) the run ends with outcome
``'sliding'``; more than ``max_switches`` switches within one step ends it with
``'chattering'``; a point in no cell ends it with ``'left_domain'``.

For an input known in advance, :func:`simulate_pwa` advances runs of samples that stay in
one cell in bulk (the sampled flow is a linear recurrence, solved in modal form by
``scipy.signal.lfilter``), with the same checks, vectorised.

:func:`simulate_pwa_ivp` is an independent reference: scipy's ``solve_ivp`` per cell with
the faces as terminal events (``direction=-1``).

Modules: :mod:`.faces` (faces, domain, next cell), :mod:`.crossing` (closed-form
crossing search, ``expm_small``), :mod:`.bulk` (bulk in-cell advance),
:mod:`.stepping` (:class:`PWAStepper`); this module keeps the drivers and the public
names, importable from here as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .crossing import expm_small
from .faces import (
    _fmt,
    _input_outside,
    _leaves_domain,
    _scaled_faces,
    _tolerance,
    next_cell,
)
from .stepping import PWAStepper
from .system import PWASystem

__all__ = ['PWAStepper', 'PWAResult', 'simulate_pwa', 'simulate_pwa_ivp', 'OUTCOMES',
           'expm_small', 'next_cell']

OUTCOMES = ('ok', 'sliding', 'chattering', 'left_domain')


@dataclass
class PWAResult:
    """A simulated trajectory.

    ``t`` (N+1,), ``x`` (N+1, n_x) at the sample instants; ``u`` (N, n_u) the held inputs;
    ``cell`` (N+1,) the active cell index at each instant; ``switches`` a list of
    ``(time, from_cell_name, to_cell_name)``; ``outcome`` one of :data:`OUTCOMES` with a
    ``message``; if the run stopped early the arrays end at the last completed sample and
    ``t_stop``/``x_stop`` hold where it stopped.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    cell: np.ndarray
    switches: list[tuple[float, str, str]] = field(default_factory=list)
    outcome: str = 'ok'
    message: str = ''
    t_stop: float = float('nan')
    x_stop: np.ndarray | None = None

    def cell_names(self, system: PWASystem) -> list[str]:
        """Name of the active cell at each sample instant."""
        return [system.names[q] for q in self.cell]

    def trace(self, system: PWASystem) -> list[tuple[float, float, str]]:
        """Active cells with times: ``(t_enter, t_leave, cell_name)`` segments in order,
        from the exact switch times (the last segment ends where the run ended)."""
        if not len(self.cell):
            return []
        t_end = float(self.t_stop) if np.isfinite(self.t_stop) else float(self.t[-1])
        out = []
        t0, name = float(self.t[0]), system.names[self.cell[0]]
        for ts, a, b in self.switches:
            if a != name:      # defensive: the switch list is authoritative
                name = a
            out.append((t0, float(ts), name))
            t0, name = float(ts), b
        out.append((t0, t_end, name))
        return out


def _inputs(system: PWASystem, u, n_steps: int, dt: float) -> Callable:
    if u is None:
        if system.n_u:
            raise ValueError(f'simulate: the system has n_u = {system.n_u} inputs; pass u')
        zero = np.zeros(0)
        return lambda k, t, x: zero
    if callable(u):
        return lambda k, t, x: u(t, x)
    arr = np.asarray(u, dtype=float)
    if arr.ndim <= 1 and arr.size == system.n_u:
        const = arr.reshape(system.n_u)
        return lambda k, t, x: const
    if arr.ndim == 1 and system.n_u == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2 or arr.shape[1] != system.n_u or arr.shape[0] < n_steps:
        raise ValueError(f'simulate: u must be a constant of {system.n_u} entries, a callable '
                         f'u(t, x) or an array ({n_steps}, {system.n_u}); got shape {arr.shape}')
    if not np.all(np.isfinite(arr[:n_steps])):
        k = int(np.argwhere(~np.isfinite(arr[:n_steps]))[0, 0])
        raise ValueError(f'simulate: u at step {k} is not finite ({_fmt(arr[k])})')
    arr = np.ascontiguousarray(arr)
    return lambda k, t, x: arr[k]


def _n_steps(dt: float, n_steps: int | None, t_end: float | None) -> int:
    if not dt > 0:
        raise ValueError(f'simulate: dt must be > 0, got {dt}')
    if (n_steps is None) == (t_end is None):
        raise ValueError('simulate: give exactly one of n_steps and t_end')
    if n_steps is None:
        n_steps = int(round(t_end / dt))
    if n_steps < 1:
        raise ValueError(f'simulate: need at least one step, got {n_steps}')
    return int(n_steps)


def simulate_pwa(system: PWASystem, x0, u=None, dt: float = 5e-4, n_steps: int | None = None,
                 t_end: float | None = None, max_switches: int = 50,
                 bulk: bool = True) -> PWAResult:
    """Simulate under a zero-order-hold input with exact per-cell steps.

    Parameters
    ----------
    system : PWASystem
    x0 : array (n_x,)
    u : None, constant (n_u,), array (n_steps, n_u) or callable ``u(t, x) -> (n_u,)``
        The input held over each sample period ``[k dt, (k+1) dt)``; a callable is sampled
        at the start of the period (sampled feedback).
    dt : float
        Sample period (s).
    n_steps, t_end : int or float
        Horizon: exactly one of them.
    bulk : bool
        For an input known in advance (not a callable), advance runs of samples that stay in
        one cell in bulk (:meth:`PWAStepper._advance_block`); same result as step by step
        to rounding (~1e-12 relative), much cheaper. A callable (feedback) input is always
        stepped one sample at a time.

    Returns
    -------
    PWAResult
    """
    n = _n_steps(dt, n_steps, t_end)
    uf = _inputs(system, u, n, dt)
    st = PWAStepper(system, x0, max_switches=max_switches)
    X = np.empty((n + 1, system.n_x))
    U = np.empty((n, system.n_u))
    Q = np.empty(n + 1, dtype=int)
    X[0] = st.x
    k_done = 0
    if bulk and not callable(u) and n > 1:
        if u is None or np.ndim(u) <= 1 and np.size(u) == system.n_u:
            Uall = np.tile(system._u(u), (n, 1))
        else:
            Uall = np.asarray(u, dtype=float).reshape(len(u), -1)[:n]
        U[:] = Uall
        st.q = st._initial_cell(Uall[0])
        Q[0] = st.q
        first_bad = n
        if system.domain is not None and system.n_u:
            dom = system.domain[system.n_x:]
            s = 1e-9 * (1.0 + np.abs(dom).max(axis=1))
            bad = np.flatnonzero(np.any((Uall < dom[:, 0] - s) | (Uall > dom[:, 1] + s),
                                        axis=1))
            first_bad = int(bad[0]) if bad.size else n
        k, K = 0, 32
        while k < n:
            blk = st._advance_block(Uall[k:min(k + K, first_bad)], dt)
            m = len(blk)
            X[k + 1:k + 1 + m] = blk
            Q[k + 1:k + 1 + m] = st.q
            k += m
            if k >= n:
                break
            if m == K:
                K = min(2 * K, 8192)
                continue
            st._advance(Uall[k], dt)      # the step the block could not take
            if st.outcome != 'ok':
                break
            X[k + 1], Q[k + 1] = st.x, st.q
            k += 1
            K = 32
        k_done = k
    else:
        checked = not callable(u)
        for k in range(n):
            uk = uf(k, st.t, st.x)
            if not checked or k == 0:
                uk = system._u(uk)
                if not np.all(np.isfinite(uk)):
                    raise ValueError(f'simulate_pwa: u = {_fmt(uk)} at step {k} is not finite')
            U[k] = uk
            if k == 0:
                st.q = st._initial_cell(uk)
                Q[0] = st.q
            st._advance(uk, dt)
            if st.outcome != 'ok':
                break
            X[k + 1] = st.x
            Q[k + 1] = st.q
            k_done = k + 1
    t = dt * np.arange(k_done + 1)
    res = PWAResult(t, X[:k_done + 1], U[:k_done], Q[:k_done + 1], st.switches, st.outcome,
                    st.message)
    res.t_stop, res.x_stop = st.t, st.x.copy()
    return res


def simulate_pwa_ivp(system: PWASystem, x0, u=None, dt: float = 5e-4,
                     n_steps: int | None = None, t_end: float | None = None,
                     rtol: float = 1e-10, atol: float = 1e-12,
                     max_switches: int = 50) -> PWAResult:
    """Reference simulation: ``solve_ivp`` (RK45) per cell, faces as terminal events.

    Same inputs and result as :func:`simulate_pwa`; every face row of the active cell is an
    event function with ``terminal=True`` and ``direction=-1`` (leaving the cell).
    """
    n = _n_steps(dt, n_steps, t_end)
    uf = _inputs(system, u, n, dt)
    faces = _scaled_faces(system)
    x = system._x(x0).copy()
    X = np.empty((n + 1, system.n_x))
    U = np.empty((n, system.n_u))
    Q = np.empty(n + 1, dtype=int)
    X[0] = x
    switches: list[tuple[float, str, str]] = []
    q = None
    outcome, message, t_stop = 'ok', '', float('nan')
    k_done = 0
    for k in range(n):
        t0, t1 = k * dt, (k + 1) * dt
        uk = system._u(uf(k, t0, x))
        U[k] = uk
        why = _input_outside(system, uk)
        if why:
            outcome, t_stop, message = 'left_domain', t0, f'left_domain at t = {t0:.6g} s: {why}'
            break
        if q is None:
            q, why = next_cell(system, faces, x, uk, None)
            if q is None:
                raise ValueError(f'simulate_pwa_ivp: initial state x0 = {_fmt(x)} lies in '
                                 'no cell')
            Q[0] = q
        Gx, Gu, g0 = faces[q]
        c0 = Gu @ uk + g0
        if np.any(Gx @ x + c0 < -_tolerance(Gx, x, c0)):
            # the new input moved [x; u] out of the cell
            nq, why = next_cell(system, faces, x, uk, None)
            if nq is None:
                holders = system.containing(x, uk, tol=1e-7)
                if not holders:
                    outcome, t_stop = 'left_domain', t0
                    message = f'left_domain at t = {t0:.6g} s after an input change'
                    break
                nq = holders[0]
            switches.append((t0, system.names[q], system.names[nq]))
            q = nq
        t, n_sw = t0, 0
        while t < t1 - 1e-15 * max(1.0, t1):
            c = system.cells[q]
            Gx, Gu, g0 = faces[q]
            c0 = Gu @ uk + g0
            events = []
            for i in range(len(c0)):
                def ev(_t, y, i=i, Gx=Gx, c0=c0):
                    return Gx[i] @ y + c0[i]
                ev.terminal = True
                ev.direction = -1
                events.append(ev)
            bu = c.B @ uk + c.f
            sol = solve_ivp(lambda _t, y, A=c.A, bu=bu: A @ y + bu, (t, t1), x,
                            method='RK45', rtol=rtol, atol=atol, events=events or None)
            hit = [(te[0], ye[0]) for te, ye in zip(sol.t_events or [], sol.y_events or [])
                   if len(te) and te[0] >= t]     # >=: a face reached exactly at t
            if sol.status == 1 and hit:
                te, ye = min(hit, key=lambda p: p[0])
                if system.domain is not None and _leaves_domain(system, faces, q, ye, uk):
                    outcome, t_stop, x = 'left_domain', te, ye
                    message = (f'left_domain at t = {te:.6g} s: the state left the declared '
                               f'domain in cell {system.names[q]!r}')
                    break
                # the event point carries the solver's dense-output error: loosen the faces
                # by the distance the flow covers in 1e-9 dt
                nq, why = next_cell(system, faces, ye, uk, exclude=q, slack_time=1e-9 * dt)
                if nq is None:
                    outcome, t_stop, x = why, te, ye
                    message = f'{why} at t = {te:.6g} s leaving cell {system.names[q]!r}'
                    break
                switches.append((float(te), system.names[q], system.names[nq]))
                n_sw += 1
                t, x, q = float(te), ye.copy(), nq
                if n_sw > max_switches:
                    outcome, t_stop = 'chattering', t
                    message = f'more than {max_switches} switches in one step at t = {t:.6g}'
                    break
            else:
                t, x = t1, sol.y[:, -1].copy()
        if outcome != 'ok':
            break
        X[k + 1], Q[k + 1] = x, q
        k_done = k + 1
    res = PWAResult(dt * np.arange(k_done + 1), X[:k_done + 1], U[:k_done], Q[:k_done + 1],
                    switches, outcome, message)
    res.t_stop = t_stop if outcome != 'ok' else k_done * dt
    res.x_stop = x.copy()
    return res
