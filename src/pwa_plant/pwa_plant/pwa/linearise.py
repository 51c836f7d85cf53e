"""Cutting a nonlinearity into affine cells: tangent (2.18)-(2.21) and secant (2.22).

One variable (results are :class:`~pwa_plant.pwa.piecewise.PiecewiseAffine1D`):

- :func:`tangent_linearise` — tangents ``k = f'(v*)``, ``d = f(v*) - k v*`` (2.18)-(2.19) at
  chosen points; the breaks are where neighbouring tangents cross (as Tables C.4, C.5 print
  them), or midway between the points;
- :func:`secant_linearise` — lines through chosen points (2.22);
- :func:`secant_breakpoints` — beyond the thesis: the secant points chosen automatically,
  either the fewest cells whose worst-case error stays within ``max_error`` or, for
  ``n_cells``, the smallest achievable worst-case error (greedy cover at the bisected
  error level, which is optimal when a segment's error grows with its length);
- :func:`error_report` — the worst approximation error in every cell, and where.

Two variables (results are :class:`PiecewiseAffine2D`, cells as polygons ``G [v1; v2; 1] >= 0``):

- :func:`tangent_linearise_2d` — tangent planes (2.20)-(2.21) at the centres of a rectangular
  grid, one plane per rectangle (discontinuous at the grid lines in general);
- :func:`secant_linearise_2d` — the plane through the three corners of every triangle of a
  triangulated grid (continuous; the 2-D form of (2.22));
- :func:`error_report` works on both.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .piecewise import PiecewiseAffine1D

__all__ = ['tangent_linearise', 'secant_linearise', 'secant_breakpoints', 'error_report',
           'CellError', 'AffinePiece', 'PiecewiseAffine2D', 'tangent_linearise_2d',
           'secant_linearise_2d']


def _vec(f: Callable, v: np.ndarray) -> np.ndarray:
    """Evaluate ``f`` on an array, falling back to a loop for scalar-only callables."""
    try:
        out = np.asarray(f(v), dtype=float)
        if out.shape == v.shape:
            return out
    except (TypeError, ValueError):
        pass
    return np.array([float(f(x)) for x in v.ravel()]).reshape(v.shape)


def tangent_linearise(f: Callable, df: Callable, points: Sequence[float],
                      breaks: str = 'crossing', names: Sequence[str] = ()) -> PiecewiseAffine1D:
    """Tangents of ``f`` at ``points`` (2.18)-(2.19), one cell each.

    Parameters
    ----------
    f, df : callable
        The function and its derivative.
    points : increasing sequence of float
        Linearisation points ``v*``.
    breaks : {'crossing', 'midpoint'}
        ``'crossing'``: a break where neighbouring tangents meet (continuous result); it must
        lie between the two points, else ``ValueError`` names them. ``'midpoint'``: halfway.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 1 or p.size < 1 or not np.all(np.isfinite(p)) or np.any(np.diff(p) <= 0):
        raise ValueError(f'tangent_linearise: points must be finite and increasing, got {p}')
    k = np.array([float(df(v)) for v in p])
    d = np.array([float(f(v)) for v in p]) - k * p
    if not (np.all(np.isfinite(k)) and np.all(np.isfinite(d))):
        raise ValueError('tangent_linearise: f or df is not finite at a point')
    w = []
    for i in range(p.size - 1):
        if breaks == 'midpoint':
            w.append(0.5 * (p[i] + p[i + 1]))
            continue
        if breaks != 'crossing':
            raise ValueError(f"tangent_linearise: breaks must be 'crossing' or 'midpoint', "
                             f'got {breaks!r}')
        if k[i] == k[i + 1]:
            raise ValueError(f'tangent_linearise: tangents at {p[i]} and {p[i + 1]} are '
                             "parallel; use breaks='midpoint'")
        c = (d[i + 1] - d[i]) / (k[i] - k[i + 1])
        if not p[i] < c < p[i + 1]:
            raise ValueError(f'tangent_linearise: tangents at {p[i]} and {p[i + 1]} cross at '
                             f"{c:.6g}, outside the two points; use breaks='midpoint'")
        w.append(c)
    return PiecewiseAffine1D(tuple(w), tuple(k), tuple(d), tuple(names))


def secant_linearise(f: Callable, points: Sequence[float], extend: str = 'slope',
                     names: Sequence[str] = ()) -> PiecewiseAffine1D:
    """Secants of ``f`` through ``(points[i], f(points[i]))`` (2.22), ``len(points)-1`` cells."""
    p = np.asarray(points, dtype=float)
    return PiecewiseAffine1D.from_points(p, _vec(f, p), extend=extend, names=names)


def _segment_error(f: Callable, a: float, b: float, fa: float, fb: float, n: int = 65) -> float:
    v = np.linspace(a, b, n)
    r = _vec(f, v) - (fa + (fb - fa) * (v - a) / (b - a))
    i = int(np.argmax(np.abs(r)))
    best = abs(float(r[i]))
    if 0 < i < n - 1:
        # parabola through the three samples around the peak: evaluate at its vertex
        y0, y1, y2 = r[i - 1], r[i], r[i + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            s = float(np.clip(0.5 * (y0 - y2) / den, -1.0, 1.0))
            vs = v[i] + s * (v[1] - v[0])
            rs = float(f(vs)) - (fa + (fb - fa) * (vs - a) / (b - a))
            best = max(best, abs(rs))
    return best


def _greedy(f: Callable, lo: float, hi: float, eps: float, max_cells: int) -> list[float] | None:
    """Fewest secant points from lo to hi with every segment's error <= eps (None if > max)."""
    pts = [lo]
    a, fa = lo, float(f(lo))
    fhi = float(f(hi))
    width = (hi - lo) * 1e-9
    while True:
        # a last segment that fits up to rounding closes the cover (no sliver cell)
        if _segment_error(f, a, hi, fa, fhi) <= eps * (1 + 1e-6):
            pts.append(hi)
            return pts
        if len(pts) >= max_cells:
            return None
        left, right = a, hi   # error(left) <= eps < error(right)
        for _ in range(60):
            mid = 0.5 * (left + right)
            if _segment_error(f, a, mid, fa, float(f(mid))) <= eps:
                left = mid
            else:
                right = mid
            if right - left < width:
                break
        if left - a < width:
            return None   # eps too small to make progress
        a, fa = left, float(f(left))
        pts.append(a)


def secant_breakpoints(f: Callable, lo: float, hi: float, n_cells: int | None = None,
                       max_error: float | None = None, extend: str = 'slope',
                       max_cells: int = 200) -> PiecewiseAffine1D:
    """Secant linearisation of ``f`` on ``[lo, hi]`` with automatically chosen points.

    Give exactly one of

    - ``max_error``: the fewest cells whose worst-case error on ``[lo, hi]`` is at most it;
    - ``n_cells``: at most that many cells with the smallest worst-case error (the error level
      is bisected; the points are the greedy cover at that level).

    ``f`` should accept arrays (it is called on a grid of 65 points per segment; a
    scalar-only ``f`` works, slower). The end points are always ``lo`` and ``hi``.
    """
    if (n_cells is None) == (max_error is None):
        raise ValueError('secant_breakpoints: give exactly one of n_cells and max_error')
    lo, hi = float(lo), float(hi)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(f'secant_breakpoints: need finite lo < hi, got lo={lo}, hi={hi}')
    if max_error is not None:
        if not max_error > 0:
            raise ValueError(f'secant_breakpoints: max_error must be > 0, got {max_error}')
        pts = _greedy(f, lo, hi, float(max_error), max_cells)
        if pts is None:
            raise ValueError(f'secant_breakpoints: max_error {max_error} needs more than '
                             f'{max_cells} cells')
        return secant_linearise(f, pts, extend=extend)
    n = int(n_cells)
    if n < 1:
        raise ValueError(f'secant_breakpoints: n_cells must be >= 1, got {n_cells}')
    e_hi = _segment_error(f, lo, hi, float(f(lo)), float(f(hi)), n=513)
    if e_hi == 0.0 or n == 1:
        return secant_linearise(f, [lo, hi], extend=extend)
    e_lo = 0.0
    best = [lo, hi]
    for _ in range(50):
        eps = 0.5 * (e_lo + e_hi)
        pts = _greedy(f, lo, hi, eps, n)
        if pts is None:
            e_lo = eps
        else:
            e_hi, best = eps, pts
        if e_hi - e_lo < 1e-6 * e_hi:
            break
    return secant_linearise(f, best, extend=extend)


@dataclass(frozen=True)
class CellError:
    """Worst absolute error of a PWA approximation in one cell.

    ``lo``/``hi`` are the cell's extent within the checked range (for 2-D cells, the bounding
    box corners); ``at`` is where the worst error is (a float, or ``(v1, v2)``).
    """

    name: str
    lo: float | tuple[float, float]
    hi: float | tuple[float, float]
    max_error: float
    at: float | tuple[float, float]


def _report_1d(f, pwa: PiecewiseAffine1D, lo: float, hi: float, n: int) -> list[CellError]:
    edges = np.r_[lo, [b for b in pwa.breaks if lo < b < hi], hi]
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        mid = 0.5 * (a + b)
        q = int(pwa.cell(mid))
        k, d = pwa.slopes[q], pwa.offsets[q]
        v = np.linspace(a, b, n)
        err = np.abs(_vec(f, v) - (k * v + d))
        i = int(np.argmax(err))
        at, e = float(v[i]), float(err[i])
        lo_i, hi_i = v[max(i - 1, 0)], v[min(i + 1, n - 1)]
        if hi_i > lo_i:
            res = minimize_scalar(lambda s, k=k, d=d: -abs(float(f(s)) - (k * s + d)),
                                  bounds=(lo_i, hi_i), method='bounded',
                                  options={'xatol': 1e-12 * max(1.0, abs(b - a))})
            if -res.fun > e:
                at, e = float(res.x), float(-res.fun)
        out.append(CellError(pwa.names[q], float(a), float(b), e, at))
    return out


def error_report(f: Callable, pwa, lo, hi, n: int = 2001) -> list[CellError]:
    """Worst absolute error ``|f - pwa|`` in every cell over the range ``[lo, hi]``.

    Parameters
    ----------
    f : callable
        The nonlinearity: ``f(v)`` (1-D) or ``f(v1, v2)`` (2-D), array-friendly preferably.
    pwa : PiecewiseAffine1D or PiecewiseAffine2D
    lo, hi : float (1-D) or pair of floats (2-D)
        The range checked.
    n : int
        Samples per cell (1-D, then refined by a bounded scalar search) or per axis of the
        range (2-D).

    Returns
    -------
    list of CellError, one per cell met in the range, left to right (1-D) or in cell order.
    """
    if isinstance(pwa, PiecewiseAffine1D):
        lo, hi = float(lo), float(hi)
        if not lo < hi:
            raise ValueError(f'error_report: need lo < hi, got {lo}, {hi}')
        return _report_1d(f, pwa, lo, hi, n)
    if isinstance(pwa, PiecewiseAffine2D):
        lo = np.asarray(lo, float)
        hi = np.asarray(hi, float)
        if lo.shape != (2,) or hi.shape != (2,) or np.any(lo >= hi):
            raise ValueError(f'error_report: 2-D range needs lo < hi per axis, got {lo}, {hi}')
        m = int(max(64, np.sqrt(n) * 8))
        g1, g2 = np.meshgrid(np.linspace(lo[0], hi[0], m), np.linspace(lo[1], hi[1], m),
                             indexing='ij')
        v1, v2 = g1.ravel(), g2.ravel()
        fv = np.asarray(f(v1, v2), dtype=float).reshape(-1)
        q = pwa.cell(v1, v2)
        out = []
        for i, piece in enumerate(pwa.pieces):
            sel = q == i
            if not np.any(sel):
                continue
            err = np.abs(fv[sel] - (piece.k[0] * v1[sel] + piece.k[1] * v2[sel] + piece.d))
            j = int(np.argmax(err))
            out.append(CellError(piece.name, (float(v1[sel].min()), float(v2[sel].min())),
                                 (float(v1[sel].max()), float(v2[sel].max())),
                                 float(err[j]), (float(v1[sel][j]), float(v2[sel][j]))))
        return out
    raise ValueError(f'error_report: pwa must be PiecewiseAffine1D or PiecewiseAffine2D, '
                     f'got {type(pwa).__name__}')


@dataclass(frozen=True)
class AffinePiece:
    """``k[0] v1 + k[1] v2 + d`` on the polygon ``G [v1; v2; 1] >= 0`` (G: (m, 3))."""

    name: str
    G: np.ndarray
    k: tuple[float, float]
    d: float


@dataclass(frozen=True)
class PiecewiseAffine2D:
    """A piecewise affine function of two variables over polygonal cells (2.21).

    ``cell(v1, v2)`` returns the first piece whose closed polygon holds the point, or -1
    outside all pieces; ``__call__`` evaluates (NaN outside).
    """

    pieces: tuple[AffinePiece, ...]

    def cell(self, v1, v2) -> np.ndarray:
        v1 = np.asarray(v1, float)
        v2 = np.asarray(v2, float)
        out = np.full(np.broadcast(v1, v2).shape, -1, dtype=int)
        for i in range(len(self.pieces) - 1, -1, -1):
            G = self.pieces[i].G
            inside = np.all(G[:, 0, None] * v1.ravel() + G[:, 1, None] * v2.ravel()
                            + G[:, 2, None] >= -1e-12, axis=0).reshape(out.shape)
            out[inside] = i
        return out

    def __call__(self, v1, v2):
        v1 = np.asarray(v1, float)
        v2 = np.asarray(v2, float)
        q = self.cell(v1, v2)
        k = np.array([[p.k[0], p.k[1], p.d] for p in self.pieces] + [[np.nan] * 3])
        kq = k[q]
        return kq[..., 0] * v1 + kq[..., 1] * v2 + kq[..., 2]

    def max_jump(self, n: int = 50) -> float:
        """Largest difference between two pieces on their shared edges (``n`` samples/edge)."""
        worst = 0.0
        for a, pa in enumerate(self.pieces):
            verts = _vertices(pa.G)
            for row in pa.G:
                on = [p for p in verts if abs(row[:2] @ p + row[2]) < 1e-9]
                if len(on) < 2:
                    continue
                p0, p1 = on[0], on[-1]
                s = np.linspace(0.0, 1.0, n)
                pts = p0[:, None] + (p1 - p0)[:, None] * s
                va = pa.k[0] * pts[0] + pa.k[1] * pts[1] + pa.d
                for b, pb in enumerate(self.pieces):
                    if b == a:
                        continue
                    inb = np.all(pb.G[:, :2] @ pts + pb.G[:, 2:3] >= -1e-9, axis=0)
                    if np.any(inb):
                        vb = pb.k[0] * pts[0, inb] + pb.k[1] * pts[1, inb] + pb.d
                        worst = max(worst, float(np.max(np.abs(va[inb] - vb))))
        return worst


def _vertices(G: np.ndarray) -> list[np.ndarray]:
    """Corners of the bounded polygon ``G [v; 1] >= 0``."""
    out = []
    for i in range(len(G)):
        for j in range(i + 1, len(G)):
            M = G[[i, j], :2]
            if abs(np.linalg.det(M)) < 1e-14:
                continue
            p = np.linalg.solve(M, -G[[i, j], 2])
            if np.all(G[:, :2] @ p + G[:, 2] >= -1e-9) and \
                    not any(np.allclose(p, q) for q in out):
                out.append(p)
    return out


def _grid(v1: Sequence[float], v2: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(v1, float)
    b = np.asarray(v2, float)
    for name, g in (('v1', a), ('v2', b)):
        if g.ndim != 1 or g.size < 2 or not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0):
            raise ValueError(f'grid {name} must be >= 2 finite increasing values, got {g}')
    return a, b


def _rect(a0, a1, b0, b1) -> np.ndarray:
    return np.array([[1.0, 0.0, -a0], [-1.0, 0.0, a1], [0.0, 1.0, -b0], [0.0, -1.0, b1]])


def tangent_linearise_2d(f: Callable, grad: Callable, v1: Sequence[float],
                         v2: Sequence[float]) -> PiecewiseAffine2D:
    """Tangent planes (2.20)-(2.21) at the centre of every rectangle of the grid ``v1 x v2``.

    ``grad(a, b)`` returns ``(df/dv1, df/dv2)``. Cell ``'i,j'`` is ``[v1[i], v1[i+1]] x
    [v2[j], v2[j+1]]``; the outer rectangles are not extended beyond the grid.
    """
    a, b = _grid(v1, v2)
    pieces = []
    for i in range(a.size - 1):
        for j in range(b.size - 1):
            ca, cb = 0.5 * (a[i] + a[i + 1]), 0.5 * (b[j] + b[j + 1])
            k1, k2 = (float(g) for g in grad(ca, cb))
            d = float(f(ca, cb)) - k1 * ca - k2 * cb
            pieces.append(AffinePiece(f'{i},{j}', _rect(a[i], a[i + 1], b[j], b[j + 1]),
                                      (k1, k2), d))
    return PiecewiseAffine2D(tuple(pieces))


def secant_linearise_2d(f: Callable, v1: Sequence[float],
                        v2: Sequence[float]) -> PiecewiseAffine2D:
    """Planes through the grid values on two triangles per rectangle (continuous).

    Rectangle ``(i, j)`` is split along its diagonal from ``(v1[i], v2[j])`` to
    ``(v1[i+1], v2[j+1])`` into triangles ``'i,j,lower'`` (below the diagonal) and
    ``'i,j,upper'``; each plane interpolates ``f`` at its three corners, so neighbouring
    pieces agree on shared edges and the result is continuous.
    """
    a, b = _grid(v1, v2)
    pieces = []
    for i in range(a.size - 1):
        for j in range(b.size - 1):
            x0, x1, y0, y1 = a[i], a[i + 1], b[j], b[j + 1]
            f00, f10, f01, f11 = (float(f(x, y)) for x, y in
                                  ((x0, y0), (x1, y0), (x0, y1), (x1, y1)))
            s = (y1 - y0) / (x1 - x0)
            # diagonal: v2 - y0 - s (v1 - x0) = 0; lower triangle has it <= 0
            diag = np.array([s, -1.0, y0 - s * x0])
            # lower: corners (x0,y0), (x1,y0), (x1,y1)
            k1 = (f10 - f00) / (x1 - x0)
            k2 = (f11 - f10) / (y1 - y0)
            G = np.vstack([diag, [0.0, 1.0, -y0], [-1.0, 0.0, x1]])
            pieces.append(AffinePiece(f'{i},{j},lower', G, (k1, k2), f00 - k1 * x0 - k2 * y0))
            # upper: corners (x0,y0), (x0,y1), (x1,y1)
            k2u = (f01 - f00) / (y1 - y0)
            k1u = (f11 - f01) / (x1 - x0)
            Gu = np.vstack([-diag, [1.0, 0.0, -x0], [0.0, -1.0, y1]])
            pieces.append(AffinePiece(f'{i},{j},upper', Gu, (k1u, k2u),
                                      f00 - k1u * x0 - k2u * y0))
    return PiecewiseAffine2D(tuple(pieces))
