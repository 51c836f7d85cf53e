"""Open-loop model evaluation of C.7: sinusoidal valve inputs on all three models.

``u = A sin(2 pi f t)`` with ``A`` = 20 / 40 / 60 % and ``f`` = 1 / 2 / 3 Hz, free motion,
starting at rest near the retracted end (``x0 = 5 mm``, as the C.6 runs start retracted),
six periods. The drift is the mean rod velocity over the last five periods,
``(x(t_end) - x(t_end - 5 T)) / 5 T``. The thesis' findings (C.7): the full-order model
drifts in the positive direction (unequal areas), the reduced one does not, the PWA model
stays close to the reduced one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import DT, HydraulicParams
from .plant import MODELS, HydraulicPlant

__all__ = ['OpenLoopRun', 'open_loop_run', 'drift_table', 'AMPLITUDES', 'FREQUENCIES']

AMPLITUDES = (0.2, 0.4, 0.6)
FREQUENCIES = (1.0, 2.0, 3.0)


@dataclass
class OpenLoopRun:
    """One sinusoidal run: time [s], command [1], position [m], velocity [m/s], P_L [Pa]."""

    model: str
    amplitude: float
    frequency: float
    t: np.ndarray
    u: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    p_l: np.ndarray
    violations: list
    p_s: np.ndarray | None = None   # Pa, supply pressure per step (runs with a Supply)
    demand: np.ndarray | None = None  # (N, 2): valve supply edge c = K |z|, fed chamber P_x

    @property
    def drift(self) -> float:
        """Mean velocity over the last five periods [m/s]."""
        m = int(round(5.0 / self.frequency / DT))
        return float((self.x[-1] - self.x[-1 - m]) / (m * DT))


def open_loop_run(params: HydraulicParams, model: str, amplitude: float, frequency: float,
                  periods: int = 6, x0: float = 0.005, pwa_flow=None, supply=None,
                  p_s_step: float = 5e3) -> OpenLoopRun:
    """Simulate one C.7 run (command sampled at mid-step, held for ``DT``).

    ``pwa_flow`` selects the PWA flow variant (default :meth:`PWAFlow.for_supply`).
    ``supply`` (a :class:`~pwa_plant.hydraulics.supply.Supply`, full-order model only) moves
    ``P_S`` every step from the valve's demand, quantised to ``p_s_step`` [Pa] (0.05 bar).
    """
    if model not in MODELS:
        raise ValueError(f'open_loop_run: model must be one of {MODELS}, got {model!r}')
    if not 0 < amplitude <= 1:
        raise ValueError(f'open_loop_run: amplitude must be in (0, 1], got {amplitude}')
    if not frequency > 0 or periods < 6:
        raise ValueError('open_loop_run: need frequency > 0 and at least 6 periods')
    plant = HydraulicPlant(params, model=model, environment='free', x0={'x': x0},
                           on_violation='record', pwa_flow=pwa_flow)
    n = int(round(periods / frequency / DT))
    t = (np.arange(n) + 1) * DT
    u = amplitude * np.sin(2.0 * math.pi * frequency * (np.arange(n) + 0.5) * DT)
    out = np.empty((n, 3))
    true = plant.true_output
    if supply is None:
        step = plant.step
        for k in range(n):
            step(u[k], DT)
            y = true()
            out[k, 0] = y[0]
            out[k, 1] = y[1]
            out[k, 2] = y[4]
        return OpenLoopRun(model, amplitude, frequency, t, u, out[:, 0], out[:, 1],
                           out[:, 2], list(plant.violations))
    if model != 'full_order':
        raise ValueError('open_loop_run: a sagging supply needs the full-order model (the '
                         'reduced and PWA models take P_S as a constant, C.4)')
    from .supply import valve_demand
    p_s = params.P_S
    p_s_trace = np.empty(n)
    demand = np.empty((n, 2))
    for k in range(n):
        c, p_x = valve_demand(plant.params, plant._s)
        demand[k] = c, p_x
        p_s = supply.step(p_s, c, p_x, DT)
        plant.set_supply_pressure(round(p_s / p_s_step) * p_s_step)
        p_s_trace[k] = plant.params.P_S
        plant.step(u[k], DT)
        y = true()
        out[k, 0] = y[0]
        out[k, 1] = y[1]
        out[k, 2] = y[4]
    return OpenLoopRun(model, amplitude, frequency, t, u, out[:, 0], out[:, 1], out[:, 2],
                       list(plant.violations), p_s_trace, demand)


def drift_table(params: HydraulicParams, amplitudes=AMPLITUDES, frequencies=FREQUENCIES,
                models=MODELS + ('pwa_literal',), periods: int = 6, progress: bool = False
                ) -> dict[tuple[str, float, float], OpenLoopRun]:
    """All runs, keyed ``(model, amplitude, frequency)``.

    ``'pwa_literal'`` is the PWA model with (C.17), (C.20), (C.21) read literally
    (``PWAFlow(include_cqp=True, signed=False)``), see :mod:`pwa_model`.
    """
    from .pwa_model import PWAFlow
    literal = PWAFlow.for_supply(params, include_cqp=True, signed=False)
    runs = {}
    for model in models:
        for a in amplitudes:
            for f in frequencies:
                if model == 'pwa_literal':
                    runs[model, a, f] = open_loop_run(params, 'pwa', a, f, periods,
                                                      pwa_flow=literal)
                    runs[model, a, f].model = 'pwa_literal'
                    continue
                runs[model, a, f] = open_loop_run(params, model, a, f, periods)
                if progress:
                    print(f'  fig-c10 {model} {a:.0%} {f:g} Hz: drift '
                          f'{runs[model, a, f].drift * 1e3:+.3f} mm/s', flush=True)
    return runs
