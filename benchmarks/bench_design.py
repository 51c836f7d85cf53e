"""Gain-design speed: reports, pole placement, SDPs and one optimisation evaluation.

    python benchmarks/bench_design.py [--repeat N]

Prints the best-of-N wall time of: building and analysing both Paper E closed loops
(poles, zeros, bandwidth: what ``design poles`` does without plots), one pole placement with
the linear scenario check, each SDP of ``hydraulic_lmi.project_cases``, the multiple-Lyapunov study
(Fig. E.5, 4 periods), and one closed-loop simulation of the Paper D optimisation per mode
(the unit of cost of ``least_squares``: one per free gain per iteration). Wall-clock numbers
depend on the machine; they are never asserted in tests.
"""

from __future__ import annotations

import argparse
import time

from pwa_controller.design import hydraulic_lmi
from pwa_controller.design import hydraulic_models as dm
from pwa_controller.design.analysis import minimal_poles
from pwa_controller.design.hydraulic_placement import place_mode
from pwa_controller.design.lyapunov import periodic_switching_study
from pwa_controller.design.optimise import SCENARIOS_D, TABLE_D1, _simulate_with_uf
from pwa_controller.design.paper_e import load_plant_params, table_e2_report
from pwa_controller.gains import GAIN_PRESETS


def best(fn, repeat: int) -> float:
    out = float('inf')
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--repeat', type=int, default=3)
    n = ap.parse_args().repeat
    params = load_plant_params('paper_e')
    consts = dm.hydraulic_constants(params)
    op = dm.printed_operating_point(params, dm.POSITION)
    kept, _ = minimal_poles(dm.paper_e_closed_loop(consts, op, GAIN_PRESETS['paper_e'].position))
    rows = [
        ('Table E.2 report (both modes)', lambda: table_e2_report(params)),
        ('pole placement + linear check', lambda: place_mode(consts, op, kept)),
        ('Fig. E.5 study (4 periods)', lambda: periodic_switching_study(periods=4)),
    ]
    for name in ('linear', 'switched', 'hydraulic'):
        rows.append((f'SDPs: {name}', lambda name=name: hydraulic_lmi.project_cases(name)))
    pd = load_plant_params('paper_d')
    for mode in (dm.POSITION, dm.FORCE):
        sc = SCENARIOS_D[mode]
        rows.append((f'optimisation: one {dm.mode_name(mode)} run ({sc.t_end} s)',
                     lambda sc=sc, mode=mode: _simulate_with_uf(sc, TABLE_D1[mode], pd)))
    print(f'best of {n}:')
    for name, fn in rows:
        print(f'  {name:<42} {1e3 * best(fn, n):9.1f} ms')


if __name__ == '__main__':
    main()
