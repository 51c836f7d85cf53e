"""The thesis' mass-spring-damper (2.4)-(2.26) through the generic cost comparison.

:func:`msd_benchmark` runs :func:`~pwa_plant.pwa.benchmark.compare_at_equal_error` and
:func:`~pwa_plant.pwa.benchmark.compare_free_run` on :func:`.examples.msd_pwa` against
:func:`.examples.msd_rhs` (``reproduce bench-pwa``, ``benchmarks/bench_pwa.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pwa_plant.pwa.benchmark import compare_at_equal_error, compare_free_run

from .examples import MSDParams, msd_pwa, msd_rhs

__all__ = ['msd_benchmark']


def msd_benchmark(quick: bool = False, repeats: int | None = None,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Mass-spring-damper (2.5) against its 3-cell PWA (2.25), at the project's 2 kHz.

    Input ``F = 10 sin(pi t) + 4 sin(7 t)`` N (the velocity visits all three cells), held at
    ``DT = 5e-4`` s over 10 s (``quick``: 1 s, fewer free-run steps tried). Returns the
    :func:`compare_at_equal_error`
    figures with the key ``speedup_msd`` (sampled stepping, solve_ivp at equal error) and
    the free-run comparison under ``free_*`` keys (``speedup_msd_free``).
    """
    p = MSDParams()
    dt = 5e-4
    t_end = 1.0 if quick else 10.0
    reps = repeats or (1 if quick else 3)

    def force(t):
        return np.array([10.0 * np.sin(np.pi * t) + 4.0 * np.sin(7.0 * t)])

    t = dt * np.arange(int(round(t_end / dt)))
    u = np.array([force(tk) for tk in t])

    def rhs(tt, x, uk):
        return msd_rhs(tt, x, uk[0], p)

    sampled = compare_at_equal_error(msd_pwa(p), rhs, [0.0, 0.0], u, dt, repeats=reps,
                                     progress=progress)
    dts = [t_end / m for m in ((2000, 200, 50) if quick else
                               (20000, 5000, 2000, 1000, 500, 200, 100))]
    free = compare_free_run(msd_pwa(p), rhs, [0.0, 0.0], force, t_end, repeats=reps,
                            progress=progress, pwa_dts=dts)
    out = dict(sampled)
    out['speedup_msd'] = sampled['speedup']
    out.update({f'free_{k}': v for k, v in free.items()})
    out['speedup_msd_free'] = free['speedup']
    return out
