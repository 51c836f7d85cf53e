"""Closed-loop scenarios on the hydraulic models: the 'done when' of issue 5 in numbers.

E.4.1 (full-order model, Table E.2 gains with FF, force noise std 500 N): one switch to force
at contact, one back on the way down, position error while ramping within a few mm, held
force within 1 % of 3500 N, back at the start position. The plain relay chatters. Without FF
the force -> position switch ends in the limit cycle of Chapter 3.1.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mode_switch.relays import FORCE
from mode_switch.scenarios import DT, SCENARIOS, RelaySpec, run_scenario, scenario_params
from pwa_controller.compensator import DeadZoneCompensator
from pwa_controller.controller import MEASUREMENT_INDEX
from pwa_plant.hydraulics import DT as PLANT_DT
from pwa_plant.hydraulics import MEASUREMENT_FIELDS


def test_contracts_with_the_plant():
    assert DT == PLANT_DT
    for name, i in MEASUREMENT_INDEX.items():
        assert MEASUREMENT_FIELDS[i] == name


def test_compensator_inverts_the_plants_deadzone():
    dz = scenario_params('e41').deadzone
    comp = DeadZoneCompensator(dz)
    u_c = np.linspace(-0.89, 0.89, 2001)
    assert_allclose([dz(comp(float(v))) for v in u_c], u_c, atol=1e-12)
    # steep, finite middle cell: 1 / k_creep (E.23)
    assert_allclose(comp.map.slopes[1], 1.0 / dz.k_creep)


@pytest.fixture(scope='module')
def e41():
    return run_scenario('e41', seed=0)


def _ramp_error(res, t_skip=0.3):
    """|x_true - r(-1)| during position control, leaving out t_skip s after each switch."""
    L = res.loop
    err = np.abs(L.true('x') - L.ref_position)
    ok = L.mode == -1
    for ts in res.indicators['switch_times_s']:
        ok &= ~((L.t >= ts) & (L.t < ts + t_skip))
    return err[ok]


def test_e41_switches_once_each_way(e41):
    ind = e41.indicators
    assert ind['switches_to_force'] == 1
    assert ind['switches_to_position'] == 1
    # contact at x_s = 0.11 m after 0.11 / 0.03 = 3.67 s; the force threshold is
    # F_L >= xi + alpha = 3500 N measured
    assert 3.67 < ind['t_switch_force_s'] < 3.75
    # back to position on the way down, once F_L <= xi + beta = 500 N (measured, noisy)
    assert 7.0 < ind['t_switch_position_s'] < 9.0


def test_e41_tracking_force_and_return(e41):
    L = e41.loop
    ind = e41.indicators
    assert _ramp_error(e41).max() < 2e-3                 # "within a few millimetres"
    tf = ind['t_switch_force_s']
    hold = (L.t > tf + 1.0) & (L.t < tf + 2.0)
    assert np.all(L.mode[hold] == FORCE)
    assert abs(np.mean(L.true('f_l')[hold]) - 3500.0) < 35.0   # 1 % of 3500 N
    assert abs(np.mean(L['f_l'][hold]) - 3500.0) < 35.0
    assert abs(L.true('x')[-1]) < 1e-3                    # back at the start position
    assert abs(L.u[-1]) < 0.2


def test_plain_relay_chatters_with_the_same_noise():
    res = run_scenario('e41', seed=0, t_end=5.0, relay=RelaySpec('relay'))
    # F_H = F_L - 2000 N crosses zero on every noise peak once the force is near 2000 N
    assert res.indicators['switches_to_force'] > 10
    assert res.indicators['switches_to_position'] > 10


def test_without_ff_force_to_position_switch_limit_cycles():
    # Paper D structure (Table D.1 gains, no FF) in E.4.1: the force phase works, the switch
    # back does not (Chapter 3.1): -K1 x on the displaced rod, the reset integrator and the
    # new gains saturate the valve, the rod swings back into the stop: mode limit cycle
    res = run_scenario('e41', seed=0, gains='paper_d', t_end=10.5)
    ind = res.indicators
    tf, tp = ind['t_switch_force_s'], ind['t_switch_position_s']
    assert ind['switches_to_force'] >= 5 and ind['switches_to_position'] >= 5
    assert ind['switch_times_s'][1] == tp and tp - tf > 3.0    # the force hold itself works
    assert np.mean(res.loop.true('x')[res.loop.t > 9.5]) > 0.05  # not on its way home
    # the same run with FF = K1 (the Paper E structure) switches once each way
    ff = run_scenario('e41', seed=0, gains='paper_d', feed_forward=True, t_end=10.5)
    assert ff.indicators['switches_to_force'] == 1
    assert ff.indicators['switches_to_position'] == 1


def test_paper_d_ramp_lag_matches_the_integral_law():
    # no FF: in steady ramp tracking d/dt u_c = 0 gives x - r = -K1 v / Ki (Table D.1)
    res = run_scenario('paper-d-003', seed=0, t_end=4.5)
    ind = res.indicators
    assert ind['switches_to_force'] == 1 and ind['switches_to_position'] == 0
    assert_allclose(ind['sse_position'], -73.3 * 0.03 / 5000.0, rtol=0.05)
    # Table D.2 prints 0.7 mm for the rig; the same order
    assert 0.2e-3 < abs(ind['sse_position']) < 1.5e-3


def test_e42_switches_to_force_when_the_prv_rises():
    spec = SCENARIOS['e42']
    res = run_scenario(spec, seed=0, t_end=5.0)
    ind = res.indicators
    assert ind['switches_to_force'] == 1 and ind['switches_to_position'] == 0
    assert 4.0 < ind['t_switch_force_s'] < 4.3            # PRV high from 4 s (E.4.2)
    assert _ramp_error(res).max() < 2e-3


def test_e41_on_the_pwa_model_switches_once_each_way():
    # the same controller and supervisor on the PWA model (C.16)-(C.28) of the plant
    res = run_scenario('e41', model='pwa', seed=0)
    ind = res.indicators
    assert ind['switches_to_force'] == 1 and ind['switches_to_position'] == 1
    assert 3.67 < ind['t_switch_force_s'] < 3.75
    assert _ramp_error(res).max() < 2e-3
    assert abs(res.loop.true('x')[-1]) < 1e-3


def test_delayed_relay_does_not_chatter_at_contact():
    res = run_scenario('e41', seed=0, t_end=5.0, relay=RelaySpec('delayed', delay_samples=40))
    ind = res.indicators
    assert ind['switches_to_force'] == 1 and ind['switches_to_position'] == 0
    # it needs F_L - xi >= 0 for 40 samples in a row: switches >= 20 ms after contact
    assert ind['t_switch_force_s'] > 0.11 / 0.03 + 0.02
