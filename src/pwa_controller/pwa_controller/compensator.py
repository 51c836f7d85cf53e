"""Static dead-zone compensator (Chapter 3.3, (D.5), (E.23)).

The compensator is the linearised dead-zone "mirrored over a unity gradient": each of the three
inner cells of the dead-zone ``g(u) = k_g u + d_g`` (Table C.4 cells II, III, IV) is inverted
to ``u = (u_c - d_g) / k_g``, and the breaks of the three-cell map
``u_f = gamma(u_c) = k_a u_c + d_a`` are where neighbouring inverted lines meet. The creep
slope of the middle cell (k_g > 0) gives the steep, finite middle slope 1/k_g of (E.23); the
saturation cells (k_g = 0) cannot be inverted and are left out, as the thesis says.

It is built from the plant's own dead-zone description (``params.deadzone`` of
``pwa_plant.hydraulics``), so a change there changes both the plant and the compensator.
"""

from __future__ import annotations

import math

import numpy as np

from pwa_plant.pwa import PiecewiseAffine1D

__all__ = ['DeadZoneCompensator']


class DeadZoneCompensator:
    """Inverse of the linearised dead-zone: ``u_f = k_a u_c + d_a``, three cells.

    Parameters
    ----------
    deadzone : pwa_plant.hydraulics.DeadZone or PiecewiseAffine1D
        The dead-zone description; a ``DeadZone`` is read through its ``linearised``
        attribute (the Table C.4 cells). The cell that holds ``u = 0`` and its two
        neighbours are inverted.

    Raises
    ------
    ValueError
        If the characteristic has no cell on each side of the zero cell, or one of the three
        cells has a zero or non-finite slope (not invertible).
    """

    def __init__(self, deadzone) -> None:
        pwa = getattr(deadzone, 'linearised', deadzone)
        if pwa is not deadzone and callable(pwa) and not isinstance(pwa, PiecewiseAffine1D):
            pwa = pwa()
        if not isinstance(pwa, PiecewiseAffine1D):
            raise ValueError('DeadZoneCompensator: need a DeadZone (with .linearised) or a '
                             f'PiecewiseAffine1D, got {type(deadzone).__name__}')
        c = int(pwa.cell(0.0))
        if c < 1 or c > pwa.n_cells - 2:
            raise ValueError('DeadZoneCompensator: the dead-zone needs a cell on each side of '
                             f'the cell at u = 0 ({pwa.names[c]}); it has {pwa.n_cells} cells')
        slopes, offsets, names = [], [], []
        for i in (c - 1, c, c + 1):
            k, d = pwa.slopes[i], pwa.offsets[i]
            if not (math.isfinite(k) and k > 0.0):
                raise ValueError(f'DeadZoneCompensator: dead-zone cell {pwa.names[i]} has '
                                 f'slope {k}; need a finite positive slope to invert it')
            slopes.append(1.0 / k)
            offsets.append(-d / k)
            names.append(f'inverse of {pwa.names[i]}')
        self.deadzone = pwa
        self.map = PiecewiseAffine1D.from_cells(slopes, offsets, names)
        self._lo, self._hi = self.map.breaks
        self._k = self.map.slopes
        self._d = self.map.offsets

    @property
    def breaks(self) -> tuple[float, float]:
        """Cell boundaries of the compensator in ``u_c``."""
        return self._lo, self._hi

    def __call__(self, u_c: float) -> float:
        """Compensated command ``u_f`` for one control value ``u_c`` (Python float);
        ``ValueError`` for NaN or +-inf (a NaN would otherwise fall into the last cell)."""
        if not math.isfinite(u_c):
            raise ValueError(f'DeadZoneCompensator: u_c = {u_c!r} is not finite')
        if u_c < self._lo:
            return self._k[0] * u_c + self._d[0]
        if u_c < self._hi:
            return self._k[1] * u_c + self._d[1]
        return self._k[2] * u_c + self._d[2]

    def apply(self, u_c) -> np.ndarray:
        """Vectorised :meth:`__call__`."""
        return self.map(np.asarray(u_c, float))
