"""Paper D's closed loop (D.7)-(D.11), linearised at a steady state, from the PWA plant cells.

(D.7)-(D.11) write the loop "plant + dead-zone compensator + integral state feedback" with
the cells of the compensator (``k_a, d_a``, (D.5)), the dead-zone (``k_g, d_g``, Table C.4),
the flow coefficient (``k_o, d_o`` of C_q, Tables C.6/C.7) and the friction (``k_w, d_w``,
Table C.5). The flow of the PWA model is ``Q_L = C_q(P_L) z`` with ``z = g(gamma(u_c))``:
a product of two affine maps, which (D.8) makes affine by evaluating the ``P_L`` factor at
the operating point. Here the product is linearised consistently (tangent at the steady
state ``(P_L*, u_c*)``):

    Q_L ~ Q* + C_q(P_L*) g'(u_c*) (u_c - u_c*) + k_o z* (P_L - P_L*),

``g'`` the slope of the composed compensator and dead-zone (about 1 by design). The cells
come from the project's one source of each (``params.stribeck_linearised``,
``params.deadzone``, ``pwa_plant.hydraulics.PWAFlow``, ``pwa_controller.compensator``);
the valve LPF is left out as in E.3.5. States ``x_e = (x, x_dot, P_L, F_L, e)`` with the
project's ``e_dot = y - r``; the force mode has the environment spring ``F_L_dot = c x_dot``
of (D.7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from . import hydraulic_models as dm

__all__ = ['PaperDPoint', 'paper_d_point', 'paper_d_closed_loop']


@dataclass(frozen=True)
class PaperDPoint:
    """Steady state of one mode and the cell coefficients there."""

    mode: int
    velocity: float      # m/s
    load_force: float    # N
    P_L: float           # Pa
    u_c: float           # control value before the compensator (normalised)
    z: float             # valve opening after the dead-zone (normalised)
    k_w: float           # N s/m, friction cell slope (Table C.5)
    d_w: float           # N
    C_q: float           # m^3/(s sqrt... ) flow gain C_q(P_L*) [m^3/s per unit opening]
    k_o: float           # slope of the C_q cell [m^3/(s Pa)]
    g_slope: float       # d z / d u_c of compensator + dead-zone at u_c*
    cells: str           # which cells, for the report


def _composed(params):
    from pwa_controller.compensator import DeadZoneCompensator

    comp = DeadZoneCompensator(params.deadzone)
    dz = params.deadzone.linearised

    def z_of(u):
        return float(dz(comp(u)))

    def slope(u):
        return float(dz.slope(comp(u))) * float(comp.map.slope(u))

    return comp, dz, z_of, slope


def paper_d_point(params, mode: int, *, velocity: float | None = None,
                  load_force: float | None = None) -> PaperDPoint:
    """The steady state of (D.3) a mode is linearised at.

    Position: ramp speed ``v`` (default 0.05 m/s, the (D.15) ramp), free motion;
    ``A_bar P_L = k_w v + d_w``; ``Q_L = A_bar v`` gives ``z*`` and ``u_c*``.
    Force: at rest against the stop holding ``F_L`` (default 3500 N, (D.16)); ``Q_L = 0``.
    """
    from pwa_plant.hydraulics import PWAFlow

    dm.mode_name(mode)
    consts = dm.hydraulic_constants(params)
    v = (0.05 if velocity is None else float(velocity)) if mode == dm.POSITION else \
        (0.0 if velocity is None else float(velocity))
    force = (0.0 if load_force is None else float(load_force)) if mode == dm.POSITION else \
        (3500.0 if load_force is None else float(load_force))
    fr = params.stribeck_linearised
    k_w = float(fr.slope(v))
    d_w = float(fr(v)) - k_w * v
    p_l = (k_w * v + d_w + force) / consts.A_bar
    if not abs(p_l) < consts.P_S:
        raise ValueError(f'paper_d_point: load pressure {p_l:.4g} Pa beyond the supply')
    flow = PWAFlow.for_supply(params)
    q = consts.A_bar * v + float(getattr(params, 'C_L', 0.0)) * p_l
    sg = 1.0 if q >= 0 else -1.0
    pt = sg * p_l
    cq = float(flow.cq(pt))
    k_o = float(flow.cq.slope(pt))
    if cq <= 0:
        raise ValueError(f'paper_d_point: no flow gain at P_L = {p_l:.4g} Pa (C_q = {cq})')
    z = q / cq
    comp, dz, z_of, slope = _composed(params)
    if abs(z) < 1e-15:
        u = brentq(lambda w: z_of(w) - z, -0.5, 0.5) if z_of(-0.5) < z < z_of(0.5) else 0.0
    else:
        lo, hi = (-1.5, 0.0) if z < 0 else (0.0, 1.5)
        if not (z_of(lo) - z) * (z_of(hi) - z) <= 0:
            raise ValueError(f'paper_d_point: the valve cannot deliver z = {z:.4g} '
                             '(beyond saturation)')
        u = brentq(lambda w: z_of(w) - z, lo, hi, xtol=1e-14)
    cells = (f'friction {fr.names[fr.cell(v)]}, C_q {flow.cq.names[flow.cq.cell(pt)]}, '
             f'dead-zone {dz.names[dz.cell(comp(u))]}, compensator '
             f'{comp.map.names[comp.map.cell(u)]}')
    return PaperDPoint(mode, v, force, p_l, float(u), float(z), k_w, d_w, cq,
                       sg * k_o, slope(u), cells)


def paper_d_closed_loop(params, mode: int, gains, point: PaperDPoint | None = None,
                        ff: float | None = None) -> dm.AffineModel:
    """The linearised closed loop (D.3)/(D.7)-(D.11) of a mode, input ``r``.

    ``gains``: a ``ModeGains`` (its ``ff`` is used, 0 for Paper D), a mapping or a
    5-sequence ``(K1, K2, K3, K4, Ki)`` (then FF = 0 unless ``ff`` is given, as (D.6)).
    """
    consts = dm.hydraulic_constants(params)
    pt = paper_d_point(params, mode) if point is None else point
    if pt.mode != mode:
        raise ValueError(f'operating point is for mode {pt.mode}, model asked for {mode}')
    k = dm.gain_vector(gains)
    if ff is None:
        ff = float(getattr(gains, 'ff', 0.0))
    g = 4.0 * consts.E / consts.V_t
    c_l = float(getattr(params, 'C_L', 0.0))
    b_u = g * pt.C_q * pt.g_slope           # dP_L_dot / du_c
    a_pp = g * (pt.k_o * pt.z - c_l)        # dP_L_dot / dP_L from the flow and leakage
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 1] = -pt.k_w / consts.m
    A[1, 2] = consts.A_bar / consts.m
    A[1, 3] = -1.0 / consts.m
    A[2, 1] = -g * consts.A_bar
    A[2, 2] = a_pp
    A[2, :] -= b_u * k
    B = np.zeros((5, 1))
    B[2, 0] = b_u * ff
    B[4, 0] = -1.0
    f = np.zeros(5)
    f[1] = -pt.d_w / consts.m
    # Q* - C_q g' u* - k_o z* P*: the constant of the tangent flow
    f[2] = g * (pt.C_q * pt.z - pt.C_q * pt.g_slope * pt.u_c - pt.k_o * pt.z * pt.P_L)
    C = np.zeros((1, 5))
    if mode == dm.FORCE:
        A[3, 1] = consts.c
        A[4, 3] = 1.0
        C[0, 3] = 1.0
    else:
        A[4, 0] = 1.0
        C[0, 0] = 1.0
    return dm.AffineModel(A, B, f, C, dm.STATE_NAMES, ('r',),
                          ('x [m]',) if mode == dm.POSITION else ('F_L [N]',),
                          name=f'Paper D {dm.mode_name(mode)} closed loop (D.7)-(D.11), '
                               f'linearised at {pt.cells}')
