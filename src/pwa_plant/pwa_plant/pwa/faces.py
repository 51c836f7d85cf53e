"""Faces of the cells and the choice of the next cell (the PWA simulation's geometry).

Each cell's face rows with unit normals plus the rows of the declared domain it
reaches (:func:`_scaled_faces`), the tolerances of face values, leaving the domain
(:func:`_leaves_domain`, :func:`_input_outside`) and :func:`next_cell`: the cell to
continue in after a crossing, among the candidates of the grid index
(:meth:`~pwa_plant.pwa.system.PWASystem.candidates`), no scan of all cells.
Part of :mod:`.simulate` (see its docstring).
"""

from __future__ import annotations

import numpy as np

from .system import PWASystem

__all__ = ['next_cell']


def _scaled_faces(system: PWASystem):
    """Per cell ``(Gx, Gu, g0)``: its face rows with unit normals over ``[x; u]``, followed
    by the rows of the declared state domain that the cell reaches (all ``2 n_x`` of them
    for a cell that is not a box), so that leaving the domain is a face crossing found like
    any other. Cached on the system; :func:`_domain_mask` tells which rows are the domain's."""
    cached = getattr(system, '_faces_cache', None)
    if cached is not None:
        return cached[0]
    nx = system.n_x
    nz = nx + system.n_u
    dom = system.domain
    bx = system.boxes() if dom is not None else None
    out, masks = [], []
    for q, c in enumerate(system.cells):
        G = c.G
        nrm = np.linalg.norm(G[:, :-1], axis=1)
        nrm[nrm == 0] = 1.0
        Gs = G / nrm[:, None]
        extra = []
        if dom is not None:
            for i in range(nx):
                lo, hi = dom[i]
                # a box cell strictly inside the domain on this side needs no domain row
                if bx is None or not bx[0][q, i] > lo:
                    r = np.zeros(nz + 1)
                    r[i], r[-1] = 1.0, -lo
                    extra.append(r)
                if bx is None or not bx[1][q, i] < hi:
                    r = np.zeros(nz + 1)
                    r[i], r[-1] = -1.0, hi
                    extra.append(r)
        if extra:
            Gs = np.vstack([Gs, extra])
        mask = np.zeros(len(Gs), bool)
        mask[len(G):] = True
        out.append((np.ascontiguousarray(Gs[:, :nx]), np.ascontiguousarray(Gs[:, nx:-1]),
                    Gs[:, -1].copy()))
        masks.append(mask)
    system._faces_cache = (out, masks)
    return out


def _domain_mask(system: PWASystem) -> list[np.ndarray]:
    """Per cell, which rows of :func:`_scaled_faces` are the declared domain's."""
    _scaled_faces(system)
    return system._faces_cache[1]


def _leaves_domain(system: PWASystem, faces, q: int, x, u) -> bool:
    """Whether the flow of cell ``q`` at ``x`` (on or beyond a domain row) heads out of the
    declared domain: some domain row of the cell is at or below its tolerance and its rate
    is negative (or the point is already clearly outside)."""
    mask = _domain_mask(system)[q]
    if not mask.any():
        return False
    Gx, Gu, g0 = faces[q]
    c0 = Gu @ u + g0
    vals = (Gx @ x + c0)[mask]
    tol = 1e-7 * (np.abs(c0[mask]) + np.abs(Gx[mask]) @ np.abs(x) + 1e-7) + 1e-300
    if np.any(vals < -1e3 * tol):
        return True
    rates = Gx[mask] @ system.cells[q].rhs(x, u)
    return bool(np.any((vals <= tol) & (rates < 0.0)))


def _input_outside(system: PWASystem, u) -> str:
    """'' when the held input lies in the domain's input range, else a phrase naming it."""
    dom = system.domain
    if dom is None or not system.n_u:
        return ''
    lo, hi = dom[system.n_x:, 0], dom[system.n_x:, 1]
    s = 1e-9 * (1.0 + np.abs(dom[system.n_x:]).max(axis=1))
    bad = np.flatnonzero((u < lo - s) | (u > hi + s))
    if not bad.size:
        return ''
    i = int(bad[0])
    return f'input u[{i}] = {u[i]:.6g} outside the domain [{lo[i]:.6g}, {hi[i]:.6g}]'


def _tolerance(Gx, x, c0, rel: float = 1e-9) -> np.ndarray:
    """Tolerance of each face value ``Gx x + c0``: ``rel`` times the size of the terms it sums
    (so a face in m/s is not swamped by a state in Pa, and states near 0 work), plus a
    rounding floor of ``1e-7 max|x|`` for a component computed from larger ones."""
    ax = np.abs(x)
    return rel * (np.abs(c0) + np.abs(Gx) @ ax + 1e-7 * np.max(ax, initial=0.0)) + 1e-300


def _fmt(v) -> str:
    return '[' + ', '.join(f'{float(a):.12g}' for a in np.ravel(v)) + ']'


def _stack(system: PWASystem, faces):
    """All cells' (unit-normal) face rows stacked, cached on the system."""
    st = getattr(system, '_face_stack', None)
    if st is None:
        sizes = np.array([len(g0) for _, _, g0 in faces])
        starts = np.r_[0, np.cumsum(sizes)[:-1]]
        nx, nu = system.n_x, system.n_u
        GX = np.vstack([f[0] for f in faces]) if sizes.sum() else np.zeros((0, nx))
        GU = np.vstack([f[1] for f in faces]) if sizes.sum() else np.zeros((0, nu))
        G0 = np.concatenate([f[2] for f in faces]) if sizes.sum() else np.zeros(0)
        st = (GX, GU, G0, starts, sizes)
        system._face_stack = st
    return st


def next_cell(system: PWASystem, faces, x: np.ndarray, u: np.ndarray,
              exclude: int | None, slack_time: float = 0.0) -> tuple[int | None, str]:
    """Cell to continue in from the face point ``x`` (not ``exclude``).

    Returns ``(q, '')`` for a cell holding ``x`` whose field points into it (on every
    active face of that cell), or ``(None, 'sliding')`` if cells hold ``x`` but every field
    points out, or ``(None, 'left_domain')`` if no cell holds ``x``. ``slack_time`` is the
    time resolution of the crossing: faces are loosened by the distance the exiting flow
    covers in that time.
    """
    v_exit = system.cells[exclude].rhs(x, u) if exclude is not None else None
    cand = system.candidates(x, u, tol=1e-6)
    holders = []
    ax = np.abs(x)
    if len(cand) < len(faces):
        # grid index or box test: only the cells that may hold x are evaluated
        for q in cand.tolist():
            if q == exclude:
                continue
            Gx, Gu, g0 = faces[q]
            c0 = Gu @ u + g0
            vals = Gx @ x + c0
            tol = 1e-7 * (np.abs(c0) + np.abs(Gx) @ ax + 1e-7 * np.max(ax, initial=0.0)) \
                + 1e-300
            if v_exit is not None and slack_time:
                tol = tol + 4.0 * np.abs(Gx @ v_exit) * slack_time
            if (vals >= -tol).all():
                holders.append((q, vals, tol))
    else:
        GX, GU, G0, starts, sizes = _stack(system, faces)
        aGX = getattr(system, '_face_stack_abs', None)
        if aGX is None or aGX.shape != GX.shape:
            aGX = system._face_stack_abs = np.abs(GX)
        c0 = GU @ u + G0
        vals = GX @ x + c0
        tol = 1e-7 * (np.abs(c0) + aGX @ ax + 1e-7 * np.max(ax, initial=0.0)) + 1e-300
        if v_exit is not None and slack_time:
            tol = tol + 4.0 * np.abs(GX @ v_exit) * slack_time
        ok = vals >= -tol
        for q in range(len(faces)):
            if q == exclude:
                continue
            a, k = starts[q], sizes[q]
            if k == 0 or ok[a:a + k].all():
                holders.append((q, vals[a:a + k], tol[a:a + k]))
    if not holders:
        return None, 'left_domain'
    first = None
    for q, vals, tol in holders:
        c = system.cells[q]
        v = c.rhs(x, u)
        active = vals <= tol
        Ga = faces[q][0][active]
        rates = Ga @ v
        scale = 1e-12 * (1.0 + np.abs(Ga) @ np.abs(v))
        if not np.all(rates >= -scale):
            continue
        # a face the flow only grazes (rate 0, e.g. at rest on a break) decides by the
        # second derivative, d2/dt2 (g x) = g A v with the input held: a cell the flow
        # curves out of at once is passed over (it would be left at tau = 0, over and over)
        graze = np.abs(rates) <= scale
        if not graze.any():
            return q, ''
        acc = Ga[graze] @ (c.A @ v)
        if np.all(acc >= -1e-12 * (1.0 + np.abs(Ga[graze]) @ np.abs(c.A @ v))):
            return q, ''
        if first is None:
            first = q
    if first is not None:
        return first, ''
    return None, 'sliding'


def _onto_faces(faces, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``x`` (a crossing point, accepted by :func:`next_cell` within its tolerance) moved
    onto the faces of its new cell that it misses by rounding, so the step that starts there
    does not see itself outside (a face through 0, such as a break at ``omega = 0``, has no
    size to scale a relative tolerance with). The move is the rounding of the crossing."""
    Gx, Gu, g0 = faces
    if not len(g0):
        return x
    v = Gx @ x + Gu @ u + g0
    neg = np.flatnonzero(v < 0.0)
    for i in neg.tolist():
        n2 = float(Gx[i] @ Gx[i])
        if n2 > 0.0:
            x = x - (v[i] / n2) * Gx[i]
    return x
