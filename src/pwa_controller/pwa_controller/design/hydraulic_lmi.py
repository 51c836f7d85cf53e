"""The thesis' Lyapunov cases through the generic SDP of :mod:`.lmi` (1.27)-(1.29).

:func:`hydraulic_loop_pwa` — the linearised Paper E loop (E.27) of a mode as a one-cell
``PWASystem``; :func:`project_cases` — the SDPs with known answers (a linear system, the
switched system (1.14), the Paper E loops) that ``design lmi`` and ``reproduce lmi-pwa`` run.
"""

from __future__ import annotations

import numpy as np

from . import hydraulic_models as dm
from .lmi import LMIResult, common_quadratic, pwq_lyapunov, stable_linear_system

__all__ = ['hydraulic_loop_pwa', 'CASES', 'project_cases']


def hydraulic_loop_pwa(mode: int, friction: str | None = None, gains='paper_e'):
    """The linearised Paper E loop (E.27) of a mode as a one-cell system about its
    equilibrium (4 states: the decoupled F_L / x is left out, see analysis.minimal_poles).

    ``friction=None`` uses the E.3.5 operating point, else
    :func:`.hydraulic_models.operating_point` with that friction line.
    """
    from pwa_controller.gains import GAIN_PRESETS
    from pwa_plant.pwa.system import Cell, PWASystem

    from .paper_e import load_plant_params

    params = load_plant_params('paper_e')
    consts = dm.hydraulic_constants(params)
    op = (dm.printed_operating_point(params, mode) if friction is None
          else dm.operating_point(params, mode, friction=friction))
    loop = dm.paper_e_closed_loop(consts, op, GAIN_PRESETS[gains].for_mode(mode))
    idx = [0, 1, 2, 4] if mode == dm.POSITION else [1, 2, 3, 4]
    A = loop.A[np.ix_(idx, idx)]
    return PWASystem([Cell(dm.mode_name(mode), np.zeros((0, 5)), A, None, np.zeros(4))], 4, 0,
                     domain=[(-1.0, 1.0)] * 4)


CASES = ('all', 'linear', 'switched', 'hydraulic')


def project_cases(which: str = 'all') -> dict[str, LMIResult]:
    """The SDPs with known answers owned here: ``linear``, ``switched`` (1.14) and
    ``hydraulic`` (the linearised Paper E loops (E.27), whose eigenvalues give the answer).

    The tunnel-diode loop (B.13)-(B.18) is certified by
    ``diode_circuit.pwa_model.lyapunov_certificate`` (its ``lmi-pwa`` entry runs both).
    """
    from pwa_plant.thesis.examples import A1_SWITCHED, A2_SWITCHED, switched_system

    if which not in CASES:
        raise ValueError(f"case must be one of {', '.join(CASES)}, got {which!r} (the diode "
                         "loop: python -m diode_circuit.pwa_model --lmi)")
    out: dict[str, LMIResult] = {}
    if which in ('all', 'linear'):
        out['stable linear system'] = pwq_lyapunov(stable_linear_system(), expected=True)
    if which in ('all', 'switched'):
        out['switched (1.14), common quadratic'] = common_quadratic(
            [A1_SWITCHED, A2_SWITCHED], expected=False)
        out['switched (1.14), piecewise quadratic'] = pwq_lyapunov(switched_system(),
                                                                   expected=False)
    if which in ('all', 'hydraulic'):
        for mode in (dm.POSITION, dm.FORCE):
            out[f'Paper E {dm.mode_name(mode)} loop (E.27), Table E.2'] = pwq_lyapunov(
                hydraulic_loop_pwa(mode), expected=True)
        out['Paper E position loop, friction of Table C.5 cell VI (unstable)'] = pwq_lyapunov(
            hydraulic_loop_pwa(dm.POSITION, friction='cell'), expected=False)
    return out
