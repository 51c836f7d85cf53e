"""Grid index, box fast paths of the checks, and the declared domain enforced in simulation."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_plant.pwa import Cell, PWASystem, grid_system, simulate_pwa, simulate_pwa_ivp
from pwa_plant.pwa.piecewise import PiecewiseAffine1D


def drift_line(domain=((-1.0, 1.0), (-2.0, 2.0))):
    """x_dot = u on a grid of 4 cells cut at -0.5, 0, 0.5 (unbounded outer cells)."""
    return grid_system([(0, [-0.5, 0.0, 0.5])], 1, 1,
                       lambda idx: ([[0.0]], [[1.0]], [0.0]), domain=domain)


def three_split(jump: float = 0.0, n0: int = 6, n1: int = 5):
    """A 3-state grid system, n0 x n1 x 4 cells (default 120), continuous except a jump of
    ``jump`` in f[2] across the middle break of x0 (n0 even: x0 = 0)."""
    b0 = np.linspace(-1, 1, n0 + 1)[1:-1]
    b1, b2 = np.linspace(-1, 1, n1 + 1)[1:-1], [-0.5, 0.0, 0.5]
    p0 = PiecewiseAffine1D.from_points(np.r_[-1, b0, 1], np.sin(np.r_[-1, b0, 1]))
    p1 = PiecewiseAffine1D.from_points(np.r_[-1, b1, 1], np.r_[-1, b1, 1] ** 2)

    def dyn(idx):
        i, j, k = idx
        A = np.array([[-1.0, 0.1, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, -3.0]])
        A[1, 0] += p0.slopes[i]
        A[2, 1] += p1.slopes[j]
        f = np.array([0.0, p0.offsets[i], p1.offsets[j] + (jump if i >= n0 // 2 else 0.0)])
        return A, np.zeros((3, 0)), f

    return grid_system([(0, p0), (1, p1), (2, b2)], 3, 0, dyn,
                       domain=[(-1.0, 1.0)] * 3)


def test_candidates_are_a_small_superset_of_the_holders():
    s = three_split()
    assert len(s.cells) == 120 and s.grid is not None
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1.2, 1.2, (300, 3))
    pts[:50, 0] = s.grid[0][1][2]          # exactly on a break: two candidates
    for x in pts:
        cand = set(s.candidates(x).tolist())
        held = set(s.containing(x))
        brute = {q for q, c in enumerate(s.cells) if c.contains(x, np.zeros(0))}
        assert held == brute and held <= cand and len(cand) <= 8
    assert len(s.candidates(pts[0])) == 2


@pytest.mark.parametrize('jump', [0.0, 0.25])
def test_box_continuity_equals_the_lp_check(jump):
    s = three_split(jump, n0=4, n1=3)        # 48 cells: the LP path takes a few seconds
    fast = s.continuity()
    general = PWASystem(s.cells, 3, 0, domain=s.domain)
    general._box_cache = None           # force the LP path
    slow = general.continuity()
    assert_allclose(fast.max_jump, slow.max_jump, rtol=1e-9, atol=1e-12)
    assert {(a, b) for a, b, _ in fast.pairs} == {(a, b) for a, b, _ in slow.pairs}
    jf = {(a, b): j for a, b, j in fast.pairs}
    for a, b, j in slow.pairs:
        assert_allclose(jf[a, b], j, rtol=1e-9, atol=1e-12)
    # a continuous cut leaves only the rounding of the secants; the jump is exact
    if jump:
        assert_allclose(fast.max_jump, jump, rtol=1e-12)
        assert fast.component == 2
    else:
        assert fast.max_jump < 1e-12


def test_box_partition_finds_the_overlap_and_hole_like_the_lp_check():
    s = three_split(n0=4, n1=3)
    assert s.check_partition().ok
    cells = list(s.cells)
    c = cells[0]                          # x0 in (-inf, b0[0]]: stretch it to -0.5
    G = c.G.copy()
    G[0] = [-1.0, 0, 0, 0.0]
    cells[0] = Cell(c.name, G, c.A, None, c.f)
    bad = PWASystem(cells, 3, 0, domain=s.domain)
    rep = bad.check_partition()
    general = PWASystem(cells, 3, 0, domain=s.domain)
    general._box_cache = None
    ref = general.check_partition()
    assert rep.overlaps and {(a, b) for a, b, _ in rep.overlaps} == \
        {(a, b) for a, b, _ in ref.overlaps}
    assert_allclose(sorted(d for *_, d in rep.overlaps), sorted(d for *_, d in ref.overlaps),
                    rtol=1e-6)


def test_leaving_the_domain_ends_the_run_at_the_exact_time():
    s = drift_line()
    for bulk in (True, False):
        r = simulate_pwa(s, [0.2], u=[1.0], dt=0.1, t_end=3.0, bulk=bulk)
        assert r.outcome == 'left_domain'
        assert_allclose(r.t_stop, 0.8, rtol=1e-12)
        assert_allclose(r.x_stop, [1.0], rtol=1e-12)
        assert 'declared domain' in r.message
        assert r.t[-1] <= 0.8 and np.all(np.abs(r.x) <= 1.0)
    ref = simulate_pwa_ivp(s, [0.2], u=[1.0], dt=0.1, t_end=3.0)
    assert ref.outcome == 'left_domain'
    assert_allclose(ref.t_stop, 0.8, rtol=1e-8)
    # inside the domain the same system runs to the end
    assert simulate_pwa(s, [0.2], u=[1.0], dt=0.1, t_end=0.7).outcome == 'ok'
    # without a domain the outer cell extrapolates and the run is 'ok'
    free = drift_line(domain=None)
    assert simulate_pwa(free, [0.2], u=[1.0], dt=0.1, t_end=3.0).outcome == 'ok'


def test_an_input_outside_the_domain_ends_the_run():
    s = drift_line()
    u = np.array([[0.5]] * 5 + [[2.5]] * 5)
    for bulk in (True, False):
        r = simulate_pwa(s, [0.0], u=u, dt=0.1, n_steps=10, bulk=bulk)
        assert r.outcome == 'left_domain'
        assert_allclose(r.t_stop, 0.5, rtol=1e-12)
        assert 'u[0] = 2.5' in r.message
    ref = simulate_pwa_ivp(s, [0.0], u=u, dt=0.1, n_steps=10)
    assert ref.outcome == 'left_domain' and 'u[0] = 2.5' in ref.message


def test_459_cell_checks_run_on_the_grid():
    # 17 x 27 = 459 cells (the count the issue timed at 114 s for continuity)
    b0 = np.linspace(-np.pi, np.pi, 18)[1:-1]
    b1 = np.linspace(-5, 5, 28)[1:-1]
    p0 = PiecewiseAffine1D.from_points(np.r_[-np.pi, b0, np.pi], np.sin(np.r_[-np.pi, b0,
                                                                               np.pi]))
    s = grid_system([(0, p0), (1, b1)], 2, 0,
                    lambda idx: ([[0.0, 1.0], [-p0.slopes[idx[0]], -0.1]], None,
                                 [0.0, -p0.offsets[idx[0]]]),
                    domain=[(-np.pi, np.pi), (-5.0, 5.0)])
    assert len(s.cells) == 459
    assert s.check_partition().ok
    rep = s.continuity()
    assert rep.max_jump < 1e-12
    # neighbours only: each interior cell meets its 8 neighbours
    assert len(rep.pairs) == (17 - 1) * 27 + 17 * (27 - 1) + 2 * (17 - 1) * (27 - 1)


def test_a_run_started_at_rest_on_a_corner_picks_the_cell_it_curves_into():
    # x1_dot = x2, x2_dot = 1 (constant push) on the four quadrants, started at the corner
    # (0, 0): the velocity is 0, so both faces are grazed; the acceleration points into
    # x2 > 0, x1 > 0 (second derivative of x1 is x2_dot = 1 > 0)
    cells = []
    for name, s1, s2 in (('--', -1, -1), ('-+', -1, 1), ('+-', 1, -1), ('++', 1, 1)):
        G = np.array([[s1, 0.0, 0.0], [0.0, s2, 0.0]])
        cells.append(Cell(name, G, [[0.0, 1.0], [0.0, 0.0]], None, [0.0, 1.0]))
    s = PWASystem(cells, 2, 0, domain=[(-1.0, 1.0), (-1.0, 1.0)])
    r = simulate_pwa(s, [0.0, 0.0], dt=0.1, n_steps=5)
    assert r.outcome == 'ok'
    assert s.names[r.cell[1]] == '++'
    assert_allclose(r.x[-1], [0.5 * 0.5 ** 2, 0.5], rtol=1e-12)
