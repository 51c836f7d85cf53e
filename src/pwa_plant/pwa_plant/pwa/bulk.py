"""Bulk advance: runs of samples that stay in one cell, solved as a linear recurrence in
modal form (``scipy.signal.lfilter``) and checked vectorised (mixin of PWAStepper).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from .crossing import _H


class _BulkAdvance:
    """:meth:`_advance_block` and its modal cache (mixin of PWAStepper)."""

    def _modal(self, q: int, h: float):
        """Cell ``q``'s step ``h`` in modal form: ``Phi = V diag(lam) V^-1`` and the input
        map ``V^-1 [Gamma_u, gamma_f]``; ``None`` if ``Phi`` is not safely diagonalisable."""
        key = (q, h)
        if key in self._modal_cache:
            return self._modal_cache[key]
        P, Gam, gam = self._blocks(q, h)
        out = None
        try:
            lam, V = np.linalg.eig(P)
            if np.linalg.cond(V) < 1e6:
                Vi = np.linalg.inv(V)
                out = (lam, V, Vi, Vi @ np.hstack([Gam, gam[:, None]]))
        except np.linalg.LinAlgError:
            out = None
        self._modal_cache[key] = out
        return out

    def _advance_block(self, U: np.ndarray, h: float) -> np.ndarray:
        """Advance over the held inputs ``U`` (K, n_u), steps of ``h``, as long as the flow
        stays in the current cell; return the states reached (k, n_x), ``k <= K``.

        Inside one cell the sampled flow is the linear recurrence
        ``x_{k+1} = Phi x_k + Gamma_u u_k + gamma_f``; in modal coordinates each component is
        a first-order recurrence, solved in bulk by ``scipy.signal.lfilter``. The states are
        then checked exactly as in :meth:`step` (faces at every sample, excursions between
        samples); the block is cut before the first sample that fails, which the caller then
        advances with the careful single-step path.
        """
        q = self.q
        if self._omega[q] * h > 1.0 or not len(U):
            return np.empty((0, self.system.n_x))
        modal = self._modal(q, h)
        if modal is None:
            return np.empty((0, self.system.n_x))
        lam, V, Vi, Win = modal
        K = len(U)
        Ua = np.hstack([U, np.ones((K, 1))])
        w = Ua @ Win.T
        y0 = Vi @ self.x
        Y = np.empty((K, lam.size), dtype=complex)
        for i, li in enumerate(lam):
            Y[:, i] = lfilter([1.0], [1.0, -li], w[:, i], zi=[li * y0[i]])[0]
        X = (Y @ V.T).real
        Gx, Gu, g0 = self._faces[q]
        if len(g0):
            GA, GB, Gf = self._rates[q]
            c0 = U @ Gu.T + g0
            vals = X @ Gx.T + c0
            aX = np.abs(X)
            tol = 1e-9 * (np.abs(c0) + aX @ np.abs(Gx).T
                          + 1e-7 * aX.max(axis=1, keepdims=True)) + 1e-300
            bad = np.any(vals < -tol, axis=1)
            Xp = np.vstack([self.x[None, :], X[:-1]])
            if self._udep[q]:
                # the new input of each sample must keep the start point in the cell
                v_start = Xp @ Gx.T + c0
                aXp = np.abs(Xp)
                tol0 = 1e-9 * (np.abs(c0) + aXp @ np.abs(Gx).T
                               + 1e-7 * aXp.max(axis=1, keepdims=True)) + 1e-300
                bad |= np.any(v_start < -tol0, axis=1)
            rb = U @ GB.T + Gf
            d0 = Xp @ GA.T + rb
            d1 = X @ GA.T + rb
            sus = (d0 < 0) & (d1 > 0)
            if sus.any():
                if self._anorm[q] * h <= 1.0:       # cubic model trusted on non-stiff steps
                    v0 = Xp @ Gx.T + c0
                    cubic = np.einsum('sj,jkm->skm', _H,
                                      np.stack([v0, d0 * h, vals, d1 * h]))
                    sus &= cubic.min(axis=0) < 0.1 * np.minimum(v0, vals)
                bad |= np.any(sus, axis=1)
            if bad.any():
                X = X[:int(np.argmax(bad))]
        if len(X):
            self.x = X[-1].copy()
            self.t += len(X) * h
        return X
