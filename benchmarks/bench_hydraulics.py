"""Benchmark of the hydraulic rig models (issue 4): control periods per wall second.

Usage: ``PYTHONPATH=src/pwa_plant python benchmarks/bench_hydraulics.py [seconds [rounds]]``
Goals: full order >= 20x real time, PWA >= 5x cheaper than the full order.
"""

from __future__ import annotations

import sys

from pwa_plant.hydraulics.bench import benchmark

if __name__ == '__main__':
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    benchmark(seconds=seconds, repeats=rounds, verbose=True)
