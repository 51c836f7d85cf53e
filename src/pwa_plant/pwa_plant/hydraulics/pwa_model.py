"""Piecewise affine flow coefficients of the PWA model, (C.17)-(C.21), Tables C.6-C.9.

``C_q(P) = K sqrt(0.5 (P_S - P))`` (C.18) and ``C_qp(P) = K / (4 sqrt(0.5 (P_S - P)))``
(C.19, for ``z = 1``) are cut into five secant cells (C.20), (C.21) over the signed load
pressure ``P = sign(z) P_L`` in ``[0, P_S]``; beyond the ends the outer lines continue.

Breakpoints. Reading the printed Table C.6/C.7 cells (first run, whose ``d_o`` of cell I puts
its mean supply at 96.6 bar) as a chain of secants, neighbouring lines cross at
``P/P_S ~ 0.50, 0.80, 0.95, 0.97``: cells that narrow geometrically towards the supply
pressure, where the square root bends hardest. We use ``P/P_S = 0.5, 0.8, 0.95, 0.97`` and
end the last ``C_q`` cell exactly at ``P_S`` (so the stall pressure, ``C_q = 0`` at
``P = P_S``, is that of the reduced model: what a hard-stop contact settles to); the last
``C_qp`` cell ends at ``0.995 P_S`` since ``C_qp`` is unbounded at ``P_S``.

Table C.8 (``k_n``). As printed, neighbouring ``C_qp`` lines of the first run cross at 5.3,
7.9, 9.3 and 9.4 bar, a tenth of the ``C_q`` crossings (48, 77, 92, 93.5 bar); read with
``E-16`` instead of ``E-15`` they cross where the ``C_q`` cells do, and cells I-III agree
with the secants regenerated here to ~15 %. We take that as a misprinted exponent
(``table_c6_c9`` in :mod:`studies` sets both side by side).

How the flow is formed. ``C_q(P_L)`` is already the exact flow gain at every load pressure
up to the secant error, so adding ``C_qp P_L`` as (C.17) prints would count the pressure
dependence twice (and (C.19) drops the minus sign of ``dQ_L/dP_L``). The PWA model therefore
uses ``Q_L = C_q(sign(z) P_L) z`` by default, and (C.17) literally with ``include_cqp=True``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pwa_plant.pwa import PiecewiseAffine1D

__all__ = ['PWAFlow', 'BREAK_FRACTIONS', 'cq_exact', 'cqp_exact', 'flow_cells']

BREAK_FRACTIONS = (0.5, 0.8, 0.95, 0.97)   # of P_S, see the module docstring
CELL_NAMES = ('I', 'II', 'III', 'IV', 'V')


def cq_exact(p, K: float, P_S: float):
    """(C.18) for ``z > 0``: ``K sqrt(0.5 (P_S - p))`` [m^3/s], 0 beyond ``P_S``."""
    p = np.asarray(p, float)
    return K * np.sqrt(np.maximum(0.5 * (P_S - p), 0.0))


def cqp_exact(p, K: float, P_S: float):
    """(C.19) for ``z = 1``: ``K / (4 sqrt(0.5 (P_S - p)))`` [m^3/(s Pa)]."""
    p = np.asarray(p, float)
    return K / (4.0 * np.sqrt(0.5 * (P_S - p)))


def flow_cells(K: float, P_S: float, fractions: Sequence[float] = BREAK_FRACTIONS,
               cqp_end: float = 0.995) -> tuple[PiecewiseAffine1D, PiecewiseAffine1D]:
    """Secant cells of ``C_q`` and ``C_qp`` for supply ``P_S`` (Tables C.6-C.9).

    Returns
    -------
    (cq, cqp) : PiecewiseAffine1D
        ``k_o, d_o`` are ``cq.slopes, cq.offsets``; ``k_n, d_n`` are ``cqp``'s.
    """
    fr = [float(f) for f in fractions]
    if any(not 0 < f < 1 for f in fr) or any(b <= a for a, b in zip(fr, fr[1:])):
        raise ValueError(f'flow_cells: fractions must be increasing in (0, 1), got {fr}')
    if not fr[-1] < cqp_end < 1:
        raise ValueError(f'flow_cells: cqp_end must lie in ({fr[-1]}, 1), got {cqp_end}')
    pts = np.array([0.0, *fr, 1.0]) * P_S
    cq = PiecewiseAffine1D.from_points(pts, cq_exact(pts, K, P_S), names=CELL_NAMES)
    pts_n = np.array([0.0, *fr, cqp_end]) * P_S
    cqp = PiecewiseAffine1D.from_points(pts_n, cqp_exact(pts_n, K, P_S), names=CELL_NAMES)
    return cq, cqp


@dataclass(frozen=True)
class PWAFlow:
    """The load flow of the PWA model, ``Q_L(z, P_L)``.

    Attributes
    ----------
    cq, cqp : PiecewiseAffine1D
        (C.20), (C.21) cells over the signed load pressure [Pa].
    include_cqp : bool
        Add the ``C_qp P_L`` term of (C.17) as printed (see the module docstring).
    signed : bool
        Evaluate the cells at ``sign(z) P_L`` as (C.18) implies (default). ``False`` reads
        (C.20) literally, ``C_q(P_L)`` for either sign of ``z``: retraction then sees the
        cells mirrored, which makes the model drift (see ``fig-c10``).
    """

    cq: PiecewiseAffine1D
    cqp: PiecewiseAffine1D
    include_cqp: bool = False
    signed: bool = True

    @classmethod
    def for_supply(cls, params, P_S: float | None = None, include_cqp: bool = False,
                   fractions: Sequence[float] = BREAK_FRACTIONS,
                   signed: bool = True) -> PWAFlow:
        """Cells for ``params.K`` at supply ``P_S`` (default ``params.P_S``)."""
        P_S = params.P_S if P_S is None else float(P_S)
        if not (math.isfinite(P_S) and P_S > 0):
            raise ValueError(f'PWAFlow.for_supply: P_S must be > 0, got {P_S}')
        cq, cqp = flow_cells(params.K, P_S, fractions)
        return cls(cq, cqp, include_cqp, signed)

    def __post_init__(self) -> None:
        object.__setattr__(self, '_cb', self.cq.breaks)
        object.__setattr__(self, '_ck', self.cq.slopes)
        object.__setattr__(self, '_cd', self.cq.offsets)
        object.__setattr__(self, '_nb', self.cqp.breaks)
        object.__setattr__(self, '_nk', self.cqp.slopes)
        object.__setattr__(self, '_nd', self.cqp.offsets)

    def flow(self, z: float, p_l: float) -> float:
        """``Q_L`` [m^3/s] for opening ``z`` and load pressure ``p_l`` [Pa] (scalar)."""
        pt = p_l if (z > 0.0 or not self.signed) else -p_l
        i = _cell(self._cb, pt)
        q = z * (self._ck[i] * pt + self._cd[i])
        if self.include_cqp:
            n = _cell(self._nb, pt)
            q += (self._nk[n] * pt + self._nd[n]) * z * p_l
        return q

    def dq_dp(self, z: float, p_l: float) -> float:
        """``dQ_L/dP_L`` [m^3/(s Pa)] in the active cell (scalar)."""
        sg = 1.0 if (z > 0.0 or not self.signed) else -1.0
        pt = sg * p_l
        i = _cell(self._cb, pt)
        d = z * sg * self._ck[i]
        if self.include_cqp:
            n = _cell(self._nb, pt)
            d += (self._nk[n] * pt + self._nd[n]) * z + self._nk[n] * sg * z * p_l
        return d


def _cell(breaks: tuple[float, ...], v: float) -> int:
    i = 0
    for b in breaks:
        if v < b:
            return i
        i += 1
    return i
