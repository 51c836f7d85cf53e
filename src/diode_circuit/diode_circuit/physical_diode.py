"""A smooth physical tunnel-diode characteristic: the rig's "true" diode.

The standard three-current form (Sze, *Physics of Semiconductor Devices*, ch. 8; Roy's
tunnel-diode model)::

    i(v) = I_p (v / V_p) exp(1 - v / V_p)                     tunnel current
         + I_v (exp(A (v - V_v)) - exp(-A V_v))               excess current
         + I_s (exp(v / (n V_T)) - 1)                         thermal (diode) current

The excess term is shifted by its value at 0 so that ``i(0) = 0`` like (2.7). For ``v < 0``
(reverse bias, outside the 0-0.5 V range any source characterises) the curve continues as
the straight line of its slope at 0 (C1, about 5 ohm: a tunnel diode conducts in reverse);
above ``V_CLIP`` the thermal exponential continues linearly so that the wild transients of a
stiff solver cannot overflow.

The parameters are fitted (:func:`fit_tunnel_diode`, ``scipy.optimize.least_squares``) to
the 1N3716 data-sheet points of Table A.2 / B.2 (peak 65 mV / 4.7 mA with zero slope, valley
350 mV / 0.6 mA with zero slope, forward 500 mV / 4.7 mA) and to the vertices of Table B.6
(the secant interpolation of the measured curve, Fig. 2.8, passes through the measured curve
at W1-W3: 4.22 mA at 41.1 mV, 0.41 mA at 325.2 mV, 0.40 mA at 434.2 mV). The two sources
disagree near the valley (0.6 mA in the data sheet, 0.4 mA measured), so the fit is a
compromise there; the residuals are stored with the values.

Fixed, not fitted: ``V_v`` = 350 mV (the data-sheet valley voltage, where Sze's excess
current is referred to; fitting it too would make ``I_v`` and ``V_v`` one degree of freedom),
``n = 1`` and ``V_T = k T / q`` at 300 K (an ideal junction: with ``n`` free the fit drives
it to 0.35, an unphysical value, to follow the steep rise from 0.43 to 0.5 V).

Run ``python -m diode_circuit.physical_diode`` to regenerate ``data/diode_physical.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np
import yaml
from scipy.optimize import least_squares

__all__ = ['FIT_POINTS', 'TunnelDiode', 'V_CLIP', 'VT_300K', 'fit_points', 'fit_residuals',
           'fit_tunnel_diode', 'load_physical_diode']

VT_300K = 1.380649e-23 * 300.0 / 1.602176634e-19   # V, k T / q at 300 K (25.85 mV)
V_CLIP = 1.0    # V: above, the thermal exponential continues along its tangent (no overflow)
SLOPE_SCALE = 0.01   # V: a slope residual dh/dv [A/V] enters as dh/dv * 10 mV [A]


@dataclass(frozen=True)
class TunnelDiode:
    """The three-current characteristic of the module docstring; ``h(v) -> i`` (V -> A)."""

    ip: float          # A, tunnel peak current parameter
    vp: float          # V, tunnel peak voltage parameter
    iv: float          # A, excess current at v = V_v
    a: float           # 1/V, excess current exponent
    vv: float = 0.350  # V, valley voltage the excess current refers to (data sheet)
    i_s: float = 1e-12  # A, saturation current
    n: float = 1.0     # ideality factor
    vt: float = VT_300K

    def __post_init__(self) -> None:
        for name in ('ip', 'vp', 'iv', 'a', 'vv', 'i_s', 'n', 'vt'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f'TunnelDiode: {name} = {v!r} must be finite and positive')

    def _forward(self, v):
        z = v / (self.n * self.vt)
        zc = V_CLIP / (self.n * self.vt)
        ez = np.where(z < zc, np.exp(np.minimum(z, zc)), np.exp(zc) * (1.0 + z - zc))
        i = (self.ip * (v / self.vp) * np.exp(1.0 - v / self.vp)
             + self.iv * (np.exp(self.a * (v - self.vv)) - np.exp(-self.a * self.vv))
             + self.i_s * (ez - 1.0))
        di = (self.ip / self.vp * (1.0 - v / self.vp) * np.exp(1.0 - v / self.vp)
              + self.iv * self.a * np.exp(self.a * (v - self.vv))
              + self.i_s / (self.n * self.vt) * np.exp(np.minimum(z, zc)))
        return i, di

    def __call__(self, v):
        v = np.asarray(v, dtype=float)
        vf = np.maximum(v, 0.0)
        i, _ = self._forward(vf)
        out = np.where(v >= 0.0, i, self.slope0 * v)
        return out if out.ndim else float(out)

    def slope(self, v):
        """``dh/dv`` [A/V]."""
        v = np.asarray(v, dtype=float)
        _, di = self._forward(np.maximum(v, 0.0))
        out = np.where(v >= 0.0, di, self.slope0)
        return out if out.ndim else float(out)

    def scalar(self):
        """``(h, dh)``: :meth:`__call__` and :meth:`slope` as closures on one Python float
        (``math``, no arrays), the same formulas term by term (the test compares them on a
        grid). The rig's integrator evaluates them ~200 times per 0.5 ms step: the numpy
        forms cost 17 us a call, these ~2 us."""
        import math

        ip, vp, iv, a, vv, i_s = self.ip, self.vp, self.iv, self.a, self.vv, self.i_s
        nvt = self.n * self.vt
        zc = V_CLIP / nvt
        ezc = math.exp(zc)
        e_av = math.exp(-a * vv)
        s0 = self.slope0
        exp = math.exp

        def h(v: float) -> float:
            if v < 0.0:
                return s0 * v
            z = v / nvt
            ez = exp(z) if z < zc else ezc * (1.0 + z - zc)
            return (ip * (v / vp) * exp(1.0 - v / vp) + iv * (exp(a * (v - vv)) - e_av)
                    + i_s * (ez - 1.0))

        def dh(v: float) -> float:
            if v < 0.0:
                return s0
            z = v / nvt
            return (ip / vp * (1.0 - v / vp) * exp(1.0 - v / vp) + iv * a * exp(a * (v - vv))
                    + i_s / nvt * exp(z if z < zc else zc))

        return h, dh

    @property
    def slope0(self) -> float:
        """``dh/dv`` at 0 [A/V], also the reverse-bias conductance."""
        return float(self.ip / self.vp * np.e + self.iv * self.a * np.exp(-self.a * self.vv)
                     + self.i_s / (self.n * self.vt))


def _load_yaml(name: str) -> dict:
    with resources.files('diode_circuit').joinpath('data', name).open('r') as f:
        return yaml.safe_load(f)


#: The names of the fitted points, in :func:`fit_residuals` order.
FIT_POINTS = ('datasheet peak i', 'datasheet valley i', 'datasheet forward i',
              'B.6 W1 i', 'B.6 W2 i', 'B.6 W3 i', 'datasheet peak slope x 10 mV',
              'datasheet valley slope x 10 mV')


def fit_points() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(v, i, slope_v)``: the current points (data sheet, then Table B.6 vertices, V and
    A) and the voltages where the slope must vanish (data-sheet peak and valley)."""
    ds = _load_yaml('datasheet_1n3716.yaml')
    b6 = _load_yaml('diode_pwa_table_b6.yaml')
    v = [ds['peak']['v'], ds['valley']['v'], ds['forward']['v']]
    i = [ds['peak']['i'], ds['valley']['i'], ds['forward']['i']]
    k, d = b6['slopes'], b6['offsets']      # offsets with d_II = 0.0048 A (misprint fixed)
    for j, w in enumerate(b6['breaks']):    # vertex W_j: the end of cell j (its left cell)
        v.append(w)
        i.append(k[j] * w + d[j])
    return np.array(v), np.array(i), np.array([ds['peak']['v'], ds['valley']['v']])


def fit_residuals(h: TunnelDiode) -> np.ndarray:
    """Residuals [A] of ``h`` at the :data:`FIT_POINTS` (slopes times :data:`SLOPE_SCALE`)."""
    v, i, vs = fit_points()
    return np.concatenate([np.asarray(h(v)) - i, SLOPE_SCALE * np.asarray(h.slope(vs))])


def fit_tunnel_diode() -> TunnelDiode:
    """Least-squares ``I_p, V_p, I_v, A, I_s`` (``V_v``, ``n``, ``V_T`` fixed, module
    docstring) to the data-sheet and Table B.6 points; currents and saturation current are
    fitted on a log scale, every residual in A (so 1 mA weighs the same everywhere)."""
    vv = float(_load_yaml('datasheet_1n3716.yaml')['valley']['v'])

    def make(q):
        return TunnelDiode(ip=float(np.exp(q[0])), vp=float(q[1]), iv=float(np.exp(q[2])),
                           a=float(q[3]), vv=vv, i_s=float(np.exp(q[4])))

    q0 = np.array([np.log(4.7e-3), 0.065, np.log(3e-4), 10.0, np.log(1e-9)])
    lb = [np.log(1e-4), 0.02, np.log(1e-9), 1.0, np.log(1e-20)]
    ub = [np.log(5e-2), 0.2, np.log(1e-2), 100.0, np.log(1e-3)]
    sol = least_squares(lambda q: fit_residuals(make(q)) / 1e-3, q0, bounds=(lb, ub),
                        xtol=1e-14, ftol=1e-14, gtol=1e-14)
    if not sol.success:
        raise RuntimeError(f'fit_tunnel_diode: least_squares failed: {sol.message}')
    return make(sol.x)


def load_physical_diode() -> TunnelDiode:
    """The fitted characteristic stored in ``data/diode_physical.yaml``."""
    d = _load_yaml('diode_physical.yaml')['fitted']
    return TunnelDiode(**{k: float(d[k]) for k in
                          ('ip', 'vp', 'iv', 'a', 'vv', 'i_s', 'n', 'vt')})


def _main() -> None:   # pragma: no cover - regenerates data/diode_physical.yaml
    from .diode import peak_valley

    h = fit_tunnel_diode()
    r = fit_residuals(h)
    pv = peak_valley(h)
    doc = {
        'source': ('python -m diode_circuit.physical_diode (fit_tunnel_diode): '
                   'scipy.optimize.least_squares of the Sze/Roy three-current form to the '
                   'Table A.2 data-sheet points (data/datasheet_1n3716.yaml, zero slope at '
                   'peak and valley) and the Table B.6 vertices W1-W3 '
                   '(data/diode_pwa_table_b6.yaml, d_II = 0.0048 A). Fixed: vv (data-sheet '
                   'valley), n = 1, vt = kT/q at 300 K. Units A, V, 1/V.'),
        'fitted': {k: float(f'{getattr(h, k):.8g}') for k in
                   ('ip', 'vp', 'iv', 'a', 'vv', 'i_s', 'n', 'vt')},
        'residuals_ma': {name: float(f'{1e3 * x:.4g}') for name, x in zip(FIT_POINTS, r)},
        'peak': {'v': float(f'{pv.peak_v:.4g}'), 'i': float(f'{pv.peak_i:.4g}')},
        'valley': {'v': float(f'{pv.valley_v:.4g}'), 'i': float(f'{pv.valley_i:.4g}')},
    }
    print('# Smooth tunnel-diode characteristic of the simulated rig (the "true" 1N3716).\n'
          '# Regenerate: python -m diode_circuit.physical_diode > '
          'diode_circuit/data/diode_physical.yaml')
    print(yaml.safe_dump(doc, sort_keys=False, width=100), end='')


if __name__ == '__main__':   # pragma: no cover
    _main()
