"""PWA systems (1.16): polyhedral cells over state and input, each with affine dynamics.

A :class:`Cell` ``C_q`` is the polyhedron ``{z = [x; u] : G_q [x; u; 1] >= 0}`` (every entry
non-negative, as (B.20)) with the dynamics and output

    x_dot = A_q x + B_q u + f_q,        y = C_q x + D_q u + g_q.

A :class:`PWASystem` is a list of cells of equal dimensions. Besides evaluating the vector
field it runs the checks a user needs before trusting a partition:

- :meth:`PWASystem.check_partition`: the cells cover a declared box ``domain`` and their
  interiors do not overlap (holes by sampling, overlaps exactly by linear programming);
- :meth:`PWASystem.continuity`: the largest jump of the vector field where two cells meet,
  and where it is (exact: the jump is affine, its maximum over the shared face is an LP);
- :meth:`PWASystem.extended_A` (1.22), :meth:`PWASystem.cell_bounding` (1.23)-(1.24) and
  :meth:`PWASystem.continuity_matrices` (1.25)-(1.26): the matrices of the piecewise
  quadratic Lyapunov analysis (1.27)-(1.29).

:func:`slab_cells` builds the cell matrices of a partition along one coordinate, as the
thesis' (B.21)-(B.26) for the tunnel diode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linprog

__all__ = ['Cell', 'PWASystem', 'PartitionReport', 'ContinuityReport', 'slab_cells',
           'grid_system', 'Equilibrium', 'equilibria', 'shift_to_equilibrium',
           'polytope_vertices']

_TOL = 1e-9


def _matrix(name: str, what: str, value, shape: tuple[int, int] | None = None) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.ndim == 0:
        a = a.reshape(1, 1)
    if a.ndim != 2:
        raise ValueError(f'cell {name!r}: {what} must be a matrix, got {a.ndim} dimensions')
    if shape is not None and a.shape != shape:
        raise ValueError(f'cell {name!r}: {what} has shape {a.shape}, expected {shape}')
    if not np.all(np.isfinite(a)):
        i, j = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f'cell {name!r}: {what}[{i}, {j}] is not finite ({a[i, j]})')
    return a


def _vector(name: str, what: str, value, n: int) -> np.ndarray:
    v = np.array(value, dtype=float).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f'cell {name!r}: {what} has {v.size} entries, expected {n}')
    if not np.all(np.isfinite(v)):
        i = int(np.argwhere(~np.isfinite(v))[0, 0])
        raise ValueError(f'cell {name!r}: {what}[{i}] is not finite ({v[i]})')
    return v


@dataclass(frozen=True, eq=False)
class Cell:
    """One cell ``C_q = {[x; u] : G [x; u; 1] >= 0}`` with affine dynamics and output.

    Parameters
    ----------
    name : str
        Label used in every report and error (the thesis' Roman numerals).
    G : array (m, n_x + n_u + 1)
        Cell matrix over ``[x; u; 1]`` as (B.20); ``m = 0`` rows is the whole space.
    A : array (n_x, n_x)
    B : array (n_x, n_u)
        A 1-D array of length ``n_x`` is one input column; ``None`` means no input.
    f : array (n_x,)
        Affine term.
    C, D, g : arrays (n_y, n_x), (n_y, n_u), (n_y,), optional
        Output; ``C=None`` means ``y = x``.
    """

    name: str
    G: np.ndarray
    A: np.ndarray
    B: np.ndarray | None
    f: np.ndarray
    C: np.ndarray | None = None
    D: np.ndarray | None = None
    g: np.ndarray | None = None
    n_x: int = field(init=False)
    n_u: int = field(init=False)

    def __post_init__(self) -> None:
        name = str(self.name)
        object.__setattr__(self, 'name', name)
        A = _matrix(name, 'A', self.A)
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f'cell {name!r}: A has shape {A.shape}, must be square')
        if self.B is None:
            B = np.zeros((n, 0))
        else:
            B = np.array(self.B, dtype=float)
            if B.ndim == 1:
                B = B.reshape(-1, 1)
            B = _matrix(name, 'B', B)
            if B.shape[0] != n:
                raise ValueError(f'cell {name!r}: B has {B.shape[0]} rows, A has {n}')
        m = B.shape[1]
        f = _vector(name, 'f', self.f, n)
        G = np.array(self.G, dtype=float)
        if G.size == 0:
            G = np.zeros((0, n + m + 1))
        if G.ndim == 1:
            G = G.reshape(1, -1)
        G = _matrix(name, 'G', G)
        if G.shape[1] != n + m + 1:
            raise ValueError(f'cell {name!r}: G has {G.shape[1]} columns, expected '
                             f'n_x + n_u + 1 = {n} + {m} + 1 = {n + m + 1} (over [x; u; 1])')
        if self.C is None:
            C = np.eye(n)
        else:
            C = np.array(self.C, dtype=float)
            if C.ndim == 1:
                C = C.reshape(1, -1)
            C = _matrix(name, 'C', C)
            if C.shape[1] != n:
                raise ValueError(f'cell {name!r}: C has {C.shape[1]} columns, A has {n}')
        p = C.shape[0]
        if self.D is None:
            D = np.zeros((p, m))
        else:
            D = np.array(self.D, dtype=float)
            D = _matrix(name, 'D', D.reshape(p, -1) if D.ndim < 2 else D, (p, m))
        g = np.zeros(p) if self.g is None else _vector(name, 'g', self.g, p)
        for key, val in (('A', A), ('B', B), ('f', f), ('G', G), ('C', C), ('D', D), ('g', g)):
            val.setflags(write=False)
            object.__setattr__(self, key, val)
        object.__setattr__(self, 'n_x', n)
        object.__setattr__(self, 'n_u', m)

    def faces(self, x, u) -> np.ndarray:
        """``G [x; u; 1]``: one entry per face, non-negative inside."""
        return self.G[:, :self.n_x] @ x + self.G[:, self.n_x:-1] @ u + self.G[:, -1]

    def contains(self, x, u, tol: float = _TOL) -> bool:
        """Whether ``[x; u]`` lies in the closed cell (faces >= -tol)."""
        return bool(np.all(self.faces(x, u) >= -tol))

    def rhs(self, x, u) -> np.ndarray:
        """``A x + B u + f``."""
        return self.A @ x + self.B @ u + self.f


@dataclass(frozen=True)
class PartitionReport:
    """Outcome of :meth:`PWASystem.check_partition`.

    ``holes``: sample points ``[x; u]`` that lie in no cell (at most ``max_listed``);
    ``overlaps``: ``(cell_a, cell_b, depth)`` pairs whose interiors meet, ``depth`` being the
    radius of the largest ball-like slack (LP value ``t``) common to both.
    """

    holes: tuple[tuple[float, ...], ...]
    n_holes: int
    n_samples: int
    overlaps: tuple[tuple[str, str, float], ...]

    @property
    def ok(self) -> bool:
        return self.n_holes == 0 and not self.overlaps

    def describe(self) -> str:
        parts = []
        if self.n_holes:
            parts.append(f'{self.n_holes} of {self.n_samples} samples lie in no cell, e.g. '
                         f'[x; u] = {list(self.holes[0])}')
        for a, b, depth in self.overlaps:
            parts.append(f'cells {a!r} and {b!r} overlap (common interior depth {depth:.3g})')
        return '; '.join(parts) or 'cells cover the domain without overlap'


@dataclass(frozen=True)
class ContinuityReport:
    """Outcome of :meth:`PWASystem.continuity`.

    ``max_jump`` is ``max |(A_a x + B_a u + f_a) - (A_b x + B_b u + f_b)|`` (max over state
    components) over every intersection of two cells; ``cells`` and ``where`` (a point
    ``[x; u]``) tell where it is attained; ``component`` is the state index. ``pairs`` lists
    ``(a, b, jump)`` for every pair of cells that meet.
    """

    max_jump: float
    cells: tuple[str, str] | None
    where: tuple[float, ...] | None
    component: int | None
    pairs: tuple[tuple[str, str, float], ...]


class PWASystem:
    """Piecewise affine system (1.16) over polyhedral cells of ``[x; u]``.

    Parameters
    ----------
    cells : sequence of Cell
        Names must be unique; every cell has ``n_x`` states and ``n_u`` inputs.
    n_x, n_u : int
    domain : sequence of (lo, hi) pairs, length ``n_x + n_u``, optional
        The box over ``[x; u]`` the cells are meant to cover; needed by the partition and
        continuity checks (LPs need bounds) and by :meth:`continuity_matrices`.
    """

    def __init__(self, cells: Sequence[Cell], n_x: int, n_u: int,
                 domain: Sequence[tuple[float, float]] | None = None) -> None:
        cells = tuple(cells)
        if not cells:
            raise ValueError('PWASystem: need at least one cell')
        if int(n_x) < 1 or int(n_u) < 0:
            raise ValueError(f'PWASystem: n_x = {n_x} must be >= 1 and n_u = {n_u} >= 0')
        seen = set()
        for c in cells:
            if not isinstance(c, Cell):
                raise ValueError(f'PWASystem: {c!r} is not a Cell')
            if c.name in seen:
                raise ValueError(f'PWASystem: two cells are named {c.name!r}')
            seen.add(c.name)
            if c.n_x != n_x:
                raise ValueError(f'cell {c.name!r}: A is {c.n_x}x{c.n_x}, system has n_x = {n_x}')
            if c.n_u != n_u:
                raise ValueError(f'cell {c.name!r}: B has {c.n_u} columns, system has '
                                 f'n_u = {n_u}')
        self.cells = cells
        self.n_x = int(n_x)
        self.n_u = int(n_u)
        self.names = tuple(c.name for c in cells)
        if domain is not None:
            d = np.array(domain, dtype=float)
            if d.shape != (n_x + n_u, 2):
                raise ValueError(f'PWASystem: domain must be {n_x + n_u} (lo, hi) pairs over '
                                 f'[x; u], got shape {d.shape}')
            for i, (lo, hi) in enumerate(d):
                if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                    raise ValueError(f'PWASystem: domain[{i}] = ({lo}, {hi}) is not a finite '
                                     'interval with lo < hi')
            domain = d
        self.domain = domain
        # stacked face matrices for a vectorised find_cell
        self._G_all = np.vstack([c.G for c in cells]) if any(c.G.shape[0] for c in cells) \
            else np.zeros((0, n_x + n_u + 1))
        self._rows = np.cumsum([0] + [c.G.shape[0] for c in cells])
        # grid structure (set by grid_system): ((index, breaks), ...) per split, the cells in
        # row-major order of the split cells; None for a general partition
        self.grid: tuple[tuple[int, np.ndarray], ...] | None = None
        self._box_cache: tuple | None | bool = False

    # ------------------------------------------------------------------ structure
    def boxes(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Every cell as a box ``lo <= [x; u] <= hi`` (arrays (N, n_z)), clipped to the
        domain (``+-inf`` without one), when every face is axis-aligned (one non-zero
        coefficient over ``[x; u]``, as for :func:`grid_system`); ``None`` otherwise.
        Empty cells (within the domain) have some ``lo > hi``."""
        if self._box_cache is not False:
            return self._box_cache
        nz = self.n_x + self.n_u
        N = len(self.cells)
        lo = np.full((N, nz), -np.inf)
        hi = np.full((N, nz), np.inf)
        if self.domain is not None:
            lo[:] = self.domain[:, 0]
            hi[:] = self.domain[:, 1]
        out: tuple | None = (lo, hi)
        for q, c in enumerate(self.cells):
            for row in c.G:
                nzs = np.flatnonzero(row[:-1])
                if nzs.size == 0:
                    if row[-1] < -_TOL:
                        lo[q, 0], hi[q, 0] = 1.0, 0.0     # infeasible row: empty cell
                    continue
                if nzs.size > 1:
                    out = None
                    break
                i = int(nzs[0])
                v = -row[-1] / row[i]
                if row[i] > 0:
                    lo[q, i] = max(lo[q, i], v)
                else:
                    hi[q, i] = min(hi[q, i], v)
            if out is None:
                break
        self._box_cache = out
        return out

    def candidates(self, x, u=None, tol: float = 1e-7) -> np.ndarray:
        """Indices of the cells that may hold ``[x; u]`` (a superset of :meth:`containing`),
        found without scanning the cells: by the grid index (a ``searchsorted`` per split)
        for grid systems, by one vectorised box test for axis-aligned cells, else all.
        ``tol`` is relative to the size of each coordinate (plus an absolute ``tol``)."""
        z = np.concatenate([self._x(x), self._u(u)])
        if self.grid is not None:
            ranges, shape = [], []
            for index, breaks in self.grid:
                v = z[index]
                s = tol * (1.0 + abs(v))
                a = int(np.searchsorted(breaks, v - s, side='right'))
                b = int(np.searchsorted(breaks, v + s, side='right'))
                ranges.append(np.arange(a, b + 1))
                shape.append(len(breaks) + 1)
            mesh = np.meshgrid(*ranges, indexing='ij')
            return np.ravel_multi_index([m.ravel() for m in mesh], shape)
        bx = self.boxes()
        if bx is not None:
            s = tol * (1.0 + np.abs(z))
            inside = np.all((bx[0] <= z + s) & (z - s <= bx[1]), axis=1)
            return np.flatnonzero(inside)
        return np.arange(len(self.cells))

    def in_domain(self, z, tol: float = 1e-9) -> bool:
        """Whether ``z = [x; u]`` lies in the declared domain (True without one)."""
        if self.domain is None:
            return True
        z = np.asarray(z, float)
        s = tol * (1.0 + np.abs(self.domain).max(axis=1))
        return bool(np.all((z >= self.domain[:, 0] - s) & (z <= self.domain[:, 1] + s)))

    # ------------------------------------------------------------------ evaluation
    def index(self, name: str) -> int:
        """Position of the cell called ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f'PWASystem: no cell named {name!r}; cells are '
                             f'{list(self.names)}') from None

    def _u(self, u) -> np.ndarray:
        if u is None:
            u = np.zeros(self.n_u)
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (self.n_u,):
            raise ValueError(f'PWASystem: u has {u.size} entries, system has n_u = {self.n_u}')
        return u

    def _x(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.shape != (self.n_x,):
            raise ValueError(f'PWASystem: x has {x.size} entries, system has n_x = {self.n_x}')
        return x

    def containing(self, x, u=None, tol: float = _TOL) -> list[int]:
        """Indices of every cell whose closure holds ``[x; u]``."""
        x, u = self._x(x), self._u(u)
        z1 = np.concatenate([x, u, [1.0]])
        return [int(q) for q in self.candidates(x, u, tol=max(tol, 1e-7))
                if np.all(self.cells[q].G @ z1 >= -tol)]

    def find_cell(self, x, u=None, tol: float = _TOL) -> int:
        """Index of the (first) cell holding ``[x; u]``.

        Raises
        ------
        ValueError
            If the point lies in no cell (outside the partition or in a hole).
        """
        qs = self.containing(x, u, tol)
        if not qs:
            raise ValueError(f'PWASystem: [x; u] = {list(np.r_[self._x(x), self._u(u)])} '
                             'lies in no cell')
        return qs[0]

    def rhs(self, x, u=None, q: int | None = None) -> np.ndarray:
        """Vector field ``A_q x + B_q u + f_q`` of the cell holding ``[x; u]`` (or of ``q``)."""
        x, u = self._x(x), self._u(u)
        c = self.cells[self.find_cell(x, u) if q is None else q]
        return c.rhs(x, u)

    def output(self, x, u=None, q: int | None = None) -> np.ndarray:
        """Output ``C_q x + D_q u + g_q`` of the cell holding ``[x; u]`` (or of ``q``)."""
        x, u = self._x(x), self._u(u)
        c = self.cells[self.find_cell(x, u) if q is None else q]
        return c.C @ x + c.D @ u + c.g

    # ------------------------------------------------------------------ checks
    def _need_domain(self, what: str) -> np.ndarray:
        if self.domain is None:
            raise ValueError(f'PWASystem.{what}: declare a domain (box over [x; u]) first')
        return self.domain

    def _lp(self, c_obj, G_list, t_var: bool):
        """Solve max c.z (+t) s.t. G z_ext >= t (or >= 0) for all G in G_list, z in domain."""
        dom = self._need_domain('check')
        nz = self.n_x + self.n_u
        rows, rhs = [], []
        for G in G_list:
            if G.shape[0] == 0:
                continue
            # G[:, :nz] z + G[:, -1] >= t  ->  -G z + t <= G[:, -1]
            a = -G[:, :nz]
            if t_var:
                a = np.hstack([a, np.ones((G.shape[0], 1))])
            rows.append(a)
            rhs.append(G[:, -1])
        bounds = [tuple(b) for b in dom]
        if t_var:
            bounds.append((None, 1.0))
        A_ub = np.vstack(rows) if rows else None
        b_ub = np.concatenate(rhs) if rhs else None
        res = linprog(-np.asarray(c_obj, float), A_ub=A_ub, b_ub=b_ub, bounds=bounds,
                      method='highs')
        return res

    def check_partition(self, n_samples: int = 20000, seed: int = 0,
                        max_listed: int = 10) -> PartitionReport:
        """Check that the cells cover ``domain`` and that no two interiors overlap.

        Holes are found by sampling (``n_samples`` uniform points plus the box corners), so
        a hole thinner than the sample spacing can be missed; overlaps are exact: for each
        pair of cells an LP maximises ``t`` with ``G_a z >= t``, ``G_b z >= t``, ``z`` in the
        domain, and a positive ``t`` means the interiors meet.
        """
        dom = self._need_domain('check_partition')
        nz = self.n_x + self.n_u
        if self.boxes() is not None:
            return self._check_partition_boxes(n_samples, seed, max_listed)
        rng = np.random.default_rng(seed)
        pts = dom[:, 0] + (dom[:, 1] - dom[:, 0]) * rng.random((n_samples, nz))
        corners = np.array(np.meshgrid(*dom, indexing='ij')).reshape(nz, -1).T
        pts = np.vstack([pts, corners])
        vals = np.hstack([pts, np.ones((len(pts), 1))]) @ self._G_all.T
        inside = np.zeros(len(pts), bool)
        r = self._rows
        for q in range(len(self.cells)):
            inside |= np.all(vals[:, r[q]:r[q + 1]] >= -1e-9, axis=1)
        holes = pts[~inside]
        overlaps = []
        boxes = [self._box(q) for q in range(len(self.cells))]
        for a in range(len(self.cells)):
            for b in range(a + 1, len(self.cells)):
                if boxes[a] is None or boxes[b] is None:
                    continue      # an empty cell overlaps nothing
                lo = np.maximum(boxes[a][0], boxes[b][0])
                hi = np.minimum(boxes[a][1], boxes[b][1])
                if np.any(hi - lo <= 1e-9 * (1 + np.abs(lo))):
                    continue      # bounding boxes only touch: interiors cannot meet
                Ga, Gb = self._scaled(a), self._scaled(b)
                res = self._lp(np.r_[np.zeros(nz), 1.0], [Ga, Gb], t_var=True)
                if res.status == 0 and -res.fun > 1e-7:
                    overlaps.append((self.names[a], self.names[b], float(-res.fun)))
        return PartitionReport(tuple(tuple(map(float, h)) for h in holes[:max_listed]),
                               int(len(holes)), int(len(pts)), tuple(overlaps))

    def _check_partition_boxes(self, n_samples: int, seed: int,
                               max_listed: int) -> PartitionReport:
        """:meth:`check_partition` for axis-aligned cells: overlaps exactly from the boxes
        (interiors meet iff every side of the intersection has positive length), holes by
        sampling tested against the boxes (a grid system covers by construction: then
        the samples only confirm it)."""
        dom = self.domain
        nz = self.n_x + self.n_u
        lo, hi = self.boxes()
        scale = 1e-9 * (1.0 + np.abs(dom).max(axis=1))
        rng = np.random.default_rng(seed)
        pts = dom[:, 0] + (dom[:, 1] - dom[:, 0]) * rng.random((n_samples, nz))
        corners = np.array(np.meshgrid(*dom, indexing='ij')).reshape(nz, -1).T
        pts = np.vstack([pts, corners])
        inside = np.zeros(len(pts), bool)
        if self.grid is not None:
            inside[:] = True         # the slabs of every split cover the line: no holes
        else:
            for q in range(len(self.cells)):
                inside |= np.all((pts >= lo[q] - scale) & (pts <= hi[q] + scale), axis=1)
        holes = pts[~inside]
        overlaps = []
        for a in range(len(self.cells) - 1):
            ilo = np.maximum(lo[a], lo[a + 1:])
            ihi = np.minimum(hi[a], hi[a + 1:])
            w = ihi - ilo
            # the LP depth of the general check: the largest t with every face slack >= t
            # (the domain bounds are no faces), capped at 1
            n_faces = (ilo > dom[:, 0] + scale).astype(int) + (ihi < dom[:, 1] - scale)
            per = np.where(n_faces == 2, 0.5 * w, np.where(n_faces == 1, w, np.inf))
            depth = np.minimum(per.min(axis=1), 1.0)
            for j in np.flatnonzero(np.all(w > scale, axis=1) & (depth > 1e-7)):
                b = a + 1 + int(j)
                overlaps.append((self.names[a], self.names[b], float(depth[j])))
        return PartitionReport(tuple(tuple(map(float, h)) for h in holes[:max_listed]),
                               int(len(holes)), int(len(pts)), tuple(overlaps))

    def _box(self, q: int):
        """Bounding box ``(lo, hi)`` of cell ``q`` within the domain (None if empty)."""
        nz = self.n_x + self.n_u
        lo, hi = np.empty(nz), np.empty(nz)
        G = self.cells[q].G
        for i in range(nz):
            c = np.zeros(nz)
            c[i] = 1.0
            r1 = self._lp(-c, [G], t_var=False)     # _lp maximises: -z_i -> min
            r2 = self._lp(c, [G], t_var=False)
            if r1.status != 0 or r2.status != 0:
                return None
            lo[i], hi[i] = r1.x[i], r2.x[i]
        return lo, hi

    def _scaled(self, q: int) -> np.ndarray:
        """Face rows of cell ``q`` normalised to unit normals over ``[x; u]``."""
        G = self.cells[q].G
        nrm = np.linalg.norm(G[:, :-1], axis=1)
        nrm[nrm == 0] = 1.0
        return G / nrm[:, None]

    def validate(self, n_samples: int = 20000) -> None:
        """Raise ``ValueError`` naming the cells if the partition has holes or overlaps."""
        rep = self.check_partition(n_samples=n_samples)
        if not rep.ok:
            raise ValueError(f'PWASystem: {rep.describe()}')

    def continuity(self) -> ContinuityReport:
        """Largest jump of the vector field across every intersection of two cells.

        The jump ``(A_a - A_b) x + (B_a - B_b) u + (f_a - f_b)`` is affine, so its largest
        absolute component over the (bounded) intersection is attained at a vertex: one LP
        per component and sign. Requires ``domain``.
        """
        nz = self.n_x + self.n_u
        if self.boxes() is not None:
            self._need_domain('continuity')
            return self._continuity_boxes()
        best = (0.0, None, None, None)
        pairs = []
        # bounding boxes (2 n_z LPs per cell) rule out most pairs before their own LPs
        boxes = [self._box(q) for q in range(len(self.cells))]
        dom = self.domain
        slack = 1e-7 * (1.0 + np.abs(dom).max(axis=1))
        for a in range(len(self.cells)):
            for b in range(a + 1, len(self.cells)):
                if boxes[a] is None or boxes[b] is None or \
                        np.any(np.minimum(boxes[a][1], boxes[b][1])
                               < np.maximum(boxes[a][0], boxes[b][0]) - slack):
                    continue
                ca, cb = self.cells[a], self.cells[b]
                feas = self._lp(np.zeros(nz), [ca.G, cb.G], t_var=False)
                if feas.status != 0:
                    continue
                J = np.hstack([ca.A - cb.A, ca.B - cb.B])
                j0 = ca.f - cb.f
                worst = (0.0, None, None)
                for i in range(self.n_x):
                    for sgn in (1.0, -1.0):
                        res = self._lp(sgn * J[i], [ca.G, cb.G], t_var=False)
                        if res.status != 0:
                            continue
                        val = abs(J[i] @ res.x + j0[i])
                        if val > worst[0]:
                            worst = (val, res.x, i)
                if worst[1] is None:
                    worst = (float(np.max(np.abs(J @ feas.x + j0))) if self.n_x else 0.0,
                             feas.x, int(np.argmax(np.abs(J @ feas.x + j0))))
                pairs.append((ca.name, cb.name, float(worst[0])))
                if worst[0] >= best[0]:
                    best = (float(worst[0]), (ca.name, cb.name),
                            tuple(map(float, worst[1])), int(worst[2]))
        return ContinuityReport(best[0], best[1], best[2], best[3], tuple(pairs))

    def _continuity_boxes(self) -> ContinuityReport:
        """:meth:`continuity` for axis-aligned cells, without LPs: two cells meet where
        their boxes intersect (a box), and the largest ``|J_i z + j_i|`` of the affine jump
        over a box ``c +- r`` is ``|J_i c + j_i| + |J_i| r``, vectorised over all pairs."""
        lo, hi = self.boxes()
        N = len(self.cells)
        scale = 1e-9 * (1.0 + np.abs(self.domain).max(axis=1))
        AB = np.array([np.hstack([c.A, c.B]) for c in self.cells])        # (N, n_x, n_z)
        F = np.array([c.f for c in self.cells])                           # (N, n_x)
        nonempty = np.all(hi >= lo - scale, axis=1)
        best = (0.0, None, None, None)
        pairs = []
        for a in range(N - 1):
            if not nonempty[a]:
                continue
            ilo = np.maximum(lo[a], lo[a + 1:])
            ihi = np.minimum(hi[a], hi[a + 1:])
            meet = np.flatnonzero(np.all(ihi >= ilo - scale, axis=1) & nonempty[a + 1:])
            if not meet.size:
                continue
            b = a + 1 + meet
            ilo, ihi = ilo[meet], np.maximum(ihi[meet], ilo[meet])
            c = 0.5 * (ilo + ihi)
            r = 0.5 * (ihi - ilo)
            J = AB[a][None] - AB[b]                                       # (k, n_x, n_z)
            j0 = F[a][None] - F[b]
            mid = np.einsum('kij,kj->ki', J, c) + j0
            spread = np.einsum('kij,kj->ki', np.abs(J), r)
            worst = np.abs(mid) + spread                                  # (k, n_x)
            comp = worst.argmax(axis=1)
            val = worst[np.arange(len(b)), comp]
            for k, bb in enumerate(b):
                pairs.append((self.names[a], self.names[bb], float(val[k])))
            k = int(np.argmax(val))
            if val[k] >= best[0]:
                i = int(comp[k])
                sgn = np.sign(mid[k, i]) or 1.0
                where = c[k] + sgn * np.sign(J[k, i]) * r[k]
                best = (float(val[k]), (self.names[a], self.names[b[k]]),
                        tuple(map(float, where)), i)
        return ContinuityReport(best[0], best[1], best[2], best[3], tuple(pairs))

    # ------------------------------------------------------------------ Lyapunov matrices
    def extended_A(self, q: int, u=None) -> np.ndarray:
        """``Ā_q = [[A_q, f_q + B_q u], [0, 0]]`` of (1.22), shape ``(n_x+1, n_x+1)``.

        With ``u`` (a constant input, default 0 for ``n_u = 0`` systems) folded into the affine
        term, ``d/dt [x; 1] = Ā_q [x; 1]`` inside cell ``q``.
        """
        c = self.cells[q]
        if u is None and self.n_u and np.any(c.B):
            raise ValueError(f'cell {c.name!r}: B is non-zero; pass the constant input u '
                             'to fold into the affine term')
        u = self._u(u)
        Ab = np.zeros((self.n_x + 1, self.n_x + 1))
        Ab[:-1, :-1] = c.A
        Ab[:-1, -1] = c.f + c.B @ u
        return Ab

    def contains_origin(self, q: int, u=None, tol: float = _TOL) -> bool:
        """Whether cell ``q`` holds ``x = 0`` (the set ``I_0`` of (1.24))."""
        return self.cells[q].contains(np.zeros(self.n_x), self._u(u), tol)

    def cell_bounding(self, q: int, u=None) -> np.ndarray:
        """Cell bounding matrix ``Ē_q = [E_q, e_q]`` of (1.23), shape ``(m_q, n_x+1)``.

        ``Ē_q [x; 1] >= 0`` (entry-wise) for every ``x`` in cell ``q`` (at input ``u``; the
        input columns of ``G_q`` are folded into the last column). For a cell of ``I_0``
        (it holds the origin) (1.24) asks ``e_q = 0``: only the homogeneous rows of ``G_q``
        (those with zero offset) are kept, which still bound the cell, only less tightly,
        so ``E_q`` is then ``(m'_q, n_x+1)`` with a zero last column, possibly ``m'_q = 0``.
        Used in (1.28)-(1.29) as ``Ē_q^T U_q Ē_q`` with ``U_q >= 0`` entry-wise.
        """
        c = self.cells[q]
        Gu = c.G[:, self.n_x:-1]
        if u is None and np.any(Gu):
            raise ValueError(f'cell {c.name!r}: G depends on the input; pass u')
        u = self._u(u)
        E = np.hstack([c.G[:, :self.n_x], (c.G[:, -1] + Gu @ u)[:, None]])
        if self.contains_origin(q, u):
            E = E[np.abs(E[:, -1]) <= _TOL]
            E[:, -1] = 0.0
        return E

    def continuity_matrices(self, u=None) -> list[np.ndarray]:
        """Continuity matrices ``F̄_q = [F_q, f̂_q]`` of (1.25)-(1.26), one per cell.

        Each ``F̄_q`` has shape ``(n_x + K, n_x + 1)`` (``K`` equal for all cells) and
        ``F̄_q [x; 1] = F̄_r [x; 1]`` wherever cells ``q`` and ``r`` meet, so a piecewise
        quadratic ``L(x) = [x;1]^T F̄_q^T T F̄_q [x;1]`` (1.27) is continuous. Construction:
        the first ``n_x`` rows are ``[I, 0]`` (the state itself); then one row per distinct
        face hyperplane ``h [x; 1] = 0`` that no cell straddles: the row is the affine
        piece, on cell ``q``, of the continuous function ``max(0, h [x; 1]) - max(0, h_0)``
        (``h_0`` its value at the origin), so ``f̂_q = 0`` for every cell holding the origin
        (1.26). Hyperplanes that cut through some cell are left out (the function would not
        be affine there), which only restricts the Lyapunov functions, never breaks
        (1.25). Thesis (B.28)-(B.31) uses one hand-made row instead; any row of ours is a
        valid row there too. Requires ``domain`` (to decide sides by LP).
        """
        self._need_domain('continuity_matrices')
        u = self._u(u)
        nx = self.n_x
        hyper = []
        for c in self.cells:
            Gu = c.G[:, nx:-1]
            for row, rowu in zip(c.G, Gu):
                h = np.r_[row[:nx], row[-1] + rowu @ u]
                nrm = np.linalg.norm(h[:-1])
                if nrm < _TOL:
                    continue
                h = h / nrm
                # orient: first non-zero normal entry positive, so h and -h coincide
                if h[np.flatnonzero(np.abs(h[:-1]) > _TOL)[0]] < 0:
                    h = -h
                if not any(np.allclose(h, k, atol=1e-9) for k in hyper):
                    hyper.append(h)
        rows_per_cell: list[list[np.ndarray]] = [[] for _ in self.cells]
        ranges = self._ranges_on_cells(np.array(hyper).reshape(-1, nx + 1), u)
        for k, h in enumerate(hyper):
            sides = []
            for q in range(len(self.cells)):
                lo, hi = ranges[q](k)
                if lo >= -1e-9:
                    sides.append(1)
                elif hi <= 1e-9:
                    sides.append(0)
                else:
                    sides = None
                    break
            if sides is None:
                continue
            h0 = max(0.0, h[-1])
            for q, s in enumerate(sides):
                rows_per_cell[q].append(h - np.r_[np.zeros(nx), h0] if s
                                        else np.r_[np.zeros(nx), -h0])
        out = []
        for q in range(len(self.cells)):
            F = np.vstack([np.hstack([np.eye(nx), np.zeros((nx, 1))]), *rows_per_cell[q]]) \
                if rows_per_cell[q] else np.hstack([np.eye(nx), np.zeros((nx, 1))])
            out.append(F)
        return out

    def continuity_matrices_error(self, F: Sequence[np.ndarray], u=None) -> tuple[float, tuple]:
        """Largest ``|F̄_q [x; 1] - F̄_r [x; 1]|`` over every intersection of two cells.

        Checks any set of continuity matrices (1.25), ours or printed ones such as
        (B.28)-(B.31); zero (to rounding) means they are valid. Returns ``(error, (q_name,
        r_name))``. Exact: the difference is affine, its maximum over the bounded
        intersection an LP per row and sign. Requires ``domain``.
        """
        self._need_domain('continuity_matrices_error')
        u = self._u(u)
        nx = self.n_x
        F = [np.asarray(f, dtype=float) for f in F]
        if len(F) != len(self.cells):
            raise ValueError(f'continuity_matrices_error: {len(F)} matrices for '
                             f'{len(self.cells)} cells')
        for c, f in zip(self.cells, F):
            if f.ndim != 2 or f.shape[1] != nx + 1 or f.shape[0] != F[0].shape[0]:
                raise ValueError(f'cell {c.name!r}: continuity matrix has shape {f.shape}, '
                                 f'expected ({F[0].shape[0]}, {nx + 1})')
        dom = self.domain[:nx]
        worst, where = 0.0, None
        for a in range(len(self.cells)):
            for b in range(a + 1, len(self.cells)):
                Es = [np.hstack([c.G[:, :nx], (c.G[:, -1] + c.G[:, nx:-1] @ u)[:, None]])
                      for c in (self.cells[a], self.cells[b])]
                E = np.vstack(Es)
                kw = dict(A_ub=-E[:, :nx] if len(E) else None,
                          b_ub=E[:, -1] if len(E) else None,
                          bounds=[tuple(r) for r in dom], method='highs')
                if linprog(np.zeros(nx), **kw).status != 0:
                    continue
                D = F[a] - F[b]
                for row in D:
                    for sgn in (1.0, -1.0):
                        res = linprog(-sgn * row[:nx], **kw)
                        if res.status == 0:
                            val = abs(row[:nx] @ res.x + row[-1])
                            if val > worst:
                                worst, where = float(val), (self.names[a], self.names[b])
        return worst, where

    def _ranges_on_cells(self, H: np.ndarray, u: np.ndarray) -> list:
        """Per cell, a function ``k -> (min, max)`` of ``H[k] [x; 1]`` over the cell.

        A cell with an interior has its vertices enumerated once (one LP for an interior
        point, then qhull), so each hyperplane costs a matrix product, not two LPs: the
        continuity matrices of a closed loop with hundreds of non-box cells and as many
        hyperplanes took minutes of LPs. Box cells, flat cells and 1-D systems use
        :meth:`_range_on_cell`.
        """
        out: list = []
        for q in range(len(self.cells)):
            V = None if self.boxes() is not None else self._cell_vertices(q, u)
            if V is None:
                out.append(lambda k, q=q: self._range_on_cell(q, H[k], u))
            elif V.size == 0:
                out.append(lambda k: (0.0, 0.0))   # empty at this input: either side will do
            else:
                vals = V @ H[:, :-1].T + H[:, -1]
                lo, hi = vals.min(axis=0), vals.max(axis=0)
                out.append(lambda k, lo=lo, hi=hi: (float(lo[k]), float(hi[k])))
        return out

    def _cell_vertices(self, q: int, u: np.ndarray) -> np.ndarray | None:
        """Vertices ``(k, n_x)`` of cell ``q`` (at input ``u``) within the domain
        (:func:`polytope_vertices`)."""
        nx = self.n_x
        c = self.cells[q]
        E = np.hstack([c.G[:, :nx], (c.G[:, -1] + c.G[:, nx:-1] @ u)[:, None]])
        return polytope_vertices(E, self.domain[:nx])

    def _range_on_cell(self, q: int, h: np.ndarray, u: np.ndarray) -> tuple[float, float]:
        """min and max of ``h [x; 1]`` over cell ``q`` (at input ``u``) within the domain."""
        nx = self.n_x
        bx = self.boxes()
        if bx is not None:
            lo, hi = bx[0][q], bx[1][q]
            s = 1e-9 * (1.0 + np.abs(u))
            if np.any(lo > hi) or np.any(u < lo[nx:] - s) or np.any(u > hi[nx:] + s):
                return 0.0, 0.0     # empty cell at this input: either side will do
            hx = h[:-1]
            return (float(h[-1] + np.minimum(hx * lo[:nx], hx * hi[:nx]).sum()),
                    float(h[-1] + np.maximum(hx * lo[:nx], hx * hi[:nx]).sum()))
        c = self.cells[q]
        dom = self.domain[:nx]
        E = np.hstack([c.G[:, :nx], (c.G[:, -1] + c.G[:, nx:-1] @ u)[:, None]])
        kw = dict(A_ub=-E[:, :nx] if len(E) else None, b_ub=E[:, -1] if len(E) else None,
                  bounds=[tuple(b) for b in dom], method='highs')
        lo = linprog(h[:-1], **kw)
        hi = linprog(-h[:-1], **kw)
        if lo.status != 0 or hi.status != 0:
            return 0.0, 0.0  # empty cell at this input: either side will do
        return float(lo.fun + h[-1]), float(-hi.fun + h[-1])


def polytope_vertices(E: np.ndarray, bounds: np.ndarray) -> np.ndarray | None:
    """Vertices ``(k, n)`` of ``{x : E[:, :n] x + E[:, n] >= 0, lo <= x <= hi}``.

    ``bounds`` is ``(n, 2)`` (finite). One LP (the Chebyshev centre: the largest ball
    inside) and qhull's halfspace intersection. Returns an empty ``(0, n)`` array when the
    set is empty, and None when the vertices cannot be had (no interior, ``n < 2``, unbounded
    bounds, a qhull failure): then the caller uses LPs.
    """
    from scipy.spatial import HalfspaceIntersection, QhullError

    E = np.asarray(E, float)
    dom = np.asarray(bounds, float)
    n = dom.shape[0]
    if n < 2 or not np.all(np.isfinite(dom)):
        return None
    # qhull's form [a, b]: a x + b <= 0
    H = np.vstack([-E.reshape(-1, n + 1), np.hstack([np.eye(n), -dom[:, 1:]]),
                   np.hstack([-np.eye(n), dom[:, :1]])])
    nrm = np.linalg.norm(H[:, :-1], axis=1)
    flat = nrm < _TOL
    if np.any(H[flat, -1] > _TOL):
        return np.zeros((0, n))               # a row 0 >= positive: empty
    H = H[~flat] / nrm[~flat, None]
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.hstack([H[:, :-1], np.ones((len(H), 1))]),
                  b_ub=-H[:, -1], bounds=[(None, None)] * n + [(0.0, None)], method='highs')
    if res.status == 2:
        return np.zeros((0, n))               # infeasible: empty
    if res.status != 0 or res.x[-1] < 1e-7 * (1.0 + float(np.max(np.abs(dom)))):
        return None                           # no interior: LPs decide
    try:
        return HalfspaceIntersection(H, res.x[:n]).intersections
    except (QhullError, ValueError):
        return None


def slab_cells(breaks: Sequence[float], index: int, n_z: int) -> list[np.ndarray]:
    """Cell matrices ``G`` of slabs ``breaks[i-1] <= z[index] <= breaks[i]``, as (B.21)-(B.26).

    Parameters
    ----------
    breaks : increasing sequence of float, length N-1
    index : int
        Which entry of ``z = [x; u]`` the slabs cut.
    n_z : int
        ``n_x + n_u``; the matrices have ``n_z + 1`` columns.

    Returns
    -------
    list of N arrays: the first is ``[-e_index, w_0]`` (one row), inner ones two rows
    ``[e_index, -w_{i-1}]`` and ``[-e_index, w_i]``, the last ``[e_index, -w_{N-2}]``.
    """
    w = [float(b) for b in breaks]
    if any(not np.isfinite(v) for v in w) or any(a >= b for a, b in zip(w, w[1:])):
        raise ValueError(f'slab_cells: breaks {w} must be finite and strictly increasing')
    if not 0 <= index < n_z:
        raise ValueError(f'slab_cells: index {index} outside [x; u] of size {n_z}')
    e = np.zeros(n_z + 1)
    e[index] = 1.0

    def lower(wv):   # z >= wv
        r = e.copy()
        r[-1] = -wv
        return r

    def upper(wv):   # z <= wv
        r = -e.copy()
        r[-1] = wv
        return r

    if not w:
        return [np.zeros((0, n_z + 1))]
    out = [upper(w[0])[None, :]]
    for a, b in zip(w, w[1:]):
        out.append(np.vstack([lower(a), upper(b)]))
    out.append(lower(w[-1])[None, :])
    return out


def grid_system(splits: Sequence[tuple[int, object]], n_x: int, n_u: int, dynamics,
                domain: Sequence[tuple[float, float]] | None = None) -> PWASystem:
    """A PWA system on the grid of slabs cut along several entries of ``z = [x; u]``.

    This is how the thesis' models are assembled: each nonlinearity is cut in one variable
    (the dead-zone in ``u``, Table C.4; the friction in the velocity, Table C.5; the diode in
    ``x1``, Table B.6), and the cells of the model are the combinations.

    Parameters
    ----------
    splits : sequence of ``(index, cuts)``
        ``index`` the entry of ``[x; u]`` that is cut; ``cuts`` a
        :class:`~pwa_plant.pwa.piecewise.PiecewiseAffine1D` (its breaks and names are used)
        or an increasing sequence of breaks.
    n_x, n_u : int
    dynamics : callable ``dynamics(idx) -> (A, B, f)`` or ``(A, B, f, C, D, g)``
        ``idx`` is the tuple of cell indices, one per split (left to right).
    domain : optional box over ``[x; u]``

    Returns
    -------
    PWASystem whose cells are named by joining the split cells' names with ``'|'``.
    """
    from itertools import product

    from .piecewise import PiecewiseAffine1D

    n_z = n_x + n_u
    per_split = []
    grid = []
    for index, cuts in splits:
        if isinstance(cuts, PiecewiseAffine1D):
            breaks, names = cuts.breaks, cuts.names
        else:
            breaks = tuple(float(b) for b in cuts)
            names = tuple(str(i) for i in range(len(breaks) + 1))
        if not 0 <= int(index) < n_z:
            raise ValueError(f'grid_system: split index {index} outside [x; u] of size {n_z}')
        per_split.append((names, slab_cells(breaks, int(index), n_z)))
        grid.append((int(index), np.asarray(breaks, dtype=float)))
    cells = []
    for idx in product(*[range(len(G)) for _, G in per_split]):
        G = np.vstack([per_split[j][1][i] for j, i in enumerate(idx)])
        name = '|'.join(per_split[j][0][i] for j, i in enumerate(idx))
        dyn = dynamics(idx)
        if len(dyn) not in (3, 6):
            raise ValueError(f'grid_system: dynamics{idx} must return (A, B, f) or '
                             f'(A, B, f, C, D, g), got {len(dyn)} items')
        cells.append(Cell(name, G, *dyn))
    system = PWASystem(cells, n_x, n_u, domain=domain)
    system.grid = tuple(grid)
    return system


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium ``A_q x + B_q u + f_q = 0`` lying in its own cell ``q``."""

    cell: str
    index: int
    x: tuple[float, ...]
    eigenvalues: tuple[complex, ...]
    stable: bool                    # every eigenvalue of A_q in the open left half-plane


def equilibria(system: PWASystem, u=None) -> list[Equilibrium]:
    """Every equilibrium of ``system`` at the constant input ``u`` that lies in its cell.

    In each cell with an invertible ``A_q``, ``x = -A_q^-1 (B_q u + f_q)`` is solved and kept
    when the cell (closed, relative tolerance 1e-9 per face) holds ``[x; u]``; cells with
    singular ``A_q`` are skipped; a point on a face shared by several cells is listed once
    (first cell). Local stability is that of ``A_q`` (meaningful for an interior point).
    """
    u = system._u(u)
    out = []
    for q, c in enumerate(system.cells):
        try:
            x = np.linalg.solve(c.A, -(c.B @ u + c.f))
        except np.linalg.LinAlgError:
            continue
        x = x + 0.0      # no signed zeros in reports
        if any(np.allclose(x, e.x, rtol=1e-9, atol=1e-12) for e in out):
            continue     # the same point on a face shared by several cells: listed once
        z1 = np.concatenate([x, u, [1.0]])
        # per face: relative to the size of the terms it sums (states of mixed units)
        tol = 1e-9 * (np.abs(c.G) @ np.abs(z1)) + 1e-300
        if np.all(c.G @ z1 >= -tol):
            ev = np.linalg.eigvals(c.A)
            out.append(Equilibrium(c.name, q, tuple(map(float, x)),
                                   tuple(complex(e) for e in ev), bool(np.all(ev.real < 0))))
    return out


def shift_to_equilibrium(system: PWASystem, x_star, domain=None, *, u=None) -> PWASystem:
    """``system`` at the constant input ``u`` in coordinates ``z = x - x_star``, autonomous.

    The input is folded into the affine terms (``f + B u``) and the faces (``G`` offsets),
    every cell keeps ``A``, its affine term becomes ``A x* + B u + f`` (set exactly to zero
    in the cells holding ``x*`` when it is zero to rounding) and its faces move with the
    origin: the form :func:`pwa_controller.design.lmi.pwq_lyapunov` asks for. ``domain``
    (absolute state coordinates, ``n_x`` pairs; default the state part of the system's)
    is shifted too. The grid index is kept.
    """
    u = system._u(u)
    nx = system.n_x
    xs = np.asarray(x_star, float).reshape(-1)
    if xs.shape != (nx,):
        raise ValueError(f'shift_to_equilibrium: x_star has {xs.size} entries, system has '
                         f'n_x = {nx}')
    home = system.containing(xs, u)
    cells = []
    for q, c in enumerate(system.cells):
        G = np.hstack([c.G[:, :nx], (c.G[:, -1] + c.G[:, nx:-1] @ u)[:, None]])
        G[:, -1] = G[:, -1] + G[:, :nx] @ xs
        f = c.A @ xs + c.B @ u + c.f
        if q in home and np.max(np.abs(f)) <= 1e-9 * (1.0 + np.max(np.abs(c.A @ xs))):
            f = np.zeros_like(f)
        cells.append(Cell(c.name, G, c.A, None, f, c.C, None, c.C @ xs + c.D @ u + c.g))
    dom = system.domain[:nx] if domain is None and system.domain is not None else domain
    if dom is not None:
        dom = [(lo - x, hi - x) for (lo, hi), x in zip(np.asarray(dom, float), xs)]
    out = PWASystem(cells, nx, 0, domain=dom)
    if system.grid is not None and all(i < nx for i, _ in system.grid):
        out.grid = tuple((i, b - xs[i]) for i, b in system.grid)
    return out
