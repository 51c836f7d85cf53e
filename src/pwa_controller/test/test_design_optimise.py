"""Paper D least-squares gain optimisation (D.15)/(D.16) on closed-loop simulations."""

from __future__ import annotations

import numpy as np
import pytest

from pwa_controller.design import hydraulic_models as dm
from pwa_controller.design import optimise as op

SHORT = {dm.POSITION: op.ScenarioD(dm.POSITION, 0.6), dm.FORCE: op.ScenarioD(dm.FORCE, 0.5)}


def test_table_d1_order():
    assert op.table_d1_order((73.3, 9e-4, 1.65e-8, 0.0, 5e3)) == [5e3, 73.3, 9e-4, 1.65e-8, 0.0]


def test_force_cost_is_the_integral():
    sc = SHORT[dm.FORCE]
    res = op._simulate_with_uf(sc, op.TABLE_D1[dm.FORCE], op.load_plant_params('paper_d'))
    r = op.cost_terms(sc, res)
    integrand = ((3500.0 - res['f_l']) * res.t) ** 2
    dt = res.t[1] - res.t[0]
    # left Riemann sum of int ((r - F_L) t)^2 dt (D.16)
    np.testing.assert_allclose(r @ r, integrand.sum() * dt, rtol=1e-12)
    assert r @ r > 0


def test_position_cost_counts_saturation():
    # a huge K1 saturates the valve at the start of the ramp: u_d enters (D.15)
    sc = SHORT[dm.POSITION]
    p = op.load_plant_params('paper_d')
    res = op._simulate_with_uf(sc, (5e4, 1e-3, 1e-8, 0.0, 5e3), p)
    u_f = res.meta['u_f']
    assert np.max(np.abs(u_f)) > 1.0
    r = op.cost_terms(sc, res)
    track = ((res.ref - res['x']) * res.t) * np.sqrt(res.t[1] - res.t[0])
    assert r @ r > track @ track


@pytest.mark.parametrize('mode', [dm.POSITION, dm.FORCE])
def test_optimisation_lowers_cost_and_keeps_fixed_gain(mode, capsys):
    res = op.optimise_mode(mode, max_nfev=8, scenario=SHORT[mode], progress=True)
    assert res.cost < res.cost_start
    assert res.history_cost[0] == pytest.approx(res.cost_start)
    fixed = 3 if mode == dm.POSITION else 0       # K4 in position, K1 in force (D.3.5)
    assert res.gains[fixed] == 0.0
    assert res.nfev <= 8 + 1
    err = capsys.readouterr().err
    assert 'simulation    1: S =' in err          # progress is shown while it runs


def test_bad_start_is_refused():
    with pytest.raises(ValueError, match='must be > 0'):
        op.optimise_mode(dm.POSITION, start=(0.0, 1e-3, 1e-8, 0.0, 5e3), max_nfev=4,
                         scenario=SHORT[dm.POSITION], progress=False)
    with pytest.raises(ValueError, match="'paper', 'table'"):
        op.optimise_mode(dm.FORCE, start='nowhere', progress=False)


def test_unknown_sensor_model():
    sc = op.ScenarioD(dm.FORCE, 0.1, sensors='perfect')
    with pytest.raises(ValueError, match="'ideal' or 'rig'"):
        op.simulate_mode(sc, op.TABLE_D1[dm.FORCE])


def test_rig_noise_enters_force_cost():
    # the measured force carries the D.3.4 noise (500 N std): the (D.16) cost of the same
    # gains is far larger than noise-free, and the fixed seed makes it repeat exactly
    p = op.load_plant_params('paper_d')
    sc = op.ScenarioD(dm.FORCE, 0.3, sensors='rig')
    r1 = op.cost_terms(sc, op._simulate_with_uf(sc, op.TABLE_D1[dm.FORCE], p))
    r2 = op.cost_terms(sc, op._simulate_with_uf(sc, op.TABLE_D1[dm.FORCE], p))
    sc0 = op.ScenarioD(dm.FORCE, 0.3)
    r0 = op.cost_terms(sc0, op._simulate_with_uf(sc0, op.TABLE_D1[dm.FORCE], p))
    assert r1 @ r1 == r2 @ r2
    # noise part alone ~ 500^2 * int t^2 dt = 2.5e5 * 0.009 = 2250
    assert r1 @ r1 - r0 @ r0 > 1000.0
