"""The identification experiments of C.6, run on the simulated rig (full-order model).

- :func:`valve_frf` / :func:`identify_valve` (C.6.1): sinusoidal commands at 10 / 25 / 90 %
  opening, 2-100 Hz (2-50 Hz at 90 %) in 2 Hz steps; the measured spool position is fitted
  over four periods with a sinusoid, giving magnitude and phase; (C.1) is fitted to the FRF
  by least squares, returning ``omega0`` and ``zeta`` (Table C.2).
- :func:`deadzone_sweep` (C.6.2): constant commands 1-20 % in 0.5 % steps, from fully
  retracted (``u > 0``) or fully extended (``u < 0``); the rod velocity is the slope of a
  least-squares line through the position (Fig. C.6). The dead band is where the line
  through the clearly open points (|u| >= 13 %) reaches zero velocity.
- :func:`stribeck_sweep` (C.6.3): constant commands 5-50 % in 1 % steps against a constant
  counter-force; steady velocity from the position slope, friction from (C.10) with the
  averaged ``P_A``, ``P_B``, ``F_L`` (acceleration zero); (C.11) fitted to the points
  (Fig. C.8) with :func:`fit_stribeck.fit_stribeck`.

Every run uses the rig's sensors (16-bit, :class:`SensorConfig`), noise-free by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .fit_stribeck import FitResult, fit_stribeck
from .params import DT, HydraulicParams
from .plant import HydraulicPlant
from .sensors import MEASUREMENT_FIELDS, SensorConfig

__all__ = ['valve_frf', 'fit_second_order', 'identify_valve', 'deadzone_sweep',
           'DeadzoneSweep', 'stribeck_sweep', 'StribeckSweep', 'FRF_OPENINGS',
           'frf_frequencies']

FRF_OPENINGS = (0.10, 0.25, 0.90)
_IX = {f: i for i, f in enumerate(MEASUREMENT_FIELDS)}


def frf_frequencies(opening: float, step: float = 2.0) -> np.ndarray:
    """2 Hz to 100 Hz (50 Hz at 90 % opening) in ``step`` Hz (C.6.1)."""
    f_max = 50.0 if opening > 0.5 else 100.0
    return np.arange(2.0, f_max + 1e-9, step)


def _sine_fit(t: np.ndarray, y: np.ndarray, omega: float) -> complex:
    """Least-squares ``y ~ a sin(w t) + b cos(w t) + c``; returns ``a + j b``."""
    m = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    a, b, _ = np.linalg.lstsq(m, y, rcond=None)[0]
    return complex(a, b)


def valve_frf(params: HydraulicParams, opening: float, freqs, periods_settle: int = 2,
              periods_fit: int = 4, sensors: SensorConfig | None = None) -> np.ndarray:
    """Measured FRF ``nu/u`` (complex) of the simulated valve at ``freqs`` [Hz].

    The command ``opening * sin(2 pi f t)`` is sampled at mid-step and held for ``DT``
    (the held signal's fundamental then has no delay); the spool sensor is read after every
    step. A fresh rig per frequency, rod starting mid-stroke.
    """
    if not 0 < opening <= 1:
        raise ValueError(f'valve_frf: opening must be in (0, 1], got {opening}')
    sensors = SensorConfig() if sensors is None else sensors
    out = []
    for f in np.asarray(freqs, float):
        if not 0 < f < 0.5 / DT:
            raise ValueError(f'valve_frf: frequency {f} Hz outside (0, {0.5 / DT}) Hz')
        w = 2.0 * math.pi * f
        plant = HydraulicPlant(params, 'full_order', 'free', sensors=sensors,
                               x0={'x': 0.1}, on_violation='record')
        n_settle = int(math.ceil(periods_settle / f / DT))
        n_fit = int(round(periods_fit / f / DT))
        ys = np.empty(n_fit)
        for k in range(n_settle + n_fit):
            plant.step(opening * math.sin(w * (k + 0.5) * DT), DT)
            if k >= n_settle:
                ys[k - n_settle] = plant.measure()[_IX['spool']]
        t = (np.arange(n_settle, n_settle + n_fit) + 1) * DT
        # the held command's fundamental: amplitude sinc(w DT / 2), no delay
        gain_zoh = math.sin(w * DT / 2) / (w * DT / 2)
        out.append(_sine_fit(t, ys, w) / (opening * gain_zoh))
    return np.array(out)


def fit_second_order(freqs, frf, x0=(500.0, 0.7)) -> tuple[float, float]:
    """Least-squares fit of (C.1) ``w0^2 / (s^2 + 2 zeta w0 s + w0^2)`` to an FRF."""
    w = 2.0 * math.pi * np.asarray(freqs, float)
    g = np.asarray(frf, complex)

    def resid(q):
        w0, zeta = q
        model = w0 ** 2 / (w0 ** 2 - w ** 2 + 2j * zeta * w0 * w)
        r = model - g
        return np.concatenate([r.real, r.imag])

    sol = least_squares(resid, np.asarray(x0, float), bounds=([1.0, 0.01], [1e5, 5.0]))
    return float(sol.x[0]), float(sol.x[1])


def identify_valve(params: HydraulicParams, step: float = 2.0, openings=FRF_OPENINGS,
                   progress: bool = False) -> dict[float, tuple[float, float, np.ndarray,
                                                                 np.ndarray]]:
    """``{opening: (omega0, zeta, freqs, frf)}`` for Table C.2."""
    res = {}
    for a in openings:
        freqs = frf_frequencies(a, step)
        frf = valve_frf(params, a, freqs)
        w0, zeta = fit_second_order(freqs, frf)
        res[a] = (w0, zeta, freqs, frf)
        if progress:
            print(f'  table-c2 {a:.0%}: omega0 = {w0:.1f} rad/s, zeta = {zeta:.3f}', flush=True)
    return res


def _slope(t: np.ndarray, x: np.ndarray) -> float:
    return float(np.polyfit(t, x, 1)[0])


@dataclass
class DeadzoneSweep:
    """Fig. C.6: commands [1] and rod velocities [m/s] for both directions."""

    u_pos: np.ndarray
    v_pos: np.ndarray
    u_neg: np.ndarray
    v_neg: np.ndarray

    @staticmethod
    def _band(u: np.ndarray, v: np.ndarray, open_from: float) -> float:
        sel = np.abs(u) >= open_from
        k, d = np.polyfit(u[sel], v[sel], 1)
        return float(-d / k)

    def deadband(self, open_from: float = 0.13) -> tuple[float, float]:
        """Zero-velocity intercepts of the lines through the open points (pos, neg)."""
        return (self._band(self.u_pos, self.v_pos, open_from),
                self._band(self.u_neg, self.v_neg, open_from))


def deadzone_sweep(params: HydraulicParams, openings=None, duration: float = 0.6,
                   settle: float = 0.1, sensors: SensorConfig | None = None) -> DeadzoneSweep:
    """The C.6.2 sweep on the simulated rig (full order, free motion)."""
    openings = np.arange(0.01, 0.2001, 0.005) if openings is None else np.asarray(openings)
    sensors = SensorConfig() if sensors is None else sensors
    if not 0 < settle < duration:
        raise ValueError(f'deadzone_sweep: need 0 < settle < duration, got {settle}, '
                         f'{duration}')
    n = int(round(duration / DT))
    k0 = int(round(settle / DT))
    t = (np.arange(n) + 1) * DT
    res = {}
    for sign in (1.0, -1.0):
        vs = []
        for a in openings:
            x0 = 0.0 if sign > 0 else params.stroke
            plant = HydraulicPlant(params, 'full_order', 'free', sensors=sensors,
                                   x0={'x': x0}, on_violation='record')
            xs = np.empty(n)
            for k in range(n):
                plant.step(sign * a, DT)
                xs[k] = plant.measure()[_IX['x']]
            # only the part before an end stop is reached
            inside = (xs > 0.002) & (xs < params.stroke - 0.002)
            sel = np.arange(n) >= k0
            if np.count_nonzero(sel & inside) > 20:
                sel &= inside
            vs.append(_slope(t[sel], xs[sel]))
        res[sign] = np.array(vs)
    return DeadzoneSweep(openings.copy(), res[1.0], -openings.copy(), res[-1.0])


@dataclass
class StribeckSweep:
    """Fig. C.8: steady velocities [m/s] and friction forces [N], and the (C.11) fit."""

    u: np.ndarray
    v: np.ndarray
    f: np.ndarray
    fit: FitResult
    traces: list = field(default_factory=list)   # (t [s], x [m]) of each run (Fig. C.7)


def stribeck_sweep(params: HydraulicParams, openings=None, counter_force: float = 1000.0,
                   max_time: float = 1.5, sensors: SensorConfig | None = None
                   ) -> StribeckSweep:
    """The C.6.3 sweep: constant commands against ``counter_force`` [N] (not printed).

    Extending runs start fully retracted against ``+counter_force``, retracting runs fully
    extended against ``-counter_force`` (the second cylinder pulls). Each run lasts until
    the rod has covered 80 % of the stroke or ``max_time``; velocity and mean forces are
    taken over the middle 60 % of the samples.
    """
    openings = np.arange(0.05, 0.5001, 0.01) if openings is None else np.asarray(openings)
    sensors = SensorConfig() if sensors is None else sensors
    p = params
    us, vs, fs, traces = [], [], [], []
    n_max = int(round(max_time / DT))
    for sign in (1.0, -1.0):
        for a in openings:
            x0 = 0.0 if sign > 0 else p.stroke
            plant = HydraulicPlant(p, 'full_order', 'free', sensors=sensors, x0={'x': x0},
                                   load_force=sign * counter_force, on_violation='record')
            rows = []
            for _ in range(n_max):
                plant.step(sign * a, DT)
                rows.append(plant.measure())
                if abs(rows[-1][0] - x0) > 0.8 * p.stroke:
                    break
            y = np.array(rows)
            n = len(y)
            sel = slice(int(0.2 * n), int(0.8 * n))
            t = (np.arange(n) + 1) * DT
            v = _slope(t[sel], y[sel, _IX['x']])
            f = (np.mean(y[sel, _IX['p_a']]) * p.A_A - np.mean(y[sel, _IX['p_b']]) * p.A_B
                 - np.mean(y[sel, _IX['f_l']]))
            us.append(sign * a)
            vs.append(v)
            fs.append(f)
            traces.append((t, y[:, _IX['x']].copy()))
    v = np.array(vs)
    f = np.array(fs)
    fit = fit_stribeck(v, f, x0=p.stribeck.as_tuple())
    return StribeckSweep(np.array(us), v, f, fit, traces)
