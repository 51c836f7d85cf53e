"""The kernel generator (:mod:`pwa_plant.hydraulics.kernels`): templates, shared pieces, and
that every generated kernel takes the dead-zone and friction from their one definition.

Bitwise equality with the hand-written kernels it replaced is ``test/test_kernels_golden.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pwa_plant.hydraulics import DeadZone, HydraulicPlant, PWAFlow, load_params, stribeck
from pwa_plant.hydraulics import kernels as K
from pwa_plant.hydraulics.params import DEADZONE_SOURCE

P = load_params('paper_e')
FLOW = PWAFlow.for_supply(P)


def _all_fast_kernels():
    out = {}
    for env in ('free', 'hard_stop'):
        out[f'full_order/{env}'] = K.make_full_order_fast(P, env)
        out[f'reduced/{env}'] = K.make_reduced_fast(P, env)
        out[f'pwa/{env}'] = K.make_pwa_fast(P, env, FLOW)
    out['full_order/antagonist'] = K.make_full_order_antagonist_fast(P)
    out['reduced/antagonist'] = K.make_reduced_antagonist_fast(P)
    out['pwa/antagonist'] = K.make_reduced_antagonist_fast(P, FLOW)
    plant = HydraulicPlant(P, model='pwa', environment='hard_stop')
    out['pwa/plant_step'] = plant.step
    return out


KERNELS = _all_fast_kernels()


@pytest.mark.parametrize('name', sorted(KERNELS))
def test_generated_kernel_inlines_the_one_dead_zone_and_friction(name):
    src = KERNELS[name].source
    body = [ln.strip() for ln in src.splitlines()]
    assert not any(ln.startswith('%') for ln in body) and '[[' not in src
    compile(src, name, 'exec')
    nu = 'nu' if name.startswith('full_order') else 'u'
    a = 'au' if name == 'pwa/plant_step' else 'an'
    lines = src.splitlines()
    blocks = 0
    for var in (nu, nu + '_'):     # stage one, stage two (the full order's spool moves)
        dz = DeadZone.source(var, 'z', a, beta='beta', alpha='alpha', k_creep='kcr',
                             creep_break='cbr', saturation_break='sbr').splitlines()
        starts = [i for i, ln in enumerate(lines) if ln.strip() == dz[0]]
        for i in starts:     # the definition's lines, consecutive, at one indentation
            ind = lines[i][:len(lines[i]) - len(lines[i].lstrip())]
            assert lines[i:i + len(dz)] == [ind + ln for ln in dz]
        blocks += len(starts)
    assert blocks == (2 if name.startswith('full_order') else 1)
    if name.startswith('pwa'):
        assert 'f_k = wk[j] * v' in body and 'tanh' not in src
    else:
        assert 'f_cs = th * (fc + dfs * ee)' in body and 'wk[' not in src
    # no dead-zone or friction constant appears outside the shared pieces
    assert src.count('kcr') == blocks and src.count('dfs * ee') == src.count(
        'f_cs = th') + 2 * src.count('sl = (gamma')


def test_dead_zone_call_is_compiled_from_its_source():
    dz = P.deadzone
    assert DeadZone.__call__.__qualname__ == 'DeadZone.__call__'
    assert 'creep_break' in DEADZONE_SOURCE and dz.source('nu', 'z').startswith('a = nu')
    # Table C.4 lines: creep, shifted, saturated; continuous at the meeting points
    assert dz(0.05) == dz.k_creep * 0.05
    assert dz(0.5) == 0.5 - dz.beta and dz(-0.5) == -0.5 + dz.beta
    assert dz(1.5) == dz.alpha and dz(-1.5) == -dz.alpha
    grid = np.linspace(-1.3, 1.3, 20001)
    np.testing.assert_allclose([dz(float(u)) for u in grid], dz.linearised(grid), atol=1e-15)


def test_scalar_friction_pieces_are_c11_and_table_c5():
    fric, pfric = K.make_friction(P), K.make_pwa_friction(P)
    v = np.concatenate([-np.geomspace(0.3, 1e-5, 60), [0.0], np.geomspace(1e-5, 0.3, 60)])
    np.testing.assert_allclose([fric(w) for w in v], stribeck(v, P.stribeck), rtol=1e-12,
                               atol=1e-12)
    lin = P.stribeck_linearised
    grid = np.concatenate([np.linspace(-0.4, 0.4, 8001), lin.breaks])
    assert [pfric(float(w)) for w in grid] == [float(lin(float(w))) for w in grid]


@pytest.mark.parametrize('n', [0, 1, 4, 6])
def test_cell_chain_picks_the_piecewise_affine_cell(n):
    breaks = tuple(np.sort(np.random.default_rng(n).uniform(-1, 1, n)))
    src = K._cell_source('v', 'i', 'b', n)
    fn = eval(compile('lambda v, ' + ''.join(f'b{k}, ' for k in range(n)) + ': ('
                      + src.split('=', 1)[1].strip() + ')', '<chain>', 'eval'))
    for v in [*np.linspace(-1.5, 1.5, 3001), *breaks, math.nan, math.inf, -math.inf]:
        expect = int(np.searchsorted(breaks, v, side='right')) if not math.isnan(v) else n
        assert fn(float(v), *breaks) == expect


def test_expand_flags_blocks_and_inline_terms():
    template = ('a = 1 [[x: + 2]][[!x: + 3]]\n%if x\nb = 1\n%elif y\nb = 2\n%else\nb = 3\n'
                '%end\n    %contact_force q\n')
    env = {'x': True, 'y': True, 'stop': False}
    out = K.expand(template, env)
    assert out.splitlines()[:2] == ['a = 1 + 2', 'b = 1']
    assert 'x_s' not in out and '    if q < 0.0:' in out.splitlines()
    out = K.expand(template, {**env, 'x': False, 'stop': True})
    assert out.splitlines()[:2] == ['a = 1 + 3', 'b = 2']
    assert '    if q > x_s:' in out.splitlines()
    assert K.expand(template, {'x': False, 'y': False, 'stop': False}).splitlines()[1] == 'b = 3'
    with pytest.raises(ValueError, match='unbalanced'):
        K.expand('%if x\na = 1\n', {'x': True})
    with pytest.raises(KeyError):
        K.expand('%if missing\n%end\n', {})


def test_a_template_is_compiled_once_per_source():
    a = K.make_reduced_fast(P, 'free')
    b = K.make_reduced_fast(load_params('paper_c'), 'free')
    assert a.source == b.source and a.__code__ is b.__code__
    assert a([0.1, 0.0, 0.0], 0.5, 5e-4) != b([0.1, 0.0, 0.0], 0.5, 5e-4)
    assert K.make_reduced_fast(P, 'hard_stop').source != a.source


def test_fast_kernels_refuse_what_they_do_not_model():
    with pytest.raises(ValueError, match='make_full_order_antagonist_fast'):
        K.make_full_order_fast(P, 'antagonist')
    cqp = PWAFlow.for_supply(P, include_cqp=True)
    for call in (lambda: K.make_pwa_fast(P, 'free', cqp),
                 lambda: K.make_reduced_antagonist_fast(P, cqp)):
        with pytest.raises(ValueError, match='need make_pwa'):
            call()
