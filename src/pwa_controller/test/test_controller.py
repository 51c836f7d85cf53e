"""The control law (E.22), its sign convention, the reset at switches, and the chain
compensator -> LPF -> saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_controller.compensator import DeadZoneCompensator
from pwa_controller.controller import HybridController, IntegralStateFeedback
from pwa_controller.gains import GAIN_PRESETS
from pwa_controller.lpf import SecondOrderLowPass
from pwa_plant.pwa import PiecewiseAffine1D

DT = 5e-4


def meas(x=0.0, xd=0.0, pl=0.0, fl=0.0):
    return np.array([x, xd, 0.5e7 + pl / 2, 0.5e7 - pl / 2, pl, fl, 0.0])


def test_isf_law_and_sign_of_e():
    c = IntegralStateFeedback(k=(2.0, 3.0), ki=10.0, ff=2.0)
    u = c.step((1.5, 0.1), y=1.5, r=1.0, dt=0.01)
    # e = (1.5 - 1.0) * 0.01 = 0.005 > 0: output above reference -> e positive
    assert_allclose(c.e, 0.005)
    assert_allclose(u, 2.0 * 1.0 - (2.0 * 1.5 + 3.0 * 0.1) - 10.0 * 0.005)
    c.reset()
    assert c.e == 0.0


def test_isf_integrator_drives_first_order_plant_to_reference():
    # x_dot = u, u = -k x - ki e: closed loop s^2 + k s + ki, zero steady-state error
    c = IntegralStateFeedback(k=(4.0,), ki=4.0)
    x, dt = 0.0, 1e-3
    for _ in range(20000):
        u = c.step((x,), x, 1.0, dt)
        x += u * dt
    assert_allclose(x, 1.0, atol=1e-6)


def test_isf_bad_input():
    with pytest.raises(ValueError, match=r'k\[1\] = nan'):
        IntegralStateFeedback(k=(1.0, math.nan), ki=1.0)
    with pytest.raises(ValueError, match='ki = nan'):
        IntegralStateFeedback(k=(1.0,), ki=math.nan)
    c = IntegralStateFeedback(k=(1.0, 2.0), ki=1.0)
    with pytest.raises(ValueError, match='must have 2 gains'):
        c.set_gains((1.0,), 1.0)
    with pytest.raises(ValueError, match='x has 1 entries'):
        c.step((1.0,), 0.0, 0.0, 0.1)
    with pytest.raises(ValueError, match='dt must be > 0'):
        c.step((1.0, 0.0), 0.0, 0.0, 0.0)


def test_hybrid_position_law_matches_e22_without_filter():
    g = GAIN_PRESETS['paper_e']
    ctl = HybridController(g, None, None, u_max=1e9)
    y = meas(x=0.01, xd=0.02, pl=1e6, fl=100.0)
    u = ctl.step(y, -1, 0.012, DT)
    e = (0.01 - 0.012) * DT
    k1, k2, k3, k4, ki = g.position.vector
    expected = 190.0 * 0.012 - (k1 * 0.01 + k2 * 0.02 + k3 * 1e6 + k4 * 100.0) - ki * e
    assert_allclose(u, expected, rtol=1e-12)
    assert_allclose(ctl.e, e)


def test_integrator_reset_at_every_mode_change_and_force_law():
    g = GAIN_PRESETS['paper_e']
    ctl = HybridController(g, None, None, u_max=1e9)
    y = meas(x=0.11, pl=3.4e6, fl=3000.0)
    for _ in range(100):
        ctl.step(y, -1, 0.12, DT)
    assert ctl.e < 0
    u = ctl.step(y, 1, 3500.0, DT)
    assert ctl.switches == 1
    e = (3000.0 - 3500.0) * DT          # restarted from zero
    assert_allclose(ctl.e, e)
    assert_allclose(u, 5e-5 * 3500.0 - (5.9e-8 * 3.4e6 + 5e-5 * 3000.0) - 1.2e-3 * e)
    ctl.step(y, -1, 0.12, DT)
    assert_allclose(ctl.e, (0.11 - 0.12) * DT)
    assert ctl.switches == 2


def test_chain_compensator_lpf_saturation_and_filter_state_survives_switch():
    dz = PiecewiseAffine1D(breaks=(-0.1, 0.1), slopes=(1.0, 0.04, 1.0),
                           offsets=(0.1, 0.0, -0.1))  # synthetic dead-zone for the test
    comp = DeadZoneCompensator(dz)
    lpf = SecondOrderLowPass()
    ctl = HybridController(GAIN_PRESETS['paper_e'], comp, lpf, u_max=1.0)
    ref = SecondOrderLowPass()
    y = meas(x=0.0)
    us, refs = [], []
    for k in range(40):
        mode = -1 if k < 20 else 1
        r = 0.001 if mode == -1 else 100.0
        us.append(ctl.step(y, mode, r, DT))
        refs.append(min(1.0, max(-1.0, ref.step(comp(ctl.u_c)))))
    # the controller's filter equals one uninterrupted filter over the switch
    assert_allclose(us, refs, atol=1e-15)
    # saturation
    ctl.reset()
    for _ in range(200):
        u = ctl.step(meas(x=0.0), -1, 1.0, DT)
    assert u == 1.0 and ctl.u_lpf > 1.0


def test_hybrid_bad_input():
    g = GAIN_PRESETS['paper_e']
    with pytest.raises(ValueError, match='u_max'):
        HybridController(g, None, None, u_max=0.0)
    with pytest.raises(ValueError, match='GainSet'):
        HybridController({'position': 1})
    ctl = HybridController(g)
    with pytest.raises(ValueError, match='mode must be -1'):
        ctl.step(meas(), 0, 0.0, DT)
    with pytest.raises(ValueError, match='NaN'):
        ctl.step(meas(), -1, math.nan, DT)
