"""The thesis' small examples as ready-made systems, shared by tests, studies and benchmarks.

- :func:`switched_system` — (1.14)-(1.15): two stable foci switched on the sign of
  ``x1 x2``; as a PWA system with the four quadrants as cells (the set ``x1 x2 <= 0`` is not
  convex, so each of the two modes owns two quadrant cones). ``reverse=True`` is the
  time-reversed system of Sect. 1.2.1.4.
- :class:`MSDParams`, :func:`msd_rhs`, :func:`msd_damper`, :func:`msd_pwa` — the
  mass-spring-damper with cubic damper (2.4)-(2.5) and its 3-cell PWA form (2.24)-(2.26).
  **The thesis prints no numbers for this example**: the parameters below are the
  project's choice (documented in :class:`MSDParams`), picked so the velocity swings
  over about ±1.5 m/s under the benchmark input, the range where the three tangents of
  Fig. 2.9 are a visible but moderate approximation.
- :func:`thermostat` — Fig. 1.1, after Lygeros [2]: ``T_dot = -a (T - T_out)`` off,
  ``-a (T - T_on)`` on; on at ``T <= T_min``, off at ``T >= T_max``.
- :func:`bouncing_ball` — Fig. 1.6: free fall, impact ``x2+ = -e x2-`` at ``x1 = 0``.
- :func:`switched_loop` — the structure of the position/force loop: mode ``h`` = -1/+1,
  integral error ``e_dot = y - r(h)``, reset ``e := 0`` on every switch (E.3.1), with a
  first-order plant and hysteresis thresholds (a toy, not the rig).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pwa_plant.pwa.automaton import Edge, HybridAutomaton, Mode
from pwa_plant.pwa.linearise import tangent_linearise
from pwa_plant.pwa.piecewise import PiecewiseAffine1D
from pwa_plant.pwa.system import Cell, PWASystem, slab_cells

__all__ = ['A1_SWITCHED', 'A2_SWITCHED', 'switched_system', 'MSDParams', 'msd_damper',
           'msd_damper_slope', 'msd_rhs', 'msd_damper_pwa', 'msd_pwa', 'thermostat',
           'thermostat_period', 'bouncing_ball', 'bouncing_ball_zeno_time', 'switched_loop']

#: (1.15)
A1_SWITCHED = np.array([[-1.0, 10.0], [-100.0, -1.0]])
A2_SWITCHED = np.array([[-1.0, 100.0], [-10.0, -1.0]])


def switched_system(reverse: bool = False, mode: int | None = None) -> PWASystem:
    """(1.14): ``A1`` where ``x1 x2 <= 0`` (quadrants II, IV), ``A2`` where ``x1 x2 > 0``.

    ``mode=1`` or ``2`` gives the single subsystem on the same four cells (for Figs.
    1.5a, b); ``reverse=True`` negates the matrices (time reversal). Domain: ``[-1e6, 1e6]^2``:
    the switched system grows by ``sqrt(10) e^{-t_q}`` ~ 3 per quarter turn (Fig. 1.5c), and
    a simulation ends with ``'left_domain'`` when it leaves the declared domain, so the box
    is wide enough for the runs of the studies (12 quarter turns from radius 1).
    """
    s = -1.0 if reverse else 1.0
    A = {1: s * A1_SWITCHED, 2: s * A2_SWITCHED}
    quad = {'Q1': ([1, 0, 0], [0, 1, 0], 2), 'Q2': ([-1, 0, 0], [0, 1, 0], 1),
            'Q3': ([-1, 0, 0], [0, -1, 0], 2), 'Q4': ([1, 0, 0], [0, -1, 0], 1)}
    cells = [Cell(name, np.array([r1, r2], float), A[mode or m], None, np.zeros(2))
             for name, (r1, r2, m) in quad.items()]
    return PWASystem(cells, 2, 0, domain=[(-1e6, 1e6), (-1e6, 1e6)])


@dataclass(frozen=True)
class MSDParams:
    """Mass-spring-damper (2.5) with cubic damper (2.4). Not printed in the thesis: chosen.

    m: 1.0 kg (M_msd); s: 25.0 N/m (s_msd, natural frequency 5 rad/s);
    a1: 2.0 N s^3/m^3 and a2: 0.5 N s/m (damper ``a1 v^3 + a2 v``);
    v_lin: 1.0 m/s, the outer linearisation points ``±v_lin`` (the third is 0, Fig. 2.9).
    """

    m: float = 1.0        # kg
    s: float = 25.0       # N/m
    a1: float = 2.0       # N s^3 / m^3
    a2: float = 0.5       # N s / m
    v_lin: float = 1.0    # m/s


def msd_damper(v, p: MSDParams = MSDParams()):
    """Damping force (2.4) ``a1 v^3 + a2 v`` (N)."""
    return p.a1 * np.asarray(v) ** 3 + p.a2 * np.asarray(v)


def msd_damper_slope(v, p: MSDParams = MSDParams()):
    """``d b / d v = 3 a1 v^2 + a2``."""
    return 3.0 * p.a1 * np.asarray(v) ** 2 + p.a2


def msd_rhs(t, x, F, p: MSDParams = MSDParams()):
    """(2.5): ``x = (position, velocity)``, ``F`` the force (N)."""
    return np.array([x[1], (F - msd_damper(x[1], p) - p.s * x[0]) / p.m])


def msd_damper_pwa(p: MSDParams = MSDParams()) -> PiecewiseAffine1D:
    """Tangents of (2.4) at ``-v_lin, 0, v_lin`` (Fig. 2.9), breaks where they cross
    (``±2 v_lin / 3``)."""
    return tangent_linearise(lambda v: msd_damper(v, p), lambda v: msd_damper_slope(v, p),
                             [-p.v_lin, 0.0, p.v_lin], names=('1', '2', '3'))


def msd_pwa(p: MSDParams = MSDParams(), damper: PiecewiseAffine1D | None = None,
            v_max: float = 10.0) -> PWASystem:
    """(2.25)-(2.26): ``A_q = [[0, 1], [-s/m, -k_q/m]]``, ``b = [0, 1/m]``,
    ``f_q = [0, -d_q/m]``, cells sliced on the velocity ``x2`` at the damper's breaks.

    Domain: ``|x1| <= 10 m``, ``|x2| <= v_max``, ``|F| <= 50 N`` (a run that leaves it ends
    with ``'left_domain'``).
    """
    damper = damper or msd_damper_pwa(p)
    Gs = slab_cells(damper.breaks, 1, 3)
    cells = []
    for name, G, k, d in zip(damper.names, Gs, damper.slopes, damper.offsets):
        A = np.array([[0.0, 1.0], [-p.s / p.m, -k / p.m]])
        cells.append(Cell(name, G, A, np.array([0.0, 1.0 / p.m]), np.array([0.0, -d / p.m]),
                          C=np.array([[1.0, 0.0]])))
    return PWASystem(cells, 2, 1, domain=[(-10.0, 10.0), (-v_max, v_max), (-50.0, 50.0)])


def thermostat(a: float = 0.1, T_out: float = 0.0, T_on: float = 30.0, T_min: float = 19.0,
               T_max: float = 21.0) -> HybridAutomaton:
    """Fig. 1.1 (Lygeros): modes ``'off'`` and ``'on'`` (temperatures in degC, ``a`` in 1/s)."""
    if not T_min < T_max:
        raise ValueError(f'thermostat: T_min = {T_min} must be below T_max = {T_max}')
    return HybridAutomaton(
        [Mode('off', lambda t, x: -a * (x - T_out)), Mode('on', lambda t, x: -a * (x - T_on))],
        [Edge('off', 'on', lambda t, x: x[0] - T_min, direction=-1),
         Edge('on', 'off', lambda t, x: x[0] - T_max, direction=+1)])


def thermostat_period(a: float = 0.1, T_out: float = 0.0, T_on: float = 30.0,
                      T_min: float = 19.0, T_max: float = 21.0) -> float:
    """Analytic limit-cycle period: ``(ln((T_max-T_out)/(T_min-T_out))
    + ln((T_on-T_min)/(T_on-T_max))) / a``."""
    return (np.log((T_max - T_out) / (T_min - T_out))
            + np.log((T_on - T_min) / (T_on - T_max))) / a


def bouncing_ball(e: float = 0.8, g: float = 9.81) -> HybridAutomaton:
    """Fig. 1.6: ``x1_dot = x2``, ``x2_dot = -g``; at ``x1 = 0`` falling, ``x2+ = -e x2-``.

    ``e`` (the thesis' ``a``, ``0 < a < 1``) is not printed; 0.8 is our choice.
    """
    if not 0 < e < 1:
        raise ValueError(f'bouncing_ball: restitution e = {e} must lie in (0, 1)')
    return HybridAutomaton(
        [Mode('fly', lambda t, x: np.array([x[1], -g]))],
        [Edge('fly', 'fly', lambda t, x: x[0], direction=-1,
              reset=lambda x: np.array([0.0, -e * x[1]]))])


def bouncing_ball_zeno_time(h0: float = 1.0, e: float = 0.8, g: float = 9.81) -> float:
    """Analytic Zeno time from rest at ``h0``: ``sqrt(2 h0/g) (1 + 2 e / (1 - e))``."""
    return float(np.sqrt(2 * h0 / g) * (1 + 2 * e / (1 - e)))


def switched_loop(k: float = 4.0, ki: float = 4.0, r_pos: float = 1.0, r_force: float = 0.2,
                  up: float = 0.9, down: float = 0.3) -> HybridAutomaton:
    """Toy hybrid loop with the rig's mode logic: state ``(y, e)``, modes -1 and +1.

    Plant ``y_dot = -y + u``, law ``u = -k (y - r(h)) - ki e``, ``e_dot = y - r(h)``;
    ``-1 -> +1`` when ``y`` rises through ``up``, ``+1 -> -1`` when it falls through
    ``down``; every switch resets ``e := 0``.
    """
    def flow(r):
        return lambda t, x: np.array([-x[0] - k * (x[0] - r) - ki * x[1], x[0] - r])

    def reset(x):
        return np.array([x[0], 0.0])

    return HybridAutomaton(
        [Mode(-1, flow(r_pos)), Mode(+1, flow(r_force))],
        [Edge(-1, +1, lambda t, x: x[0] - up, direction=+1, reset=reset),
         Edge(+1, -1, lambda t, x: x[0] - down, direction=-1, reset=reset)])
