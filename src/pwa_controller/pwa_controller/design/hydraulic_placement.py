"""Pole placement for each hydraulic mode (3.5.2, E.3.5), with reachability and saturation checks.

A thin user of the generic :mod:`.placement` (:func:`~.placement.place_state_feedback`,
:func:`~.placement.check_poles`) on the Paper E plant of :mod:`.hydraulic_models`.

The gains are computed by python-control (``control.place``, i.e. scipy's
``place_poles``; ``control.acker`` for repeated poles, which ``place_poles`` refuses for a
single input) on the mode's reduced plant + integrator of :func:`.hydraulic_models.paper_e_plant`,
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

from .hydraulic_models import (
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
from .placement import check_poles, place_state_feedback

__all__ = ['DEFAULT_DESIGN_GAINS', 'PlacementResult', 'ScenarioCheck', 'place_mode',
           'scenario_check', 'nonlinear_check']

DEFAULT_DESIGN_GAINS = {POSITION: ('K1', 'K2', 'K3', 'Ki'), FORCE: ('K2', 'K3', 'K4', 'Ki')}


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
