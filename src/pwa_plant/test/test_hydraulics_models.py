"""Cross-checks between implementations and the thesis' findings of C.6 and C.7."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from pwa_plant.hydraulics import DT, HydraulicPlant, PWAFlow, load_params, stribeck
from pwa_plant.hydraulics.fit_stribeck import fit_stribeck
from pwa_plant.hydraulics.identification import (
    deadzone_sweep,
    fit_second_order,
    identify_valve,
    stribeck_sweep,
)
from pwa_plant.hydraulics.kernels import (
    make_full_order,
    make_full_order_antagonist_fast,
    make_full_order_fast,
    make_pwa,
    make_pwa_fast,
    make_reduced,
    make_reduced_antagonist_fast,
    make_reduced_fast,
)
from pwa_plant.hydraulics.pwa_model import cq_exact, flow_cells
from pwa_plant.hydraulics.studies import ENTRIES, THESIS_D_N, THESIS_D_O, THESIS_K_N, THESIS_K_O
from pwa_plant.hydraulics.validation import open_loop_run

P = load_params('paper_e')
PC = load_params('paper_c')


@pytest.mark.parametrize('env', ['free', 'hard_stop'])
@pytest.mark.parametrize('f_load', [0.0, 800.0])
def test_flat_kernels_equal_generic_ones(env, f_load):
    rnd = random.Random(3)
    flow = PWAFlow.for_supply(P)
    pairs = [(make_reduced(P, env, f_load), make_reduced_fast(P, env, f_load)),
             (make_pwa(P, env, flow, f_load), make_pwa_fast(P, env, flow, f_load))]
    full = (make_full_order(P, env, f_load), make_full_order_fast(P, env, f_load))
    for _ in range(400):
        h = rnd.choice([2.5e-4, 5e-4])
        u = rnd.uniform(-1, 1)
        v = rnd.uniform(-0.3, 0.3) * rnd.choice([1.0, 0.01])
        x = rnd.uniform(-1e-3, 0.201)
        s = [x, v, rnd.uniform(-1.1e7, 1.1e7)]
        for slow, fast in pairs:
            np.testing.assert_allclose(fast(s, u, h), slow(s, u, h), rtol=1e-9, atol=1e-12)
        s6 = [rnd.uniform(-1.2, 1.2), rnd.uniform(-50, 50), rnd.uniform(-1e5, 1.1e7),
              rnd.uniform(-1e5, 1.1e7), x, v]
        w0 = rnd.uniform(200, 900)
        np.testing.assert_allclose(full[1](s6, u, h, w0), full[0](s6, u, h, w0), rtol=1e-9,
                                   atol=1e-9)


def test_flat_antagonist_kernel_equals_generic_one():
    rnd = random.Random(5)
    slow, fast = make_full_order(P, 'antagonist', 300.0), make_full_order_antagonist_fast(P, 300.0)
    for _ in range(400):
        h = rnd.choice([2.5e-4, 5e-4])
        s = [rnd.uniform(-1.2, 1.2), rnd.uniform(-50, 50), rnd.uniform(-1e5, 1.1e7),
             rnd.uniform(-1e5, 1.1e7), rnd.uniform(-1e-3, 0.201),
             rnd.uniform(-0.3, 0.3) * rnd.choice([1.0, 0.01]), rnd.uniform(-1e5, 5e6),
             rnd.uniform(-1e5, 5e6), rnd.uniform(0, 4e6)]
        u, w0 = rnd.uniform(-1, 1), rnd.uniform(200, 900)
        np.testing.assert_allclose(fast(s, u, h, w0), slow(s, u, h, w0), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize('pwa', [False, True])
def test_flat_reduced_antagonist_kernels_equal_generic_ones(pwa):
    rnd = random.Random(7)
    flow = PWAFlow.for_supply(P)
    slow = make_pwa(P, 'antagonist', flow, 200.0) if pwa else make_reduced(P, 'antagonist',
                                                                             200.0)
    fast = make_reduced_antagonist_fast(P, flow if pwa else None, 200.0)
    for _ in range(400):
        s = [rnd.uniform(-1e-3, 0.201), rnd.uniform(-0.3, 0.3) * rnd.choice([1.0, 0.01]),
             rnd.uniform(-1.1e7, 1.1e7), rnd.uniform(-1e5, 5e6), rnd.uniform(-1e5, 5e6),
             rnd.uniform(0, 4e6)]
        u, h = rnd.uniform(-1, 1), rnd.choice([2.5e-4, 5e-4])
        np.testing.assert_allclose(fast(s, u, h), slow(s, u, h), rtol=1e-9, atol=1e-9)


def test_flow_cells_against_tables_c6_to_c9():
    # the first run's mean supply from d_o of cell I: K sqrt(P_S / 2) = 0.554e-3
    p_s = 2 * (THESIS_D_O[0][0] / PC.K) ** 2
    assert p_s == pytest.approx(96.66e5, rel=1e-3)
    cq, cqp = flow_cells(PC.K, p_s)
    assert cq.max_jump()[0] < 1e-15 and cq(p_s) == pytest.approx(0.0, abs=1e-15)
    for i in range(3):    # cells I-III: regenerated secants within 10 % of the printed ones
        assert cq.slopes[i] == pytest.approx(THESIS_K_O[i][0], rel=0.10)
        assert cq.offsets[i] == pytest.approx(THESIS_D_O[i][0], rel=0.05)
        # Table C.8 read with E-16 (a tenth of the printed k_n)
        assert cqp.slopes[i] == pytest.approx(THESIS_K_N[i][0] / 10, rel=0.20)
    assert cqp.offsets[0] == pytest.approx(THESIS_D_N[0][0], rel=0.10)
    pl = np.linspace(0, 0.95 * p_s, 500)
    assert np.max(np.abs(cq(pl) / cq_exact(pl, PC.K, p_s) - 1)) < 0.06


def test_pwa_flow_is_the_reduced_flow_up_to_the_cells():
    flow = PWAFlow.for_supply(P)
    for z in (0.3, -0.3):
        for p_l in (-3e6, 0.0, 2e6, 6e6):
            pt = p_l if z > 0 else -p_l
            exact = z * P.K * math.sqrt(0.5 * (P.P_S - pt))
            # inside the cells (0 <= pt <= 0.95 P_S) within 6 %; below 0 (load aiding the
            # motion) cell I is extrapolated, within 10 % down to -0.6 P_S
            rel = 0.06 if pt >= 0 else 0.10
            assert flow.flow(z, p_l) == pytest.approx(exact, rel=rel)
    # (C.17) literally adds C_qp P_L on top
    lit = PWAFlow.for_supply(P, include_cqp=True)
    assert lit.flow(0.5, 2e6) > flow.flow(0.5, 2e6)


def test_extension_faster_than_retraction_by_area_ratio():
    # steady free motion, friction small: v+/|v-| = (A_B/A_A)^(-1/2) = 1.31
    def v_steady(u):
        plant = HydraulicPlant(PC, model='full_order', x0={'x': 0.1 if u > 0 else 0.19})
        for _ in range(150):
            plant.step(u, DT)
        return plant.true_output()[1]

    ratio = v_steady(0.8) / -v_steady(-0.8)
    assert ratio == pytest.approx((PC.A_B / PC.A_A) ** -0.5, rel=0.03)


@pytest.mark.parametrize('amp,freq', [(0.2, 1.0), (0.6, 3.0)])
def test_c7_findings_drift(amp, freq):
    full = open_loop_run(PC, 'full_order', amp, freq)
    red = open_loop_run(PC, 'reduced', amp, freq)
    pwa = open_loop_run(PC, 'pwa', amp, freq)
    assert full.drift > 2e-3                      # positive, mm/s-scale: 3 and 19 mm/s
    assert abs(red.drift) < 1e-5                  # the reduced model does not drift
    assert abs(pwa.drift - red.drift) < 5e-5      # PWA close to reduced
    rms = np.sqrt(np.mean((pwa.x - red.x) ** 2))
    amplitude = np.ptp(red.x)
    assert rms < 0.01 * amplitude
    assert not full.violations
    # (C.17)/(C.20)/(C.21) read literally: a slight drift, small against the full order's
    literal = open_loop_run(PC, 'pwa', amp, freq,
                            pwa_flow=PWAFlow.for_supply(PC, include_cqp=True, signed=False))
    assert 1e-5 < abs(literal.drift) < 0.05 * full.drift


def test_table_c2_recovered_within_10_percent():
    res = identify_valve(PC, step=10.0)
    for a, (w0, zeta, *_) in res.items():
        # the issue asks for 10 %; the exact valve update recovers Table C.2 within 1 %
        assert w0 == pytest.approx(PC.omega0(a), rel=0.01)
        assert zeta == pytest.approx(0.7, rel=0.01)


def test_second_order_fit_is_exact_on_exact_data():
    f = np.arange(2.0, 101.0, 2.0)
    w = 2 * np.pi * f
    g = 600.0 ** 2 / (600.0 ** 2 - w ** 2 + 2j * 0.55 * 600.0 * w)
    w0, zeta = fit_second_order(f, g)
    assert w0 == pytest.approx(600.0, rel=1e-6) and zeta == pytest.approx(0.55, rel=1e-6)


def test_fig_c6_deadband_about_ten_percent():
    sweep = deadzone_sweep(PC, np.arange(0.01, 0.2001, 0.01), duration=0.3)
    pos, neg = sweep.deadband()
    assert pos == pytest.approx(0.1, abs=0.005) and neg == pytest.approx(-0.1, abs=0.005)
    # creep inside the band: slow but not zero (C.6.2)
    inside = sweep.u_pos < 0.095
    assert np.all(sweep.v_pos[inside] > 0)
    assert np.all(sweep.v_pos[inside] < 0.1 * sweep.v_pos[-1])


def test_stribeck_fit_provenance_and_sweep():
    fit = fit_stribeck()
    assert fit.params.as_tuple() == pytest.approx(P.stribeck.as_tuple(), rel=1e-4)
    assert fit.rms < 8.0
    sweep = stribeck_sweep(PC, [0.11, 0.12, 0.14, 0.2, 0.3, 0.5], max_time=1.0)
    assert np.all(sweep.v[:6] > 0) and np.all(sweep.v[6:] < 0)
    # the measured friction is the model's (C.11) at the measured velocities (in the
    # Stribeck dip, |v| ~ 0.02 m/s, the negative slope makes the rod judder: less exact) ...
    err_pts = np.abs(sweep.f - stribeck(sweep.v, PC.stribeck))
    assert np.median(err_pts) < 1.0 and err_pts.max() < 15.0
    # ... and the fitted curve follows it over the measured range
    v = np.linspace(np.abs(sweep.v).min(), np.abs(sweep.v).max(), 50)
    err = np.abs(stribeck(v, sweep.fit.params) - stribeck(v, PC.stribeck))
    assert err.max() < 10.0
    assert sweep.fit.params.sigma == pytest.approx(PC.stribeck.sigma, rel=0.1)


def test_entries_registered():
    names = {e.name for e in ENTRIES}
    assert names == {'fig-c10', 'fig-c9', 'table-c2', 'fig-c6', 'fig-c8', 'table-c3-c5',
                     'table-c6-c9', 'bench-hydraulics'}


def test_table_c3_c5_entry(tmp_path):
    entry = next(e for e in ENTRIES if e.name == 'table-c3-c5')
    assert 'Table C.5' in entry.circular
    res = entry.run(tmp_path, True)
    o, t = res.ours, res.thesis
    # C.3: the cylinder code's areas; the print rounds A_A up by 3.5 %
    assert o['A_A'] == pytest.approx(t['A_A'], rel=0.04) and o['A_A'] < t['A_A']
    assert o['A_B'] == pytest.approx(t['A_B'], rel=0.01)
    assert o['A_bar'] == pytest.approx(t['A_bar'], rel=0.015)        # Paper E's 0.001
    assert o['K_rated_flow_lpm_at_70bar'] == pytest.approx(40.0, rel=1e-3)
    # C.4: cells I, II, IV, V are (C.2) with alpha = 1, beta = 0.1, exactly
    assert o['k_g'] == t['k_g'] and o['d_g'] == t['d_g']
    assert o['dz_breaks'] == pytest.approx([-1.1, -0.1 / 0.96, 0.1 / 0.96, 1.1])
    # C.5: the printed cell IV gives breaks out of order (III and V of negative width)
    b = o['c5_breaks_as_printed']
    assert b[2] < b[1] and b[3] > b[4]
    assert o['c5_breaks_fixed'] == sorted(o['c5_breaks_fixed'])
    # the re-linearised fit: outer and plateau cells close, the steep Stribeck cells not
    assert o['k_w'][0] == pytest.approx(1105.0, rel=0.1)
    assert o['d_w'][1] == pytest.approx(-90.8, abs=1.0) and o['d_w'][5] == pytest.approx(90.7,
                                                                                       abs=1.0)
    assert o['k_w'][2] > 0 > t['k_w'][2]
    # E.3.5's position-mode friction line: sigma within 0.1 %, F_c 33 % above d_s
    assert o['sigma_fit'] == pytest.approx(res.expected['sigma_fit'], rel=1e-3)
    assert o['f_c_fit'] == pytest.approx(1.33 * res.expected['f_c_fit'], rel=0.01)
    assert (tmp_path / res.plots[0]).stat().st_size > 10_000


def test_table_c6_c9_entry(tmp_path):
    entry = next(e for e in ENTRIES if e.name == 'table-c6-c9')
    res = entry.run(tmp_path, True)
    assert len(res.ours['k_o']) == 5 and len(res.ours['p_l_breaks']) == 4
    assert res.ours['p_l_breaks'][0] == pytest.approx(50e5)
    assert (tmp_path / res.plots[0]).is_file()


def test_valve_update_is_the_exact_second_order_response():
    from scipy.linalg import expm

    from pwa_plant.hydraulics.kernels import valve_exact
    step = valve_exact(0.7)
    w0, h, u = 628.3, 5e-4, 0.3
    a = np.array([[0.0, 1.0, 0.0], [-w0 ** 2, -2 * 0.7 * w0, w0 ** 2], [0.0, 0.0, 0.0]])
    ref = expm(a * h) @ np.array([0.1, -20.0, u])
    np.testing.assert_allclose(step(0.1, -20.0, u, h, w0), ref[:2], rtol=1e-12, atol=1e-12)
    assert valve_exact(1.0) is None


def test_kernel_friction_matches_c11_and_its_slope():
    from pwa_plant.hydraulics.kernels import make_friction, make_jslope, make_pwa_jslope
    fric, jslope = make_friction(P), make_jslope(P)
    v = np.concatenate([-np.geomspace(0.3, 1e-4, 40), [0.0], np.geomspace(1e-4, 0.3, 40)])
    np.testing.assert_allclose([fric(w) for w in v], stribeck(v, P.stribeck), rtol=1e-12,
                               atol=1e-12)
    # without a reversal the J slope is the steeper exact slope of (C.11) at either end
    s = P.stribeck
    for w in (0.08, -0.12, 0.25, 0.003):
        num = (float(stribeck(w + 1e-8, s)) - float(stribeck(w - 1e-8, s))) / 2e-8
        assert jslope(w, w) == pytest.approx(num, rel=1e-5)
    assert jslope(0.003, 0.08) == pytest.approx(jslope(0.003, 0.003))
    # a predicted reversal: the maximum slope, at v = 0
    assert jslope(0.01, -0.01) == pytest.approx(s.gamma * s.f_s + s.sigma)
    pj = make_pwa_jslope(P)
    assert pj(0.1, 0.1) == 1105.0 and pj(0.01, -0.01) == max(P.stribeck_k_w)
