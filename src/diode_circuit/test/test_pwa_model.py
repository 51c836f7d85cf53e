"""The PWA model of B.7 against the nonlinear one, and its equilibrium analysis."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import CircuitPlant, load_circuit
from diode_circuit.closed_loop import (
    LoopGains,
    classify,
    run_closed_loop,
    simulate_continuous_loop,
)
from diode_circuit.diode import load_pwa_diode
from diode_circuit.pwa_model import (
    DIODE_DOMAIN,
    PWAPlant,
    diode_pwa_circuit,
    diode_pwa_system,
    equilibrium_analysis,
    lyapunov_certificate,
    shift_to_equilibrium,
)
from pwa_plant.pwa.simulate import simulate_pwa

P = load_circuit()
H = load_pwa_diode()


def test_closed_loop_pwa_system_is_b13_b18():
    s = diode_pwa_system(P, 0.2)
    assert s.names == ('I', 'II', 'III', 'IV') and s.n_x == 3 and s.n_u == 0
    c2 = s.cells[1]
    np.testing.assert_allclose(c2.A, [[0.0135 / 47e-6, 1 / 47e-6, 0],
                                      [-11 / 1e-3, -1505 / 1e-3, -30000 / 1e-3],
                                      [1, 0, 0]])
    np.testing.assert_allclose(c2.f, [-0.0048 / 47e-6, 0, -0.2])     # reference in f (B.8)
    np.testing.assert_allclose(c2.G, [[1, 0, 0, -0.0411], [-1, 0, 0, 0.3252]])  # (B.21)
    assert s.check_partition(n_samples=2000).ok
    # continuous: the field jumps by |delta d| / C <= 0.055 mA / 47 uF = 1.2 V/s only
    assert s.continuity().max_jump < 1.2
    printed = diode_pwa_system(P, 0.2, diode=load_pwa_diode(printed=True))
    assert printed.continuity().max_jump > 900.0


@pytest.mark.parametrize('r,cell,stable', [(0.025, 'I', True), (0.2, 'II', False),
                                           (0.5, 'IV', True)])
def test_equilibrium_analysis_predicts_the_simulation(r, cell, stable):
    eq = equilibrium_analysis(diode_pwa_system(P, r))
    assert eq.cell == cell and eq.stable is stable
    assert eq.x[0] == pytest.approx(r)
    v = classify(simulate_continuous_loop(P, H, r, t_end=0.06))
    assert v.outcome == ('converged' if stable else 'limit_cycle')


def test_negative_ki_unstable_in_every_cell():
    eq = equilibrium_analysis(diode_pwa_system(P, 0.2, LoopGains(ki=-30000.0)))
    assert eq.unstable_everywhere and not eq.stable


def test_exact_pwa_steps_agree_with_the_stiff_solver():
    # two implementations of the same model: PWAStepper (expm per cell) and LSODA
    a = run_closed_loop(P, H, 0.2, t_end=0.03, plant=PWAPlant(P))
    b = run_closed_loop(P, H, 0.2, t_end=0.03, plant=CircuitPlant(P, H))
    np.testing.assert_allclose(a.x[:, 0], b.x[:, 0], atol=1e-5)


def test_continuous_pwa_agrees_with_solve_ivp():
    s = diode_pwa_system(P, 0.5)
    pw = simulate_pwa(s, np.zeros(3), dt=5e-4, t_end=0.02)
    nl = simulate_continuous_loop(P, H, 0.5, t_end=0.02)
    np.testing.assert_allclose(pw.x[:, 0], nl.x[:, 0], atol=1e-6)
    assert diode_pwa_circuit(P).check_partition(n_samples=2000).ok


def test_bad_inputs_refused():
    with pytest.raises(ValueError, match='r = 0.8'):
        diode_pwa_system(P, 0.8)
    with pytest.raises(ValueError, match='PiecewiseAffine1D'):
        diode_pwa_system(P, 0.2, diode=lambda v: v)


@pytest.mark.parametrize('r,status', [(0.025, 'feasible'), (0.2, 'infeasible'),
                                      (0.5, 'feasible')])
def test_lyapunov_certificate_of_issue_6(r, status):
    # the PWQ Lyapunov SDP (1.27)-(1.29) on the loop shifted to its equilibrium: certified
    # where the simulation converges, infeasible at 0.2 V where it cycles
    res, eq = lyapunov_certificate(P, r)
    assert res.status == status
    assert eq.x[0] == pytest.approx(r)


def test_negative_ki_has_no_certificate():
    res, _ = lyapunov_certificate(P, 0.2, LoopGains(ki=-30000.0))
    assert res.status == 'infeasible'


def _shifted(r):
    s = diode_pwa_system(P, r)
    eq = equilibrium_analysis(s)
    return shift_to_equilibrium(s, eq.x, DIODE_DOMAIN), eq


def test_shifted_system_about_the_equilibrium():
    # x* of (B.13)-(B.18): x1 = r, x2 = h(r) on the Table B.6 cell, x3 from the second row
    sh, eq = _shifted(0.5)
    x2 = 0.0563 * 0.5 - 0.0241
    assert eq.cell == 'IV'
    np.testing.assert_allclose(eq.x, [0.5, x2, -(11 * 0.5 + 1505 * x2) / 30000], rtol=1e-12)
    q = sh.names.index('IV')
    assert np.all(sh.cells[q].f == 0.0)          # exact zero in the cell holding x*
    assert sh.contains_origin(q)
    # the faces moved with the origin: x1 = W_j - r lies on cells j and j + 1 only
    for j, w in enumerate(H.breaks):
        assert sorted(sh.containing(np.array([w - 0.5, 0.0, 0.0]))) == [j, j + 1]
        assert sh.containing(np.array([w - 0.5 + 1e-3, 0.0, 0.0])) == [j + 1]
    np.testing.assert_allclose(np.asarray(sh.domain), np.asarray(DIODE_DOMAIN) -
                               np.asarray(eq.x)[:, None], rtol=1e-12)
    with pytest.raises(ValueError, match='x_star has 2'):
        shift_to_equilibrium(diode_pwa_system(P, 0.5), [0.1, 0.2])


def test_operating_box_is_the_documented_one():
    np.testing.assert_array_equal(DIODE_DOMAIN, [(-0.1, 0.7), (-0.05, 0.05), (-0.05, 0.05)])


def test_unbounded_cells_give_no_certificate():
    # without the operating box the one-sided cells I and IV relax nothing in the
    # S-procedure, so even the stable 0.025 V loop has no certificate
    from pwa_controller.design.lmi import pwq_lyapunov

    sh, _ = _shifted(0.025)
    assert not pwq_lyapunov(sh).feasible
    assert pwq_lyapunov(sh, bound_domain=True).feasible


def test_certificate_by_sampling():
    # independent of the solver's check: L > 0 and dL/dt < 0 at random points of every cell
    # of the box, and L continuous across the cell faces
    res, _ = lyapunov_certificate(P, 0.025)
    sh, _ = _shifted(0.025)
    rng = np.random.default_rng(0)
    dom = np.asarray(sh.domain)
    pts = rng.uniform(dom[:, 0], dom[:, 1], size=(4000, 3))
    seen = set()
    for x in pts:
        q = sh.find_cell(x)
        name = sh.names[q]
        seen.add(name)
        Pq = res.P[name]
        if Pq.shape == (3, 3):
            L, Ld = x @ Pq @ x, 2 * x @ Pq @ (sh.cells[q].A @ x)
        else:
            xb = np.append(x, 1.0)
            L, Ld = xb @ Pq @ xb, 2 * xb @ Pq @ (sh.extended_A(q) @ xb)
        assert L > 0 and Ld < 0, (name, x)
    assert seen == {'I', 'II', 'III', 'IV'}
    for w in H.breaks:
        xb = np.array([w - 0.025, 0.003, -0.01, 1.0])
        vals = []
        for q, name in enumerate(sh.names):
            Pq = res.P[name]
            v = xb[:3] @ Pq @ xb[:3] if Pq.shape == (3, 3) else xb @ Pq @ xb
            if sh.cells[q].contains(xb[:3], np.zeros(0), tol=1e-9):
                vals.append(v)
        assert len(vals) == 2
        np.testing.assert_allclose(vals[0], vals[1], rtol=1e-6)


def test_certificate_domain_errors():
    with pytest.raises(ValueError, match='lies outside the domain'):
        lyapunov_certificate(P, 0.5, domain=[(-0.1, 0.3), (-0.05, 0.05), (-0.05, 0.05)])
    with pytest.raises(ValueError, match='three \\(lo, hi\\) pairs'):
        lyapunov_certificate(P, 0.5, domain=[(-0.1, 0.7)])


def test_lmi_cases_and_command(capsys):
    from diode_circuit.pwa_model import main

    assert main(['--lmi']) == 0
    out = capsys.readouterr().out
    assert out.count('expected feasible: ok') == 2 and out.count('expected infeasible: ok') == 2
    assert 'r = 0.2 V, k_i = -30000 (equilibrium in cell II): infeasible' in out
    assert main(['--lmi', '--circuit', 'V.9']) == 2
    assert "no component set 'V.9'" in capsys.readouterr().err


def test_lmi_pwa_entry(tmp_path):
    from diode_circuit.studies import study_lmi_pwa

    res = study_lmi_pwa(tmp_path, True)
    o = res.ours
    assert (o['feasible_linear'], o['feasible_switched_1_14'], o['feasible_diode_0025'],
            o['feasible_diode_0200'], o['feasible_diode_0500'],
            o['feasible_diode_ki_negative']) == (1, 0, 1, 0, 1, 0)
    for k, v in res.thesis.items():
        assert o[k] == v, k
    poles = o['diode_cell_max_real_pole']
    # only cell II (k = -0.0135 A/V) has eigenvalues in the right half plane (~ +66 rad/s)
    assert [p > 0 for p in poles] == [False, True, False, False]
    assert 50 < poles[1] < 80


def test_pwa_plant_refuses_the_nanosecond_circuits():
    plant = PWAPlant(load_circuit('V.1'))
    with pytest.raises(ValueError, match=r'circuit V.1 has a cell growing like exp\(1.11e\+09'):
        plant.step(1.0, 5e-4)
