"""Piecewise-quadratic Lyapunov functions for PWA systems: the SDP (1.27)-(1.29).

For a :class:`pwa_plant.pwa.PWASystem` (cells ``q`` with ``x_dot = A_q x + f_q``) find a
symmetric ``T`` and symmetric, entry-wise non-negative ``U_q``, ``W_q`` with

- ``q`` in ``I_0`` (cell holds the origin, ``f_q = 0``): ``P_q = F_q^T T F_q`` and
  ``A_q^T P_q + P_q A_q + E_q^T U_q E_q < 0``, ``P_q - E_q^T W_q E_q > 0``  (1.28);
- ``q`` in ``I_1``: ``P̄_q = F̄_q^T T F̄_q`` and the same with ``Ā_q``, ``Ē_q``  (1.29),

where ``Ē_q`` (cell bounding, (1.23)-(1.24)) and ``F̄_q`` (continuity, (1.25)-(1.26)) come
from ``PWASystem.cell_bounding`` / ``continuity_matrices``: the one implementation of those
matrices in the project. ``L(x) = [x; 1]^T P̄_q [x; 1]`` is then a continuous piecewise
quadratic Lyapunov function and the equilibrium at the origin is exponentially stable.

Solver: cvxpy with Clarabel. Clarabel is a maintained interior-point solver for conic
programmes (semidefinite cones included) published as a pure wheel (no system BLAS or
licence), and it returns primal/dual infeasibility certificates; cvxpy keeps the LMIs
readable. Because the constraints are homogeneous in ``(T, U, W)``, strict feasibility is
posed with margin 1 on the state part (``<= -diag(I, 0)``, ``>= diag(I, 0)``) after
scaling the states (diagonal balancing) and time (dividing by the largest eigenvalue
modulus), so that one margin fits every cell.

The solver's word is not taken: :func:`pwq_lyapunov` recomputes every LMI from the returned
matrices and checks its eigenvalues and the signs of ``U_q, W_q``. A solver "optimal" whose
check fails is reported as ``inconclusive``; a solver error or a malformed problem raises
``ValueError`` with the reason, never a solver traceback.

The tools are generic: any ``PWASystem`` (shifted so the equilibrium under study is the
origin) and, for a local certificate, an operating box. The thesis' cases ((1.14), the
linearised Paper E loops) are :mod:`.hydraulic_lmi`; the tunnel-diode loop of Paper B is
built and certified by ``diode_circuit.pwa_model`` (``diode_pwa_system``,
``lyapunov_certificate``), which also registers the ``lmi-pwa`` reproduce entry.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

__all__ = ['LMIResult', 'pwq_lyapunov', 'common_quadratic', 'stable_linear_system']

_SOLVER = 'CLARABEL'


@dataclass(frozen=True)
class LMIResult:
    """Outcome of an SDP: ``status`` is ``'feasible'``, ``'infeasible'`` or ``'inconclusive'``.

    ``margins[name]`` holds, per cell, ``(max eig of dec + I/2, min eig of pos - I/2)`` in
    the scaled coordinates (``I`` on the state part), recomputed from the returned
    matrices; ``feasible`` is True only when the first is <= 0 and the second >= 0 in every
    cell (so ``L_dot <= -|z|^2/2``, ``L >= |z|^2/2``) and every multiplier is non-negative.
    """

    status: str
    solver_status: str
    feasible: bool
    margins: dict[str, tuple[float, float]] = field(default_factory=dict)
    T: np.ndarray | None = None
    P: dict[str, np.ndarray] = field(default_factory=dict)   # in the original coordinates
    detail: str = ''
    expected: bool | None = None
    #: per cell, a lower bound of the decay rate of ``L`` (1 / the system's time unit) that
    #: the certificate proves: ``L_dot <= -rate L`` in that cell (feasible results only)
    rates: dict[str, float] = field(default_factory=dict)

    @property
    def decay_rate(self) -> float:
        """The certified decay rate of ``L``: ``L(t) <= L(0) exp(-decay_rate t)`` while the
        state stays in the certified region (``|x|`` decays at half of it); nan if none."""
        return min(self.rates.values()) if self.rates else float('nan')

    def bounding_cells(self, k: int = 3) -> list[tuple[str, float]]:
        """The ``k`` cells that bound the rate: smallest rate, then least slack in the
        decrease LMI (its largest eigenvalue nearest 0), with their rates."""
        return sorted(self.rates.items(),
                      key=lambda kv: (kv[1], -self.margins.get(kv[0], (0.0, 0.0))[0]))[:k]

    @property
    def expected_ok(self) -> bool:
        """True when no expectation was set or the outcome matches it."""
        return self.expected is None or self.expected == self.feasible

    def summary(self) -> str:
        """One line: status, solver status, worst margins, expectation."""
        worst = ''
        if self.margins:
            dec = max(m[0] for m in self.margins.values())
            pos = min(m[1] for m in self.margins.values())
            worst = f'; worst eigenvalues: decrease {dec:.3g}, positivity {pos:.3g}'
        exp = '' if self.expected is None else (
            f'; expected {"feasible" if self.expected else "infeasible"}: '
            f'{"ok" if self.expected_ok else "MISMATCH"}')
        return f'{self.status} (solver: {self.solver_status}){worst}{exp}'


def _scaling(system) -> tuple[np.ndarray, float]:
    """Diagonal state scaling ``x = D z`` and time scale for the whole PWA system."""
    n = system.n_x
    M = np.zeros((n, n))
    for q in range(len(system.cells)):
        M += np.abs(system.cells[q].A)
    M += 1e-300
    _, (s, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    D = np.diag(s)
    Di = np.diag(1.0 / s)
    w = max(max(float(np.max(np.abs(np.linalg.eigvals(Di @ c.A @ D))))
                for c in system.cells), 1e-12)
    return D, w


def _margin(dim: int, n: int) -> np.ndarray:
    """``I`` on the state part: ``diag(1, ..., 1, 0)`` in the extended coordinates.

    In a cell of ``I_1`` the extended form vanishes at ``x_bar = (0, 1)`` when ``f_q = 0``
    (a one-sided cell has ``e^T U e >= 0``), so a margin on the whole of ``R^(n+1)`` would
    make even a linear system infeasible; ``L_dot <= -|x|^2``, ``L >= |x|^2`` is what
    exponential stability needs.
    """
    m = np.zeros((dim, dim))
    m[:n, :n] = np.eye(n)
    return m


def _sym_nonneg(cp, m: int, name: str, cons: list):
    if m == 0:
        return None
    X = cp.Variable((m, m), symmetric=True, name=name)
    cons.append(X >= 0)
    return X


def _box(system, box) -> np.ndarray:
    """The state box ``(n_x, 2)`` bounding the cells: ``box`` or ``system.domain``."""
    n = system.n_x
    src = 'box' if box is not None else 'system.domain'
    b = box if box is not None else system.domain
    if b is None:
        raise ValueError('pwq_lyapunov: bound_domain needs a box (the system has no domain)')
    b = np.asarray(b, float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < n:
        raise ValueError(f'pwq_lyapunov: {src} must be {n} (lo, hi) pairs for the states, '
                         f'got shape {b.shape}')
    b = b[:n]
    bad = [i for i in range(n) if not (np.all(np.isfinite(b[i])) and b[i, 0] < b[i, 1])]
    if bad:
        raise ValueError(f'pwq_lyapunov: {src} row {bad[0]} is {b[bad[0]].tolist()}; need '
                         'finite lo < hi')
    if not np.all((b[:, 0] < 0) & (0 < b[:, 1])):
        raise ValueError(f'pwq_lyapunov: {src} {b.tolist()} does not hold the origin (the '
                         'equilibrium under study) in its interior')
    return b


def _domain_rows(system, box=None) -> np.ndarray:
    """``[e_i, -lo_i]`` and ``[-e_i, hi_i]`` for every state bound of the box."""
    n = system.n_x
    rows = []
    for i, (lo, hi) in enumerate(_box(system, box)):
        r = np.zeros(n + 1)
        r[i], r[-1] = 1.0, -lo
        rows.append(r)
        r = np.zeros(n + 1)
        r[i], r[-1] = -1.0, hi
        rows.append(r)
    return np.array(rows)


def _s_procedure_rows(Ebar: np.ndarray, box: np.ndarray) -> np.ndarray:
    """The rows of a bounded cell's ``Ebar [x; 1] >= 0`` the S-procedure needs: its facets
    (each once) and the trivial row ``1 >= 0``.

    Every other row ``r`` is implied by them (affine Farkas: ``r = sum l_i f_i + m 1`` with
    ``l, m >= 0``), so its products with any row are non-negative combinations of products
    of the kept ones: ``Ebar^T U Ebar`` loses nothing, and the multipliers ``U``, ``W``
    shrink from ``m x m`` to about ``2 n + 1`` square. A cell of a closed loop has its grid
    faces, the saturation faces and every face of the box (most of them redundant, some
    twice): 480 cells had ~14 rows each. Without vertices (a flat cell, qhull failing) the
    rows are kept as they are.
    """
    from pwa_plant.pwa.system import polytope_vertices

    n = Ebar.shape[1] - 1
    V = polytope_vertices(Ebar, box)
    if V is None or len(V) <= n:
        return Ebar
    nrm = np.linalg.norm(Ebar[:, :n], axis=1)
    size = 1.0 + float(np.max(np.abs(box)))
    keep: list[np.ndarray] = []
    for row, r in zip(Ebar, nrm):
        if r <= 1e-12:
            continue                       # a constant row: 1 >= 0 below covers it
        h = row / r
        on = V[np.abs(V @ h[:n] + h[n]) <= 1e-9 * size]
        if len(on) < n or np.linalg.matrix_rank(on[1:] - on[0], tol=1e-9 * size) < n - 1:
            continue                       # not a facet: implied by the others
        if not any(np.allclose(h, k, rtol=0, atol=1e-9) for k in keep):
            keep.append(h)
    return np.vstack([*keep, np.r_[np.zeros(n), 1.0]])


def _upper_bound_I1(T: np.ndarray, Fs: list[np.ndarray], n: int) -> float:
    """``beta`` with ``L = |F_q z_bar|_T^2 <= beta |z|^2`` on every cell (scaled coordinates).

    ``F_q z_bar = [z; phi(z)]`` where each row of ``phi`` is one continuous piecewise affine
    function of ``z`` over all cells (``Fs``: every cell's matrix), zero at the origin
    ((1.26)), with the slopes ``F_q[k, :n]``; along the segment from 0 to ``z`` (the box is
    convex) ``|phi_k(z)| <= max_q |F_q[k, :n]| |z|``. So
    ``L <= lambda_max(T) (1 + sum_k max_q |F_q[k, :n]|^2) |z|^2``.
    """
    lip = np.max([np.linalg.norm(F[n:, :n], axis=1) for F in Fs], axis=0) \
        if Fs[0].shape[0] > n else np.zeros(0)
    return max(float(np.max(np.linalg.eigvalsh(T))), 0.0) * (1.0 + float(np.sum(lip ** 2)))


def pwq_lyapunov(system, u=None, *, expected: bool | None = None, bound_domain: bool = False,
                 box=None, eps_rel: float = 1e-7, rate: float = 0.0) -> LMIResult:
    """Search a piecewise quadratic Lyapunov function (1.27)-(1.29) for ``system``.

    Parameters
    ----------
    system : pwa_plant.pwa.PWASystem
        Autonomous (or with a constant input ``u`` folded into the affine terms), the
        equilibrium under study at the origin, with a ``domain`` (needed for the continuity
        matrices). Cells holding the origin must have ``f_q = 0``.
    u : array, optional
        Constant input.
    expected : bool, optional
        The known answer, stored in the result (for the project's test cases).
    bound_domain : bool
        Add the faces of the operating box (``box``, default ``system.domain``) to the cell
        bounding of every ``I_1`` cell, so the S-procedure sees bounded cells. Without it an
        unbounded one-sided cell has ``E_q^T U_q E_q = u e e^T >= 0``, which relaxes
        nothing, and the affine cross terms of a shifted PWA system make (1.29) infeasible
        even for globally stable loops (the tunnel-diode loop at 0.025 V is an example, see
        ``diode_circuit.pwa_model``). The certificate then proves decrease on the box only:
        a local result over the operating range, which is what Ch. 4 asks for (the region of
        attraction is the largest sublevel set of L inside the box, not computed here).
    box : sequence of (lo, hi), optional
        The operating box for ``bound_domain`` in the system's (shifted) coordinates, one
        pair per state, holding the origin; implies ``bound_domain=True``. Default: the
        system's own ``domain`` (which also serves the continuity matrices).
    eps_rel : float
        A certificate counts only if the margins are at least this fraction of the size of
        the matrices involved (guards against numerically meaningless "solutions").
    rate : float
        Decay rate to certify (1 / the system's time unit, >= 0): the decrease LMI becomes
        ``A^T P + P A + rate P + E^T U E < 0``, so ``L_dot <= -rate L`` in every cell.
        ``LMIResult.rates`` holds per cell the larger of ``rate`` and what the margin alone
        proves.

    Raises
    ------
    ValueError
        No cells, a cell of ``I_0`` with a non-zero affine term (the origin is not an
        equilibrium), dimension mismatches, a malformed box, or a solver failure (named).
    """
    import cvxpy as cp

    cells = getattr(system, 'cells', None)
    if not cells:
        raise ValueError('pwq_lyapunov: the system has no cells')
    if not (np.isfinite(rate) and rate >= 0):
        raise ValueError(f'pwq_lyapunov: rate must be finite and >= 0, got {rate!r}')
    n = system.n_x
    if box is not None:
        bound_domain = True
    box_rows = _domain_rows(system, box) if bound_domain else None
    box_xy = _box(system, box) if bound_domain else None
    try:
        Fbar = system.continuity_matrices(u)
    except ValueError as exc:
        raise ValueError(f'pwq_lyapunov: continuity matrices: {exc}') from None
    D, w = _scaling(system)
    Di = np.diag(1.0 / np.diag(D))
    Dbar = scipy.linalg.block_diag(D, [[1.0]])
    k_rows = Fbar[0].shape[0]
    row_scale = np.max([np.max(np.abs(F @ Dbar), axis=1) for F in Fbar
                        if F.shape == (k_rows, n + 1)], axis=0)
    row_scale = np.where(row_scale > 0, row_scale, 1.0)
    T = cp.Variable((k_rows, k_rows), symmetric=True, name='T')
    cons: list = []
    exprs = []
    for q, c in enumerate(cells):
        i0 = system.contains_origin(q, u)
        Abar = system.extended_A(q, u)
        Ebar = system.cell_bounding(q, u)
        if bound_domain and not i0:
            Ebar = _s_procedure_rows(np.vstack([Ebar, box_rows]), box_xy)
        F = Fbar[q]
        if F.shape != (k_rows, n + 1):
            raise ValueError(f'pwq_lyapunov: continuity matrix of cell {c.name!r} has shape '
                             f'{F.shape}, expected {(k_rows, n + 1)}')
        # scaled coordinates z = D^-1 x, tau = w t
        Ab = (np.linalg.inv(Dbar) @ Abar @ Dbar) / w
        Eb = Ebar @ Dbar
        # T is free, so each row of F may be rescaled (T -> S^T T S): normalise the rows in
        # the scaled coordinates, with one row scale shared by all cells (continuity)
        Fb = (F @ Dbar) / row_scale[:, None]
        if i0:
            if np.linalg.norm(Abar[:n, n]) > 1e-9 * max(1.0, np.linalg.norm(Abar[:n, :n])):
                raise ValueError(f'pwq_lyapunov: cell {c.name!r} holds the origin but its '
                                 f'affine term is {Abar[:n, n].tolist()}: the origin is not '
                                 'an equilibrium (shift the coordinates first)')
            if np.linalg.norm(Fb[:, n]) > 1e-9:
                raise ValueError(f'pwq_lyapunov: continuity matrix of cell {c.name!r} (I_0) '
                                 'has a non-zero last column, against (1.26)')
            A_, E_, F_ = Ab[:n, :n], Eb[:, :n], Fb[:, :n]
        else:
            A_, E_, F_ = Ab, Eb, Fb
        m = E_.shape[0]
        P = F_.T @ T @ F_
        U = _sym_nonneg(cp, m, f'U_{c.name}', cons)
        W = _sym_nonneg(cp, m, f'W_{c.name}', cons)
        dec = A_.T @ P + P @ A_ + (rate / w) * P
        pos = P
        if U is not None:
            dec = dec + E_.T @ U @ E_
            pos = pos - E_.T @ W @ E_
        dim = A_.shape[0]
        dec = 0.5 * (dec + dec.T)
        pos = 0.5 * (pos + pos.T)
        I_bar = _margin(dim, n)
        cons.append(dec << -I_bar)
        cons.append(pos >> I_bar)
        exprs.append((c.name, i0, A_, E_, F_, U, W))
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        prob.solve(solver=_SOLVER)
    except cp.error.SolverError as exc:
        raise ValueError(f'pwq_lyapunov: the solver {_SOLVER} failed ({exc}); the SDP is '
                         'probably ill-posed (check the scaling of the model)') from None
    except cp.error.DCPError as exc:  # pragma: no cover - construction bug
        raise ValueError(f'pwq_lyapunov: the SDP is not well-formed: {exc}') from None
    status = str(prob.status)
    if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return LMIResult('infeasible', status, False, detail='the solver returned an '
                         'infeasibility certificate', expected=expected)
    if T.value is None:
        return LMIResult('inconclusive', status, False, detail='no solution returned',
                         expected=expected)
    Tv = 0.5 * (T.value + T.value.T)
    margins = {}
    ok = True
    Ps = {}
    rates = {}
    scale = max(1.0, float(np.max(np.abs(Tv))))
    beta_1 = _upper_bound_I1(Tv, [F_ for _, _, _, _, F_, _, _ in exprs], n)
    for name, i0, A_, E_, F_, U, W in exprs:
        P = F_.T @ Tv @ F_
        dec = A_.T @ P + P @ A_ + (rate / w) * P
        pos = P.copy()
        if U is not None:
            Uv, Wv = U.value, W.value
            if np.min(Uv) < -1e-9 * scale or np.min(Wv) < -1e-9 * scale:
                ok = False
            Uv = np.maximum(Uv, 0.0)   # the certificate uses the non-negative part
            Wv = np.maximum(Wv, 0.0)
            dec = dec + E_.T @ Uv @ E_
            pos = pos - E_.T @ Wv @ E_
        # certificate with half the imposed margin (the other half absorbs solver tolerance):
        # x_bar^T dec x_bar <= -|x|^2 / 2 and x_bar^T pos x_bar >= |x|^2 / 2 for every x_bar
        half = 0.5 * _margin(dec.shape[0], n)
        ev_dec = float(np.max(np.linalg.eigvalsh(0.5 * (dec + dec.T) + half)))
        ev_pos = float(np.min(np.linalg.eigvalsh(0.5 * (pos + pos.T) - half)))
        margins[name] = (ev_dec, ev_pos)
        # decay: dec <= -(1/2 - ev_dec) I_bar, so L_dot <= -(1/2 - ev_dec) |z|^2 in the cell
        # (scaled time tau = w t); L <= beta |z|^2 there (an I_0 cell: its P; else beta_1)
        beta = float(np.max(np.linalg.eigvalsh(P))) if i0 else beta_1
        rates[name] = max(rate, w * (0.5 - ev_dec) / beta if beta > 0 else float('inf'))
        size = max(1.0, float(np.max(np.abs(dec))), float(np.max(np.abs(pos))))
        if not (ev_dec <= eps_rel * size and ev_pos >= -eps_rel * size):
            ok = False
        # back to the original coordinates: L = z^T P z, z = D^-1 x (time scale irrelevant)
        Tr = (np.linalg.inv(Dbar) if not i0 else Di)
        Ps[name] = Tr.T @ P @ Tr
    if ok:
        return LMIResult('feasible', status, True, margins, Tv, Ps,
                         detail='certificate checked by eigenvalues', expected=expected,
                         rates=rates)
    return LMIResult('inconclusive', status, False, margins, Tv, Ps,
                     detail='the solver reported a solution but the recomputed LMIs are not '
                            'strictly satisfied', expected=expected)


def common_quadratic(As: Sequence[np.ndarray], expected: bool | None = None) -> LMIResult:
    """A common quadratic Lyapunov function ``P > 0``, ``A_i^T P + P A_i < 0`` for all ``i``."""
    import cvxpy as cp

    As = [np.asarray(A, float) for A in As]
    if not As:
        raise ValueError('common_quadratic: no matrices given')
    n = As[0].shape[0]
    for i, A in enumerate(As):
        if A.shape != (n, n):
            raise ValueError(f'common_quadratic: matrix {i} has shape {A.shape}, expected '
                             f'{(n, n)}')
    _, (sc, _) = scipy.linalg.matrix_balance(sum(np.abs(A) for A in As) + 1e-300,
                                             permute=False, separate=True)
    D = np.diag(sc)
    Di = np.diag(1.0 / sc)
    Bs = [Di @ A @ D for A in As]   # the same systems in z = D^-1 x
    w = max(float(np.max(np.abs(np.linalg.eigvals(B)))) for B in Bs) or 1.0
    P = cp.Variable((n, n), symmetric=True)
    cons = [P >> np.eye(n)] + [(B.T / w) @ P + P @ (B / w) << -np.eye(n) for B in Bs]
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        prob.solve(solver=_SOLVER)
    except cp.error.SolverError as exc:
        raise ValueError(f'common_quadratic: the solver {_SOLVER} failed ({exc})') from None
    if prob.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE) or P.value is None:
        return LMIResult('infeasible', str(prob.status), False, expected=expected)
    Pz = 0.5 * (P.value + P.value.T)
    # margins in the scaled coordinates (half the imposed one must survive)
    margins = {f'A{i + 1}': (float(np.max(np.linalg.eigvalsh(B.T @ Pz + Pz @ B) / w)) + 0.5,
                             float(np.min(np.linalg.eigvalsh(Pz))) - 0.5)
               for i, B in enumerate(Bs)}
    ok = all(d <= 0 and p >= 0 for d, p in margins.values())
    Px = Di.T @ Pz @ Di          # L = z^T Pz z = x^T Px x
    return LMIResult('feasible' if ok else 'inconclusive', str(prob.status), ok, margins, Pz,
                     {'P': Px}, expected=expected)


# --- a generic test case -------------------------------------------------------------------------

def stable_linear_system():
    """A one-cell PWA system with a stable (Hurwitz) matrix: the trivially feasible case."""
    from pwa_plant.pwa.system import Cell, PWASystem

    A = np.array([[0.0, 1.0], [-4.0, -0.5]])   # poles -0.25 +- 1.98j
    return PWASystem([Cell('all', np.zeros((0, 3)), A, None, np.zeros(2))], 2, 0,
                     domain=[(-1.0, 1.0), (-1.0, 1.0)])
