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
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import matrix_balance
from scipy.optimize import brentq
from scipy.signal import lfilter

from .system import PWASystem

__all__ = ['PWAStepper', 'PWAResult', 'simulate_pwa', 'simulate_pwa_ivp', 'OUTCOMES',
           'expm_small']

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


def _scaled_faces(system: PWASystem):
    """Per cell ``(Gx, Gu, g0)``: its face rows with unit normals over ``[x; u]``, followed
    by the rows of the declared state domain that the cell reaches (all ``2 n_x`` of them
    for a cell that is not a box), so that leaving the domain is a face crossing found like
    any other. Cached on the system; :func:`_domain_mask` tells which rows are the domain's."""
    cached = getattr(system, '_faces_cache', None)
    if cached is not None:
        return cached[0]
    nx = system.n_x
    nz = nx + system.n_u
    dom = system.domain
    bx = system.boxes() if dom is not None else None
    out, masks = [], []
    for q, c in enumerate(system.cells):
        G = c.G
        nrm = np.linalg.norm(G[:, :-1], axis=1)
        nrm[nrm == 0] = 1.0
        Gs = G / nrm[:, None]
        extra = []
        if dom is not None:
            for i in range(nx):
                lo, hi = dom[i]
                # a box cell strictly inside the domain on this side needs no domain row
                if bx is None or not bx[0][q, i] > lo:
                    r = np.zeros(nz + 1)
                    r[i], r[-1] = 1.0, -lo
                    extra.append(r)
                if bx is None or not bx[1][q, i] < hi:
                    r = np.zeros(nz + 1)
                    r[i], r[-1] = -1.0, hi
                    extra.append(r)
        if extra:
            Gs = np.vstack([Gs, extra])
        mask = np.zeros(len(Gs), bool)
        mask[len(G):] = True
        out.append((np.ascontiguousarray(Gs[:, :nx]), np.ascontiguousarray(Gs[:, nx:-1]),
                    Gs[:, -1].copy()))
        masks.append(mask)
    system._faces_cache = (out, masks)
    return out


def _domain_mask(system: PWASystem) -> list[np.ndarray]:
    """Per cell, which rows of :func:`_scaled_faces` are the declared domain's."""
    _scaled_faces(system)
    return system._faces_cache[1]


def _leaves_domain(system: PWASystem, faces, q: int, x, u) -> bool:
    """Whether the flow of cell ``q`` at ``x`` (on or beyond a domain row) heads out of the
    declared domain: some domain row of the cell is at or below its tolerance and its rate
    is negative (or the point is already clearly outside)."""
    mask = _domain_mask(system)[q]
    if not mask.any():
        return False
    Gx, Gu, g0 = faces[q]
    c0 = Gu @ u + g0
    vals = (Gx @ x + c0)[mask]
    tol = 1e-7 * (np.abs(c0[mask]) + np.abs(Gx[mask]) @ np.abs(x) + 1e-7) + 1e-300
    if np.any(vals < -1e3 * tol):
        return True
    rates = Gx[mask] @ system.cells[q].rhs(x, u)
    return bool(np.any((vals <= tol) & (rates < 0.0)))


def _input_outside(system: PWASystem, u) -> str:
    """'' when the held input lies in the domain's input range, else a phrase naming it."""
    dom = system.domain
    if dom is None or not system.n_u:
        return ''
    lo, hi = dom[system.n_x:, 0], dom[system.n_x:, 1]
    s = 1e-9 * (1.0 + np.abs(dom[system.n_x:]).max(axis=1))
    bad = np.flatnonzero((u < lo - s) | (u > hi + s))
    if not bad.size:
        return ''
    i = int(bad[0])
    return f'input u[{i}] = {u[i]:.6g} outside the domain [{lo[i]:.6g}, {hi[i]:.6g}]'


def _tolerance(Gx, x, c0, rel: float = 1e-9) -> np.ndarray:
    """Tolerance of each face value ``Gx x + c0``: ``rel`` times the size of the terms it sums
    (so a face in m/s is not swamped by a state in Pa, and states near 0 work), plus a
    rounding floor of ``1e-7 max|x|`` for a component computed from larger ones."""
    ax = np.abs(x)
    return rel * (np.abs(c0) + np.abs(Gx) @ ax + 1e-7 * np.max(ax, initial=0.0)) + 1e-300


_ONE = np.ones(1)
_minr = np.minimum.reduce


def expm_small(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: balancing, Taylor series, scaling and squaring.

    ``M`` is first balanced by a diagonal similarity ``D^-1 M D`` (LAPACK ``gebal`` via
    ``scipy.linalg.matrix_balance``; the models here mix pressures of 1e7 Pa with
    positions of 0.1 m), scaled by ``2^-s`` to 1-norm <= 1/2, where the series converges to
    rounding in at most 20 terms, squared ``s`` times and transformed back. numpy only
    otherwise: ``scipy.linalg.expm`` (the reference in the tests, agreement ~1e-15) calls a
    threaded BLAS that, on a loaded machine, costs ~100x more per call for these tiny
    matrices.
    """
    M = np.asarray(M, dtype=float)
    if not M.size:
        return np.eye(len(M))
    Bm, T = matrix_balance(M, permute=False)
    d = np.diag(T)
    nrm = float(np.abs(Bm).sum(axis=0).max())
    sq = max(0, int(np.ceil(np.log2(nrm / 0.5)))) if nrm > 0.5 else 0
    A = Bm / 2.0**sq
    E = np.eye(len(M)) + A
    P = A
    for k in range(2, 21):
        P = P @ A / k
        E = E + P
        if np.abs(P).max() <= 1e-17 * np.abs(E).max():
            break
    for _ in range(sq):
        E = E @ E
    return E * d[:, None] / d[None, :]


def _balanced_norm(A: np.ndarray) -> float:
    """1-norm of ``A`` after diagonal balancing: the scale-free size of the dynamics."""
    if not A.size:
        return 0.0
    return float(np.abs(matrix_balance(A, permute=False)[0]).sum(axis=0).max())


def _fmt(v) -> str:
    return '[' + ', '.join(f'{float(a):.12g}' for a in np.ravel(v)) + ']'


_S = np.linspace(0.0, 1.0, 9)[1:-1, None]
_H = np.hstack([2 * _S**3 - 3 * _S**2 + 1, _S**3 - 2 * _S**2 + _S, -2 * _S**3 + 3 * _S**2,
                _S**3 - _S**2])


def _hermite_low(g0, g1, d0, d1) -> np.ndarray:
    """Rows whose cubic Hermite interpolant dips below a tenth of its end values.

    A cheap pre-filter for the excursion check, used only on steps with ``||A|| h <= 1``
    where the cubic follows the face function closely; on stiffer steps every face that
    heads out and comes back is checked on the sub-grid."""
    cubic = _H @ np.vstack([g0, d0, g1, d1])
    return np.min(cubic, axis=0) < 0.1 * np.minimum(g0, g1)



# ---------------------------------------------------------------- modal (closed-form) search
_EPS = float(np.finfo(float).eps)
_MODAL_COND = 1e3          # balanced eigenvector condition number up to which the modal form
#                            is used (its rounding is ~ cond * eps of the terms it sums)


def _cexpm1(z: np.ndarray) -> np.ndarray:
    """``exp(z) - 1`` for complex ``z``, accurate near 0 (no cancellation)."""
    x, y = z.real, z.imag
    return (np.expm1(x) * np.cos(y) - 2.0 * np.sin(0.5 * y) ** 2) + 1j * (np.exp(x) * np.sin(y))


def _cexpm1_scalar(z: complex) -> complex:
    x, y = z.real, z.imag
    s = math.sin(0.5 * y)
    return complex(math.expm1(x) * math.cos(y) - 2.0 * s * s, math.exp(x) * math.sin(y))


def _mode_at(cm, t: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_mode_grid` at one time ``t``, in scalar arithmetic (cheaper for a few modes)."""
    E, F = [], []
    for li in cm.lam_py:
        if isinstance(li, float):
            lt = li * t
            E.append(math.exp(lt))
            F.append(math.expm1(lt) / li if li else t)
        else:
            E.append(cmath.exp(li * t))
            F.append(_cexpm1_scalar(li * t) / li)
    return np.array(E, dtype=complex), np.array(F, dtype=complex)


def _mode_grid(lam: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``exp(lam t)`` and ``(exp(lam t) - 1) / lam`` (``t`` where ``lam = 0``), (K, r)."""
    z = lam[None, :] * t[:, None]
    nz = lam != 0
    safe = np.where(nz, lam, 1.0)
    E = np.exp(z)
    F = np.where(nz[None, :], _cexpm1(z) / safe[None, :], t[:, None] + 0j)
    return E, F


@dataclass(frozen=True)
class _CellModal:
    """Modal form of one cell's flow with the input held.

    With ``A = V diag(lam) V^-1`` (eigenvectors of the diagonally balanced ``A``, condition
    number ``cond``) and ``y = V^-1 x``, ``beta = V^-1 (B u + f)``, the exact in-cell solution
    is ``y_i(t) = exp(lam_i t) y_i(0) + (exp(lam_i t) - 1) / lam_i beta_i`` and
    ``x(t) = Re(Vw y(t))``, one representative per conjugate pair (weight 2 in ``Vw``). A face
    ``g x + c0`` is then ``c0 + sum_i Re(W_i y_i(t))`` with ``W = Gx Vw``: a sum of real
    exponentials (each monotone in t) and damped sinusoids."""

    lam: np.ndarray           # (r,) complex representatives
    real: np.ndarray          # (r,) bool: real mode
    Vw: np.ndarray            # (n, r) weighted eigenvectors
    Vi: np.ndarray            # (r, n) rows of V^-1
    Vin: np.ndarray           # (r, n_u + 1): V^-1 [B, f]
    W: np.ndarray             # (k, r) faces on the modal basis
    absW: np.ndarray          # (k, r)
    lam_py: tuple             # python scalars (float for real modes, complex otherwise)
    fast: float               # largest |lam|
    grow: float               # largest Re(lam) > 0, else 0


def _cell_modal(cell, Gx: np.ndarray) -> _CellModal | None:
    """:class:`_CellModal` of ``cell`` (faces ``Gx``), or None if ``A`` is not safely
    diagonalisable (defective or nearly so: balanced eigenvector condition > 1e3)."""
    A = cell.A
    try:
        Bm, T = matrix_balance(A, permute=False)
        d = np.diag(T)
        lam, Vb = np.linalg.eig(Bm)
        cond = float(np.linalg.cond(Vb))
        if not np.isfinite(cond) or cond > _MODAL_COND:
            return None
        Vbi = np.linalg.inv(Vb)
    except np.linalg.LinAlgError:
        return None
    V = Vb * d[:, None]
    Vi = Vbi / d[None, :]
    reps, real, wgt = [], [], []
    for i, li in enumerate(lam):
        if li.imag == 0.0:
            reps.append(i)
            real.append(True)
            wgt.append(1.0)
        elif li.imag > 0.0:
            j = [k for k in range(len(lam)) if k not in reps and lam[k] == np.conj(li)]
            if not j:
                return None
            reps.append(i)
            real.append(False)
            wgt.append(2.0)
    n_cpx = sum(1 for r in real if not r)
    if len(reps) + n_cpx != len(lam):
        return None
    reps = np.array(reps)
    lr = lam[reps]
    Vw = V[:, reps] * np.array(wgt)[None, :]
    Vr = Vi[reps]
    Vin = Vr @ np.hstack([cell.B, cell.f[:, None]])
    # real modes: make the eigenvector data exactly real
    rm = np.array(real)
    lr = np.where(rm, lr.real + 0j, lr)
    W = Gx @ Vw
    lam_py = tuple(float(v.real) if r else complex(v) for v, r in zip(lr, real))
    return _CellModal(lr, rm, Vw, Vr, Vin, W, np.abs(W), lam_py,
                      float(np.max(np.abs(lr), initial=0.0)),
                      float(max(0.0, np.max(lr.real, initial=0.0))))


def _stack(system: PWASystem, faces):
    """All cells' (unit-normal) face rows stacked, cached on the system."""
    st = getattr(system, '_face_stack', None)
    if st is None:
        sizes = np.array([len(g0) for _, _, g0 in faces])
        starts = np.r_[0, np.cumsum(sizes)[:-1]]
        nx, nu = system.n_x, system.n_u
        GX = np.vstack([f[0] for f in faces]) if sizes.sum() else np.zeros((0, nx))
        GU = np.vstack([f[1] for f in faces]) if sizes.sum() else np.zeros((0, nu))
        G0 = np.concatenate([f[2] for f in faces]) if sizes.sum() else np.zeros(0)
        st = (GX, GU, G0, starts, sizes)
        system._face_stack = st
    return st


def next_cell(system: PWASystem, faces, x: np.ndarray, u: np.ndarray,
              exclude: int | None, slack_time: float = 0.0) -> tuple[int | None, str]:
    """Cell to continue in from the face point ``x`` (not ``exclude``).

    Returns ``(q, '')`` for a cell holding ``x`` whose field points into it (on every
    active face of that cell), or ``(None, 'sliding')`` if cells hold ``x`` but every field
    points out, or ``(None, 'left_domain')`` if no cell holds ``x``. ``slack_time`` is the
    time resolution of the crossing: faces are loosened by the distance the exiting flow
    covers in that time.
    """
    v_exit = system.cells[exclude].rhs(x, u) if exclude is not None else None
    cand = system.candidates(x, u, tol=1e-6)
    holders = []
    ax = np.abs(x)
    if len(cand) < len(faces):
        # grid index or box test: only the cells that may hold x are evaluated
        for q in cand.tolist():
            if q == exclude:
                continue
            Gx, Gu, g0 = faces[q]
            c0 = Gu @ u + g0
            vals = Gx @ x + c0
            tol = 1e-7 * (np.abs(c0) + np.abs(Gx) @ ax + 1e-7 * np.max(ax, initial=0.0)) \
                + 1e-300
            if v_exit is not None and slack_time:
                tol = tol + 4.0 * np.abs(Gx @ v_exit) * slack_time
            if (vals >= -tol).all():
                holders.append((q, vals, tol))
    else:
        GX, GU, G0, starts, sizes = _stack(system, faces)
        aGX = getattr(system, '_face_stack_abs', None)
        if aGX is None or aGX.shape != GX.shape:
            aGX = system._face_stack_abs = np.abs(GX)
        c0 = GU @ u + G0
        vals = GX @ x + c0
        tol = 1e-7 * (np.abs(c0) + aGX @ ax + 1e-7 * np.max(ax, initial=0.0)) + 1e-300
        if v_exit is not None and slack_time:
            tol = tol + 4.0 * np.abs(GX @ v_exit) * slack_time
        ok = vals >= -tol
        for q in range(len(faces)):
            if q == exclude:
                continue
            a, k = starts[q], sizes[q]
            if k == 0 or ok[a:a + k].all():
                holders.append((q, vals[a:a + k], tol[a:a + k]))
    if not holders:
        return None, 'left_domain'
    for q, vals, tol in holders:
        v = system.cells[q].rhs(x, u)
        active = vals <= tol
        rates = faces[q][0][active] @ v
        scale = 1e-12 * (1.0 + np.abs(faces[q][0][active]) @ np.abs(v))
        if np.all(rates >= -scale):
            return q, ''
    return None, 'sliding'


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


def _onto_faces(faces, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``x`` (a crossing point, accepted by :func:`next_cell` within its tolerance) moved
    onto the faces of its new cell that it misses by rounding, so the step that starts there
    does not see itself outside (a face through 0, such as a break at ``omega = 0``, has no
    size to scale a relative tolerance with). The move is the rounding of the crossing."""
    Gx, Gu, g0 = faces
    if not len(g0):
        return x
    v = Gx @ x + Gu @ u + g0
    neg = np.flatnonzero(v < 0.0)
    for i in neg.tolist():
        n2 = float(Gx[i] @ Gx[i])
        if n2 > 0.0:
            x = x - (v[i] / n2) * Gx[i]
    return x


class PWAStepper:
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

    # -------------------------------------------------------------- bulk stepping
    def _modal(self, q: int, h: float):
        """Cell ``q``'s step ``h`` in modal form: ``Phi = V diag(lam) V^-1`` and the input
        map ``V^-1 [Gamma_u, gamma_f]``; ``None`` if ``Phi`` is not safely diagonalisable."""
        key = (q, h)
        if key in self._modal_cache:
            return self._modal_cache[key]
        P, Gam, gam = self._blocks(q, h)
        out = None
        try:
            lam, V = np.linalg.eig(P)
            if np.linalg.cond(V) < 1e6:
                Vi = np.linalg.inv(V)
                out = (lam, V, Vi, Vi @ np.hstack([Gam, gam[:, None]]))
        except np.linalg.LinAlgError:
            out = None
        self._modal_cache[key] = out
        return out

    def _advance_block(self, U: np.ndarray, h: float) -> np.ndarray:
        """Advance over the held inputs ``U`` (K, n_u), steps of ``h``, as long as the flow
        stays in the current cell; return the states reached (k, n_x), ``k <= K``.

        Inside one cell the sampled flow is the linear recurrence
        ``x_{k+1} = Phi x_k + Gamma_u u_k + gamma_f``; in modal coordinates each component is
        a first-order recurrence, solved in bulk by ``scipy.signal.lfilter``. The states are
        then checked exactly as in :meth:`step` (faces at every sample, excursions between
        samples); the block is cut before the first sample that fails, which the caller then
        advances with the careful single-step path.
        """
        q = self.q
        if self._omega[q] * h > 1.0 or not len(U):
            return np.empty((0, self.system.n_x))
        modal = self._modal(q, h)
        if modal is None:
            return np.empty((0, self.system.n_x))
        lam, V, Vi, Win = modal
        K = len(U)
        Ua = np.hstack([U, np.ones((K, 1))])
        w = Ua @ Win.T
        y0 = Vi @ self.x
        Y = np.empty((K, lam.size), dtype=complex)
        for i, li in enumerate(lam):
            Y[:, i] = lfilter([1.0], [1.0, -li], w[:, i], zi=[li * y0[i]])[0]
        X = (Y @ V.T).real
        Gx, Gu, g0 = self._faces[q]
        if len(g0):
            GA, GB, Gf = self._rates[q]
            c0 = U @ Gu.T + g0
            vals = X @ Gx.T + c0
            aX = np.abs(X)
            tol = 1e-9 * (np.abs(c0) + aX @ np.abs(Gx).T
                          + 1e-7 * aX.max(axis=1, keepdims=True)) + 1e-300
            bad = np.any(vals < -tol, axis=1)
            Xp = np.vstack([self.x[None, :], X[:-1]])
            if self._udep[q]:
                # the new input of each sample must keep the start point in the cell
                v_start = Xp @ Gx.T + c0
                aXp = np.abs(Xp)
                tol0 = 1e-9 * (np.abs(c0) + aXp @ np.abs(Gx).T
                               + 1e-7 * aXp.max(axis=1, keepdims=True)) + 1e-300
                bad |= np.any(v_start < -tol0, axis=1)
            rb = U @ GB.T + Gf
            d0 = Xp @ GA.T + rb
            d1 = X @ GA.T + rb
            sus = (d0 < 0) & (d1 > 0)
            if sus.any():
                if self._anorm[q] * h <= 1.0:       # cubic model trusted on non-stiff steps
                    v0 = Xp @ Gx.T + c0
                    cubic = np.einsum('sj,jkm->skm', _H,
                                      np.stack([v0, d0 * h, vals, d1 * h]))
                    sus &= cubic.min(axis=0) < 0.1 * np.minimum(v0, vals)
                bad |= np.any(sus, axis=1)
            if bad.any():
                X = X[:int(np.argmax(bad))]
        if len(X):
            self.x = X[-1].copy()
            self.t += len(X) * h
        return X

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

    def _xtol(self, h: float) -> float:
        return max(4 * np.finfo(float).eps * max(1.0, abs(self.t)), 1e-13 * h)

    def _cell_modal(self, q: int) -> _CellModal | None:
        cm = self._cm[q]
        if cm is False:
            cm = self._cm[q] = _cell_modal(self.system.cells[q], self._faces[q][0])
        return cm

    def _grid(self, q: int, h: float, cm: _CellModal, cache: bool):
        """Bracketing grid of a step ``h`` in cell ``q``: ``n_sub`` equal intervals, plus
        geometric points ``2^j / |lam|`` from the ends where a fast mode decays (from 0) or
        grows (towards ``h``) faster than the equal spacing resolves; the modal factors at
        the points. Cached per (cell, h)."""
        key = (q, h)
        g = self._grids.get(key) if cache else None
        if g is not None:
            return g
        ts = np.linspace(0.0, h, self.n_sub + 1)
        w = h / self.n_sub
        extra = []
        if cm.fast * w > 1.0:
            extra.append(np.geomspace(1.0 / cm.fast, w, max(2, int(np.log2(cm.fast * w)) + 2)))
        if cm.grow * w > 1.0:
            extra.append(h - np.geomspace(1.0 / cm.grow, w, max(2, int(np.log2(cm.grow * w))
                                                                 + 2)))
        if extra:
            ts = np.unique(np.concatenate([ts] + extra))
            ts = ts[(ts >= 0.0) & (ts <= h)]
        E, F = _mode_grid(cm.lam, ts)
        aE = np.abs(E)
        g = (ts, E, F, np.maximum(aE[:-1], aE[1:]), np.diff(ts))
        if cache:
            if len(self._grids) > 4096:
                self._grids.clear()
            self._grids[key] = g
        return g

    def _first_exit(self, q: int, u, h: float, cache: bool = True
                    ) -> tuple[float, np.ndarray] | None:
        """Earliest ``(tau, x(tau))``, ``tau`` in ``[0, h]``, at which the flow leaves cell
        ``q``; ``None`` if it stays.

        In closed form where the cell's ``A`` is safely diagonalisable (:class:`_CellModal`):
        each face along the exact solution is ``c0 + sum_i T_i(t)``, real modes ``T_i``
        monotone in ``t``, complex pairs with a Lipschitz bound ``|W_i (lam_i y_i + beta_i)|
        e^{Re(lam_i) t}``. On every interval of a grid (:meth:`_grid`), all faces at once, the
        sum of the terms' lower bounds is a certified lower bound of the face; an interval
        whose bound stays above ``-tol/2`` cannot hold a crossing. The rest are bisected in
        time order until certified, or until a face value is below ``-tol`` (an exit); its
        first root is then found by brentq on the closed form once the interval is
        certified monotone (upper bound of the derivative < 0). So no crossing is missed and
        no thin cell stepped over, for any stiffness. Otherwise (defective ``A``) the
        sub-grid walk :meth:`_first_exit_walk`.
        """
        cm = self._cell_modal(q)
        if cm is None:
            return self._first_exit_walk(q, u, h)
        Gx, Gu, g0 = self._faces[q]
        c0 = Gu @ u + g0
        x = self.x
        vals = Gx @ x + c0
        if np.any(vals < -_tolerance(Gx, x, c0)):
            return 0.0, x
        if not len(g0):
            return None
        ts, E, F, aEm, wid = self._grid(q, h, cm, cache)
        y0 = cm.Vi @ x
        beta = cm.Vin @ np.append(u, 1.0)
        Y = E * y0 + F * beta                               # (K+1, r)
        T = (Y[:, None, :] * cm.W[None, :, :]).real         # (K+1, k, r) face terms
        X = (Y @ cm.Vw.T).real                              # (K+1, n)
        aX = np.abs(X)
        tol = 1e-9 * (np.abs(c0) + aX @ self._absGx[q].T
                      + 1e-7 * aX.max(axis=1, keepdims=True)) + 1e-300
        tol_f = tol.min(axis=0)                             # (k,) one tolerance per face
        lo = np.minimum(T[:-1], T[1:])
        if not cm.real.all():
            dA = cm.absW * np.abs(cm.lam * y0 + beta)       # (k, r): |d/dt| / e^{Re lam t}
            lip = 0.5 * (T[:-1] + T[1:]) - 0.5 * (aEm * wid[:, None])[:, None, :] * dA
            lo = np.where(cm.real, lo, lip)
        L = c0 + lo.sum(axis=2)                             # (K, k) certified lower bounds
        flag = L <= -0.5 * tol_f
        if not flag.any():
            return None
        best = None
        for j in np.flatnonzero(flag.any(axis=0)):
            r = self._face_root(cm, j, float(c0[j]), float(tol_f[j]), y0, beta, ts,
                                np.flatnonzero(flag[:, j]), h,
                                np.inf if best is None else best)
            if r is not None and (best is None or r < best):
                best = r
        if best is None:
            return None
        if best == 0.0:
            return 0.0, x
        Eb, Fb = _mode_at(cm, best)
        return best, ((Eb * y0 + Fb * beta) @ cm.Vw.T).real

    def _face_root(self, cm: _CellModal, j: int, c0: float, tol: float, y0, beta, ts,
                   intervals, h: float, t_max: float) -> float | None:
        """First root of face ``j`` in the flagged grid ``intervals`` (before ``t_max``),
        or None if bisection certifies the face stays above ``-tol``; scalar closed form."""
        lam = cm.lam_py
        rows = []      # per mode: (real, a, b, da, |da|, Re lam) with T = Re(a e + b p)
        A0 = (cm.W[j] * y0).tolist()
        B0 = (cm.W[j] * beta).tolist()
        for i, li in enumerate(lam):
            a, b = A0[i], B0[i]
            if isinstance(li, float):
                a, b = a.real, b.real
                da = a * li + b
                rows.append((True, a, b, da, abs(da), li))
            else:
                da = a * li + b
                rows.append((False, a, b, da, abs(da), li.real))
        xt = self._xtol(h)
        memo: dict[float, tuple] = {}

        def ev(t: float):
            v = memo.get(t)
            if v is not None:
                return v
            terms, dterms, mags = [], [], []
            for (isr, a, b, da, _, sig), li in zip(rows, lam):
                if isr:
                    lt = li * t
                    e = math.exp(lt)
                    p = math.expm1(lt) / li if li else t
                    terms.append(a * e + b * p)
                    dterms.append(da * e)
                    mags.append(e)
                else:
                    e = cmath.exp(li * t)
                    p = _cexpm1_scalar(li * t) / li
                    terms.append((a * e + b * p).real)
                    dterms.append((da * e).real)
                    mags.append(math.exp(sig * t))
            v = (c0 + math.fsum(terms), terms, dterms, mags)
            memo[t] = v
            return v

        def hfun(t: float) -> float:
            return ev(t)[0]

        def bounds(a: float, b: float):
            _, Ta, Da, Ma = ev(a)
            _, Tb, Db, Mb = ev(b)
            w = b - a
            low, dlo, dhi = c0, 0.0, 0.0
            for k, (isr, _, _, _, ada, _) in enumerate(rows):
                if isr:
                    low += min(Ta[k], Tb[k])
                    dlo += min(Da[k], Db[k])
                    dhi += max(Da[k], Db[k])
                else:
                    m = max(Ma[k], Mb[k]) * ada
                    low += 0.5 * (Ta[k] + Tb[k]) - 0.5 * w * m
                    dm = 0.5 * w * m * abs(lam[k])
                    dlo += 0.5 * (Da[k] + Db[k]) - dm
                    dhi += 0.5 * (Da[k] + Db[k]) + dm
            return low, dlo, dhi

        tl = ts.tolist()
        stack = [(tl[k], tl[k + 1]) for k in intervals.tolist()[::-1]]
        n_eval = 0
        while stack:
            a, b = stack.pop()
            if a >= t_max:
                return None
            low, dlo, dhi = bounds(a, b)
            n_eval += 1
            if low > -0.5 * tol:
                continue
            ha, hb = hfun(a), hfun(b)
            if (dlo >= 0.0 and ha >= -tol) or (dhi <= 0.0 and hb >= -tol):
                continue                         # monotone and above -tol at its low end
            if hb < -tol:                        # an exit within (a, b]
                if ha <= 0.0:
                    return a
                if dhi < 0.0 or b - a <= xt or n_eval > 4000:
                    return brentq(hfun, a, b, xtol=xt, rtol=4 * _EPS)
            elif b - a <= max(xt, 1e-12 * h) or n_eval > 4000:
                continue                         # grazes within the tolerance
            m = 0.5 * (a + b)
            stack.append((m, b))
            stack.append((a, m))
        return None

    def _first_exit_walk(self, q: int, u, h: float) -> tuple[float, np.ndarray] | None:
        """:meth:`_first_exit` without a modal form (defective ``A``): earliest ``(tau,
        x(tau))``, ``tau`` in ``[0, h]``, at which the flow leaves cell ``q``; ``None`` if it
        stays.

        The exact in-cell solution is walked on a sub-grid (one cached exponential of the
        sub-step, ``||A|| s <= 1/2`` with ``A`` balanced, at least ``n_sub`` points). In the
        first sub-interval where a face goes negative the solution is its Taylor series about
        the left point, ``x(s) = sum_j c_j s^j`` with ``c_0 = x``, ``c_1 = A x + B u + f``,
        ``c_j = A c_{j-1} / j`` (to machine precision, as ``||A|| s <= 1/2``), and the crossing
        of each face is the root of a polynomial, found by brentq.
        """
        cell = self.system.cells[q]
        Gx, Gu, g0 = self._faces[q]
        c0 = Gu @ u + g0
        x = self.x
        vals = Gx @ x + c0
        if np.any(vals < -_tolerance(Gx, x, c0)):
            return 0.0, x
        n_sub = max(self.n_sub, int(np.ceil(2.0 * h * self._anorm[q])))
        s = h / n_sub
        P, Gam, gam = self._blocks(q, s)      # cached: s repeats for full-length steps
        b = cell.B @ u + cell.f
        t_prev = 0.0
        for k in range(1, n_sub + 1):
            xn = P @ x + Gam @ u + gam
            vn = Gx @ xn + c0
            out = np.flatnonzero(vn < -_tolerance(Gx, xn, c0))
            if out.size:
                # ||A|| s <= 1/2 in the balanced basis: 25 terms are exact to rounding
                coef = [x, cell.A @ x + b]
                for j in range(2, 26):
                    coef.append(cell.A @ coef[-1] / j)
                C = np.array(coef[::-1])          # highest power first, for polyval
                roots = []
                for i in out:
                    if vals[i] <= 0.0:
                        roots.append(0.0)
                        continue
                    poly = C @ Gx[i]
                    poly[-1] += c0[i]
                    roots.append(brentq(lambda r, p=poly: np.polyval(p, r), 0.0, s,
                                        xtol=self._xtol(h), rtol=4 * np.finfo(float).eps))
                r = min(roots)
                return t_prev + r, np.polyval(C, r) if r > 0 else x
            x, vals, t_prev = xn, vn, k * s
        return None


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
