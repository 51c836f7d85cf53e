"""Piecewise-quadratic Lyapunov SDP (1.27)-(1.29): known answers and certificate checks."""

from __future__ import annotations

import numpy as np
import pytest

from pwa_controller.design import hydraulic_lmi, lmi
from pwa_controller.design import hydraulic_models as dm
from pwa_plant.pwa.system import Cell, PWASystem
from pwa_plant.thesis.examples import A1_SWITCHED, A2_SWITCHED, switched_system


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


def test_bad_box_is_a_clear_error():
    sys_ = switched_system()
    with pytest.raises(ValueError, match=r'box must be 2 \(lo, hi\) pairs'):
        lmi.pwq_lyapunov(sys_, box=[(-1.0, 1.0)])
    with pytest.raises(ValueError, match='row 1 is'):
        lmi.pwq_lyapunov(sys_, box=[(-1.0, 1.0), (1.0, -1.0)])
    with pytest.raises(ValueError, match='does not hold the origin'):
        lmi.pwq_lyapunov(sys_, box=[(0.5, 1.0), (-1.0, 1.0)])


def test_box_keeps_the_known_answers():
    # bounding the cells by a box only relaxes the S-procedure: the unstable (1.14) stays
    # infeasible, and a Hurwitz one-cell system stays feasible
    assert lmi.pwq_lyapunov(switched_system(), box=[(-0.5, 0.5), (-0.5, 0.5)]).status == \
        'infeasible'
    assert lmi.pwq_lyapunov(lmi.stable_linear_system(), box=[(-2, 2), (-2, 2)]).feasible


def test_diode_case_is_not_here():
    with pytest.raises(ValueError, match='diode_circuit.pwa_model --lmi'):
        hydraulic_lmi.project_cases('diode')


@pytest.mark.parametrize('mode, friction', [(dm.POSITION, None), (dm.FORCE, None),
                                            (dm.POSITION, 'cell'), (dm.POSITION, 'tangent')])
def test_hydraulic_loops_sdp_agrees_with_eigenvalues(mode, friction):
    # one cell, origin inside: the SDP is feasible exactly when A is Hurwitz. The states
    # span twelve decades (m to Pa): this checks the scaling of the SDP
    sys_ = hydraulic_lmi.hydraulic_loop_pwa(mode, friction)
    hurwitz = bool(np.all(np.linalg.eigvals(sys_.cells[0].A).real < 0))
    res = lmi.pwq_lyapunov(sys_)
    assert res.feasible is hurwitz
    assert res.status == ('feasible' if hurwitz else 'infeasible')
    cq = lmi.common_quadratic([sys_.cells[0].A])
    assert cq.feasible is hurwitz


def test_common_quadratic_certificate_in_original_coordinates():
    A = hydraulic_lmi.hydraulic_loop_pwa(dm.FORCE).cells[0].A
    res = lmi.common_quadratic([A])
    P = res.P['P']
    assert np.min(np.linalg.eigvalsh(P)) > 0
    M = A.T @ P + P @ A
    # negative definite (relative to its size: the entries span many decades)
    d = 1 / np.sqrt(np.abs(np.diag(M)))
    assert np.max(np.linalg.eigvalsh(d[:, None] * M * d[None, :])) < 0


def test_s_procedure_keeps_facets_once_and_the_trivial_row():
    box = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    cell = np.array([[1.0, 0.0, -0.5]])                       # x >= 0.5
    rows = np.vstack([cell, lmi._domain_rows(lmi.stable_linear_system(), box), cell])
    kept = lmi._s_procedure_rows(rows, box)
    # x >= 0.5, x <= 1, y >= -1, y <= 1 (x >= -1 is implied, the repeated row kept once)
    want = {(1.0, 0.0, -0.5), (-1.0, 0.0, 1.0), (0.0, 1.0, 1.0), (0.0, -1.0, 1.0),
            (0.0, 0.0, 1.0)}
    assert {tuple(np.round(r, 12) + 0.0) for r in kept} == want and len(kept) == 5


def test_certified_decay_rate_of_a_linear_system():
    # poles -0.25 +- 1.98j: a quadratic L decays at any rate below 2 * 0.25 = 0.5, none above
    s = lmi.stable_linear_system()
    res = lmi.pwq_lyapunov(s, rate=0.4)
    assert res.feasible and res.decay_rate == pytest.approx(0.4, rel=1e-12)
    assert res.bounding_cells() == [('all', pytest.approx(0.4, rel=1e-12))]
    assert not lmi.pwq_lyapunov(s, rate=0.6).feasible
    # without an imposed rate the margin alone proves a smaller, positive one
    plain = lmi.pwq_lyapunov(s)
    assert plain.feasible and 0.05 < plain.decay_rate <= 0.5
    with pytest.raises(ValueError, match='rate must be finite and >= 0'):
        lmi.pwq_lyapunov(s, rate=-1.0)
