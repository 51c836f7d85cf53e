"""Model files: round trip bit for bit, errors naming cell and row, grid dynamics."""

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose, assert_array_equal

from pwa_plant.pwa import PiecewiseAffine1D
from pwa_plant.pwa.modelfile import (
    Characteristic,
    PWAModel,
    Variable,
    dumps_model,
    load_model,
    model_from_dict,
    save_model,
)
from pwa_plant.thesis.examples import msd_pwa


def pendulum_like():
    rng = np.random.default_rng(1)
    grav = PiecewiseAffine1D.from_points(np.linspace(-3.2, 3.2, 9),
                                         np.sin(np.linspace(-3.2, 3.2, 9)))
    sat = PiecewiseAffine1D((-2.0, 2.0), (0.0, 1.0, 0.0), (-2.0, 0.0, 2.0),
                            ('low', 'lin', 'high'))
    fric = PiecewiseAffine1D((-0.1, 0.1), (0.0, 10.0 / 3 * rng.random(), 0.0),
                             (-1 / 3, 0.0, 1 / 3))
    return PWAModel.from_grid(
        'p', [Variable('theta', 'rad'), Variable('omega', 'rad/s')],
        [Variable('tau', 'N m')],
        {'A': [[0.0, 1.0], [0.0, -0.1 * rng.random()]], 'B': [[0.0], [0.0]],
         'f': [0.0, 0.0], 'source': 'test'},
        [Characteristic('gravity', 'theta', grav, (0.0, -9.81)),
         Characteristic('coulomb', 'omega', fric, (0.0, -0.7)),
         Characteristic('sat', 'tau', sat, (0.0, 2.0 + rng.random()), 'u clipped at 2')],
        {'theta': (-3.2, 3.2), 'omega': (-12.0, 12.0), 'tau': (-4.0, 4.0)},
        sources={'g': '9.81 m/s^2'})


def test_grid_cells_are_the_sum_of_the_characteristics():
    m = pendulum_like()
    s = m.system
    assert len(s.cells) == 8 * 3 * 3 and s.grid is not None
    grav, fric, sat = (c.pwa for c in m.characteristics)
    e = [np.asarray(c.enters) for c in m.characteristics]
    A0 = np.asarray(m.affine['A'])
    rng = np.random.default_rng(2)
    for _ in range(50):
        x = rng.uniform([-3.2, -12], [3.2, 12])
        u = rng.uniform(-4, 4, 1)
        want = A0 @ x + e[0] * grav(x[0]) + e[1] * fric(x[1]) + e[2] * sat(u[0])
        assert_allclose(s.rhs(x, u), want, rtol=1e-12, atol=1e-12)
    assert s.names[s.find_cell([0.0, 0.0], [3.0])].endswith('|high')


def test_round_trip_is_bit_exact(tmp_path):
    for model in (pendulum_like(),
                  PWAModel('msd', (Variable('x', 'm'), Variable('v', 'm/s')),
                           (Variable('F', 'N'),), (Variable('x', 'm'),), msd_pwa(),
                           cell_sources={'1': 'Table 2.1'})):
        p = save_model(model, tmp_path / f'{model.name}.yaml')
        back = load_model(p)
        assert back.system.names == model.system.names
        for a, b in zip(model.system.cells, back.system.cells):
            for key in 'GABfCDg':
                assert_array_equal(getattr(a, key), getattr(b, key))
        assert_array_equal(back.system.domain, model.system.domain)
        assert back.states == model.states and back.outputs == model.outputs
        assert back.cell_sources == model.cell_sources and back.sources == model.sources
        assert dumps_model(back) == p.read_text()        # idempotent text


def test_floats_survive_repr():
    m = pendulum_like()
    d = yaml.safe_load(dumps_model(m))
    k = d['grid']['characteristics'][1]['slopes'][1]
    assert k == m.characteristics[1].pwa.slopes[1] and len(repr(k)) > 12


def _cells_doc():
    return {'pwa_model': 1, 'name': 'two', 'states': [{'name': 'x', 'unit': 'm'}],
            'inputs': [], 'domain': {'x': [-1.0, 1.0]},
            'cells': [{'name': 'L', 'G': [[-1.0, 0.0]], 'A': [[-1.0]], 'f': [0.0]},
                      {'name': 'R', 'G': [[1.0, 0.0]], 'A': [[-2.0]], 'f': [0.0]}]}


@pytest.mark.parametrize('edit, message', [
    (lambda d: d['cells'][1].update(G=[[1.0, 0.0], [2.0]]),
     r"cell 'R': G row 1 has 1 entries, expected 2 over \[x, 1\]"),
    (lambda d: d['cells'][0].update(A=[[-1.0, 3.0]]),
     r"cell 'L': A row 0 has 2 entries, expected 1 over \[x\]"),
    (lambda d: d['cells'][0].update(f=['a']), r"cell 'L': f\[0\] = 'a' is not a number"),
    (lambda d: d.update(pwa_model=2), 'format version 1'),
    (lambda d: d['domain'].pop('x'), r"domain: no range for \['x'\]"),
    (lambda d: d['cells'][0].pop('A'), "cell 'L': A is missing"),
])
def test_load_errors_name_the_cell_and_row(edit, message):
    d = _cells_doc()
    assert model_from_dict(d).system.rhs([0.5]) == pytest.approx([-1.0])
    edit(d)
    with pytest.raises(ValueError, match=message):
        model_from_dict(d, where='m.yaml')


def test_grid_errors_name_the_characteristic(tmp_path):
    d = yaml.safe_load(dumps_model(pendulum_like()))
    d['grid']['characteristics'][0]['slopes'] = [1.0]
    p = tmp_path / 'bad.yaml'
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match=r"bad.yaml: characteristic 'gravity': slopes has 1 "
                                         r"entries, expected 8"):
        load_model(p)
    d['grid']['characteristics'][0]['of'] = 'phi'
    with pytest.raises(ValueError, match="'phi' is not a state or input"):
        model_from_dict(d)
