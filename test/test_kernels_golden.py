"""Golden trajectories of the hydraulic rig kernels: bit for bit what they gave before the
kernels were generated from one definition (issue 13, Architecture).

Every model (full order, reduced, PWA with its fast and its generic flow) in every
environment (free, hard stop, antagonist), with and without a load force, runs the
``bench_hydraulics`` workload (open loop 40 % at 2 Hz from x = 0.1 m, 0.5 s) plus a few
harder commands (a square wave into the stops, the end stop at 0, an overdamped valve, a
sagging supply that rebuilds the kernels every few steps);
the closed loops E.4.1 (hard stop) and E.4.2 (antagonist) run 5 s for each model; each
``make_*`` kernel is called on random states. Each case is reduced to the SHA-256 of its
floats' bytes (``==`` on every float), with every 200th row and the last row kept as exact
floats so a failure shows where the trajectory first moved.

The reference file ``data/kernels_golden.json`` was written by
``python test/test_kernels_golden.py --write e74e07c`` with the code of commit e74e07c (the
hand-written kernels.py, before the change) first on PYTHONPATH (``git archive e74e07c src``);
it must never be rewritten to make this test pass, only when a change of the numbers is
intended (and said so in the commit).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import random
import struct
import sys
from pathlib import Path

import pytest

from pwa_plant.hydraulics import HydraulicPlant, PWAFlow, load_params
from pwa_plant.hydraulics import kernels as K

DATA = Path(__file__).with_name('data') / 'kernels_golden.json'
DT = 5e-4
P = load_params('paper_e')


def _record(rows: list[list[float]]) -> dict:
    h = hashlib.sha256()
    for r in rows:
        h.update(struct.pack(f'<{len(r)}d', *r))
    return {'sha256': h.hexdigest(), 'rows': len(rows),
            'samples': [[repr(v) for v in rows[i]] for i in range(0, len(rows), 200)],
            'last': [repr(v) for v in rows[-1]]}


def _open_loop(model, env, f_load=0.0, u_of=None, x0=None, params=P, n=1000, **kw):
    plant = HydraulicPlant(params, model=model, environment=env, x0=x0 or {'x': 0.1},
                           load_force=f_load, on_violation='record', **kw)
    u_of = u_of or (lambda k: 0.4 * math.sin(2.0 * math.pi * 2.0 * k * DT))
    rows = []
    for k in range(n):
        plant.step(u_of(k), DT)
        rows.append(list(plant._s) + [plant._f_l] + list(plant.measure_values()))
    return rows


def _square(k):
    return 0.9 if math.sin(2.0 * math.pi * 3.0 * k * DT) >= 0.0 else -0.9


def open_loop_cases():
    cases = {}
    for model in ('full_order', 'reduced', 'pwa'):
        for env in ('free', 'hard_stop', 'antagonist'):
            for f_load in (0.0, 800.0):
                cases[f'{model}/{env}/f_load={f_load}'] = lambda m=model, e=env, f=f_load: (
                    _open_loop(m, e, f))
            cases[f'{model}/{env}/square'] = lambda m=model, e=env: _open_loop(
                m, e, 300.0, _square, n=1500)
        cases[f'{model}/free/end_stop'] = lambda m=model: _open_loop(
            m, 'free', 0.0, lambda k: -0.6, x0={'x': 0.004}, n=600)
        cases[f'{model}/hard_stop/substeps=3'] = lambda m=model: _open_loop(
            m, 'hard_stop', 0.0, _square, substeps=3, contact_substeps=5)
    for name, flow_kw in (('cqp', {'include_cqp': True}), ('unsigned', {'signed': False})):
        for env in ('free', 'hard_stop', 'antagonist'):
            cases[f'pwa_{name}/{env}'] = lambda e=env, kw=flow_kw: _open_loop(
                'pwa', e, 200.0, _square, pwa_flow=PWAFlow.for_supply(P, **kw))
    def sagging():
        from pwa_plant.hydraulics.supply import LPM, Supply
        from pwa_plant.hydraulics.validation import open_loop_run
        run = open_loop_run(P, 'full_order', 0.8, 12.0, periods=6,
                            supply=Supply(P.P_S, 20.0 * LPM))   # sags to 62 bar, 249 levels
        return [list(r) for r in zip(run.t.tolist(), run.x.tolist(), run.x_dot.tolist(),
                                     run.p_l.tolist(), run.p_s.tolist())]

    cases['full_order/free/sagging_supply'] = sagging
    overdamped = dataclasses.replace(P, valve_zeta=1.3)
    for env in ('free', 'antagonist'):
        cases[f'full_order/{env}/zeta=1.3'] = lambda e=env: _open_loop(
            'full_order', e, 0.0, _square, params=overdamped)
    return cases


def closed_loop_cases():
    from mode_switch.scenarios import run_scenario

    def run(name, model):
        res = run_scenario(name, model=model, seed=0, t_end=5.0).loop
        return [[t, u, *y, *yt] for t, u, y, yt in zip(res.t.tolist(), res.u.tolist(),
                                                      res.y.tolist(), res.y_true.tolist())]

    return {f'{name}/{model}': (lambda n=name, m=model: run(n, m))
            for name in ('e41', 'e42') for model in ('full_order', 'reduced', 'pwa')}


def _random_calls(kernel, n_state, full, rnd, n=400):
    rows = []
    for _ in range(n):
        h = rnd.choice([2.5e-4, 5e-4])
        u = rnd.choice([rnd.uniform(-1, 1), rnd.uniform(-0.12, 0.12), 0.0])
        x = rnd.choice([rnd.uniform(-1e-3, 0.201), rnd.uniform(0.105, 0.115)])
        v = rnd.uniform(-0.3, 0.3) * rnd.choice([1.0, 0.01, 0.0])
        if full:
            s = [rnd.uniform(-1.2, 1.2), rnd.uniform(-50, 50), rnd.uniform(-1e5, 1.1e7),
                 rnd.uniform(-1e5, 1.1e7), x, v]
        else:
            s = [x, v, rnd.uniform(-1.1e7, 1.1e7)]
        s += [rnd.uniform(-1e5, 5e6), rnd.uniform(-1e5, 5e6), rnd.uniform(0, 4e6)][
            :n_state - len(s)]
        out = kernel(list(s), u, h, rnd.uniform(200, 900)) if full else kernel(list(s), u, h)
        rows.append(list(out))
    return rows


def kernel_cases():
    flow = PWAFlow.for_supply(P)
    cqp = PWAFlow.for_supply(P, include_cqp=True)
    cases = {}
    for env in ('free', 'hard_stop', 'antagonist'):
        for f_load in (0.0, 800.0):
            tag = f'{env}/f_load={f_load}'
            n3 = 6 if env == 'antagonist' else 3
            n6 = 9 if env == 'antagonist' else 6
            cases[f'make_full_order/{tag}'] = (K.make_full_order, (P, env, f_load), n6, True)
            cases[f'make_reduced/{tag}'] = (K.make_reduced, (P, env, f_load), n3, False)
            cases[f'make_pwa/{tag}'] = (K.make_pwa, (P, env, flow, f_load), n3, False)
            cases[f'make_pwa/cqp/{tag}'] = (K.make_pwa, (P, env, cqp, f_load), n3, False)
            if env == 'antagonist':
                cases[f'make_full_order_antagonist_fast/{tag}'] = (
                    K.make_full_order_antagonist_fast, (P, f_load), 9, True)
                cases[f'make_reduced_antagonist_fast/{tag}'] = (
                    K.make_reduced_antagonist_fast, (P, None, f_load), 6, False)
                cases[f'make_reduced_antagonist_fast/pwa/{tag}'] = (
                    K.make_reduced_antagonist_fast, (P, flow, f_load), 6, False)
            else:
                cases[f'make_full_order_fast/{tag}'] = (
                    K.make_full_order_fast, (P, env, f_load), 6, True)
                cases[f'make_reduced_fast/{tag}'] = (K.make_reduced_fast, (P, env, f_load), 3,
                                                     False)
                cases[f'make_pwa_fast/{tag}'] = (K.make_pwa_fast, (P, env, flow, f_load), 3,
                                                 False)
    out = {}
    for i, (name, (make, args, n_state, full)) in enumerate(cases.items()):
        out[name] = (lambda mk=make, a=args, ns=n_state, fu=full, seed=i:
                     _random_calls(mk(*a), ns, fu, random.Random(seed)))

    def scalars():
        fric, js, pjs = K.make_friction(P), K.make_jslope(P), K.make_pwa_jslope(P)
        vexact = K.valve_exact(P.valve_zeta)
        rnd = random.Random(99)
        vs = [0.0, -0.0, 1e-9, -1e-9] + [rnd.uniform(-0.4, 0.4) * rnd.choice([1, 1e-2, 1e-4])
                                         for _ in range(2000)]
        rows = []
        for v in vs:
            vp = v + rnd.choice([-1, 1]) * rnd.uniform(0, 0.05)
            dz = P.deadzone(v * 3.0)
            rows.append([fric(v), js(v, vp), js(v, v), pjs(v, vp), pjs(v, v), dz,
                         *vexact(v, 20 * v, 0.3, 5e-4, 600.0)])
        return rows

    out['scalars'] = scalars
    return out


def all_cases():
    return {**{f'open_loop/{k}': v for k, v in open_loop_cases().items()},
            **{f'closed_loop/{k}': v for k, v in closed_loop_cases().items()},
            **{f'kernel/{k}': v for k, v in kernel_cases().items()}}


def _golden():
    return json.loads(DATA.read_text())


CASES = all_cases()


def test_every_case_has_a_reference():
    assert sorted(_golden()['cases']) == sorted(CASES)


@pytest.mark.parametrize('name', sorted(CASES))
def test_trajectory_is_bitwise_the_reference(name):
    ref = _golden()['cases'][name]
    got = _record(CASES[name]())
    assert got['rows'] == ref['rows']
    for i, (a, b) in enumerate(zip(got['samples'], ref['samples'])):
        assert a == b, f'{name}: row {200 * i} differs: {a} != {b}'
    assert got['last'] == ref['last'], f'{name}: last row differs'
    assert got['sha256'] == ref['sha256'], f'{name}: the rows differ (the sampled ones agree)'


if __name__ == '__main__':
    # python test/test_kernels_golden.py --write [REV]: REV names the code that ran (default
    # HEAD); to write the reference from older code, put that code first on PYTHONPATH
    # (e.g. `git archive REV src | tar -x -C DIR`) and give REV
    if sys.argv[1:2] != ['--write'] or len(sys.argv) > 3:
        sys.exit('usage: python test/test_kernels_golden.py --write [REV]')
    import subprocess
    rev = sys.argv[2] if len(sys.argv) == 3 else 'HEAD'
    commit = subprocess.run(['git', 'rev-parse', '--short', rev], capture_output=True,
                            text=True, check=True).stdout.strip()
    DATA.parent.mkdir(exist_ok=True)
    doc = {'note': f'written by test/test_kernels_golden.py --write {rev} with the code of '
                   f'commit {commit}',
           'cases': {k: _record(f()) for k, f in CASES.items()}}
    DATA.write_text(json.dumps(doc, indent=0, sort_keys=True) + '\n')
    print(f'{len(CASES)} cases -> {DATA}')
