"""Linearised Paper E models, poles/bandwidth and pole placement (issue 6)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_controller.design import hydraulic_models as dm
from pwa_controller.design.analysis import (
    bandwidth_hz,
    invariant_zeros,
    minimal_poles,
    mode_report,
    transfer_function,
)
from pwa_controller.design.hydraulic_placement import nonlinear_check, place_mode, scenario_check
from pwa_controller.design.paper_e import load_plant_params, table_e2_report
from pwa_controller.gains import GAIN_PRESETS

POS, FOR = dm.POSITION, dm.FORCE


@pytest.fixture(scope='module')
def params():
    return load_plant_params('paper_e')


@pytest.fixture(scope='module')
def consts(params):
    return dm.hydraulic_constants(params)


def test_constants_from_params(consts):
    # E.3.5: A_bar = 0.001, m = 1.7026, K = 0.25e-6, E = 1e9, V_t = 0.0014, c = 1.2e8
    assert_allclose([consts.A_bar, consts.m, consts.K, consts.E, consts.V_t, consts.c],
                    [1e-3, 1.7026, 0.25e-6, 1e9, 1.4e-3, 1.2e8], rtol=1e-12)


def test_derived_position_operating_point_recovers_e35(params):
    # Omega of (E.28) from the steady force balance at 0.03 m/s: printed 2.23e3
    op = dm.operating_point(params, POS)
    assert_allclose(op.omega, 2.23e3, rtol=1.5e-3)
    # k_s = sigma of the fitted Stribeck curve ~ the printed 1.0151e3 (0.1 %)
    assert_allclose(op.k_s, 1.0151e3, rtol=2e-3)
    # d_s = F_c of the fit: 40.9 N against the printed 30.755 N (the fit is not Paper E's)
    assert 35.0 < op.d_s < 45.0
    # every friction line gives Omega within 0.2 % of 2.23e3 (P_L is only ~60-90 kPa)
    for method in dm.FRICTION_METHODS:
        assert_allclose(dm.operating_point(params, POS, friction=method).omega, 2.23e3,
                        rtol=2e-3)


def test_force_operating_point_differs_from_print(params):
    # holding 3500 N with A_bar = 1e-3: P_L = 3.5 MPa, Omega = sqrt(0.5 * 6.5e6) = 1802.8;
    # the printed 2.0125e3 would need P_L = P_S - 2 Omega^2 = 1.90 MPa (1.9 kN), not 3.5 kN
    op = dm.operating_point(params, FOR)
    assert_allclose(op.omega, np.sqrt(0.5 * (1e7 - 3.5e6)), rtol=1e-12)
    assert_allclose(1e7 - 2 * 2.0125e3 ** 2, 1.8997e6, rtol=1e-4)
    assert abs(op.omega / 2.0125e3 - 1) > 0.1


def test_omega_bad_load_pressure():
    with pytest.raises(ValueError, match='below the supply'):
        dm.omega_from_load_pressure(1e7, 1.2e7)


@pytest.mark.parametrize('mode', [POS, FOR])
def test_contract_sign_equals_printed_matrix(consts, params, mode):
    # (E.29)/(E.32) use e_dot = r - y; ours e_dot = y - r: same poles, same r -> y
    op = dm.printed_operating_point(params, mode)
    g = GAIN_PRESETS['paper_e'].for_mode(mode)
    loop = dm.paper_e_closed_loop(consts, op, g)
    a6, b6, c6 = dm.paper_e_printed_matrix(consts, op, g)
    ours, _, _ = loop.extended()
    assert_allclose(np.sort_complex(np.linalg.eigvals(a6)),
                    np.sort_complex(np.linalg.eigvals(ours)), rtol=1e-9, atol=1e-6)
    printed = dm.AffineModel(a6[:5, :5], b6[:5, None], a6[:5, 5], c6[None, :5],
                             dm.STATE_NAMES, ('r',), ('y',), name='printed')
    w = np.array([1.0, 10.0, 100.0])
    h1 = transfer_function(loop)(1j * w)
    h2 = transfer_function(printed)(1j * w)
    assert_allclose(np.squeeze(h1), np.squeeze(h2), rtol=1e-7)


def test_table_e2_poles_and_bandwidths(params):
    rep = table_e2_report(params, operating='printed')
    pos, force = rep[POS], rep[FOR]
    # Fig. 4.1 / E.3: per mode one complex pair and two real poles, all stable
    for r in (pos, force):
        assert r.poles.size == 4 and r.stable
        assert np.sum(r.poles.imag != 0) == 2
        assert_allclose(r.dc_gain, 1.0, rtol=1e-9)     # integral action: unity DC gain
    # dominant poles are real; the complex pair is the hydraulics (far left)
    assert_allclose(sorted(pos.poles.real[pos.poles.imag == 0]), [-58.06, -48.90], rtol=1e-3)
    assert_allclose(sorted(force.poles.real[force.poles.imag == 0]), [-141.5, -11.94], rtol=1e-3)
    # Fig. E.4: about 21 Hz (position) and 2.5 Hz (force)
    assert_allclose(pos.bandwidth_hz, 21.0, rtol=0.05)
    assert_allclose(force.bandwidth_hz, 2.5, rtol=0.06)
    # the zero of FF r sits at -Ki/FF
    assert_allclose(pos.zeros.real, [-5000 / 190], rtol=1e-6)
    assert_allclose(force.zeros.real, [-1.2e-3 / 5e-5], rtol=1e-6)


def test_dropped_modes_are_the_decoupled_states(consts, params):
    g = GAIN_PRESETS['paper_e']
    pos = dm.paper_e_closed_loop(consts, dm.printed_operating_point(params, POS), g.position)
    kept, dropped = minimal_poles(pos)
    assert kept.size == 4 and dropped.size == 1 and abs(dropped[0]) < 1e-9   # F_L
    force = dm.paper_e_closed_loop(consts, dm.printed_operating_point(params, FOR), g.force)
    kept, dropped = minimal_poles(force)
    assert kept.size == 4 and dropped.size == 1 and abs(dropped[0]) < 1e-9   # x (K1 = 0)
    # cross-check: the minimal transfer function has the same poles
    assert_allclose(np.sort_complex(transfer_function(force).poles()), np.sort_complex(kept),
                    rtol=1e-6)


def test_friction_cell_at_ramp_speed_destabilises(consts, params):
    # at 0.03 m/s Table C.5 puts us in cell VI (slope -0.82 N s/m): no friction damping
    op = dm.operating_point(params, POS, friction='cell')
    assert_allclose(op.k_s, -0.819, rtol=1e-9)
    r = mode_report(dm.paper_e_closed_loop(consts, op, GAIN_PRESETS['paper_e'].position))
    assert not r.stable


def test_equilibrium_position(consts, params):
    op = dm.printed_operating_point(params, POS)
    loop = dm.paper_e_closed_loop(consts, op, GAIN_PRESETS['paper_e'].position)
    xe = loop.equilibrium([0.05])
    assert_allclose(xe[:3], [0.05, 0.0, op.d_s / consts.A_bar], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('mode', [POS, FOR])
def test_pole_placement_round_trip(consts, params, mode):
    # placing the Table E.2 poles gives back Table E.2
    op = dm.printed_operating_point(params, mode)
    g = GAIN_PRESETS['paper_e'].for_mode(mode)
    kept, _ = minimal_poles(dm.paper_e_closed_loop(consts, op, g))
    res = place_mode(consts, op, kept)
    # K2 adds only ~5e-4 to a32 (the 4 E A_bar / V_t term dominates): 1e-5 is its accuracy
    assert_allclose([res.gains[k] for k in dm.GAIN_NAMES], g.vector, rtol=1e-5, atol=1e-15)
    assert res.check.within_saturation
    assert res.check.u_peak < 0.3


def test_pole_placement_repeated_poles(consts, params):
    op = dm.printed_operating_point(params, POS)
    p = [-270 + 1250j, -270 - 1250j, -50, -50]
    res = place_mode(consts, op, p, scenario=False)
    assert_allclose(np.sort_complex(res.achieved), np.sort_complex(np.asarray(p)), rtol=1e-4)


def test_bandwidth_grows_with_faster_poles(consts, params):
    op = dm.printed_operating_point(params, POS)
    slow = place_mode(consts, op, [-270 + 1255j, -270 - 1255j, -30, -25], scenario=False)
    fast = place_mode(consts, op, [-270 + 1255j, -270 - 1255j, -90, -80], scenario=False)
    assert bandwidth_hz(fast.closed_loop) > 1.5 * bandwidth_hz(slow.closed_loop)


def test_saturation_flagged_for_aggressive_design(consts, params):
    op = dm.printed_operating_point(params, FOR)
    res = place_mode(consts, op, [-1800 + 8300j, -1800 - 8300j, -2000, -1500])
    assert not res.check.within_saturation and res.check.u_peak > 1.0


@pytest.mark.parametrize('poles, match', [
    ([-1, -2, -3], '3 poles requested'),
    ([-1 + 1j, -2, -3, -4], 'conjugate'),
    ([1, -2, -3, -4], 'left half plane'),
    ([np.nan, -2, -3, -4], 'non-finite'),
])
def test_bad_pole_sets(consts, params, poles, match):
    op = dm.printed_operating_point(params, POS)
    with pytest.raises(ValueError, match=match):
        place_mode(consts, op, poles)


def test_unreachable_state_refused(consts, params):
    # F_L has no dynamics in position mode (E.29): K4 cannot place a pole there
    op = dm.printed_operating_point(params, POS)
    with pytest.raises(ValueError, match='F_L.*not controllable'):
        place_mode(consts, op, [-300 + 1200j, -300 - 1200j, -50, -40, -30],
                   design=('K1', 'K2', 'K3', 'K4', 'Ki'))


def test_wrong_dimensions():
    with pytest.raises(ValueError, match='A has shape'):
        dm.AffineModel(np.eye(3), np.zeros((2, 1)), np.zeros(2), np.zeros((1, 2)),
                       ('a', 'b'), ('u',), ('y',), name='bad')
    with pytest.raises(ValueError, match='5 values|K1, K2'):
        dm.gain_vector([1, 2, 3])


def test_scenario_check_follows_ramp(consts, params):
    op = dm.printed_operating_point(params, POS)
    chk = scenario_check(consts, op, GAIN_PRESETS['paper_e'].position)
    # after the transient the linear loop follows 0.03 m/s with FF and integral action
    assert abs(chk.y[-1] - chk.r[-1]) < 1e-4


def test_invariant_zero_position_without_ff(consts, params):
    op = dm.printed_operating_point(params, POS)
    loop = dm.paper_e_closed_loop(consts, op, GAIN_PRESETS['paper_e'].position, ff=0.0)
    assert invariant_zeros(loop).size == 0     # no FF: no finite zero


@pytest.mark.parametrize('mode', [POS, FOR])
def test_table_e2_in_the_nonlinear_loop(mode):
    # the design run in run_loop around the full-order plant (compensator, LPF, saturation):
    # the valve is asked for well under its saturation and the reference is reached
    chk = nonlinear_check(GAIN_PRESETS['paper_e'].for_mode(mode), mode, t_end=1.5)
    assert chk.within_saturation and chk.u_peak < 0.6
    if mode == POS:
        assert abs(chk.y[-1] - chk.r[-1]) < 1e-5           # 0.03 m/s ramp, m
    else:
        assert abs(chk.y[-1] - 3500.0) < 5.0                # N
