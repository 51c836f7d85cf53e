"""Speed of the rig models: control periods simulated per wall second, one process.

The workload is what the closed loop (``pwa_controller.loop.run_loop``) does per control
period: ``plant.step(u, DT)`` then ``plant.measure_values()``, here under an open-loop
sinusoid (40 % at 2 Hz, C.7) in free motion, into the hard stop and against the antagonist.
The figure reported is the real-time factor ``simulated seconds / wall seconds`` (best of
``repeats``, since the machine is shared), and the same over process CPU seconds (``*_cpu``);
the rounds interleave the configurations.
"""

from __future__ import annotations

import math
import statistics
import time

from .params import DT, HydraulicParams, load_params
from .plant import MODELS, HydraulicPlant

__all__ = ['real_time_factor', 'benchmark']


def real_time_factor(params: HydraulicParams, model: str, environment: str = 'free',
                     seconds: float = 1.0, repeats: int = 3, cpu: bool = False,
                     **plant_kw) -> float:
    """Best real-time factor of ``repeats`` runs of ``seconds`` simulated time.

    ``cpu=True`` divides by the process CPU time instead of the wall time (less disturbed
    by other load on a shared machine).
    """
    n = int(round(seconds / DT))
    best = 0.0
    clock = time.process_time if cpu else time.perf_counter
    for _ in range(repeats):
        plant = HydraulicPlant(params, model=model, environment=environment,
                               x0={'x': 0.1}, **plant_kw)
        step, measure = plant.step, plant.measure_values
        t0 = clock()
        for k in range(n):
            step(0.4 * math.sin(2.0 * math.pi * 2.0 * k * DT), DT)
            measure()
        spent = max(clock() - t0, 1e-9)
        best = max(best, n * DT / spent)
    return best


def benchmark(seconds: float = 1.0, repeats: int = 3, params: HydraulicParams | None = None,
              verbose: bool = False) -> dict[str, float]:
    """``rtf_<model>`` (free motion), ``rtf_<model>_<environment>`` for the others.

    Interleaved: every round measures each configuration once and the best round counts for
    the ``rtf_*`` figures, so a change of the machine's load does not bias one model against
    another. ``pwa_cheaper_than_full_order[_<environment>][_cpu]`` is the median over the
    rounds of the ratio within a round (PWA and full order measured back to back), which a
    burst of load in one round cannot move the way a ratio of two bests can.
    """
    params = params or load_params('paper_e')
    configs = [(env, model) for env in ('free', 'hard_stop', 'antagonist') for model in MODELS]
    out: dict[str, float] = {}
    ratios: dict[str, list[float]] = {}
    for _ in range(repeats):
        rnd: dict[str, float] = {}
        for env, model in configs:
            key = f'rtf_{model}' + ('' if env == 'free' else f'_{env}')
            for cpu, k in ((False, key), (True, key + '_cpu')):
                r = real_time_factor(params, model, env, seconds, 1, cpu=cpu)
                rnd[k] = r
                out[k] = max(out.get(k, 0.0), r)
        for env in ('free', 'hard_stop', 'antagonist'):
            sfx = '' if env == 'free' else f'_{env}'
            for c in ('', '_cpu'):
                ratios.setdefault(f'pwa_cheaper_than_full_order{sfx}{c}', []).append(
                    rnd[f'rtf_pwa{sfx}{c}'] / rnd[f'rtf_full_order{sfx}{c}'])
    for k, v in ratios.items():
        out[k] = statistics.median(v)
    if verbose:
        for env, model in configs:
            key = f'rtf_{model}' + ('' if env == 'free' else f'_{env}')
            print(f'{key:28s} {out[key]:8.1f} x real time (wall), '
                  f'{out[key + "_cpu"]:8.1f} (CPU time) = '
                  f'{1e6 * DT / out[key + "_cpu"]:5.1f} us CPU per control period', flush=True)
        for env in ('free', 'hard_stop', 'antagonist'):
            k = 'pwa_cheaper_than_full_order' + ('' if env == 'free' else f'_{env}')
            print(f'PWA / full order, {env:10s}: {out[k]:4.1f}x cheaper (wall), '
                  f'{out[k + "_cpu"]:4.1f}x (CPU time); median of {repeats} rounds '
                  f'(wall: {", ".join(f"{r:.1f}" for r in ratios[k])})', flush=True)
    return out
