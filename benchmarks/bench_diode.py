"""Tunnel-diode benchmark: cost per simulated second of the sampled closed-loop 0.2 V run
(Table B.5 gains, limit cycle), polynomial model against the PWA model at equal accuracy.

    python benchmarks/bench_diode.py [--quick]

Prints the figures of diode_circuit.studies.diode_benchmark (wall clock, best of 3).
"""

from __future__ import annotations

import argparse

from diode_circuit.studies import diode_benchmark


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='0.03 s instead of 0.1 s, 1 repeat')
    args = ap.parse_args()
    b = diode_benchmark(args.quick, progress=print)
    print(f"simulated {b['t_sim']} s of the closed loop at r = 0.2 V (2 kHz)")
    print(f"PWA (exact per cell):   {b['pwa_cost']:.3g} s per simulated s, "
          f"error {b['pwa_error_v']:.2g} V")
    print(f"polynomial (LSODA):     {b['poly_cost']:.3g} s per simulated s, rtol "
          f"{b['poly_rtol']:g}, error {b['poly_error_v']:.2g} V")
    print(f"speedup (polynomial cost / PWA cost): {b['speedup']:.3g}")
    print(f"the two models differ by up to {b['model_difference_v']:.3g} V on this run")


if __name__ == '__main__':
    main()
