"""Stribeck friction of the piston (C.11)/(E.11).

Its linearisation (Table C.5, (C.22)) lives in the parameter YAML (``stribeck_k_w``,
``stribeck_d_w``) and is read as ``HydraulicParams.stribeck_linearised``.

``f(v) = tanh(gamma v) (F_c + (F_s - F_c) exp(-|v/chi|**delta)) + sigma v``, positive with
the velocity, opposing the motion in ``m x_dd = ... - f(x_dot)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['StribeckParams', 'stribeck', 'TABLE_C5_NAMES']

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
