"""The PWA model of B.7 against the nonlinear one, and its equilibrium analysis."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import CircuitPlant, load_circuit
from diode_circuit.closed_loop import LoopGains, classify, run_closed_loop, simulate_continuous_loop
from diode_circuit.diode import load_pwa_diode
from diode_circuit.pwa_model import (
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


def test_shifted_system_is_the_one_of_issue_6():
    # two implementations of (B.13)-(B.18) about x*: ours and pwa_controller.design's
    from pwa_controller.design.lmi import DIODE_DOMAIN, diode_loop_pwa

    theirs, x_star, cell = diode_loop_pwa(0.5)
    s = diode_pwa_system(P, 0.5)
    eq = equilibrium_analysis(s)
    ours = shift_to_equilibrium(s, eq.x, DIODE_DOMAIN)
    assert cell == eq.cell
    np.testing.assert_allclose(eq.x, x_star, rtol=1e-12)
    for a, b in zip(ours.cells, theirs.cells):
        np.testing.assert_allclose(a.A, b.A, rtol=1e-12)
        np.testing.assert_allclose(a.f, b.f, atol=1e-9)
        np.testing.assert_allclose(a.G, b.G, atol=1e-12)
    with pytest.raises(ValueError, match='x_star has 2'):
        shift_to_equilibrium(s, [0.1, 0.2])


def test_pwa_plant_refuses_the_nanosecond_circuits():
    plant = PWAPlant(load_circuit('V.1'))
    with pytest.raises(ValueError, match=r'circuit V.1 has a cell growing like exp\(1.11e\+09'):
        plant.step(1.0, 5e-4)
