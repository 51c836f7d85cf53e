"""Cutting a Python nonlinear model and the `pwa` command (beyond the tutorial's run)."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from pwa_plant.pwa.cli import main
from pwa_plant.pwa.cutting import Nonlinearity, NonlinearModel, cut, load_nonlinear
from pwa_plant.pwa.linearise import error_report
from pwa_plant.pwa.modelfile import dumps_model, load_model

ROOT = Path(__file__).resolve().parents[3]
PENDULUM = ROOT / 'examples' / 'pendulum' / 'pendulum.py'


def tiny():
    return NonlinearModel(
        'tiny', [('x', 'm'), ('v', 'm/s')], [('F', 'N')], [[0.0, 1.0], [-1.0, -0.5]],
        [[0.0], [1.0]], [0.0, 0.0],
        [Nonlinearity('cubic', 'x', lambda x: x ** 3, {'v': -0.2}, max_error=0.01)],
        {'x': (-2.0, 2.0), 'v': (-5.0, 5.0), 'F': (-1.0, 1.0)})


def test_cut_meets_each_bound_and_the_vector_field_error_follows():
    pm, rep = cut(tiny())
    (name, n, err, bound, at), = rep.rows
    assert name == 'cubic' and bound == 0.01 and err <= 0.01 * (1 + 1e-6) and err > 0.009
    pwa = pm.characteristics[0].pwa
    again = max(r.max_error for r in error_report(lambda v: v ** 3, pwa, -2.0, 2.0))
    assert again == pytest.approx(err, rel=1e-9)
    assert rep.n_cells == n == len(pm.system.cells)
    rng = np.random.default_rng(0)
    for _ in range(100):
        x = rng.uniform([-2, -5], [2, 5])
        u = rng.uniform(-1, 1, 1)
        d = pm.system.rhs(x, u) - tiny().rhs(0.0, x, u)
        assert abs(d[0]) < 1e-12 and abs(d[1]) <= 0.2 * err * (1 + 1e-9)
    finer, rep2 = cut(tiny(), {'cubic': 0.001})
    assert rep2.rows[0][2] <= 0.001 * (1 + 1e-6) and rep2.n_cells > rep.n_cells
    with pytest.raises(ValueError, match=r"no characteristic named \['cube'\]"):
        cut(tiny(), {'cube': 0.1})


def test_pendulum_cut_through_zero_and_exact_saturation():
    pm, rep = cut(load_nonlinear(PENDULUM))
    by = {r[0]: r for r in rep.rows}
    assert 0.0 in pm.characteristics[0].pwa.breaks and 0.0 in pm.characteristics[1].pwa.breaks
    assert by['saturation'][1] == 3 and by['saturation'][2] < 1e-15
    assert pm.characteristics[2].pwa.breaks == (-2.0, 2.0)
    src = yaml.safe_load(dumps_model(pm))['grid']['characteristics'][0]['source']
    assert 'max error 0.01' in src and 'through 0' in src


def test_load_nonlinear_names_what_is_wrong(tmp_path):
    p = tmp_path / 'm.py'
    p.write_text('X = 1\n')
    with pytest.raises(ValueError, match='defines no MODEL'):
        load_nonlinear(p)
    p.write_text('import nosuchmodule\n')
    with pytest.raises(ValueError, match="importing it failed: ModuleNotFoundError"):
        load_nonlinear(p)


def _discontinuous(tmp_path):
    d = {'pwa_model': 1, 'name': 'jump', 'states': [{'name': 'x', 'unit': 'm'}],
         'inputs': [], 'domain': {'x': [-1.0, 1.0]},
         'cells': [{'name': 'L', 'G': [[-1.0, 0.0]], 'A': [[-1.0]], 'f': [0.25]},
                   {'name': 'R', 'G': [[1.0, 0.0]], 'A': [[-1.0]], 'f': [-0.25]}]}
    p = tmp_path / 'jump.yaml'
    p.write_text(yaml.safe_dump(d))
    return p


def test_check_reports_the_jump_and_fails_with_max_jump(tmp_path, capsys):
    p = _discontinuous(tmp_path)
    assert main(['check', str(p)]) == 0
    out = capsys.readouterr().out
    assert "largest jump of the vector field 0.5 between cells 'L' and 'R'" in out
    assert main(['check', str(p), '--max-jump', '0.1']) == 1
    assert 'FAILED: jump 0.5 > --max-jump 0.1' in capsys.readouterr().out


def test_verify_certifies_and_bad_input_is_one_line(tmp_path, capsys, monkeypatch):
    p = _discontinuous(tmp_path)
    # x_dot = -x + 0.25 (x < 0), -x - 0.25 (x > 0): the equilibrium is 0 only in the sense of
    # a sliding mode; no cell holds its own equilibrium
    assert main(['verify', str(p)]) == 2
    assert 'no equilibrium lies in its own cell' in capsys.readouterr().err
    pm, _ = cut(tiny())
    from pwa_plant.pwa.modelfile import save_model
    q = save_model(pm, tmp_path / 'tiny.yaml')
    assert main(['verify', str(q), '--box', 'x=-1,1', 'v=-2,2']) == 0
    assert 'feasible' in capsys.readouterr().out
    assert main(['simulate', str(q), '--x0', 'y=1', '--t-end', '1']) == 2
    assert capsys.readouterr().err.strip() == \
        "pwa simulate: 'y' is not one of the states ['x', 'v']"
    # an output directory that does not exist: one line, no traceback
    assert main(['simulate', str(q), '--x0', 'x=0.5', 'v=0', '--t-end', '0.1',
                 '--npz', str(tmp_path / 'nowhere' / 'r.npz')]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('pwa simulate: No such file or directory') and '\n' not in err
    monkeypatch.setitem(sys.modules, 'pwa_controller.design.lmi', None)
    assert main(['verify', str(q)]) == 2
    assert 'pwa verify needs pwa_controller.design.lmi' in capsys.readouterr().err


def test_simulate_writes_npz_with_names(tmp_path, capsys):
    pm, _ = cut(tiny())
    from pwa_plant.pwa.modelfile import save_model
    q = save_model(pm, tmp_path / 'tiny.yaml')
    assert main(['simulate', str(q), '--x0', 'x=0.5', 'v=0', '--u', 'F=0.2', '--t-end', '2',
                 '--npz', str(tmp_path / 'r.npz')]) == 0
    z = np.load(tmp_path / 'r.npz')
    assert list(z['states']) == ['x', 'v'] and z['x'].shape == (2001, 2)
    assert np.allclose(z['u'], 0.2) and str(z['outcome']) == 'ok'
    assert load_model(q).system.names == pm.system.names


def _two_cells(tmp_path):
    """x_dot = v; v_dot = -x - v for x <= 0.5 (stable focus at 0, poles -0.5 +- 0.87j),
    v_dot = x - v - 1 for x >= 0.5 (continuous at x = 0.5; a saddle at (1, 0))."""
    d = {'pwa_model': 1, 'name': 'two', 'inputs': [],
         'states': [{'name': 'x', 'unit': 'm'}, {'name': 'v', 'unit': 'm/s'}],
         'domain': {'x': [-1.0, 1.5], 'v': [-1.0, 1.0]},
         'cells': [{'name': 'L', 'G': [[-1.0, 0.0, 0.5]], 'A': [[0.0, 1.0], [-1.0, -1.0]],
                    'f': [0.0, 0.0]},
                   {'name': 'R', 'G': [[1.0, 0.0, -0.5]], 'A': [[0.0, 1.0], [1.0, -1.0]],
                    'f': [0.0, -1.0]}]}
    p = tmp_path / 'two.yaml'
    p.write_text(yaml.safe_dump(d))
    return p


def test_verify_reports_region_decay_rate_and_what_stands_in_the_way(tmp_path, capsys):
    p = _two_cells(tmp_path)
    # on x <= 0.5 only the focus: certified at half the best rate 2 * 0.5 = 1 1/s
    assert main(['verify', str(p), '--box', 'x=-1,0.5', 'v=-1,1']) == 0
    out = capsys.readouterr().out
    assert 'region: the box x in [-1, 0.5] m, v in [-1, 1] m/s (1 of 2 cells meet it)' in out
    assert 'verdict: certified: the equilibrium (0, 0) is exponentially stable' in out
    a = float(re.search(r'with a = (\S+) 1/s', out)[1])
    assert a == pytest.approx(0.5, rel=1e-3) and 'not certified:' not in out
    assert 'allows at most 1 1/s' in out and "bound the rate (least slack in L_dot <= -a L): 'L'" \
        in out
    # over the whole domain the saddle (1, 0) lies in the box: no certificate can exist
    assert main(['verify', str(p)]) == 1
    out = capsys.readouterr().out
    assert 'verdict: not certified on this box' in out
    assert "cells in the box whose own dynamics are not stable: 1 ('R')" in out
    assert 'other equilibria in the box: (1, 0) unstable' in out
