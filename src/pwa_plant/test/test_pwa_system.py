import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_plant.pwa import Cell, PWASystem, slab_cells
from pwa_plant.thesis.examples import msd_pwa, switched_system

# Table B.6 with the cell II offset corrected to 0.0048 A (PARAMETERS.md); V.1 circuit
W = (0.0411, 0.3252, 0.4342)
K = (0.1026, -0.0135, 0.0, 0.0563)
D = (0.0, 0.0048, 0.0004, -0.0241)


def diode_system(d=D, domain=((-0.2, 0.8), (-0.01, 0.01), (0.0, 1.0))):
    C, L, R = 12e-12, 4.7e-6, 1.5e3
    cells = [Cell(n, G, [[-k / C, 1 / C], [-1 / L, -R / L]], [0.0, 1 / L], [-dd / C, 0.0])
             for n, G, k, dd in zip(('I', 'II', 'III', 'IV'), slab_cells(W, 0, 3), K, d)]
    return PWASystem(cells, 2, 1, domain=domain)


def test_slab_cells_are_the_printed_cell_matrices_b21_b26():
    G = slab_cells(W, 0, 3)   # over x_A = [x1 x2 x3 1] (B.19)
    assert_allclose(G[0], [[-1, 0, 0, W[0]]])                               # (B.24)
    assert_allclose(G[1], [[1, 0, 0, -W[0]], [-1, 0, 0, W[1]]])             # (B.21)
    assert_allclose(G[2], [[1, 0, 0, -W[1]], [-1, 0, 0, W[2]]])             # (B.25)
    assert_allclose(G[3], [[1, 0, 0, -W[2]]])                               # (B.26)


def test_find_cell_rhs_and_output():
    s = diode_system()
    assert [s.names[s.find_cell([v, 0.0], [0.5])] for v in (0.0, 0.2, 0.4, 0.6)] == \
        ['I', 'II', 'III', 'IV']
    x, u = np.array([0.2, 1e-3]), np.array([0.5])
    C, L, R = 12e-12, 4.7e-6, 1.5e3
    expected = [(-(-0.0135 * 0.2 + 0.0048) + 1e-3) / C, (0.5 - R * 1e-3 - 0.2) / L]
    assert_allclose(s.rhs(x, u), expected, rtol=1e-12)
    assert_allclose(s.output(x, u), x)


def test_partition_of_the_diode_is_clean_and_holes_and_overlaps_are_named():
    assert diode_system().check_partition().ok
    # cell II shrunk to [W1, 0.3]: a hole between 0.3 and W2
    cells = list(diode_system().cells)
    c = cells[1]
    cells[1] = Cell('II', [[1, 0, 0, -W[0]], [-1, 0, 0, 0.3]], c.A, c.B, c.f)
    rep = PWASystem(cells, 2, 1, domain=diode_system().domain).check_partition()
    assert rep.n_holes > 0 and not rep.overlaps
    assert all(0.3 < h[0] < W[1] for h in rep.holes)
    # cell II stretched to 0.36: overlaps III by 0.0348 V (LP depth = half the overlap width)
    cells[1] = Cell('II', [[1, 0, 0, -W[0]], [-1, 0, 0, 0.36]], c.A, c.B, c.f)
    sys_bad = PWASystem(cells, 2, 1, domain=diode_system().domain)
    rep = sys_bad.check_partition()
    assert rep.n_holes == 0
    assert [(a, b) for a, b, _ in rep.overlaps] == [('II', 'III')]
    assert_allclose(rep.overlaps[0][2], (0.36 - W[1]) / 2, rtol=1e-6)
    with pytest.raises(ValueError, match="cells 'II' and 'III' overlap"):
        sys_bad.validate()


def test_continuity_reports_largest_jump_and_where():
    # corrected table: the current jumps are below 0.1 mA (PARAMETERS.md)
    C = 12e-12
    rep = diode_system().continuity()
    jumps_current = {(a, b): j * C for a, b, j in rep.pairs}
    assert max(jumps_current.values()) < 1e-4
    # as printed (d_II = 0.048 A) the jump at W1 is |(-0.0135 - 0.1026) W1 + 0.048| A
    rep = diode_system(d=(0.0, 0.048, 0.0004, -0.0241)).continuity()
    assert rep.cells == ('I', 'II')
    assert_allclose(rep.max_jump * C, abs((-0.0135 - 0.1026) * W[0] + 0.048), rtol=1e-9)
    assert_allclose(rep.where[0], W[0], atol=1e-12)
    assert rep.component == 0
    # the tangent MSD damper is continuous
    assert msd_pwa().continuity().max_jump < 1e-12


def test_extended_matrix_1_22():
    s = msd_pwa()
    Ab = s.extended_A(2, u=[3.0])
    c = s.cells[2]
    assert Ab.shape == (3, 3)
    assert_allclose(Ab[:2, :2], c.A)
    assert_allclose(Ab[:2, 2], c.f + c.B @ [3.0])
    assert_allclose(Ab[2], 0.0)
    x = np.array([0.1, 1.0])
    assert_allclose((Ab @ np.r_[x, 1.0])[:2], c.rhs(x, [3.0]))
    with pytest.raises(ValueError, match="cell '1': B is non-zero"):
        s.extended_A(0)


def test_cell_bounding_and_continuity_matrices_1_23_1_26():
    s = diode_system()
    rng = np.random.default_rng(1)
    F = s.continuity_matrices(u=[0.0])
    assert len({f.shape for f in F}) == 1 and F[0].shape == (2 + 3, 3)
    for q in range(4):
        E = s.cell_bounding(q, u=[0.0])
        assert E.shape[1] == 3
        lo = (-0.2, *W)[q]
        hi = (*W, 0.8)[q]
        pts = np.c_[rng.uniform(lo, hi, 50), rng.uniform(-0.01, 0.01, 50), np.ones(50)]
        assert np.all(pts @ E.T >= -1e-12)                # (1.23)
    # cell I holds the origin: e_I = 0 (1.24) and f_I = 0 (1.26)
    assert s.contains_origin(0, [0.0]) and not s.contains_origin(1, [0.0])
    assert s.cell_bounding(0, u=[0.0]).shape[0] == 0 or \
        np.all(s.cell_bounding(0, u=[0.0])[:, -1] == 0)
    assert_allclose(F[0][:, -1], 0.0)
    # (1.25): equal on the shared faces x1 = W_j
    for j, w in enumerate(W):
        for x2 in (-0.01, 0.0, 0.004):
            xb = np.array([w, x2, 1.0])
            assert_allclose(F[j] @ xb, F[j + 1] @ xb, atol=1e-12)
    # and differing inside (the rows are not all trivial)
    xb = np.array([0.38, 0.0, 1.0])
    assert np.max(np.abs(F[2] @ xb - F[0] @ xb)) > 0.1


def test_continuity_matrices_of_the_switched_system_quadrants():
    s = switched_system()
    F = s.continuity_matrices()
    # the hyperplanes x1 = 0 and x2 = 0 separate the quadrants; homogeneous cells: f_q = 0
    assert F[0].shape == (4, 3)
    for f in F:
        assert_allclose(f[:, -1], 0.0)
    for a, b, pt in ((0, 1, [0.0, 0.7]), (1, 2, [-0.4, 0.0]), (2, 3, [0.0, -0.2]),
                     (3, 0, [0.5, 0.0])):
        xb = np.r_[pt, 1.0]
        assert_allclose(F[a] @ xb, F[b] @ xb, atol=1e-12)


@pytest.mark.parametrize('kwargs, match', [
    (dict(G=[[1, 0, 0]], A=np.eye(2), B=[0, 1], f=[0, 0]), "cell 'bad': G has 3 columns"),
    (dict(G=[[1, 0, 0, 0]], A=[[1, 0]], B=[0, 1], f=[0, 0]), "cell 'bad': A has shape"),
    (dict(G=[[1, 0, 0, 0]], A=np.eye(2), B=[0, 1, 2], f=[0, 0]), "cell 'bad': B has 3 rows"),
    (dict(G=[[1, 0, 0, 0]], A=np.eye(2), B=[0, 1], f=[0, np.nan]), r"cell 'bad': f\[1\]"),
    (dict(G=[[1, 0, np.inf, 0]], A=np.eye(2), B=[0, 1], f=[0, 0]), r"cell 'bad': G\[0, 2\]"),
    (dict(G=[[1, 0, 0, 0]], A=[[0, np.nan], [0, 0]], B=[0, 1], f=[0, 0]),
     r"cell 'bad': A\[0, 1\]"),
])
def test_malformed_cells_are_refused_naming_cell_and_fault(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Cell('bad', **kwargs)


def test_malformed_systems_are_refused():
    good = msd_pwa().cells
    with pytest.raises(ValueError, match="cell '1': A is 2x2, system has n_x = 3"):
        PWASystem(good, 3, 1)
    with pytest.raises(ValueError, match="cell '1': B has 1 columns, system has n_u = 2"):
        PWASystem(good, 2, 2)
    with pytest.raises(ValueError, match="two cells are named '1'"):
        PWASystem([good[0], good[0]], 2, 1)
    with pytest.raises(ValueError, match=r'domain\[1\]'):
        PWASystem(good, 2, 1, domain=[(0, 1), (1, 0), (0, 1)])
    with pytest.raises(ValueError, match='declare a domain'):
        PWASystem(good, 2, 1).check_partition()
    with pytest.raises(ValueError, match='lies in no cell'):
        PWASystem(good[:1], 2, 1).find_cell([0.0, 5.0], [0.0])


def test_grid_system_builds_combinations_of_cuts():
    from pwa_plant.pwa import PiecewiseAffine1D, grid_system, simulate_pwa, simulate_pwa_ivp
    from pwa_plant.thesis.examples import MSDParams, msd_damper_pwa

    p = MSDParams()
    damper = msd_damper_pwa(p)
    # a continuous dead-zone with saturation in the force input: 5 cells, breaks ±2, ±12 N
    dz = PiecewiseAffine1D.from_points([-12.0, -2.0, 2.0, 12.0], [-10.0, 0.0, 0.0, 10.0],
                                       extend='flat', names=('I', 'II', 'III', 'IV', 'V'))

    def dyn(idx):
        i_u, i_v = idx
        k, d = damper.slopes[i_v], damper.offsets[i_v]
        kg, dg = dz.slopes[i_u], dz.offsets[i_u]
        A = [[0.0, 1.0], [-p.s / p.m, -k / p.m]]
        return A, [0.0, kg / p.m], [0.0, (dg - d) / p.m]

    s = grid_system([(2, dz), (1, damper)], 2, 1, dyn,
                    domain=[(-1.0, 1.0), (-3.0, 3.0), (-20.0, 20.0)])
    assert len(s.cells) == 15
    assert s.names[0] == 'I|1' and s.names[-1] == 'V|3'
    assert s.check_partition(n_samples=2000).ok
    assert s.continuity().max_jump < 1e-9           # both cuts are continuous
    assert s.names[s.find_cell([0.0, 1.0], [5.0])] == 'IV|3'
    u = (15 * np.sin(np.linspace(0, 6 * np.pi, 300)))[:, None]
    a = simulate_pwa(s, [0.0, 0.0], u, dt=0.01, n_steps=300)
    b = simulate_pwa_ivp(s, [0.0, 0.0], u, dt=0.01, n_steps=300)
    c = simulate_pwa(s, [0.0, 0.0], u, dt=0.01, n_steps=300, bulk=False)
    assert len(a.switches) > 10
    # input-driven switches (dead-zone cells) happen at the sample instants
    assert any(abs(t / 0.01 - round(t / 0.01)) < 1e-9 and a_[0] != b_[0]
               for t, a_, b_ in a.switches)
    assert_allclose(a.x, b.x, atol=1e-8)
    assert_allclose(a.x, c.x, atol=1e-10)
    assert [n for _, *n in a.switches] == [n for _, *n in c.switches]
    with pytest.raises(ValueError, match='split index 5'):
        grid_system([(5, dz)], 2, 1, dyn)


def test_printed_auxiliary_matrices_b28_b31_are_valid_continuity_matrices():
    # Paper B's 3-state closed loop (B.13)-(B.18), r folded into f (B.8); circuit V.3
    R, C, L = 1.5e3, 47e-6, 1e-3
    k1, k2, ki, r = 10.0, 5.0, 3e4, 0.2
    cells = []
    for n, G, k, d in zip(('I', 'II', 'III', 'IV'), slab_cells(W, 0, 3), K, D):
        A = [[-k / C, 1 / C, 0], [-(1 + k1) / L, -(R + k2) / L, -ki / L], [1, 0, 0]]
        cells.append(Cell(n, G, A, None, [-d / C, 0.0, -r]))
    s = PWASystem(cells, 3, 0, domain=[(-0.2, 0.8), (-0.01, 0.01), (-1.0, 1.0)])
    w1, w2, w3 = W
    eye = np.hstack([np.eye(3), np.zeros((3, 1))])
    printed = [np.vstack([[0, 0, 0, 0], eye]),                               # (B.28)
               np.vstack([[1, 0, 0, -w1], eye]),                             # (B.29)
               np.vstack([[-1, 0, 0, -w1 + 2 * w2], eye]),                   # (B.30)
               np.vstack([[0, 0, 0, -w1 + 2 * w2 - w3], eye])]               # (B.31)
    err, _ = s.continuity_matrices_error(printed)
    assert err < 1e-12
    err, _ = s.continuity_matrices_error(s.continuity_matrices())
    assert err < 1e-12
    # a wrong offset in (B.30) breaks (1.25) at W2 and W3, and is caught
    bad = [m.copy() for m in printed]
    bad[2][0, -1] += 0.01
    err, pair = s.continuity_matrices_error(bad)
    assert_allclose(err, 0.01, rtol=1e-9)
    assert pair in (('II', 'III'), ('III', 'IV'))


def _wedges():
    """Four cells of the square [-1, 1]^2 cut by the diagonals x = y and x = -y (no face is
    axis-aligned, so the cells are no boxes), continuous x_dot = A x + b max(0, x - y)."""
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])
    b = np.array([0.0, -0.5])
    faces = {'E': [[1, -1, 0], [1, 1, 0]], 'N': [[-1, 1, 0], [1, 1, 0]],
             'W': [[-1, 1, 0], [-1, -1, 0]], 'S': [[1, -1, 0], [-1, -1, 0]]}
    cells = []
    for name, G in faces.items():
        on = np.array(G[0][:2]) if name in ('E', 'S') else np.zeros(2)   # x - y >= 0 there
        cells.append(Cell(name, np.array(G, float), A + np.outer(b, on), None, np.zeros(2)))
    return PWASystem(cells, 2, 0, domain=[(-1.0, 1.0), (-1.0, 1.0)])


def test_polytope_vertices_empty_flat_and_a_triangle():
    from pwa_plant.pwa.system import polytope_vertices

    sq = [(0.0, 1.0), (0.0, 1.0)]
    V = polytope_vertices([[-1.0, -1.0, 1.0]], sq)             # x + y <= 1 in the unit square
    assert sorted(map(tuple, np.round(V, 12) + 0.0)) == [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0)]
    assert polytope_vertices([[1.0, 1.0, -3.0]], sq).shape == (0, 2)      # x + y >= 3: empty
    assert polytope_vertices([[1.0, -1.0, 0.0], [-1.0, 1.0, 0.0]], sq) is None   # x = y: flat


def test_continuity_matrices_from_vertices_equal_the_lp_ones(monkeypatch):
    import pwa_plant.pwa.system as system

    s = _wedges()
    assert s.boxes() is None
    fast = s.continuity_matrices()
    monkeypatch.setattr(system, 'polytope_vertices', lambda *a: None)    # every range by LP
    slow = _wedges().continuity_matrices()
    assert [F.shape for F in fast] == [F.shape for F in slow] == [(4, 3)] * 4
    for a, b in zip(fast, slow):
        assert_allclose(a, b, rtol=0, atol=1e-12)
    err, _ = s.continuity_matrices_error(fast)
    assert err < 1e-12
