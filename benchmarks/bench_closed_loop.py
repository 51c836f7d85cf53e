"""Closed-loop speed: steps per second of ``run_loop`` and the per-step cost of its parts.

    python benchmarks/bench_closed_loop.py [--repeat N]

Prints, for each scenario/model, the wall time of one full run and the steps per second
(best of N runs), then the per-call cost of the controller, the supervisor and the loop's own
bookkeeping (measured with a null plant that returns a constant measurement), in
microseconds. Wall-clock numbers depend on the machine; they are never asserted in tests.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from mode_switch.scenarios import (
    SCENARIOS,
    make_controller,
    make_supervisor,
    run_scenario,
    scenario_params,
)
from pwa_controller.loop import run_loop
from pwa_plant.hydraulics import MEASUREMENT_FIELDS


class NullPlant:
    """Constant measurement, no dynamics: what is left is the loop + controller + supervisor."""

    def __init__(self):
        self.t = 0.0
        self._y = np.array([0.05, 0.03, 6e6, 4e6, 2e6, 0.0, 0.1])

    def measure(self):
        return self._y

    true_output = measure

    def step(self, u, dt):
        self.t += dt


def _best(fn, repeat):
    best = float('inf')
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args(argv)
    warnings.simplefilter('ignore')
    print('scenario      model       sensors  steps   wall [s]  steps/s   x real time')
    for name, model, sensors in (('e41', 'full_order', True), ('e41', 'full_order', False),
                                 ('e41', 'pwa', True), ('paper-d-003', 'full_order', True),
                                 ('e42', 'full_order', True)):
        wall, res = _best(lambda name=name, model=model, sensors=sensors: run_scenario(
            name, model=model, sensors=sensors, record_true=True), args.repeat)
        n = res.loop.t.size
        sim = n * 5e-4
        print(f'{name:13s} {model:11s} {str(sensors):8s} {n:6d}  {wall:8.2f}  {n / wall:8.0f}'
              f'  {sim / wall:6.2f}')
    spec = SCENARIOS['e41']
    params = scenario_params(spec)
    n = 40000
    y = NullPlant().measure().tolist()
    ctl = make_controller(spec, params)
    t0 = time.perf_counter()
    for k in range(n):
        ctl.step(y, -1 if k < n // 2 else 1, 0.05, 5e-4)
    t_ctl = (time.perf_counter() - t0) / n
    sup = make_supervisor(spec)
    t0 = time.perf_counter()
    for k in range(n):
        sup.update(k * 5e-4, y)
    t_sup = (time.perf_counter() - t0) / n
    wall, _ = _best(lambda: run_loop(NullPlant(), make_controller(spec, params),
                                     make_supervisor(spec), n * 5e-4,
                                     fields=MEASUREMENT_FIELDS), args.repeat)
    t_loop = wall / n
    print(f'\nper step [us]: controller {1e6 * t_ctl:.2f}, supervisor {1e6 * t_sup:.2f}, '
          f'loop with null plant (all three + recording) {1e6 * t_loop:.2f} '
          f'-> {1 / t_loop:.0f} steps/s ceiling')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
