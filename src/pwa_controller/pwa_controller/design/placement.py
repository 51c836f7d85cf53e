"""Pole placement for each mode (3.5.2, E.3.5), with reachability and saturation checks.

The gains are computed by python-control (``control.place``, i.e. scipy's
``place_poles``; ``control.acker`` for repeated poles, which ``place_poles`` refuses for a
single input) on the mode's reduced plant + integrator of :func:`models.paper_e_plant`,
balanced first so that metres and pascals do not spoil the conditioning. The feed-forward
``FF`` does not move the poles (it only places the zero at ``-Ki/FF``).

Which gains are designed: position mode ``(K1, K2, K3, Ki)`` with ``K4 = 0`` (no external
force, E.3.5); force mode ``(K2, K3, K4, Ki)`` with ``K1 = 0`` (position irrelevant against
a stiff environment). Asking for a gain whose state is not controllable (``K4`` in position
mode: ``F_L`` has no dynamics in (E.29)) is refused with the reason.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .analysis import balanced
from .models import (
    FORCE,
    GAIN_NAMES,
    POSITION,
    STATE_NAMES,
    AffineModel,
    HydraulicConstants,
    OperatingPoint,
    feed_forward,
    gain_vector,
    mode_name,
    paper_e_closed_loop,
    paper_e_plant,
)

__all__ = ['DEFAULT_DESIGN_GAINS', 'PlacementResult', 'ScenarioCheck', 'place_mode',
           'scenario_check', 'check_poles', 'nonlinear_check', 'place_state_feedback',
           'IntegralDesign', 'place_integral', 'close_saturated_loop']

DEFAULT_DESIGN_GAINS = {POSITION: ('K1', 'K2', 'K3', 'Ki'), FORCE: ('K2', 'K3', 'K4', 'Ki')}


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


@dataclass(frozen=True)
class ScenarioCheck:
    """A linear closed-loop run of the design scenario and its valve command."""

    t: np.ndarray          # s
    y: np.ndarray          # output (m or N)
    r: np.ndarray          # reference
    u: np.ndarray          # valve command u_c = FF r - k x_e (normalised)
    u_peak: float          # max |u|
    u_max: float           # admissible |u| (valve saturation alpha, (E.2))
    within_saturation: bool
    description: str


@dataclass(frozen=True)
class PlacementResult:
    """Gains from :func:`place_mode`, the poles they achieve, and the saturation check."""

    mode: int
    gains: dict[str, float]        # K1..K4, Ki
    requested: np.ndarray          # rad/s
    achieved: np.ndarray           # rad/s, eigenvalues of the designed sub-loop
    closed_loop: AffineModel
    check: ScenarioCheck | None


def _reduced_indices(design: Sequence[str]) -> list[int]:
    idx = []
    for g in design:
        if g not in GAIN_NAMES:
            raise ValueError(f'unknown gain {g!r}; choose from {GAIN_NAMES}')
        idx.append(GAIN_NAMES.index(g))
    if len(set(idx)) != len(idx):
        raise ValueError(f'gain listed twice in {tuple(design)}')
    return sorted(idx)


def place_mode(consts: HydraulicConstants, op: OperatingPoint, poles: Sequence[complex], *,
               design: Sequence[str] | None = None, u_max: float = 1.0,
               scenario: bool = True) -> PlacementResult:
    """Gains of one mode from chosen closed-loop poles.

    Parameters
    ----------
    consts, op
        Plant constants and the mode's operating point (:mod:`.models`).
    poles : sequence of complex, rad/s
        One pole per designed gain (default four), conjugate-closed, in the open LHP.
    design : sequence of str, optional
        The gains to design (the others are 0); default :data:`DEFAULT_DESIGN_GAINS`.
    u_max : float
        Valve saturation (normalised, alpha = 1 of (E.2)) the scenario check compares with.
    scenario : bool
        Run :func:`scenario_check` on the design.

    Raises
    ------
    ValueError
        Wrong number of poles, a pole without conjugate, a pole in the RHP, or a designed
        state that is not controllable from the valve (the message names the state).
    """
    mode_name(op.mode)
    design = DEFAULT_DESIGN_GAINS[op.mode] if design is None else tuple(design)
    idx = _reduced_indices(design)
    p = check_poles(poles, len(idx), what=f'{mode_name(op.mode)} mode')
    plant = paper_e_plant(consts, op)
    A = plant.A[np.ix_(idx, idx)]
    b = plant.B[idx, :][:, [0]]
    # the states left out must not feed the designed ones, or the design is not closed
    others = [i for i in range(5) if i not in idx]
    leak = np.abs(plant.A[np.ix_(idx, others)]).sum(axis=0) if others else np.zeros(0)
    for j, i in enumerate(others):
        if leak[j] != 0:
            raise ValueError(f'{mode_name(op.mode)} mode: state {STATE_NAMES[i]} drives the '
                             f'designed states but its gain {GAIN_NAMES[i]} is not designed')
    k_red = place_state_feedback(
        A, b, p, state_names=[STATE_NAMES[i] for i in idx], what=f'{mode_name(op.mode)} mode',
        input_name='the valve', unreachable=f'; the requested poles cannot be reached with '
                                            f'gains {tuple(design)}').ravel()
    k = np.zeros(5)
    k[idx] = k_red
    gains = dict(zip(GAIN_NAMES, k.tolist()))
    loop = paper_e_closed_loop(consts, op, k)
    achieved = np.linalg.eigvals(A - b @ k_red.reshape(1, -1))
    achieved = achieved[np.lexsort((achieved.imag, achieved.real))]
    check = scenario_check(consts, op, k, u_max=u_max) if scenario else None
    return PlacementResult(op.mode, gains, p, achieved, loop, check)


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


def scenario_check(consts: HydraulicConstants, op: OperatingPoint, gains, *,
                   u_max: float = 1.0, t_end: float | None = None,
                   ramp: float = 0.03, force: float = 3500.0, dt: float = 5e-4) -> ScenarioCheck:
    """Simulate the linear closed loop on the design scenario and compare |u| with ``u_max``.

    Position: from rest at ``x = 0`` a ramp ``r = ramp * t`` (0.03 m/s, E.4.1), 2 s.
    Force: in contact with ``F_L = 0`` a step to ``force`` (3500 N, E.4.1), 2 s; the
    integral error starts at 0 as after the reset at the switch (E.3.4).
    The run is linear (dead-zone compensated, no LPF, no saturation: the assumptions of
    E.3.5); ``u`` is the command the controller would ask for.
    """
    import control

    k = gain_vector(gains)
    ff = feed_forward(gains, op.mode)
    loop = paper_e_closed_loop(consts, op, k, ff=ff)
    t_end = 2.0 if t_end is None else float(t_end)
    t = np.arange(0.0, t_end + dt / 2, dt)
    if op.mode == POSITION:
        r = ramp * t
        x0 = np.zeros(5)
        x0[2] = op.d_s / consts.A_bar   # rest with the friction offset balanced
        desc = f'position: ramp {ramp} m/s from rest, {t_end} s'
    else:
        r = np.full_like(t, force)
        x0 = np.zeros(5)
        desc = f'force: step to {force} N in contact, {t_end} s'
    a_bar, b_bar, c_bar = loop.extended()
    sys = control.ss(a_bar, b_bar, c_bar, 0.0)
    res = control.forced_response(sys, T=t, U=r, X0=np.append(x0, 1.0))
    xs = np.asarray(res.states)[:5, :]
    u = ff * r - k @ xs
    peak = float(np.max(np.abs(u)))
    return ScenarioCheck(t, np.asarray(res.outputs).ravel(), r, u, peak, float(u_max),
                         peak <= u_max, desc)


def nonlinear_check(gains, mode: int, *, params: str = 'paper_e', model: str = 'full_order',
                    t_end: float = 2.0, ramp: float = 0.03, force: float = 3500.0,
                    u_max: float = 1.0) -> ScenarioCheck:
    """Run the design in the project's closed loop around the nonlinear plant.

    ``run_loop`` with ``HybridController`` (FF as in (E.22), dead-zone compensator, 100 Hz
    LPF, saturation) and ``HydraulicPlant(model)``: position mode follows ``ramp`` in free
    motion from rest, force mode holds ``force`` in contact with the hard stop. ``u_peak``
    is the largest compensated command before saturation (what the valve is asked for).
    """
    from .optimise import ScenarioD, _simulate_with_uf

    k = gain_vector(gains)
    ff = feed_forward(gains, mode)
    sc = ScenarioD(mode, float(t_end), ramp=ramp, force=force, params=params, model=model)
    from .paper_e import load_plant_params

    res = _simulate_with_uf(sc, k, load_plant_params(params), ff=ff)
    u_f = res.meta['u_f']
    y = res['x'] if mode == POSITION else res['f_l']
    peak = float(np.max(np.abs(u_f)))
    return ScenarioCheck(res.t, y, res.ref, u_f, peak, float(u_max), peak <= u_max,
                         f'{mode_name(mode)}: {model} plant in run_loop, {t_end} s')
