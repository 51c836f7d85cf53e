"""The tunnel-diode circuit (2.6) / (A.6)-(A.7) / (B.6)-(B.7)::

    x1_dot = (-h(x1) + x2) / C          x1 = u_D, voltage across the diode [V]
    x2_dot = (u - R x2 - x1) / L        x2 = i_L, inductor current [A]

with the component sets of Tables A.1 and A.4 (``data/components.yaml``); V.3 is the default.

Every set is stiff: the inductor's ``R/L`` is 1.5e6 1/s (V.3) to 3e8 1/s (reference), the
reference and V.1 circuits switch in nanoseconds. Everything here integrates with a stiff
solver and the analytic Jacobian: LSODA by default (switches to BDF when stiff; an order of
magnitude faster here than scipy's Radau, which ``method='Radau'`` still selects).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources

import numpy as np
import yaml
from scipy.integrate import solve_ivp

__all__ = ['CircuitParams', 'CircuitPlant', 'COMPONENT_SETS', 'equilibria', 'jacobian',
           'load_circuit', 'rhs', 'simulate_open_loop']

COMPONENT_SETS = ('reference', 'experimental', 'V.1', 'V.2', 'V.3')


@dataclass(frozen=True)
class CircuitParams:
    """R, C, L of the circuit (Fig. A.2 without the op-amp)."""

    R: float          # ohm
    C: float          # F
    L: float          # H
    name: str = ''
    source: str = ''

    def __post_init__(self) -> None:
        for field in ('R', 'C', 'L'):
            value = getattr(self, field)
            if not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
                unit = {'R': 'ohm', 'C': 'F', 'L': 'H'}[field]
                raise ValueError(f'CircuitParams{" " + self.name if self.name else ""}: '
                                 f'{field} = {value!r} {unit}; component values must be '
                                 'finite and positive')
            object.__setattr__(self, field, float(value))


def load_circuit(name: str = 'V.3') -> CircuitParams:
    """One component set of ``data/components.yaml`` (Table A.1, Table A.4)."""
    with resources.files('diode_circuit').joinpath('data', 'components.yaml').open('r') as f:
        data = yaml.safe_load(f)
    if name not in data:
        raise ValueError(f'load_circuit: no component set {name!r}; have {sorted(data)}')
    d = data[name]
    return CircuitParams(d['R'], d['C'], d['L'], name, d.get('source', ''))


def _field(x1: float, x2: float, u: float, p: CircuitParams, h_x1: float) -> list[float]:
    """(A.6)-(A.7) with the diode current ``h_x1 = h(x1)`` given: the one definition that
    :func:`rhs` and the rig's float path (:class:`CircuitPlant`) share."""
    return [(-h_x1 + x2) / p.C, (u - p.R * x2 - x1) / p.L]


def _field_jacobian(p: CircuitParams, dh_x1: float) -> list[list[float]]:
    """``d (A.6)-(A.7) / dx`` with the diode slope ``dh_x1 = h'(x1)`` given."""
    return [[-dh_x1 / p.C, 1.0 / p.C], [-1.0 / p.L, -p.R / p.L]]


def rhs(t: float, x: np.ndarray, u: float, p: CircuitParams, h) -> np.ndarray:
    """(A.6)-(A.7): ``dx/dt`` for input voltage ``u`` [V] and characteristic ``h``."""
    return np.array(_field(x[0], x[1], u, p, h(x[0])))


def jacobian(t: float, x: np.ndarray, u: float, p: CircuitParams, h) -> np.ndarray:
    """``d rhs / dx``."""
    return np.array(_field_jacobian(p, h.slope(x[0])))


def equilibria(p: CircuitParams, h, u: float, v_range: Sequence[float] = (-0.1, 1.0),
               n: int = 20001) -> np.ndarray:
    """Diode voltages of the equilibria at constant ``u``: roots of ``v + R h(v) = u``."""
    v = np.linspace(v_range[0], v_range[1], n)
    g = v + p.R * np.asarray(h(v)) - u
    idx = np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) <= 0)
    roots = v[idx] - g[idx] * (v[idx + 1] - v[idx]) / (g[idx + 1] - g[idx] + 1e-300)
    return np.unique(np.round(roots, 9))


def simulate_open_loop(p: CircuitParams, h, u: Callable[[float], float], t_end: float,
                       x0: Sequence[float] = (0.0, 0.0), t_eval: np.ndarray | None = None,
                       breakpoints: Sequence[float] = (), rtol: float = 1e-8,
                       atol: Sequence[float] = (1e-9, 1e-12), max_step: float = np.inf,
                       method: str = 'LSODA'):
    """Integrate the circuit under the input ``u(t)`` from ``x0`` over ``[0, t_end]``.

    ``breakpoints`` are the times where ``u`` jumps (pulse edges): the integration restarts
    there so the step-size control never straddles a discontinuity.

    Returns
    -------
    t, x : ndarray
        Times (``t_eval`` if given) and states, shape ``(len(t), 2)``.
    """
    if not t_end > 0:
        raise ValueError(f'simulate_open_loop: t_end = {t_end!r} s must be positive')
    edges = sorted({0.0, float(t_end), *[b for b in breakpoints if 0 < b < t_end]})
    ts, xs = [], []
    x = np.asarray(x0, float)
    for a, b in zip(edges[:-1], edges[1:]):
        sol = solve_ivp(lambda t, y: rhs(t, y, float(u(t)), p, h), (a, b), x, method=method,
                        jac=lambda t, y: jacobian(t, y, 0.0, p, h), rtol=rtol,
                        atol=np.asarray(atol), max_step=max_step,
                        dense_output=t_eval is not None)
        if not sol.success:
            raise RuntimeError(f'simulate_open_loop: solver failed at t = {a:g} s: '
                               f'{sol.message}')
        if t_eval is None:
            ts.append(sol.t if not ts else sol.t[1:])
            xs.append(sol.y.T if not xs else sol.y.T[1:])
        else:
            last = b >= t_end
            te = t_eval[(t_eval >= a) & ((t_eval <= b) if last else (t_eval < b))]
            ts.append(te)
            xs.append(sol.sol(te).T if te.size else np.zeros((0, 2)))
        x = sol.y[:, -1]
    return np.concatenate(ts), np.concatenate(xs)


class CircuitPlant:
    """The circuit as a sampled plant: hold the input ``u`` for ``dt``, integrate (LSODA).

    Parameters
    ----------
    params : CircuitParams
    diode : callable with ``slope``
        ``DiodePolynomial`` or the PWA ``PiecewiseAffine1D``.
    x0 : (x1, x2), optional
    """

    def __init__(self, params: CircuitParams, diode, x0: Sequence[float] = (0.0, 0.0),
                 rtol: float = 1e-8, atol: Sequence[float] = (1e-9, 1e-12),
                 method: str = 'LSODA'):
        self.params = params
        self.method = method
        self.diode = diode
        self.rtol = rtol
        self.atol = np.asarray(atol, float)
        # a characteristic with a float fast path (TunnelDiode.scalar): 4x cheaper steps
        scalar = getattr(diode, 'scalar', None)
        self._scalar = scalar() if callable(scalar) else None
        self.reset(x0)

    def reset(self, x0: Sequence[float] = (0.0, 0.0)) -> None:
        self.state = np.asarray(x0, float).copy()
        if self.state.shape != (2,):
            raise ValueError(f'CircuitPlant: x0 must be (x1, x2), got {x0!r}')
        self.t = 0.0

    def step(self, u: float, dt: float) -> np.ndarray:
        """Hold ``u`` [V] for ``dt`` [s]; returns the new state (x1, x2)."""
        if not np.isfinite(u):
            raise ValueError(f'CircuitPlant.step: input u = {u!r} V is not finite')
        if not dt > 0:
            raise ValueError(f'CircuitPlant.step: dt = {dt!r} s must be positive')
        p, h = self.params, self.diode
        if self._scalar is not None:   # (A.6)-(A.7) on floats, no arrays per evaluation
            hs, dhs = self._scalar
            u = float(u)

            def fun(t, y):
                return _field(y[0], y[1], u, p, hs(y[0]))

            def jac(t, y):
                return _field_jacobian(p, dhs(y[0]))
        else:
            def fun(t, y):
                return rhs(t, y, u, p, h)

            def jac(t, y):
                return jacobian(t, y, u, p, h)
        sol = solve_ivp(fun, (0.0, dt), self.state, method=self.method, jac=jac,
                        rtol=self.rtol, atol=self.atol)
        if not sol.success:
            raise RuntimeError(f'CircuitPlant.step: solver failed at t = {self.t:g} s: '
                               f'{sol.message}')
        self.state = sol.y[:, -1].copy()
        self.t += dt
        return self.state
