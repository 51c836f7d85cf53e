"""Exact zero-order-hold stepping of a PWA system, :class:`PWAStepper` (see
:mod:`.simulate` for the method).
"""

from __future__ import annotations

import numpy as np

from .bulk import _BulkAdvance
from .crossing import (
    _ONE,
    _balanced_norm,
    _CrossingSearch,
    _hermite_low,
    _minr,
    _mode_at,
    expm_small,
)
from .faces import (
    _fmt,
    _input_outside,
    _leaves_domain,
    _onto_faces,
    _scaled_faces,
    _tolerance,
    next_cell,
)
from .system import PWASystem

__all__ = ['PWAStepper']


class _PerCell:
    """``values[q]`` computed by ``fn(q)`` on first use, then kept."""

    __slots__ = ('_v', '_fn')

    def __init__(self, n: int, fn) -> None:
        self._v = [None] * n
        self._fn = fn

    def __getitem__(self, q: int):
        v = self._v[q]
        if v is None:
            v = self._v[q] = self._fn(q)
        return v


class PWAStepper(_CrossingSearch, _BulkAdvance):
    """Advance a PWA system by zero-order-hold steps, ``step(u, dt)``, exactly per cell.

    Parameters
    ----------
    system : PWASystem
    x0 : array (n_x,)
        Initial state; must lie in some cell at the first input, else ``ValueError``.
    t0 : float
    max_switches : int
        More switches than this within one step ends the run (``'chattering'``).
    n_sub : int
        Equal intervals of the grid that brackets a face crossing inside a step (only when
        the fast check flags the step; the closed-form search adds geometric points for fast
        modes and bisects further where its bounds do not certify the interval).
    """

    def __init__(self, system: PWASystem, x0, t0: float = 0.0, max_switches: int = 50,
                 n_sub: int = 16) -> None:
        self.system = system
        self.x = system._x(x0).copy()
        if not np.all(np.isfinite(self.x)):
            raise ValueError(f'PWAStepper: x0 = {_fmt(self.x)} is not finite')
        self.t = float(t0)
        self.q: int | None = None
        self.max_switches = int(max_switches)
        self.n_sub = int(n_sub)
        self.switches: list[tuple[float, str, str]] = []
        self.outcome = 'ok'
        self.message = ''
        self._faces = _scaled_faces(system)
        self._has_domain = system.domain is not None
        self._u_lo = self._u_hi = None
        if self._has_domain and system.n_u:
            dom = system.domain[system.n_x:]
            slack = 1e-9 * (1.0 + np.abs(dom).max(axis=1))
            self._u_lo, self._u_hi = dom[:, 0] - slack, dom[:, 1] + slack
        self._cache: dict[tuple[int, float], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._fused: dict[tuple[int, float], np.ndarray] = {}
        self._modal_cache: dict[tuple[int, float], tuple | None] = {}
        self._cm: list = [False] * len(system.cells)     # per-cell _CellModal, lazily
        self._grids: dict[tuple[int, float], tuple] = {}
        self._fused_parts: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # per-cell data, computed when a run first enters the cell (a grid of thousands of
        # cells is mostly never visited: setting all up front cost more than the run)
        cells, faces = system.cells, self._faces
        n, m = system.n_x, system.n_u

        def aug(q):
            c = cells[q]
            M = np.zeros((n + m + 1, n + m + 1))
            M[:n, :n] = c.A
            M[:n, n:n + m] = c.B
            M[:n, -1] = c.f
            return M

        self._aug = _PerCell(len(cells), aug)
        # largest oscillation frequency per cell: a step is split so that omega h <= 1, so
        # the end-point derivative test for excursions stays meaningful
        self._omega = _PerCell(len(cells), lambda q: float(
            np.max(np.abs(np.linalg.eigvals(cells[q].A).imag), initial=0.0)))
        self._anorm = _PerCell(len(cells), lambda q: _balanced_norm(cells[q].A))
        self._absGx = _PerCell(len(cells), lambda q: np.abs(faces[q][0]))
        self._udep = _PerCell(len(cells), lambda q: bool(np.any(cells[q].G[:, n:-1])))
        # face rates: d/dt (Gx x) = GA x + GB u + Gf inside the cell
        self._rates = _PerCell(len(cells), lambda q: (faces[q][0] @ cells[q].A,
                                                      faces[q][0] @ cells[q].B,
                                                      faces[q][0] @ cells[q].f))

    # -------------------------------------------------------------- discretisation
    def _blocks(self, q: int, h: float, cache: bool = True):
        key = (q, h)
        if cache and key in self._cache:
            return self._cache[key]
        n, m = self.system.n_x, self.system.n_u
        cm = None if cache else self._cell_modal(q)
        if cm is not None:
            # one-off step length (the rest of a step after a crossing): the modal form,
            # rounding ~ cond(V) eps, at a tenth of the cost of an exponential
            E, F = _mode_at(cm, h)
            P = ((cm.Vw * E) @ cm.Vi).real
            Gf = ((cm.Vw * F) @ cm.Vin).real
            return P, np.ascontiguousarray(Gf[:, :m]), Gf[:, m].copy()
        E = expm_small(self._aug[q] * h)
        blk = (np.ascontiguousarray(E[:n, :n]), np.ascontiguousarray(E[:n, n:n + m]),
               E[:n, -1].copy())
        if cache:
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = blk
        return blk

    def _fused_matrix(self, q: int, h: float, cache: bool = True) -> np.ndarray:
        """One matrix giving, from ``[x; u; 1]``: the state after ``h``, the face values
        there, the face rates at the start and at the end, and the input part of the faces."""
        key = (q, h)
        if cache and key in self._fused:
            return self._fused[key]
        n = self.system.n_x
        Gx, Gu, g0 = self._faces[q]
        GA, GB, Gf = self._rates[q]
        k = len(g0)
        face_c = np.hstack([np.zeros((k, n)), Gu, g0[:, None]])
        rate0 = np.hstack([GA, GB, Gf[:, None]])
        rate_c = np.hstack([np.zeros((k, n)), GB, Gf[:, None]])
        cm = None if cache else self._cell_modal(q)
        if cm is not None:
            # one-off step length: W = S1 step + S0, step = Re(Vw [E V^-1, F V^-1 [B f]])
            parts = self._fused_parts.get(q)
            if parts is None:
                S1 = np.vstack([np.eye(n), Gx, np.zeros((k, n)), GA, np.zeros((k, n))])
                S0 = np.vstack([np.zeros((n, face_c.shape[1])), face_c, rate0, rate_c, face_c])
                parts = self._fused_parts[q] = (S1 @ cm.Vw, S0)
            E, F = _mode_at(cm, h)
            Mr = np.concatenate([E[:, None] * cm.Vi, F[:, None] * cm.Vin], axis=1)
            return (parts[0] @ Mr).real + parts[1]
        P, Gam, gam = self._blocks(q, h, cache)
        step = np.hstack([P, Gam, gam[:, None]])
        W = np.vstack([step, Gx @ step + face_c, rate0, GA @ step + rate_c, face_c])
        W = np.ascontiguousarray(W)
        if cache:
            if len(self._fused) > 4096:
                self._fused.clear()
            self._fused[key] = W
        return W

    def _flow(self, q: int, x, u, h: float, cache: bool = True) -> np.ndarray:
        P, Gu, gf = self._blocks(q, h, cache)
        return P @ x + Gu @ u + gf

    def _initial_cell(self, u) -> int:
        q, why = next_cell(self.system, self._faces, self.x, u, None)
        if q is None:
            if why == 'left_domain':
                raise ValueError(f'PWAStepper: initial state x0 = {_fmt(self.x)} (u = '
                                 f'{_fmt(u)}) lies in no cell')
            # on a face where every field points out: start in any cell holding it
            q = self.system.containing(self.x, u, tol=1e-7)[0]
        return q

    # -------------------------------------------------------------- stepping
    def step(self, u=None, dt: float = 5e-4) -> np.ndarray:
        """Hold ``u`` for ``dt`` seconds; return the new state.

        After the run has ended (outcome not ``'ok'``) a further step raises
        ``RuntimeError`` with the outcome.
        """
        if self.outcome != 'ok':
            raise RuntimeError(f'PWAStepper: run ended at t = {self.t:.6g} s with outcome '
                               f'{self.outcome!r}: {self.message}')
        u = self.system._u(u)
        dt = float(dt)
        if not dt > 0:
            raise ValueError(f'PWAStepper.step: dt must be > 0, got {dt}')
        if not np.all(np.isfinite(u)):
            raise ValueError(f'PWAStepper.step: u = {_fmt(u)} is not finite')
        if self.q is None:
            self.q = self._initial_cell(u)
        return self._advance(u, dt)

    def _reselect(self, u: np.ndarray) -> bool:
        """After a new input: if the current cell depends on ``u`` and no longer holds
        ``[x; u]``, move to the cell that does (a switch caused by the input). False if
        the run ended (no cell holds the point)."""
        q = self.q
        Gx, Gu, g0 = self._faces[q]
        c0 = Gu @ u + g0
        if np.all(Gx @ self.x + c0 >= -_tolerance(Gx, self.x, c0)):
            return True
        nq, why = next_cell(self.system, self._faces, self.x, u, None)
        if nq is None:
            holders = self.system.containing(self.x, u, tol=1e-7)
            if not holders:
                self._stop('left_domain', self.t, self.x, q)
                return False
            nq = holders[0]
        self.switches.append((self.t, self.system.names[q], self.system.names[nq]))
        self.q = nq
        return True

    def _advance(self, u: np.ndarray, dt: float) -> np.ndarray:
        """:meth:`step` without the input checks (``u`` a float array of n_u entries)."""
        sys_ = self.system
        if self._u_lo is not None and ((u < self._u_lo).any() or (u > self._u_hi).any()):
            why = _input_outside(sys_, u)
            if why:
                self._stop('left_domain', self.t, self.x, self.q, why)
                return self.x
        if self._udep[self.q] and not self._reselect(u):
            return self.x
        remaining, cached, n_sw = dt, True, 0
        while True:
            q = self.q
            Gx, Gu, g0 = self._faces[q]
            h = remaining
            om = self._omega[q]
            if om * h > 1.0:
                h, cached_h = 1.0 / om, True
            else:
                cached_h = cached
            W = self._fused_matrix(q, h, cached_h)
            z = np.concatenate((self.x, u, _ONE))
            r = W @ z
            nx, m = self.system.n_x, len(g0)
            x1 = r[:nx]
            vals1 = r[nx:nx + m]
            c0 = r[nx + 3 * m:]
            ok = m == 0 or _minr(vals1) >= 0.0     # clearly inside: no tolerance needed
            if not ok:
                ax1 = np.abs(x1)
                tol1 = 1e-9 * (np.abs(c0) + self._absGx[q] @ ax1 + 1e-7 * ax1.max()) + 1e-300
                ok = bool((vals1 >= -tol1).all())
            if ok and m:
                # excursion check: a face heading out at the start and back in at the end
                d0 = r[nx + m:nx + 2 * m]
                d1 = r[nx + 2 * m:nx + 3 * m]
                if _minr(np.maximum(d0, -d1)) < 0.0:   # some face: d0 < 0 < d1
                    sus = (d0 < 0) & (d1 > 0)
                    if self._anorm[q] * h <= 1.0:   # cubic model trusted on non-stiff steps
                        sus &= _hermite_low(Gx @ self.x + c0, vals1, d0 * h, d1 * h)
                    ok = not np.any(sus)
            hit = None if ok else self._first_exit(q, u, h, cached_h)
            if hit is None:          # stays (or flagged, but no crossing on the sub-grid)
                self.x = x1
                if h == remaining:
                    self.t += h
                    return self.x
                self.t += h
                remaining -= h
                continue
            tau, xs = hit
            t_s = self.t + tau
            if self._has_domain and _leaves_domain(sys_, self._faces, q, xs, u):
                dom = sys_.domain[:sys_.n_x]
                self._stop('left_domain', t_s, xs, q, 'the state left the declared domain '
                           + ', '.join(f'[{lo:.6g}, {hi:.6g}]' for lo, hi in dom))
                return self.x
            nq, why = next_cell(sys_, self._faces, xs, u, exclude=q,
                                slack_time=self._xtol(h))
            if nq is None:
                self._stop(why, t_s, xs, q)
                return self.x
            self.switches.append((t_s, sys_.names[q], sys_.names[nq]))
            n_sw += 1
            self.x, self.t, self.q = _onto_faces(self._faces[nq], xs, u), t_s, nq
            remaining -= tau
            cached = False
            if n_sw > self.max_switches:
                self._stop('chattering', t_s, xs, nq)
                return self.x
            if remaining <= 1e-15 * max(1.0, abs(self.t)):
                self.t = self.t + remaining
                return self.x

    def _stop(self, why: str, t: float, x: np.ndarray, q: int, detail: str = '') -> None:
        names = self.system.names
        self.x, self.t = x, t
        self.outcome = why
        if why == 'left_domain' and detail:
            self.message = (f'left_domain at t = {t:.6g} s, x = {_fmt(x)} (last cell '
                            f'{names[q]!r}): {detail}')
        elif why == 'sliding':
            self.message = (f'the flow slides along a face of cell {names[q]!r} at t = {t:.6g} '
                            f's, x = {_fmt(x)}: the neighbouring fields point '
                            'back into the face')
        elif why == 'chattering':
            self.message = (f'more than {self.max_switches} switches within one step at t = '
                            f'{t:.6g} s near x = {_fmt(x)} (cell {names[q]!r})')
        else:
            self.message = (f'the state left every cell at t = {t:.6g} s, x = '
                            f'{_fmt(x)} (last cell {names[q]!r})')

    @property
    def cell(self) -> str | None:
        """Name of the active cell (None before the first step)."""
        return None if self.q is None else self.system.names[self.q]
