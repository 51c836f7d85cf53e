"""Paper D's linearised closed loop (D.7)-(D.11) from the PWA plant cells."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_controller.design import hydraulic_models as dm
from pwa_controller.design.analysis import mode_report
from pwa_controller.design.optimise import TABLE_D1
from pwa_controller.design.paper_d import _composed, paper_d_closed_loop, paper_d_point
from pwa_controller.design.paper_e import load_plant_params
from pwa_plant.hydraulics import PWAFlow


@pytest.fixture(scope='module')
def params():
    return load_plant_params('paper_d')


@pytest.mark.parametrize('mode', [dm.POSITION, dm.FORCE])
def test_operating_point_is_a_steady_state(params, mode):
    pt = paper_d_point(params, mode)
    k = np.asarray(TABLE_D1[mode])
    loop = paper_d_closed_loop(params, mode, k)
    # choose e so that the law gives u_c*; at x_dot = v, P_L = P*, rows 2 and 3 vanish
    xe = np.array([0.0, pt.velocity, pt.P_L, pt.load_force, 0.0])
    if k[4] == 0:
        pytest.skip('no integrator')
    xe[4] = -(pt.u_c + k[:4] @ xe[:4]) / k[4]
    rhs = loop.A @ xe + loop.f
    assert abs(rhs[1]) < 1e-9
    assert abs(rhs[2]) < 1e-6 * abs(loop.A[2, 2] * pt.P_L + 1.0)


def test_linearisation_matches_pwa_flow(params):
    # the tangent of Q_L = C_q(P_L) g(gamma(u_c)) against finite differences of the plant's
    # own PWAFlow (a second implementation of the same flow)
    pt = paper_d_point(params, dm.POSITION)
    flow = PWAFlow.for_supply(params)
    _, _, z_of, _ = _composed(params)
    h = 1e-6
    dq_du = (flow.flow(z_of(pt.u_c + h), pt.P_L) - flow.flow(z_of(pt.u_c - h), pt.P_L)) / (2 * h)
    assert_allclose(dq_du, pt.C_q * pt.g_slope, rtol=1e-6)
    assert_allclose(flow.dq_dp(pt.z, pt.P_L), pt.k_o * pt.z, rtol=1e-9)
    # the flow at the point carries the ramp: Q = A_bar v
    assert_allclose(flow.flow(pt.z, pt.P_L), params.A_bar * 0.05, rtol=1e-9)


def test_compensated_gain_is_unity(params):
    # the compensator inverts the dead-zone (E.23): composed slope 1 in the cells used
    for mode in (dm.POSITION, dm.FORCE):
        assert_allclose(paper_d_point(params, mode).g_slope, 1.0, rtol=1e-9)


def test_table_d1_force_loop_is_stable(params):
    r = mode_report(paper_d_closed_loop(params, dm.FORCE, TABLE_D1[dm.FORCE]))
    assert r.stable and r.poles.size == 4
    assert_allclose(r.dc_gain, 1.0, rtol=1e-9)


def test_position_point_on_falling_friction_branch(params):
    # at 0.05 m/s Table C.5 cell VI (slope -0.819 N s/m) is active: no viscous damping, and
    # the linearised hydraulic pair of the Table D.1 loop has a small positive real part
    pt = paper_d_point(params, dm.POSITION)
    assert pt.k_w == pytest.approx(-0.819)
    r = mode_report(paper_d_closed_loop(params, dm.POSITION, TABLE_D1[dm.POSITION]))
    fast = r.poles[np.abs(r.poles.imag) > 500]
    assert fast.size == 2 and np.all((fast.real > 0) & (fast.real < 10))


def test_unreachable_speed(params):
    with pytest.raises(ValueError, match='cannot deliver'):
        paper_d_point(params, dm.POSITION, velocity=2.0)
