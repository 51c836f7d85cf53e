"""Pole placement for any linear model: state feedback, integral action, saturated loops.

- :func:`check_poles` — a pole set that is conjugate-closed, of the right size, in the LHP;
- :func:`place_state_feedback` — ``K`` with ``eig(A - B K)`` = poles for any ``(A, B)``
  (balanced, PBH-checked, python-control's ``place`` / ``acker``);
- :func:`place_integral` — integral action for any ``(A, B, C)``: ``e_dot = y - r``,
  ``u = -K x - Ki e`` (the project's convention, E.3.1);
- :func:`close_saturated_loop` — a plant ``PWASystem`` and a gain closed through the input
  saturation into a closed-loop ``PWASystem``.

Nothing here knows a rig: the Paper E design per mode (:func:`place_mode`) is
:mod:`.hydraulic_placement`, a thin user of these functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .analysis import balanced

__all__ = ['check_poles', 'place_state_feedback', 'IntegralDesign', 'place_integral',
           'close_saturated_loop']


def check_poles(poles: Sequence[complex], n: int, what: str = 'poles') -> np.ndarray:
    """Validate a requested pole set: ``n`` finite values, closed under conjugation, Re < 0."""
    p = np.atleast_1d(np.asarray(poles, complex))
    if p.ndim != 1 or p.size != n:
        raise ValueError(f'{what}: {p.size} poles requested, the designed loop has {n} '
                         f'(one per designed gain)')
    if not np.all(np.isfinite(p)):
        raise ValueError(f'{what}: non-finite pole in {p.tolist()}')
    for z in p:
        if z.imag != 0 and not np.any(np.isclose(p, np.conj(z), rtol=1e-9, atol=0)):
            raise ValueError(f'{what}: pole {z} has no complex conjugate partner; a real '
                             'gain vector can only place conjugate-closed sets')
    bad = p[p.real >= 0]
    if bad.size:
        raise ValueError(f'{what}: poles {bad.tolist()} are not in the open left half plane '
                         '(the design would be unstable)')
    return p


def place_state_feedback(A, B, poles: Sequence[complex], *, state_names=None,
                         what: str = 'placement', input_name: str = 'the input',
                         unreachable: str = '') -> np.ndarray:
    """Gain ``K`` (m, n) with ``eig(A - B K)`` = ``poles``, for any ``(A, B)``.

    ``A`` is balanced first (``scipy.linalg.matrix_balance``: models that mix metres with
    pascals), every eigenvalue must pass the PBH controllability test (else ``ValueError``
    naming the state it mostly lives in), then python-control places the poles
    (``control.place``; ``control.acker`` on the time-scaled system for repeated poles and
    one input) and the characteristic polynomial of the result is compared with the
    requested one (relative 1e-5 after time scaling) so that an ill-conditioned placement
    is refused rather than returned.
    """
    import control

    A = np.asarray(A, float)
    B = np.asarray(B, float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    n, m = B.shape
    if A.shape != (n, n):
        raise ValueError(f'{what}: A has shape {A.shape}, B has {n} rows')
    names = list(state_names) if state_names is not None else [f'x{i}' for i in range(n)]
    p = check_poles(poles, n, what=what)
    Ab, bb, _, T = balanced(A, B, np.eye(n))
    # unit input columns (a valve opening next to a torque in N m): controllability and the
    # poles do not change, the rank decisions below become scale-free
    bn = np.linalg.norm(bb, axis=0)
    if np.any(bn == 0):
        raise ValueError(f'{what}: input {int(np.argmin(bn))} drives no state (a zero column '
                         'of B)')
    bb = bb / bn
    for lam in np.linalg.eigvals(Ab):
        M = np.hstack([Ab - lam * np.eye(n), bb])
        sv = np.linalg.svd(M, compute_uv=False)
        if sv[-1] <= 1e-10 * sv[0]:
            v = np.linalg.svd(M.T)[2][-1]   # w with w^T [A - lam I, b] = 0
            state = names[int(np.argmax(np.abs(v)))]
            raise ValueError(
                f'{what}: the open-loop eigenvalue {lam:.4g} (mostly state {state}) is not '
                f'controllable from {input_name}{unreachable}')
    distinct = np.unique(np.round(p, 9)).size == p.size
    # time scaling (A - b k = w (A/w - b/w k)) keeps the controllability matrix of Ackermann's
    # formula well conditioned; the gain is unchanged
    w = max(float(np.max(np.abs(np.linalg.eigvals(Ab)))), float(np.max(np.abs(p))), 1.0)
    if not distinct and m > 1:
        raise ValueError(f'{what}: repeated poles with {m} inputs; give distinct poles')
    try:
        kb = (control.place(Ab, bb, p) if distinct
              else control.acker(Ab / w, bb / w, p / w))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f'{what}: pole placement failed for {p.tolist()}: {exc}') from None
    K = (np.asarray(kb, float).reshape(m, n) / bn[:, None]) @ np.linalg.inv(T)
    achieved = np.linalg.eigvals(A - B @ K)
    # compare characteristic polynomials (time-scaled): robust for repeated poles too
    err = float(np.max(np.abs(np.poly(achieved / w) - np.poly(p / w))))
    if err > 1e-5:
        raise ValueError(f'{what}: placement is numerically unreliable (achieved poles '
                         f'{achieved.tolist()} differ from the requested ones: '
                         f'characteristic polynomial off by {err:.2g})')
    return K


@dataclass(frozen=True)
class IntegralDesign:
    """State feedback with integral action for ``x_dot = A x + B u``, ``y = C x``.

    Law (the project's convention, E.22 with FF = 0): ``e_dot = y - r``,
    ``u = -K x - Ki e``. ``A_cl`` is the closed loop over ``[x; e]`` (``r`` enters as
    ``[0; -I] r``); ``poles`` its eigenvalues.
    """

    K: np.ndarray          # (m, n)
    Ki: np.ndarray         # (m, p)
    A_cl: np.ndarray       # (n + p, n + p)
    B_r: np.ndarray        # (n + p, p)
    poles: np.ndarray

    def gain(self) -> np.ndarray:
        """``[K, Ki]`` (m, n + p): the gain on ``[x; e]``."""
        return np.hstack([self.K, self.Ki])


def place_integral(A, B, C, poles: Sequence[complex], *, state_names=None,
                   output_names=None, what: str = 'integral design') -> IntegralDesign:
    """Pole placement with integral action for any ``(A, B, C)``.

    The plant is augmented with the integral error ``e_dot = C x - r`` (one per output) and
    :func:`place_state_feedback` places the ``n + p`` poles of ``[[A - B K, -B Ki], [C, 0]]``.
    An output whose integrator cannot be reached (a zero of the plant at ``s = 0``, or more
    outputs than inputs) is refused by the controllability test, naming the integrator.
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    C = np.atleast_2d(np.asarray(C, float))
    n, m = B.shape
    p = C.shape[0]
    if C.shape[1] != n:
        raise ValueError(f'{what}: C has {C.shape[1]} columns, A has {n} states')
    Aa = np.block([[A, np.zeros((n, p))], [C, np.zeros((p, p))]])
    Ba = np.vstack([B, np.zeros((p, m))])
    sn = list(state_names) if state_names is not None else [f'x{i}' for i in range(n)]
    on = list(output_names) if output_names is not None else [f'y{i}' for i in range(p)]
    Kfull = place_state_feedback(Aa, Ba, poles, state_names=sn + [f'integral of {o}'
                                                                  for o in on], what=what)
    K, Ki = Kfull[:, :n], Kfull[:, n:]
    A_cl = Aa - Ba @ Kfull
    B_r = np.vstack([np.zeros((n, p)), -np.eye(p)])
    ev = np.linalg.eigvals(A_cl)
    return IntegralDesign(K, Ki, A_cl, B_r, ev[np.lexsort((ev.imag, ev.real))])


def close_saturated_loop(plant, gain, u_max, r=None, C=None, e_domain=None,
                         names: Sequence[str] = ('low', 'lin', 'high')):
    """The closed loop of a PWA ``plant`` under ``u = sat(-[K, Ki] [x; e])``, a PWASystem.

    Parameters
    ----------
    plant : pwa_plant.pwa.PWASystem
        With ``n_u = 1`` input (saturated at ``+-u_max``) and a domain.
    gain : array (n_x + p,)
        ``[K, Ki]`` on ``[x; e]`` (e.g. :meth:`IntegralDesign.gain`); ``p = 0`` without
        integral action.
    u_max : float
    r : array (p,), optional
        Constant reference of the integrators, ``e_dot = C x - r`` (default 0).
    C : array (p, n_x), optional
        The integrated outputs (default: the plant cells' ``C`` when ``p`` matches, else
        required).
    e_domain : sequence of p (lo, hi)
        Range of the integral states (needed: the closed loop's domain is the plant's state
        domain times it).

    Returns
    -------
    PWASystem over ``[x; e]``, autonomous; each plant cell is split by the two saturation
    hyperplanes ``-k z = +-u_max`` into (at most) three cells named ``'<cell>|low'``,
    ``'|lin'``, ``'|high'``; pieces empty within the domain (by LP) are dropped. Plant cells
    that depend on the input are substituted with the input of each piece.
    """
    from scipy.optimize import linprog

    from pwa_plant.pwa import Cell, PWASystem

    if plant.n_u != 1:
        raise ValueError(f'close_saturated_loop: the plant has {plant.n_u} inputs, need 1')
    if plant.domain is None:
        raise ValueError('close_saturated_loop: the plant needs a domain')
    nx = plant.n_x
    k = np.asarray(gain, float).reshape(-1)
    p = k.size - nx
    if p < 0:
        raise ValueError(f'close_saturated_loop: gain has {k.size} entries, the plant has '
                         f'{nx} states')
    if C is None:
        C = plant.cells[0].C if p else np.zeros((0, nx))
        if C.shape[0] != p:
            raise ValueError(f'close_saturated_loop: {p} integral states but the plant has '
                             f'{C.shape[0]} outputs; give C (the integrated outputs)')
    C = np.asarray(C, float).reshape(p, nx)
    r = np.zeros(p) if r is None else np.asarray(r, float).reshape(p)
    if p and (e_domain is None or len(e_domain) != p):
        raise ValueError(f'close_saturated_loop: give e_domain, {p} (lo, hi) pairs for the '
                         'integral states')
    u_max = float(u_max)
    if not u_max > 0:
        raise ValueError(f'close_saturated_loop: u_max must be > 0, got {u_max}')
    n = nx + p
    domain = (np.vstack([plant.domain[:nx], np.asarray(e_domain, float).reshape(p, 2)])
              if p else plant.domain[:nx])
    # the three pieces: u = M z + m_const, and the rows G_s [z; 1] >= 0 of the piece
    row_lo = np.r_[-k, u_max]         # -k z >= -u_max  (not below the low limit)
    row_hi = np.r_[k, u_max]          # -k z <=  u_max  (not above the high limit)
    pieces = [(np.zeros(n), -u_max, [-row_lo]),                 # -k z <= -u_max: u = -u_max
              (-k, 0.0, [row_lo, row_hi]),                       # linear
              (np.zeros(n), u_max, [-row_hi])]                  # -k z >= u_max: u = +u_max
    cells = []
    for c in plant.cells:
        Gx, Gu, g0 = c.G[:, :nx], c.G[:, nx], c.G[:, -1]
        for (M, m0, rows), tag in zip(pieces, names):
            # plant faces with u = M z + m0
            Gz = np.hstack([Gx, np.zeros((len(g0), p))]) + np.outer(Gu, M)
            Gc = np.hstack([Gz, (g0 + Gu * m0)[:, None]])
            # rows that no longer depend on z (a plant face in u at a saturated, constant u)
            # hold or fail everywhere; on such a face (constant 0) the cell above it in u
            # holds the point, the convention of PiecewiseAffine1D ([w_{i-1}, w_i))
            const = np.all(np.abs(Gz) <= 1e-12 * (1.0 + np.abs(Gc[:, -1:])), axis=1)
            if np.any(const & ((Gc[:, -1] < -1e-12) | ((np.abs(Gc[:, -1]) <= 1e-12)
                                                       & (Gu < 0)))):
                continue
            G = np.vstack([Gc[~const], *rows])
            res = linprog(np.zeros(n), A_ub=-G[:, :-1], b_ub=G[:, -1],
                          bounds=[tuple(b) for b in domain], method='highs')
            if res.status != 0:
                continue
            # interior (not just a face): maximise the common slack
            nrm = np.linalg.norm(G[:, :-1], axis=1)
            nrm[nrm == 0] = 1.0
            Gs = G / nrm[:, None]
            res = linprog(np.r_[np.zeros(n), -1.0],
                          A_ub=np.hstack([-Gs[:, :-1], np.ones((len(Gs), 1))]),
                          b_ub=Gs[:, -1], bounds=[tuple(b) for b in domain] + [(None, 1.0)],
                          method='highs')
            if res.status != 0 or -res.fun <= 1e-12:
                continue
            b = c.B[:, 0]
            A_cl = np.zeros((n, n))
            A_cl[:nx, :nx] = c.A
            A_cl[:nx] += np.outer(b, M)
            A_cl[nx:, :nx] = C
            f_cl = np.r_[c.f + b * m0, -r]
            Cy = np.hstack([c.C, np.zeros((c.C.shape[0], p))]) + np.outer(c.D[:, 0], M)
            cells.append(Cell(f'{c.name}|{tag}', G, A_cl, None, f_cl, Cy, None,
                              c.g + c.D[:, 0] * m0))
    return PWASystem(cells, n, 0, domain=domain)
