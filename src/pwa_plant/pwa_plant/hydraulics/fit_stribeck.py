"""Fit the Stribeck model (C.11) the way C.6.3 did, to data regenerated from Table C.5.

The thesis fitted (C.11) by nonlinear least squares to 46 retracting and 45 extending
steady-state velocity/force points (Fig. C.7, C.8) and printed only the seven-cell
linearisation (Table C.5). We do not have the measurements, so we regenerate them from the
printed linearisation (``stribeck_linearised`` of the ``paper_c`` set, cell IV slope fixed) at as
many velocities as the thesis had points, and fit (C.11) to them with
``scipy.optimize.least_squares``. The fitted values are stored in the YAML files with this
module as their source; ``test_hydraulics_friction`` re-runs the fit and compares.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from pwa_plant.pwa import PiecewiseAffine1D

from .friction import StribeckParams, stribeck

__all__ = ['regenerate_measurements', 'fit_stribeck', 'FitResult']

N_RETRACT = 46   # Fig. C.7 caption
N_EXTEND = 45


class FitResult:
    """Fitted parameters, the data, and the fit's residual statistics."""

    def __init__(self, params: StribeckParams, v: np.ndarray, f: np.ndarray,
                 rms: float, max_abs: float):
        self.params = params
        self.v = v
        self.f = f
        self.rms = rms              # N
        self.max_abs = max_abs      # N

    def __repr__(self) -> str:
        return f'FitResult({self.params}, rms={self.rms:.3g} N, max={self.max_abs:.3g} N)'


def regenerate_measurements(linear: PiecewiseAffine1D | None = None,
                            v_min: float = 1e-3, v_max: float = 0.15,
                            noise: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Velocity/force "measurements" read off the linearised curve.

    Parameters
    ----------
    linear : PiecewiseAffine1D, optional
        The linearised friction; Table C.5 (fixed) from ``paper_c`` by default.
    v_min, v_max : float
        Range of |velocity| [m/s], log-spaced (the sweep's slow runs crowd near zero).
    noise : float
        Standard deviation of additive force noise [N] (0: exact points).
    seed : int
        Seed of the noise generator.

    Returns
    -------
    v, f : ndarray
        46 negative and 45 positive velocities [m/s] and the forces [N].
    """
    if not 0 < v_min < v_max:
        raise ValueError(f'regenerate_measurements: need 0 < v_min < v_max, got {v_min}, {v_max}')
    if linear is None:
        from .params import load_params
        linear = load_params('paper_c').stribeck_linearised
    v = np.concatenate([-np.geomspace(v_max, v_min, N_RETRACT),
                        np.geomspace(v_min, v_max, N_EXTEND)])
    f = np.asarray(linear(v), float)
    if noise > 0:
        f = f + np.random.default_rng(seed).normal(0.0, noise, f.shape)
    return v, f


def fit_stribeck(v: np.ndarray | None = None, f: np.ndarray | None = None,
                 x0: tuple[float, ...] = (30.0, 120.0, 1100.0, 0.01, 1.0, 500.0)) -> FitResult:
    """Nonlinear least-squares fit of (C.11) to velocity/force data.

    Parameters
    ----------
    v, f : ndarray, optional
        Data [m/s], [N]; :func:`regenerate_measurements` by default.
    x0 : tuple
        Start ``(f_c, f_s, sigma, chi, delta, gamma)``.

    Returns
    -------
    FitResult
    """
    if v is None or f is None:
        v, f = regenerate_measurements()
    v = np.asarray(v, float)
    f = np.asarray(f, float)
    if v.shape != f.shape or v.size < 6:
        raise ValueError('fit_stribeck: need at least six (v, f) pairs of equal length')

    # f_s = f_c + df keeps F_s > F_c; log-parameters keep the rest positive.
    def unpack(q):
        f_c, df, sigma, chi, delta, gamma = q
        return StribeckParams(float(f_c), float(f_c + df), float(sigma), float(chi),
                              float(delta), float(gamma))

    def resid(q):
        return stribeck(v, unpack(q)) - f

    q0 = np.array([x0[0], x0[1] - x0[0], x0[2], x0[3], x0[4], x0[5]], float)
    lo = [1e-3, 1e-3, 1e-3, 1e-5, 0.1, 1.0]
    hi = [1e4, 1e4, 1e5, 1.0, 20.0, 1e6]
    sol = least_squares(resid, q0, bounds=(lo, hi), x_scale='jac', max_nfev=20000,
                        xtol=1e-12, ftol=1e-12, gtol=1e-12)
    p = unpack(sol.x)
    r = resid(sol.x)
    return FitResult(p, v, f, float(np.sqrt(np.mean(r ** 2))), float(np.max(np.abs(r))))


if __name__ == '__main__':   # pragma: no cover - the CLI is scripts/fit_stribeck.py
    print(fit_stribeck())
