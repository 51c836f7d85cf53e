"""Piecewise affine functions of one variable: the building block of every PWA model here.

A :class:`PiecewiseAffine1D` is ``f(v) = k[i] * v + d[i]`` on cell ``i``, the cells being
``(-inf, w[0])``, ``[w[0], w[1])``, ..., ``[w[-1], inf)``. This is how the thesis prints its
linearised characteristics: the dead-zone (Table C.4), the Stribeck friction (Table C.5), the
flow coefficients (Tables C.6-C.9) and the tunnel diode (Table B.6).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ['PiecewiseAffine1D']


@dataclass(frozen=True)
class PiecewiseAffine1D:
    """``f(v) = k[i] v + d[i]`` for ``breaks[i-1] <= v < breaks[i]``.

    Parameters
    ----------
    breaks : sequence of float, length N-1, strictly increasing
        Cell boundaries.
    slopes, offsets : sequence of float, length N
        ``k`` and ``d`` of each cell, left to right.
    names : sequence of str, optional
        Cell labels (the thesis' Roman numerals), for reports and errors.
    """

    breaks: tuple[float, ...]
    slopes: tuple[float, ...]
    offsets: tuple[float, ...]
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        b = tuple(float(v) for v in self.breaks)
        k = tuple(float(v) for v in self.slopes)
        d = tuple(float(v) for v in self.offsets)
        object.__setattr__(self, 'breaks', b)
        object.__setattr__(self, 'slopes', k)
        object.__setattr__(self, 'offsets', d)
        names = tuple(self.names) or tuple(f'cell {i}' for i in range(len(k)))
        object.__setattr__(self, 'names', names)
        if len(k) != len(d) or len(k) != len(b) + 1:
            raise ValueError(f'PiecewiseAffine1D: {len(k)} slopes, {len(d)} offsets and '
                             f'{len(b)} breaks; need N slopes, N offsets, N-1 breaks')
        if len(names) != len(k):
            raise ValueError(f'PiecewiseAffine1D: {len(names)} names for {len(k)} cells')
        for i, value in enumerate(b + k + d):
            if not np.isfinite(value):
                raise ValueError(f'PiecewiseAffine1D: non-finite coefficient at index {i}')
        for i in range(len(b) - 1):
            if not b[i] < b[i + 1]:
                raise ValueError(
                    f'PiecewiseAffine1D: breaks out of order between {names[i + 1]} '
                    f'({b[i]}) and {names[i + 2]} ({b[i + 1]})')
        object.__setattr__(self, '_b', np.asarray(b))
        object.__setattr__(self, '_k', np.asarray(k))
        object.__setattr__(self, '_d', np.asarray(d))

    @classmethod
    def from_points(cls, points: Sequence[float], values: Sequence[float],
                    extend: str = 'slope', names: Sequence[str] = ()) -> PiecewiseAffine1D:
        """Secant interpolation (2.22) through ``(points[j], values[j])``.

        ``extend='slope'`` continues the first and last segment beyond the end points;
        ``extend='flat'`` holds the end values (two extra constant cells).
        """
        p = np.asarray(points, float)
        v = np.asarray(values, float)
        if p.ndim != 1 or p.shape != v.shape or p.size < 2:
            raise ValueError('from_points: need two or more points and as many values')
        if np.any(np.diff(p) <= 0):
            raise ValueError('from_points: points must be strictly increasing')
        k = np.diff(v) / np.diff(p)
        d = v[:-1] - k * p[:-1]
        breaks = p[1:-1]
        if extend == 'flat':
            k = np.concatenate([[0.0], k, [0.0]])
            d = np.concatenate([[v[0]], d, [v[-1]]])
            breaks = p
        elif extend != 'slope':
            raise ValueError(f"from_points: extend must be 'slope' or 'flat', got {extend!r}")
        return cls(tuple(breaks), tuple(k), tuple(d), tuple(names))

    @property
    def n_cells(self) -> int:
        return len(self.slopes)

    def cell(self, v):
        """Index of the cell holding ``v`` (array in, array out)."""
        return np.searchsorted(self._b, v, side='right')

    def __call__(self, v):
        i = self.cell(v)
        return self._k[i] * v + self._d[i]

    def slope(self, v):
        """Slope of the active cell at ``v``."""
        return self._k[self.cell(v)]

    def jumps(self) -> np.ndarray:
        """``f(w+) - f(w-)`` at every break: zero for a continuous function."""
        b = self._b
        return (self._k[1:] * b + self._d[1:]) - (self._k[:-1] * b + self._d[:-1])

    def max_jump(self) -> tuple[float, float]:
        """Largest absolute jump and the break where it occurs ``(jump, w)``."""
        if not self.breaks:
            return 0.0, float('nan')
        j = self.jumps()
        i = int(np.argmax(np.abs(j)))
        return float(abs(j[i])), float(self._b[i])

    def with_offsets(self, offsets: Sequence[float]) -> PiecewiseAffine1D:
        """The same cells with other offsets (e.g. after fixing a misprint)."""
        return PiecewiseAffine1D(self.breaks, self.slopes, tuple(offsets), self.names)

    @classmethod
    def from_cells(cls, slopes: Sequence[float], offsets: Sequence[float],
                   names: Sequence[str] = ()) -> PiecewiseAffine1D:
        """Cells given only by their lines, breaks at the crossings of neighbours.

        This is how Tables C.4 and C.5 print their characteristics: each cell's line, the
        breaks being where one line meets the next. Neighbouring lines must cross, and in
        increasing order; otherwise a cell would have negative width.
        """
        k = np.asarray(slopes, float)
        d = np.asarray(offsets, float)
        names = tuple(names) or tuple(f'cell {i}' for i in range(len(k)))
        breaks = []
        for i in range(len(k) - 1):
            if k[i] == k[i + 1]:
                raise ValueError(f'from_cells: {names[i]} and {names[i + 1]} are parallel '
                                 '(no break between them)')
            breaks.append((d[i + 1] - d[i]) / (k[i] - k[i + 1]))
        for i in range(len(breaks) - 1):
            if not breaks[i] < breaks[i + 1]:
                raise ValueError(
                    f'from_cells: cell {names[i + 1]} has negative width: its left break '
                    f'{breaks[i]:.6g} lies beyond its right break {breaks[i + 1]:.6g}')
        return cls(tuple(breaks), tuple(k), tuple(d), names)
