"""The closed-form search of the first face crossing within a step (and the small
matrix exponential).

With ``A_q`` diagonalised once per cell, each face along the exact solution is a sum
of exponentials and damped sinusoids; certified lower bounds on a grid of the step find
the first crossing, or prove there is none (see :mod:`.simulate`). A defective ``A``
falls back to a walk on a sub-grid with a Taylor polynomial. :class:`_CrossingSearch`
holds these methods of :class:`~.stepping.PWAStepper`.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import matrix_balance
from scipy.optimize import brentq

from .faces import _tolerance

__all__ = ['expm_small']

_ONE = np.ones(1)
_minr = np.minimum.reduce


def expm_small(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: balancing, Taylor series, scaling and squaring.

    ``M`` is first balanced by a diagonal similarity ``D^-1 M D`` (LAPACK ``gebal`` via
    ``scipy.linalg.matrix_balance``; the models here mix pressures of 1e7 Pa with
    positions of 0.1 m), scaled by ``2^-s`` to 1-norm <= 1/2, where the series converges to
    rounding in at most 20 terms, squared ``s`` times and transformed back. numpy only
    otherwise: ``scipy.linalg.expm`` (the reference in the tests, agreement ~1e-15) calls a
    threaded BLAS that, on a loaded machine, costs ~100x more per call for these tiny
    matrices.
    """
    M = np.asarray(M, dtype=float)
    if not M.size:
        return np.eye(len(M))
    Bm, T = matrix_balance(M, permute=False)
    d = np.diag(T)
    nrm = float(np.abs(Bm).sum(axis=0).max())
    sq = max(0, int(np.ceil(np.log2(nrm / 0.5)))) if nrm > 0.5 else 0
    A = Bm / 2.0**sq
    E = np.eye(len(M)) + A
    P = A
    for k in range(2, 21):
        P = P @ A / k
        E = E + P
        if np.abs(P).max() <= 1e-17 * np.abs(E).max():
            break
    for _ in range(sq):
        E = E @ E
    return E * d[:, None] / d[None, :]


def _balanced_norm(A: np.ndarray) -> float:
    """1-norm of ``A`` after diagonal balancing: the scale-free size of the dynamics."""
    if not A.size:
        return 0.0
    return float(np.abs(matrix_balance(A, permute=False)[0]).sum(axis=0).max())


_S = np.linspace(0.0, 1.0, 9)[1:-1, None]
_H = np.hstack([2 * _S**3 - 3 * _S**2 + 1, _S**3 - 2 * _S**2 + _S, -2 * _S**3 + 3 * _S**2,
                _S**3 - _S**2])


def _hermite_low(g0, g1, d0, d1) -> np.ndarray:
    """Rows whose cubic Hermite interpolant dips below a tenth of its end values.

    A cheap pre-filter for the excursion check, used only on steps with ``||A|| h <= 1``
    where the cubic follows the face function closely; on stiffer steps every face that
    heads out and comes back is checked on the sub-grid."""
    cubic = _H @ np.vstack([g0, d0, g1, d1])
    return np.min(cubic, axis=0) < 0.1 * np.minimum(g0, g1)


# ---------------------------------------------------------------- modal (closed-form) search
_EPS = float(np.finfo(float).eps)
_MODAL_COND = 1e3          # balanced eigenvector condition number up to which the modal form
#                            is used (its rounding is ~ cond * eps of the terms it sums)


def _cexpm1(z: np.ndarray) -> np.ndarray:
    """``exp(z) - 1`` for complex ``z``, accurate near 0 (no cancellation)."""
    x, y = z.real, z.imag
    return (np.expm1(x) * np.cos(y) - 2.0 * np.sin(0.5 * y) ** 2) + 1j * (np.exp(x) * np.sin(y))


def _cexpm1_scalar(z: complex) -> complex:
    x, y = z.real, z.imag
    s = math.sin(0.5 * y)
    return complex(math.expm1(x) * math.cos(y) - 2.0 * s * s, math.exp(x) * math.sin(y))


def _mode_at(cm, t: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_mode_grid` at one time ``t``, in scalar arithmetic (cheaper for a few modes)."""
    E, F = [], []
    for li in cm.lam_py:
        if isinstance(li, float):
            lt = li * t
            E.append(math.exp(lt))
            F.append(math.expm1(lt) / li if li else t)
        else:
            E.append(cmath.exp(li * t))
            F.append(_cexpm1_scalar(li * t) / li)
    return np.array(E, dtype=complex), np.array(F, dtype=complex)


def _mode_grid(lam: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``exp(lam t)`` and ``(exp(lam t) - 1) / lam`` (``t`` where ``lam = 0``), (K, r)."""
    z = lam[None, :] * t[:, None]
    nz = lam != 0
    safe = np.where(nz, lam, 1.0)
    E = np.exp(z)
    F = np.where(nz[None, :], _cexpm1(z) / safe[None, :], t[:, None] + 0j)
    return E, F


@dataclass(frozen=True)
class _CellModal:
    """Modal form of one cell's flow with the input held.

    With ``A = V diag(lam) V^-1`` (eigenvectors of the diagonally balanced ``A``, condition
    number ``cond``) and ``y = V^-1 x``, ``beta = V^-1 (B u + f)``, the exact in-cell solution
    is ``y_i(t) = exp(lam_i t) y_i(0) + (exp(lam_i t) - 1) / lam_i beta_i`` and
    ``x(t) = Re(Vw y(t))``, one representative per conjugate pair (weight 2 in ``Vw``). A face
    ``g x + c0`` is then ``c0 + sum_i Re(W_i y_i(t))`` with ``W = Gx Vw``: a sum of real
    exponentials (each monotone in t) and damped sinusoids."""

    lam: np.ndarray           # (r,) complex representatives
    real: np.ndarray          # (r,) bool: real mode
    Vw: np.ndarray            # (n, r) weighted eigenvectors
    Vi: np.ndarray            # (r, n) rows of V^-1
    Vin: np.ndarray           # (r, n_u + 1): V^-1 [B, f]
    W: np.ndarray             # (k, r) faces on the modal basis
    absW: np.ndarray          # (k, r)
    lam_py: tuple             # python scalars (float for real modes, complex otherwise)
    fast: float               # largest |lam|
    grow: float               # largest Re(lam) > 0, else 0


def _cell_modal(cell, Gx: np.ndarray) -> _CellModal | None:
    """:class:`_CellModal` of ``cell`` (faces ``Gx``), or None if ``A`` is not safely
    diagonalisable (defective or nearly so: balanced eigenvector condition > 1e3)."""
    A = cell.A
    try:
        Bm, T = matrix_balance(A, permute=False)
        d = np.diag(T)
        lam, Vb = np.linalg.eig(Bm)
        cond = float(np.linalg.cond(Vb))
        if not np.isfinite(cond) or cond > _MODAL_COND:
            return None
        Vbi = np.linalg.inv(Vb)
    except np.linalg.LinAlgError:
        return None
    V = Vb * d[:, None]
    Vi = Vbi / d[None, :]
    reps, real, wgt = [], [], []
    for i, li in enumerate(lam):
        if li.imag == 0.0:
            reps.append(i)
            real.append(True)
            wgt.append(1.0)
        elif li.imag > 0.0:
            j = [k for k in range(len(lam)) if k not in reps and lam[k] == np.conj(li)]
            if not j:
                return None
            reps.append(i)
            real.append(False)
            wgt.append(2.0)
    n_cpx = sum(1 for r in real if not r)
    if len(reps) + n_cpx != len(lam):
        return None
    reps = np.array(reps)
    lr = lam[reps]
    Vw = V[:, reps] * np.array(wgt)[None, :]
    Vr = Vi[reps]
    Vin = Vr @ np.hstack([cell.B, cell.f[:, None]])
    # real modes: make the eigenvector data exactly real
    rm = np.array(real)
    lr = np.where(rm, lr.real + 0j, lr)
    W = Gx @ Vw
    lam_py = tuple(float(v.real) if r else complex(v) for v, r in zip(lr, real))
    return _CellModal(lr, rm, Vw, Vr, Vin, W, np.abs(W), lam_py,
                      float(np.max(np.abs(lr), initial=0.0)),
                      float(max(0.0, np.max(lr.real, initial=0.0))))


class _CrossingSearch:
    """First exit of the exact in-cell flow within a step (mixin of PWAStepper)."""

    def _xtol(self, h: float) -> float:
        return max(4 * np.finfo(float).eps * max(1.0, abs(self.t)), 1e-13 * h)

    def _cell_modal(self, q: int) -> _CellModal | None:
        cm = self._cm[q]
        if cm is False:
            cm = self._cm[q] = _cell_modal(self.system.cells[q], self._faces[q][0])
        return cm

    def _grid(self, q: int, h: float, cm: _CellModal, cache: bool):
        """Bracketing grid of a step ``h`` in cell ``q``: ``n_sub`` equal intervals, plus
        geometric points ``2^j / |lam|`` from the ends where a fast mode decays (from 0) or
        grows (towards ``h``) faster than the equal spacing resolves; the modal factors at
        the points. Cached per (cell, h)."""
        key = (q, h)
        g = self._grids.get(key) if cache else None
        if g is not None:
            return g
        ts = np.linspace(0.0, h, self.n_sub + 1)
        w = h / self.n_sub
        extra = []
        if cm.fast * w > 1.0:
            extra.append(np.geomspace(1.0 / cm.fast, w, max(2, int(np.log2(cm.fast * w)) + 2)))
        if cm.grow * w > 1.0:
            extra.append(h - np.geomspace(1.0 / cm.grow, w, max(2, int(np.log2(cm.grow * w))
                                                                 + 2)))
        if extra:
            ts = np.unique(np.concatenate([ts] + extra))
            ts = ts[(ts >= 0.0) & (ts <= h)]
        E, F = _mode_grid(cm.lam, ts)
        aE = np.abs(E)
        g = (ts, E, F, np.maximum(aE[:-1], aE[1:]), np.diff(ts))
        if cache:
            if len(self._grids) > 4096:
                self._grids.clear()
            self._grids[key] = g
        return g

    def _first_exit(self, q: int, u, h: float, cache: bool = True
                    ) -> tuple[float, np.ndarray] | None:
        """Earliest ``(tau, x(tau))``, ``tau`` in ``[0, h]``, at which the flow leaves cell
        ``q``; ``None`` if it stays.

        In closed form where the cell's ``A`` is safely diagonalisable (:class:`_CellModal`):
        each face along the exact solution is ``c0 + sum_i T_i(t)``, real modes ``T_i``
        monotone in ``t``, complex pairs with a Lipschitz bound ``|W_i (lam_i y_i + beta_i)|
        e^{Re(lam_i) t}``. On every interval of a grid (:meth:`_grid`), all faces at once, the
        sum of the terms' lower bounds is a certified lower bound of the face; an interval
        whose bound stays above ``-tol/2`` cannot hold a crossing. The rest are bisected in
        time order until certified, or until a face value is below ``-tol`` (an exit); its
        first root is then found by brentq on the closed form once the interval is
        certified monotone (upper bound of the derivative < 0). So no crossing is missed and
        no thin cell stepped over, for any stiffness. Otherwise (defective ``A``) the
        sub-grid walk :meth:`_first_exit_walk`.
        """
        cm = self._cell_modal(q)
        if cm is None:
            return self._first_exit_walk(q, u, h)
        Gx, Gu, g0 = self._faces[q]
        c0 = Gu @ u + g0
        x = self.x
        vals = Gx @ x + c0
        if np.any(vals < -_tolerance(Gx, x, c0)):
            return 0.0, x
        if not len(g0):
            return None
        ts, E, F, aEm, wid = self._grid(q, h, cm, cache)
        y0 = cm.Vi @ x
        beta = cm.Vin @ np.append(u, 1.0)
        Y = E * y0 + F * beta                               # (K+1, r)
        T = (Y[:, None, :] * cm.W[None, :, :]).real         # (K+1, k, r) face terms
        X = (Y @ cm.Vw.T).real                              # (K+1, n)
        aX = np.abs(X)
        tol = 1e-9 * (np.abs(c0) + aX @ self._absGx[q].T
                      + 1e-7 * aX.max(axis=1, keepdims=True)) + 1e-300
        tol_f = tol.min(axis=0)                             # (k,) one tolerance per face
        lo = np.minimum(T[:-1], T[1:])
        if not cm.real.all():
            dA = cm.absW * np.abs(cm.lam * y0 + beta)       # (k, r): |d/dt| / e^{Re lam t}
            lip = 0.5 * (T[:-1] + T[1:]) - 0.5 * (aEm * wid[:, None])[:, None, :] * dA
            lo = np.where(cm.real, lo, lip)
        L = c0 + lo.sum(axis=2)                             # (K, k) certified lower bounds
        flag = L <= -0.5 * tol_f
        if not flag.any():
            return None
        best = None
        for j in np.flatnonzero(flag.any(axis=0)):
            r = self._face_root(cm, j, float(c0[j]), float(tol_f[j]), y0, beta, ts,
                                np.flatnonzero(flag[:, j]), h,
                                np.inf if best is None else best)
            if r is not None and (best is None or r < best):
                best = r
        if best is None:
            return None
        if best == 0.0:
            return 0.0, x
        Eb, Fb = _mode_at(cm, best)
        return best, ((Eb * y0 + Fb * beta) @ cm.Vw.T).real

    def _face_root(self, cm: _CellModal, j: int, c0: float, tol: float, y0, beta, ts,
                   intervals, h: float, t_max: float) -> float | None:
        """First root of face ``j`` in the flagged grid ``intervals`` (before ``t_max``),
        or None if bisection certifies the face stays above ``-tol``; scalar closed form."""
        lam = cm.lam_py
        rows = []      # per mode: (real, a, b, da, |da|, Re lam) with T = Re(a e + b p)
        A0 = (cm.W[j] * y0).tolist()
        B0 = (cm.W[j] * beta).tolist()
        for i, li in enumerate(lam):
            a, b = A0[i], B0[i]
            if isinstance(li, float):
                a, b = a.real, b.real
                da = a * li + b
                rows.append((True, a, b, da, abs(da), li))
            else:
                da = a * li + b
                rows.append((False, a, b, da, abs(da), li.real))
        xt = self._xtol(h)
        memo: dict[float, tuple] = {}

        def ev(t: float):
            v = memo.get(t)
            if v is not None:
                return v
            terms, dterms, mags = [], [], []
            for (isr, a, b, da, _, sig), li in zip(rows, lam):
                if isr:
                    lt = li * t
                    e = math.exp(lt)
                    p = math.expm1(lt) / li if li else t
                    terms.append(a * e + b * p)
                    dterms.append(da * e)
                    mags.append(e)
                else:
                    e = cmath.exp(li * t)
                    p = _cexpm1_scalar(li * t) / li
                    terms.append((a * e + b * p).real)
                    dterms.append((da * e).real)
                    mags.append(math.exp(sig * t))
            v = (c0 + math.fsum(terms), terms, dterms, mags)
            memo[t] = v
            return v

        def hfun(t: float) -> float:
            return ev(t)[0]

        def bounds(a: float, b: float):
            _, Ta, Da, Ma = ev(a)
            _, Tb, Db, Mb = ev(b)
            w = b - a
            low, dlo, dhi = c0, 0.0, 0.0
            for k, (isr, _, _, _, ada, _) in enumerate(rows):
                if isr:
                    low += min(Ta[k], Tb[k])
                    dlo += min(Da[k], Db[k])
                    dhi += max(Da[k], Db[k])
                else:
                    m = max(Ma[k], Mb[k]) * ada
                    low += 0.5 * (Ta[k] + Tb[k]) - 0.5 * w * m
                    dm = 0.5 * w * m * abs(lam[k])
                    dlo += 0.5 * (Da[k] + Db[k]) - dm
                    dhi += 0.5 * (Da[k] + Db[k]) + dm
            return low, dlo, dhi

        tl = ts.tolist()
        stack = [(tl[k], tl[k + 1]) for k in intervals.tolist()[::-1]]
        n_eval = 0
        while stack:
            a, b = stack.pop()
            if a >= t_max:
                return None
            low, dlo, dhi = bounds(a, b)
            n_eval += 1
            if low > -0.5 * tol:
                continue
            ha, hb = hfun(a), hfun(b)
            if (dlo >= 0.0 and ha >= -tol) or (dhi <= 0.0 and hb >= -tol):
                continue                         # monotone and above -tol at its low end
            if hb < -tol:                        # an exit within (a, b]
                if ha <= 0.0:
                    return a
                if dhi < 0.0 or b - a <= xt or n_eval > 4000:
                    return brentq(hfun, a, b, xtol=xt, rtol=4 * _EPS)
            elif b - a <= max(xt, 1e-12 * h) or n_eval > 4000:
                continue                         # grazes within the tolerance
            m = 0.5 * (a + b)
            stack.append((m, b))
            stack.append((a, m))
        return None

    def _first_exit_walk(self, q: int, u, h: float) -> tuple[float, np.ndarray] | None:
        """:meth:`_first_exit` without a modal form (defective ``A``): earliest ``(tau,
        x(tau))``, ``tau`` in ``[0, h]``, at which the flow leaves cell ``q``; ``None`` if it
        stays.

        The exact in-cell solution is walked on a sub-grid (one cached exponential of the
        sub-step, ``||A|| s <= 1/2`` with ``A`` balanced, at least ``n_sub`` points). In the
        first sub-interval where a face goes negative the solution is its Taylor series about
        the left point, ``x(s) = sum_j c_j s^j`` with ``c_0 = x``, ``c_1 = A x + B u + f``,
        ``c_j = A c_{j-1} / j`` (to machine precision, as ``||A|| s <= 1/2``), and the crossing
        of each face is the root of a polynomial, found by brentq.
        """
        cell = self.system.cells[q]
        Gx, Gu, g0 = self._faces[q]
        c0 = Gu @ u + g0
        x = self.x
        vals = Gx @ x + c0
        if np.any(vals < -_tolerance(Gx, x, c0)):
            return 0.0, x
        n_sub = max(self.n_sub, int(np.ceil(2.0 * h * self._anorm[q])))
        s = h / n_sub
        P, Gam, gam = self._blocks(q, s)      # cached: s repeats for full-length steps
        b = cell.B @ u + cell.f
        t_prev = 0.0
        for k in range(1, n_sub + 1):
            xn = P @ x + Gam @ u + gam
            vn = Gx @ xn + c0
            out = np.flatnonzero(vn < -_tolerance(Gx, xn, c0))
            if out.size:
                # ||A|| s <= 1/2 in the balanced basis: 25 terms are exact to rounding
                coef = [x, cell.A @ x + b]
                for j in range(2, 26):
                    coef.append(cell.A @ coef[-1] / j)
                C = np.array(coef[::-1])          # highest power first, for polyval
                roots = []
                for i in out:
                    if vals[i] <= 0.0:
                        roots.append(0.0)
                        continue
                    poly = C @ Gx[i]
                    poly[-1] += c0[i]
                    roots.append(brentq(lambda r, p=poly: np.polyval(p, r), 0.0, s,
                                        xtol=self._xtol(h), rtol=4 * np.finfo(float).eps))
                r = min(roots)
                return t_prev + r, np.polyval(C, r) if r > 0 else x
            x, vals, t_prev = xn, vn, k * s
        return None
