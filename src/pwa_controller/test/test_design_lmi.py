"""Piecewise-quadratic Lyapunov SDP (1.27)-(1.29): known answers and certificate checks."""

from __future__ import annotations

import numpy as np
import pytest

from pwa_controller.design import lmi
from pwa_controller.design import models as dm
from pwa_plant.pwa.examples import A1_SWITCHED, A2_SWITCHED, switched_system
from pwa_plant.pwa.system import Cell, PWASystem


def test_stable_linear_feasible():
    res = lmi.pwq_lyapunov(lmi.stable_linear_system())
    assert res.status == 'feasible' and res.feasible
    P = res.P['all']
    A = lmi.stable_linear_system().cells[0].A
    assert np.min(np.linalg.eigvalsh(P)) > 0
    assert np.max(np.linalg.eigvalsh(A.T @ P + P @ A)) < 0


def test_unstable_linear_infeasible():
    sys_ = PWASystem([Cell('all', np.zeros((0, 3)), np.array([[0.1, 1.0], [-1.0, 0.1]]),
                           None, np.zeros(2))], 2, 0, domain=[(-1, 1), (-1, 1)])
    assert lmi.pwq_lyapunov(sys_).status == 'infeasible'


def test_switched_1_14_no_common_quadratic():
    # both subsystems are stable foci (-1 +- 31.6j) ...
    for A in (A1_SWITCHED, A2_SWITCHED):
        np.testing.assert_allclose(np.linalg.eigvals(A).real, [-1, -1], rtol=1e-12)
        assert lmi.common_quadratic([A]).feasible
    # ... but no common quadratic function exists, and the switched system is unstable
    # (Fig. 1.5c), so no piecewise quadratic one either
    assert not lmi.common_quadratic([A1_SWITCHED, A2_SWITCHED]).feasible
    res = lmi.pwq_lyapunov(switched_system())
    assert res.status == 'infeasible'


@pytest.mark.parametrize('r, expected', [(0.025, True), (0.2, False), (0.5, True)])
def test_diode_loop_references(r, expected):
    sys_, x_star, cell = lmi.diode_loop_pwa(r)
    res = lmi.pwq_lyapunov(sys_, bound_domain=True)
    assert res.feasible is expected
    assert cell == {0.025: 'I', 0.2: 'II', 0.5: 'IV'}[r]


def test_diode_unbounded_cells_give_no_certificate():
    # without the operating box the one-sided cells I and IV relax nothing (see docstring)
    sys_, _, _ = lmi.diode_loop_pwa(0.025)
    assert not lmi.pwq_lyapunov(sys_).feasible


def test_diode_certificate_by_sampling():
    # independent check: L > 0 and dL/dt < 0 at random points of every cell, and L is
    # continuous across the cell faces
    sys_, x_star, _ = lmi.diode_loop_pwa(0.025)
    res = lmi.pwq_lyapunov(sys_, bound_domain=True)
    rng = np.random.default_rng(0)
    dom = np.asarray(sys_.domain)
    pts = rng.uniform(dom[:, 0], dom[:, 1], size=(4000, 3))
    n_checked = 0
    for x in pts:
        q = sys_.find_cell(x)
        name = sys_.names[q]
        P = res.P[name]
        if P.shape == (3, 3):
            L, Ld = x @ P @ x, 2 * x @ P @ (sys_.cells[q].A @ x)
        else:
            xb = np.append(x, 1.0)
            L, Ld = xb @ P @ xb, 2 * xb @ P @ (sys_.extended_A(q) @ xb)
        assert L > 0 and Ld < 0, (name, x)
        n_checked += 1
    assert n_checked == 4000
    # continuity at the faces x1 = W_j - r
    for w in dm.TABLE_B6_CELLS.breaks:
        xb = np.array([w - 0.025, 0.003, -0.01, 1.0])
        vals = []
        for q, name in enumerate(sys_.names):
            P = res.P[name]
            v = xb[:3] @ P @ xb[:3] if P.shape == (3, 3) else xb @ P @ xb
            if sys_.cells[q].contains(xb[:3], np.zeros(0), tol=1e-9):
                vals.append(v)
        assert len(vals) == 2
        np.testing.assert_allclose(vals[0], vals[1], rtol=1e-6)


def test_origin_not_equilibrium_is_refused():
    cell = Cell('c', np.zeros((0, 3)), -np.eye(2), None, np.array([1.0, 0.0]))
    sys_ = PWASystem([cell], 2, 0, domain=[(-1, 1), (-1, 1)])
    with pytest.raises(ValueError, match='not an equilibrium'):
        lmi.pwq_lyapunov(sys_)


def test_missing_domain_is_a_clear_error():
    cell = Cell('c', np.zeros((0, 3)), -np.eye(2), None, np.zeros(2))
    with pytest.raises(ValueError, match='continuity matrices'):
        lmi.pwq_lyapunov(PWASystem([cell], 2, 0))


def test_common_quadratic_dimension_error():
    with pytest.raises(ValueError, match='shape'):
        lmi.common_quadratic([np.eye(2), np.eye(3)])


def test_diode_equilibrium_outside_domain():
    with pytest.raises(ValueError, match='outside the domain'):
        lmi.diode_loop_pwa(0.9)


@pytest.mark.parametrize('mode, friction', [(dm.POSITION, None), (dm.FORCE, None),
                                            (dm.POSITION, 'cell'), (dm.POSITION, 'tangent')])
def test_hydraulic_loops_sdp_agrees_with_eigenvalues(mode, friction):
    # one cell, origin inside: the SDP is feasible exactly when A is Hurwitz. The states
    # span twelve decades (m to Pa): this checks the scaling of the SDP
    sys_ = lmi.hydraulic_loop_pwa(mode, friction)
    hurwitz = bool(np.all(np.linalg.eigvals(sys_.cells[0].A).real < 0))
    res = lmi.pwq_lyapunov(sys_)
    assert res.feasible is hurwitz
    assert res.status == ('feasible' if hurwitz else 'infeasible')
    cq = lmi.common_quadratic([sys_.cells[0].A])
    assert cq.feasible is hurwitz


def test_common_quadratic_certificate_in_original_coordinates():
    A = lmi.hydraulic_loop_pwa(dm.FORCE).cells[0].A
    res = lmi.common_quadratic([A])
    P = res.P['P']
    assert np.min(np.linalg.eigvalsh(P)) > 0
    M = A.T @ P + P @ A
    # negative definite (relative to its size: the entries span many decades)
    d = 1 / np.sqrt(np.abs(np.diag(M)))
    assert np.max(np.linalg.eigvalsh(d[:, None] * M * d[None, :])) < 0


def test_lmi_study_keys(tmp_path):
    res = lmi.lmi_study(tmp_path, True)
    assert res.ours['feasible_diode_0025'] == 1 and res.ours['feasible_diode_0200'] == 0
    poles = res.ours['diode_cell_max_real_pole']
    # only cell II (k = -0.0135 A/V) has eigenvalues in the right half plane (~ +66 rad/s)
    assert [p > 0 for p in poles] == [False, True, False, False]
    assert 50 < poles[1] < 80
