#!/usr/bin/env python3
"""Re-run the Stribeck fit behind the hydraulics YAML files (issue 4, C.6.3).

Regenerates 46 + 45 velocity/force points from Table C.5 (cell IV slope 1.833e4) and fits
(C.11) by least squares (pwa_plant.hydraulics.fit_stribeck), printing the values to put in
``src/pwa_plant/pwa_plant/data/hydraulics_*.yaml`` and how far the YAML ones are from them.

Usage: PYTHONPATH=src/pwa_plant .venv/bin/python scripts/fit_stribeck.py [--noise N] [--seed S]
"""

from __future__ import annotations

import argparse

from pwa_plant.hydraulics import load_params
from pwa_plant.hydraulics.fit_stribeck import fit_stribeck, regenerate_measurements


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--noise', type=float, default=0.0, help='force noise std [N] (default 0)')
    ap.add_argument('--seed', type=int, default=0, help='noise seed')
    args = ap.parse_args()
    v, f = regenerate_measurements(noise=args.noise, seed=args.seed)
    res = fit_stribeck(v, f)
    print(f'fit to {v.size} points: rms {res.rms:.3f} N, max {res.max_abs:.3f} N')
    names = ('f_c', 'f_s', 'sigma', 'chi', 'delta', 'gamma')
    yaml_p = load_params('paper_e').stribeck.as_tuple()
    for name, value, stored in zip(names, res.params.as_tuple(), yaml_p):
        print(f'  stribeck_{name}: {value:.6g}   (YAML: {stored:.6g})')


if __name__ == '__main__':
    main()
