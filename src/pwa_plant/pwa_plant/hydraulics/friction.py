"""Stribeck friction of the piston (C.11)/(E.11) and its linearisation (Table C.5, C.22).

``f(v) = tanh(gamma v) (F_c + (F_s - F_c) exp(-|v/chi|**delta)) + sigma v``, positive with
the velocity, opposing the motion in ``m x_dd = ... - f(x_dot)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pwa_plant.pwa import PiecewiseAffine1D

__all__ = ['StribeckParams', 'stribeck', 'stribeck_scalar', 'stribeck_slope_scalar',
           'TABLE_C5_NAMES', 'table_c5']

TABLE_C5_NAMES = ('I', 'II', 'III', 'IV', 'V', 'VI', 'VII')


@dataclass(frozen=True)
class StribeckParams:
    """Parameters of (C.11).

    Attributes
    ----------
    f_c : float
        Coulomb friction F_c [N], > 0.
    f_s : float
        Stiction F_s [N], > F_c.
    sigma : float
        Viscous coefficient [N s/m], > 0.
    chi : float
        Stribeck velocity [m/s], > 0.
    delta : float
        Stribeck shape exponent [1], != 0.
    gamma : float
        tanh steepness at the zero crossing [s/m], > 0.
    """

    f_c: float      # N
    f_s: float      # N
    sigma: float    # N s/m
    chi: float      # m/s
    delta: float    # 1
    gamma: float    # s/m

    def __post_init__(self) -> None:
        for name in ('f_c', 'f_s', 'sigma', 'chi', 'delta', 'gamma'):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f'StribeckParams: {name} is not finite ({value})')
        if self.f_c <= 0:
            raise ValueError(f'StribeckParams: f_c must be > 0, got {self.f_c}')
        if self.f_s <= self.f_c:
            raise ValueError(f'StribeckParams: f_s ({self.f_s}) must exceed f_c ({self.f_c})')
        if self.sigma <= 0:
            raise ValueError(f'StribeckParams: sigma must be > 0, got {self.sigma}')
        if self.chi <= 0:
            raise ValueError(f'StribeckParams: chi must be > 0, got {self.chi}')
        if self.delta == 0:
            raise ValueError('StribeckParams: delta must be non-zero')
        if self.gamma <= 0:
            raise ValueError(f'StribeckParams: gamma must be > 0, got {self.gamma}')

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        """``(f_c, f_s, sigma, chi, delta, gamma)``."""
        return (self.f_c, self.f_s, self.sigma, self.chi, self.delta, self.gamma)


def stribeck(v, p: StribeckParams):
    """Friction force (C.11) [N] at velocity ``v`` [m/s] (array in, array out)."""
    v = np.asarray(v, float)
    g = p.f_c + (p.f_s - p.f_c) * np.exp(-np.abs(v / p.chi) ** p.delta)
    return np.tanh(p.gamma * v) * g + p.sigma * v


def stribeck_scalar(v: float, f_c: float, f_s: float, sigma: float, chi: float,
                    delta: float, gamma: float) -> float:
    """Scalar (C.11) for the integrators' inner loop (no numpy)."""
    a = abs(v / chi)
    e = math.exp(-(a ** delta)) if a > 0.0 else (1.0 if delta > 0 else 0.0)
    return math.tanh(gamma * v) * (f_c + (f_s - f_c) * e) + sigma * v


def stribeck_slope_scalar(v: float, f_c: float, f_s: float, sigma: float, chi: float,
                          delta: float, gamma: float) -> float:
    """``df/dv`` of (C.11) [N s/m] at ``v`` (scalar), for the integrators' Jacobian."""
    th = math.tanh(gamma * v)
    a = abs(v / chi)
    if a > 0.0:
        ad = a ** delta
        e = math.exp(-ad)
        # d/dv exp(-|v/chi|^delta) = -e * delta * |v/chi|^delta / v
        de = -e * delta * ad / v
    else:
        e = 1.0 if delta > 0 else 0.0
        de = 0.0
    g = f_c + (f_s - f_c) * e
    return gamma * (1.0 - th * th) * g + th * (f_s - f_c) * de + sigma


def table_c5(k_iv: float = 1.833e4) -> PiecewiseAffine1D:
    """The linearised Stribeck friction of Table C.5, breaks where neighbouring lines meet.

    Parameters
    ----------
    k_iv : float
        Slope of cell IV [N s/m]. Printed as 1.833e3, which gives cells III and V negative
        width (see PARAMETERS.md); the default 1.833e4 assumes a dropped digit and yields
        ordered breaks at +-0.0066, +-0.0146, +-0.0543 m/s and a friction peak of ~121 N.
    """
    slopes = (1105.0, -0.254, -3867.0, k_iv, -3867.0, -0.819, 1105.0)
    offsets = (-30.7, -90.8, -147.0, 0.0, 147.0, 90.7, 30.7)
    return PiecewiseAffine1D.from_cells(slopes, offsets, TABLE_C5_NAMES)
