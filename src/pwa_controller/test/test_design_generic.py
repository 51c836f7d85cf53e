"""Generic design: pole placement with integral action for any (A, B, C), a saturated loop
closed into a PWASystem, its equilibrium shift and Lyapunov certificate, reports."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_controller.design.analysis import mode_report
from pwa_controller.design.lmi import pwq_lyapunov
from pwa_controller.design.models import AffineModel
from pwa_controller.design.placement import (
    close_saturated_loop,
    place_integral,
    place_state_feedback,
)
from pwa_plant.pwa import Cell, PWASystem, equilibria, shift_to_equilibrium, simulate_pwa


def test_integral_design_of_a_double_integrator_has_the_textbook_gains():
    # s^3 + k2 s^2 + k1 s + ki = (s+1)(s+2)(s+3) = s^3 + 6 s^2 + 11 s + 6
    d = place_integral([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [-1, -2, -3])
    assert_allclose(d.K, [[11.0, 6.0]], rtol=1e-9)
    assert_allclose(d.Ki, [[6.0]], rtol=1e-9)
    assert_allclose(np.sort(d.poles.real), [-3, -2, -1], rtol=1e-9)
    # the r -> y report of the closed loop: integral action gives DC gain 1
    loop = AffineModel(d.A_cl, d.B_r, np.zeros(3), [[1, 0, 0]], ('x', 'v', 'e'), ('r',),
                       ('y',), 'double integrator + I')
    rep = mode_report(loop)
    assert rep.stable and rep.dc_gain == pytest.approx(1.0, rel=1e-9)
    assert 0.05 < rep.bandwidth_hz < 0.5


def test_badly_scaled_plant_and_repeated_poles():
    # metres and pascals: the balanced placement still hits the poles
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1e-5], [0.0, -1e7, -10.0]])
    B = np.array([[0.0], [0.0], [1e9]])
    K = place_state_feedback(A, B, [-50, -50, -50])
    assert_allclose(np.poly(np.linalg.eigvals(A - B @ K)), np.poly([-50, -50, -50]),
                    rtol=1e-6)


def test_unreachable_integrator_is_named():
    # y = x2 but x2 is not driven: its integrator cannot be placed
    with pytest.raises(ValueError, match='mostly state'):
        place_integral([[-1, 0], [0, -2]], [[1], [0]], [[0, 1]], [-1, -2, -3],
                       state_names=['x1', 'x2'], output_names=['x2'])
    with pytest.raises(ValueError, match='not in the open left half plane'):
        place_state_feedback([[0]], [[1]], [1.0])


def first_order_plant():
    """x_dot = -x + u on x in [-5, 5], u in [-2, 2] (one cell), y = x."""
    return PWASystem([Cell('all', np.zeros((0, 3)), [[-1.0]], [[1.0]], [0.0])], 1, 1,
                     domain=[(-5.0, 5.0), (-2.0, 2.0)])


def test_saturated_loop_is_a_checked_pwa_system_that_reaches_the_reference():
    d = place_integral([[-1.0]], [[1.0]], [[1.0]], [-2.0, -3.0])
    loop = close_saturated_loop(first_order_plant(), d.gain()[0], 1.5, r=[0.8],
                                e_domain=[(-4.0, 4.0)])
    assert loop.names == ('all|low', 'all|lin', 'all|high')
    assert loop.check_partition().ok
    assert loop.continuity().max_jump < 1e-12          # saturation is continuous
    k = d.gain()[0]
    rng = np.random.default_rng(0)
    for z in rng.uniform([-5, -4], [5, 4], (50, 2)):
        u = np.clip(-k @ z, -1.5, 1.5)
        assert_allclose(loop.rhs(z), [-z[0] + u, z[0] - 0.8], rtol=1e-12, atol=1e-12)
    run = simulate_pwa(loop, [-3.0, 0.0], dt=1e-2, t_end=15.0)
    assert run.outcome == 'ok' and abs(run.x[-1, 0] - 0.8) < 1e-4
    assert {b for _, _, b in run.switches} >= {'all|lin'}
    eq, = equilibria(loop)
    assert_allclose(eq.x, [0.8, -(0.8 + k[0] * 0.8) / k[1]], rtol=1e-9)
    shifted = shift_to_equilibrium(loop, eq.x, [(-3.0, 3.0), (-3.0, 3.0)])
    assert np.all(shifted.cells[shifted.index(eq.cell)].f == 0.0)
    assert pwq_lyapunov(shifted, bound_domain=True).status == 'feasible'


def test_input_dependent_plant_cells_are_substituted():
    # the plant's cells split on u at 0 (different gains): four closed-loop pieces
    cells = [Cell('neg', [[0.0, -1.0, 0.0]], [[-1.0]], [[2.0]], [0.0]),
             Cell('pos', [[0.0, 1.0, 0.0]], [[-1.0]], [[1.0]], [0.0])]
    plant = PWASystem(cells, 1, 1, domain=[(-5.0, 5.0), (-2.0, 2.0)])
    loop = close_saturated_loop(plant, [3.0], 1.0)
    assert set(loop.names) == {'neg|low', 'neg|lin', 'pos|lin', 'pos|high'}
    assert loop.check_partition().ok
    for x in np.linspace(-5, 5, 41):
        u = float(np.clip(-3.0 * x, -1.0, 1.0))
        assert_allclose(loop.rhs([x]), [-x + (2.0 if u < 0 else 1.0) * u], atol=1e-12)


def test_verify_on_the_hydraulic_model_at_a_held_command():
    # the equilibrium's own cell (stiction cell, in contact, last flow cell) is certified;
    # with the Stribeck cells of negative slope (Table C.5 III, V) in the box no piecewise
    # quadratic function exists
    from pwa_plant.hydraulics import load_params
    from pwa_plant.hydraulics.pwa_system import pwa_model_at
    from pwa_plant.pwa.cli import restrict

    s = pwa_model_at(load_params('paper_e'), 0.3).system
    eq, = equilibria(s)
    out = {}
    for v in (0.005, 0.01):
        box = np.array([(0.11, 0.1102), (-v, v), (9.75e6, 1.05e7)])
        local = restrict(shift_to_equilibrium(s, eq.x, box), box - np.asarray(eq.x)[:, None])
        out[v] = (len(local.cells), pwq_lyapunov(local, bound_domain=True).status)
    assert out == {0.005: (1, 'feasible'), 0.01: (3, 'infeasible')}


def test_plant_saturation_faces_at_the_saturated_input_go_to_the_cell_above():
    # the plant's own saturation cut at u = +-1 (cells 'lo' [.., -1], 'mid', 'hi' [1, ..]),
    # the loop saturates at the same 1: at u = -1 the cell 'mid' (above the face) holds it,
    # at u = +1 the cell 'hi'; no hole, no overlap
    cells = [Cell('lo', [[0.0, -1.0, -1.0]], [[-1.0]], [[0.0]], [-1.0]),
             Cell('mid', [[0.0, 1.0, 1.0], [0.0, -1.0, 1.0]], [[-1.0]], [[1.0]], [0.0]),
             Cell('hi', [[0.0, 1.0, -1.0]], [[-1.0]], [[0.0]], [1.0])]
    plant = PWASystem(cells, 1, 1, domain=[(-5.0, 5.0), (-2.0, 2.0)])
    loop = close_saturated_loop(plant, [2.0], 1.0)
    assert set(loop.names) == {'mid|low', 'mid|lin', 'hi|high'}
    assert loop.check_partition().ok and loop.continuity().max_jump < 1e-12
    for x in np.linspace(-5, 5, 21):
        assert_allclose(loop.rhs([x]), [-x + np.clip(-2.0 * x, -1.0, 1.0)], atol=1e-12)
