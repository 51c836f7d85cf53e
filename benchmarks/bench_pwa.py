"""Benchmark: PWA simulation against the nonlinear model at equal error (issue 3, Speed).

Prints, for the mass-spring-damper (2.4)-(2.26), the cost per step and per simulated second
and the error against a tight-tolerance nonlinear reference, for

- the PWA model, exact per cell, in bulk (input known in advance) and one step at a time
  (as under feedback, e.g. the plant node);
- the nonlinear model with solve_ivp per sample, tolerance loosened as far as its error
  stays within the PWA model's; and fixed-step RK4 (one step per sample);
- a free run (smooth input, every method picks its own steps).

Not a test. Run from the workspace root:

    PYTHONPATH=src/pwa_plant .venv/bin/python benchmarks/bench_pwa.py [--quick] [--repeats N]

OpenBLAS threads are pinned to 1 (before numpy loads) unless already set: for the tiny
matrices here, threaded BLAS on a loaded machine costs up to 100x more per call.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

from pwa_plant.thesis.benchmark import msd_benchmark  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='2 s horizon instead of 10 s')
    ap.add_argument('--repeats', type=int, default=5, help='timings: best of N runs')
    args = ap.parse_args()
    print(f'mass-spring-damper, DT = 5e-4 s, OPENBLAS_NUM_THREADS = '
          f'{os.environ["OPENBLAS_NUM_THREADS"]}')
    r = msd_benchmark(quick=args.quick, repeats=args.repeats, progress=print)
    us = 1e6
    print()
    print(f'{"method":42s} {"us/step":>10s} {"ms/sim s":>10s} {"error":>10s}')
    rows = [
        ('PWA exact, bulk (input known ahead)', r['pwa_cost_per_step'], r['pwa_cost'],
         r['pwa_error']),
        ('PWA exact, one step at a time', r['pwa_step_cost_per_step'], r['pwa_step_cost'],
         r['pwa_error']),
        (f'nonlinear solve_ivp per sample (rtol {r["nl_rtol"]:g})', r['nl_cost_per_step'],
         r['nl_cost'], r['nl_error']),
        ('nonlinear RK4, 1 step per sample', r['rk4_cost_per_step'], r['rk4_cost'],
         r['rk4_error']),
    ]
    for name, per_step, per_s, err in rows:
        print(f'{name:42s} {per_step * us:10.3g} {per_s * 1e3:10.3g} {err:10.3g}')
    print()
    print(f'speedup_msd (solve_ivp / PWA bulk)          {r["speedup_msd"]:8.3g}')
    print(f'solve_ivp / PWA one step at a time           {r["speedup_stepwise"]:8.3g}')
    print(f'RK4 / PWA bulk                               {r["speedup_vs_rk4"]:8.3g}')
    print(f'RK4 / PWA one step at a time                 {r["speedup_stepwise_vs_rk4"]:8.3g}')
    print(f'free run: PWA dt {r["free_pwa_dt"]:g} s error {r["free_pwa_error"]:.3g} '
          f'{r["free_pwa_cost"] * 1e3:.3g} ms/s; solve_ivp rtol {r["free_nl_rtol"]:g} error '
          f'{r["free_nl_error"]:.3g} {r["free_nl_cost"] * 1e3:.3g} ms/s; '
          f'speedup_msd_free {r["speedup_msd_free"]:.3g}')


if __name__ == '__main__':
    main()
