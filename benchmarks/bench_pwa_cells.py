"""Cost of PWA simulation and checks against the cell count, and PWA vs solve_ivp at equal error.

The pendulum of the tutorial (examples/pendulum/pendulum.py: gravity, viscous and Coulomb-like
friction, saturated torque) cut into 120, 459, 1989 and 4374 cells (8 x 5 x 3, 17 x 9 x 3,
39 x 17 x 3, 54 x 27 x 3 secant cells of gravity x Coulomb x saturation, the counts of
issue 13). For each model:

- ``check``: wall time of ``check_partition`` + ``continuity`` (grid fast paths);
- ``bulk``: wall seconds per simulated second of ``simulate_pwa`` under a sampled input known
  in advance (bulk in-cell advance), ``dt`` = 1 ms;
- ``step``: the same under sampled feedback (a callable input: one sample at a time, as a
  plant node runs), ``tau = -2 theta - 0.5 omega`` plus a 1.5 N m square wave;
- ``switches`` in the run;
- ``pwa_err`` / ``ivp_cost``: the PWA model's error against a tight solve_ivp of the nonlinear
  model, and the cost of solve_ivp (RK45, restarted per sample) loosened to the same error
  (``pwa_plant.pwa.benchmark.compare_at_equal_error``).

Run (on an idle machine for figures; ``--quick`` is a smoke run of two models and 0.5 s):

    PYTHONPATH=src/pwa_plant python benchmarks/bench_pwa_cells.py [--quick] [--seconds S]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

from pwa_plant.pwa.benchmark import compare_at_equal_error
from pwa_plant.pwa.linearise import secant_breakpoints
from pwa_plant.pwa.modelfile import Characteristic, PWAModel
from pwa_plant.pwa.simulate import simulate_pwa

ROOT = Path(__file__).resolve().parents[1]
COUNTS = {120: (8, 5), 459: (17, 9), 1989: (39, 17), 4374: (54, 27)}


def pendulum():
    spec = importlib.util.spec_from_file_location('pendulum',
                                                  ROOT / 'examples' / 'pendulum' / 'pendulum.py')
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.MODEL


def model_with(nl, n_grav: int, n_coul: int) -> PWAModel:
    """The pendulum with ``n_grav`` x ``n_coul`` x 3 cells (secants of least worst error)."""
    chars = []
    for c, n in zip(nl.nonlinearities, (n_grav, n_coul, None)):
        lo, hi = nl.domain[c.of]
        if n is None:
            from pwa_plant.pwa.linearise import secant_linearise
            pwa = secant_linearise(c.fn, c.points)
        else:
            pwa = secant_breakpoints(c.fn, lo, hi, n_cells=n)
        e = [0.0, 0.0]
        for s, v in c.enters.items():
            e[[name for name, _ in nl.states].index(s)] = v
        chars.append(Characteristic(c.name, c.of, pwa, tuple(e)))
    return PWAModel.from_grid(nl.name, nl.states, nl.inputs,
                              {'A': nl.A, 'B': nl.B, 'f': nl.f}, chars, nl.domain)


def best(fn, repeats: int) -> tuple[float, object]:
    t, out = float('inf'), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='smoke run: 2 models, 0.5 s')
    ap.add_argument('--seconds', type=float, default=5.0, help='simulated seconds (5)')
    ap.add_argument('--repeats', type=int, default=3)
    args = ap.parse_args(argv)
    nl = pendulum()
    counts = [120, 459] if args.quick else list(COUNTS)
    t_sim = 0.5 if args.quick else args.seconds
    reps = 1 if args.quick else args.repeats
    dt = 1e-3
    n = int(round(t_sim / dt))
    t = dt * np.arange(n)
    square = 1.5 * np.sign(np.sin(2 * np.pi * 0.5 * t))
    u_open = (square + 0.5 * np.sin(2 * np.pi * 1.3 * t))[:, None]
    x0 = np.array([0.5, 0.0])

    def feedback(tt, x):
        k = min(int(tt / dt), n - 1)
        return np.array([float(np.clip(-2.0 * x[0] - 0.5 * x[1] + square[k], -4.0, 4.0))])

    print(f'pendulum, {t_sim:g} s simulated at dt = {dt:g} s, best of {reps}')
    print(f'{"cells":>6s} {"check [s]":>10s} {"bulk [ms/s]":>12s} {"step [ms/s]":>12s} '
          f'{"switches":>9s} {"pwa_err":>9s} {"ivp [ms/s]":>11s} {"ivp_rtol":>9s}')
    for count in counts:
        m = model_with(nl, *COUNTS[count])
        s = m.system
        assert len(s.cells) == count, (count, len(s.cells))
        t_check, _ = best(lambda s=s: (s.check_partition(), s.continuity()), 1)
        t_bulk, r = best(lambda s=s: simulate_pwa(s, x0, u_open, dt=dt, n_steps=n), reps)
        t_step, r2 = best(lambda s=s: simulate_pwa(s, x0, feedback, dt=dt, n_steps=n), reps)
        if r.outcome != 'ok' or r2.outcome != 'ok':
            print(f'{count}: run ended {r.outcome} / {r2.outcome}: {r.message} {r2.message}')
            return 1
        cmp = compare_at_equal_error(s, nl.rhs, x0, u_open, dt, repeats=reps)
        print(f'{count:6d} {t_check:10.3f} {1e3 * t_bulk / t_sim:12.3f} '
              f'{1e3 * t_step / t_sim:12.3f} {len(r2.switches):9d} {cmp["pwa_error"]:9.2e} '
              f'{1e3 * cmp["nl_cost"]:11.3f} {cmp["nl_rtol"]:9.1e}')
        sys.stdout.flush()
    return 0


if __name__ == '__main__':
    sys.exit(main())
