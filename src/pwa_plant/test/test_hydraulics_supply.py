"""The sagging supply (pwa_plant.hydraulics.supply) and the plant on it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pwa_plant.hydraulics import DT, HydraulicPlant, load_params
from pwa_plant.hydraulics.supply import LPM, Supply, fit_line_conductance, valve_demand
from pwa_plant.hydraulics.validation import open_loop_run

P = load_params('paper_c')


def test_flow_limit_and_line_loss():
    s = Supply(100e5, 40.0 * LPM)
    c = P.K * 0.5
    # below the limit the pump holds its set pressure
    p_s, q = s.pressure(c, 20e5)
    assert p_s == 100e5 and q == pytest.approx(c * math.sqrt(80e5))
    # a wide-open valve on an empty chamber would draw more: P_S falls to pass q_max
    big = 4.0 * P.K
    p_s, q = s.pressure(big, 0.0)
    assert q == pytest.approx(40.0 * LPM) and p_s == pytest.approx((40.0 * LPM / big) ** 2)
    # continuous where the pump saturates
    c_sat = 40.0 * LPM / math.sqrt(100e5)
    assert s.pressure(c_sat * (1 - 1e-9), 0.0)[0] == pytest.approx(
        s.pressure(c_sat * (1 + 1e-9), 0.0)[0], rel=1e-6)
    # a line loss: Q = k sqrt(p_pump - P_S) = c sqrt(P_S - p_x) at the same flow
    k = 1e-7
    p_s, q = Supply(100e5, 1.0, k).pressure(c, 0.0)
    assert q == pytest.approx(k * math.sqrt(100e5 - p_s)) == pytest.approx(c * math.sqrt(p_s))
    with pytest.raises(ValueError, match='q_max'):
        Supply(q_max=0.0)


def test_fit_line_conductance_hits_the_mean():
    c = np.full(100, 0.5 * P.K)
    px = np.zeros(100)
    k = fit_line_conductance(P, c, px, 85e5)
    assert Supply(P.P_S, 40.0 * LPM, k).pressure(c[0], 0.0)[0] == pytest.approx(85e5, rel=1e-6)
    with pytest.raises(ValueError, match='flow limit alone'):
        fit_line_conductance(P, np.full(3, 10 * P.K), np.zeros(3), 99e5)


def test_set_supply_pressure_keeps_the_state_and_changes_the_flow():
    a = HydraulicPlant(P, environment='free', x0={'x': 0.05})
    b = HydraulicPlant(P, environment='free', x0={'x': 0.05})
    for _ in range(200):
        a.step(0.5, DT)
        b.step(0.5, DT)
    s0 = a.state.copy()
    a.set_supply_pressure(60e5)
    np.testing.assert_array_equal(a.state, s0)
    assert a.params.P_S == 60e5 and b.params.P_S == 100e5
    for _ in range(400):
        a.step(0.5, DT)
        b.step(0.5, DT)
    assert 0.5 < a.state[5] / b.state[5] < 0.9      # slower on 60 bar (~sqrt(0.6))
    with pytest.raises(ValueError, match='P_S must be'):
        a.set_supply_pressure(-1.0)


def test_sagging_supply_in_the_open_loop_run():
    s = Supply(P.P_S, 40.0 * LPM, 1.1e-7)
    r = open_loop_run(P, 'full_order', 0.6, 3.0, supply=s)
    assert 70e5 < r.p_s.mean() < 90e5 and r.p_s.min() < 60e5
    c, px = valve_demand(P, [0.6, 0.0, 50e5, 30e5, 0.05, 0.0])
    assert c == pytest.approx(0.5 * P.K) and px == 50e5
    nominal = open_loop_run(P, 'full_order', 0.6, 3.0)
    assert 0.2 < r.drift / nominal.drift < 0.7        # the sag halves the positive drift
    with pytest.raises(ValueError, match='full-order'):
        open_loop_run(P, 'reduced', 0.6, 3.0, supply=s)
