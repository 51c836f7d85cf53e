"""The hydraulic PWA model (C.16)-(C.28) as a :class:`~pwa_plant.pwa.PWASystem`, per opening.

Why per opening. The PWA model's load flow is ``Q_L = z C_q(sign(z) P_L)`` (C.20) with the
valve opening ``z = dz(u)`` (Table C.4): inside a cell ``C_q`` is affine in ``P_L``, so
``Q_L = z (k_o sign(z) P_L + d_o)`` holds the product ``z P_L`` of the input and a state.
That is bilinear, not affine, in ``[x; u]``: the model is *not* a PWA system (1.16) over
``[x; u]``, and no choice of cells makes it one (the product is not affine on any open
set). It is affine inside every cell once the input is held, which is what the kernels in
:mod:`.kernels` exploit, and for every constant opening it *is* an autonomous PWA system
over ``x = (x, x_dot, P_L)``. :func:`pwa_model_at` builds that system from the same
definitions the kernels use (:attr:`HydraulicParams.stribeck_linearised` Table C.5,
:class:`~.pwa_model.PWAFlow` Tables C.6-C.7, :attr:`HydraulicParams.deadzone` Table C.4,
the stops of ``params``), so ``pwa check`` and ``pwa verify`` run on the thesis' own model
at a held valve command.

Cells (a grid): the friction along ``x_dot`` (7 cells), the flow gain along ``P_L`` (5, mirrored
for ``z < 0``), and the end stops and the hard stop along ``x`` (breaks at 0, ``x_s`` and the
stroke: contact springs ``c_end``, ``c_stop``), 140 cells with the hard stop.
"""

from __future__ import annotations

import numpy as np

from pwa_plant.pwa import PiecewiseAffine1D
from pwa_plant.pwa.modelfile import Characteristic, PWAModel, Variable

from .pwa_model import PWAFlow

__all__ = ['pwa_model_at', 'STATES']

STATES = (Variable('x', 'm'), Variable('x_dot', 'm/s'), Variable('p_l', 'Pa'))


def _mirror(f: PiecewiseAffine1D) -> PiecewiseAffine1D:
    """``g(p) = f(-p)`` as a PiecewiseAffine1D (cells reversed)."""
    return PiecewiseAffine1D(tuple(-b for b in f.breaks[::-1]), tuple(-k for k in f.slopes[::-1]),
                             f.offsets[::-1], tuple(f'{n}-' for n in f.names[::-1]))


def pwa_model_at(params, u: float, environment: str = 'hard_stop', f_load: float = 0.0,
                 flow: PWAFlow | None = None, v_max: float = 0.5) -> PWAModel:
    """The PWA model (C.16)-(C.28) at the held valve command ``u`` as a model file.

    Parameters
    ----------
    params : HydraulicParams
    u : float
        Valve command (normalised); the opening is ``z = params.deadzone.linearised(u)``.
    environment : {'free', 'hard_stop'}
        ``'hard_stop'`` adds the contact spring ``c_stop`` beyond ``x_s`` (the antagonist
        cylinder of E.4.2 is not a PWA element and is refused).
    f_load : float
        Constant load force [N].
    flow : PWAFlow, optional
        Default :meth:`PWAFlow.for_supply` (the kernels' default); ``include_cqp`` or
        ``signed=False`` variants are refused (not those of the fast kernels).
    v_max : float
        Velocity range of the domain [m/s].

    Returns
    -------
    PWAModel with states ``x, x_dot, p_l``, no input, domain ``x`` over the stroke +- 1 mm,
    ``|x_dot| <= v_max``, ``|P_L| <= 1.1 P_S``.
    """
    if environment not in ('free', 'hard_stop'):
        raise ValueError(f"pwa_model_at: environment must be 'free' or 'hard_stop', got "
                         f'{environment!r}')
    p = params
    flow = PWAFlow.for_supply(p) if flow is None else flow
    if flow.include_cqp or not flow.signed:
        raise ValueError('pwa_model_at: include_cqp or signed=False are not PWA in P_L alone')
    z = float(p.deadzone.linearised(float(u)))
    c4 = 4.0 * p.E / p.V_t
    A_bar, m = p.A_bar, p.m
    cq = flow.cq if z > 0.0 else _mirror(flow.cq)
    # P_L_dot = c4 (z C_q(sign(z) P_L) - A v - C_L P_L);  m v_dot = A P_L - f(v) - F - springs
    A = [[0.0, 1.0, 0.0], [0.0, 0.0, A_bar / m], [0.0, -c4 * A_bar, -c4 * p.C_L]]
    f = [0.0, -f_load / m, 0.0]
    chars = [Characteristic('friction', 'x_dot', p.stribeck_linearised, (0.0, -1.0 / m, 0.0),
                            'Table C.5 (params.stribeck_linearised), -1/m'),
             Characteristic('flow', 'p_l', cq, (0.0, 0.0, c4 * z),
                            f'C_q(sign(z) P_L) (C.20), Tables C.6-C.7, times 4 E / V_t z, '
                            f'z = {z!r} = dz({float(u)!r}) (Table C.4)')]
    L = p.stroke
    if environment == 'hard_stop':
        br = (0.0, p.x_s, L)
        k = (p.c_end, 0.0, p.c_stop, p.c_stop + p.c_end)
        d = (0.0, 0.0, -p.c_stop * p.x_s, -p.c_stop * p.x_s - p.c_end * L)
        names = ('below 0', 'free', 'contact', 'contact, end')
    else:
        br = (0.0, L)
        k = (p.c_end, 0.0, p.c_end)
        d = (0.0, 0.0, -p.c_end * L)
        names = ('below 0', 'free', 'end')
    chars.append(Characteristic('stops', 'x', PiecewiseAffine1D(br, k, d, names),
                                (0.0, -1.0 / m, 0.0),
                                'end stops c_end at 0 and the stroke, hard stop c_stop beyond '
                                'x_s (params), -1/m'))
    # |P_L| up to 1.1 P_S: the stall pressure P_S (C_q = 0, a hard-stop contact settles
    # there) is then inside the domain; beyond it the last flow cell continues (back-flow)
    domain = {'x': (-1e-3, L + 1e-3), 'x_dot': (-v_max, v_max),
              'p_l': (-1.1 * p.P_S, 1.1 * p.P_S)}
    return PWAModel.from_grid(
        f'hydraulic PWA model at u = {float(u):g} ({environment})', STATES, (),
        {'A': A, 'B': np.zeros((3, 0)), 'f': f,
         'source': '(C.16)-(C.28): x_dot = v, m v_dot = A_bar P_L - ..., '
                   'V_t/(4 E) P_L_dot = Q_L - A_bar v - C_L P_L'},
        chars, domain,
        description='the reduced hydraulic model with the PWA dead-zone, friction and flow '
                    'gain of Appendix C at a held valve command (see '
                    'pwa_plant.hydraulics.pwa_system for why per command)',
        sources={'params': 'pwa_plant/hydraulics/data (load_params), PARAMETERS.md'})
