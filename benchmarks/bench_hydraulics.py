"""Benchmark of the hydraulic rig models (issue 4): control periods per wall second.

Usage: ``PYTHONPATH=src/pwa_plant .venv/bin/python benchmarks/bench_hydraulics.py [seconds]``
Goals: full order >= 20x real time, PWA >= 5x cheaper than the full order.
"""

from __future__ import annotations

import sys

from pwa_plant.hydraulics.bench import benchmark

if __name__ == '__main__':
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    res = benchmark(seconds=seconds, repeats=3, verbose=True)
    print(f"PWA / full order: {res['pwa_cheaper_than_full_order']:.1f}x cheaper (wall), "
          f"{res['pwa_cheaper_than_full_order_cpu']:.1f}x (CPU time)")
