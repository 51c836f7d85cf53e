import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_plant.pwa import (
    PiecewiseAffine1D,
    error_report,
    secant_breakpoints,
    secant_linearise,
    secant_linearise_2d,
    tangent_linearise,
    tangent_linearise_2d,
)
from pwa_plant.thesis.examples import MSDParams, msd_damper, msd_damper_pwa


def cubic(v):
    return 2.0 * v**3 + 0.5 * v


def test_tangents_2_18_2_19_and_their_crossings():
    p = MSDParams()
    f = msd_damper_pwa(p)
    # tangent at 0: k = a2, d = 0; at ±v*: k = 3 a1 v*^2 + a2, d = ∓2 a1 v*^3
    assert_allclose(f.slopes, [6.5, 0.5, 6.5])
    assert_allclose(f.offsets, [4.0, 0.0, -4.0])
    # they cross at ±2 v*/3 and the result is continuous
    assert_allclose(f.breaks, [-2 / 3, 2 / 3])
    assert f.max_jump()[0] < 1e-12
    # and touch the curve at the linearisation points (2.18)
    assert_allclose(f([-1.0, 0.0, 1.0]), msd_damper(np.array([-1.0, 0.0, 1.0])), atol=1e-12)


def test_error_report_per_cell_finds_worst_error_and_where():
    f = msd_damper_pwa()
    rep = error_report(msd_damper, f, -1.5, 1.5)
    assert [r.name for r in rep] == ['1', '2', '3']
    # outer cells: worst at the range ends, |f(1.5) - (6.5*1.5 - 4)| = 7.5 - 5.75
    assert_allclose([rep[0].max_error, rep[2].max_error], [1.75, 1.75], rtol=1e-9)
    assert_allclose([rep[0].at, rep[2].at], [-1.5, 1.5])
    # middle cell: 2 v^3 at the break 2/3: 16/27
    assert_allclose(rep[1].max_error, 16 / 27, rtol=1e-9)
    assert_allclose(abs(rep[1].at), 2 / 3, rtol=1e-9)


def test_error_report_finds_interior_maximum():
    # secant of sin on [0, pi]: the chord is 0, worst error 1 at pi/2
    f = secant_linearise(np.sin, [0.0, np.pi])
    (r,) = error_report(np.sin, f, 0.0, np.pi, n=11)
    assert_allclose([r.max_error, r.at], [1.0, np.pi / 2], rtol=1e-7)


def test_secant_2_22_through_points():
    f = secant_linearise(cubic, [-1.0, 0.0, 1.0])
    assert_allclose(f.slopes, [2.5, 2.5])
    assert f.n_cells == 2


def test_auto_breakpoints_minimise_worst_error_for_given_cells():
    # x^2 on [0, 1]: uniform points are optimal, error h^2/4 with h = 1/n
    for n in (2, 4, 7):
        f = secant_breakpoints(np.square, 0.0, 1.0, n_cells=n)
        assert f.n_cells == n
        rep = error_report(np.square, f, 0.0, 1.0)
        assert_allclose(max(r.max_error for r in rep), 1 / (4 * n**2), rtol=1e-4)
        assert_allclose(f.breaks, np.arange(1, n) / n, atol=1e-4)
    # the cubic: the optimum equalises the errors of the inner cells
    f = secant_breakpoints(cubic, -1.5, 1.5, n_cells=5)
    errs = [r.max_error for r in error_report(cubic, f, -1.5, 1.5)]
    assert max(errs) < 0.2832
    assert max(errs[:4]) - min(errs[:4]) < 1e-4 * max(errs)
    # better than uniform points
    uni = secant_linearise(cubic, np.linspace(-1.5, 1.5, 6))
    assert max(r.max_error for r in error_report(cubic, uni, -1.5, 1.5)) > 1.2 * max(errs)


def test_auto_breakpoints_fewest_cells_for_error_bound():
    for bound in (0.1, 0.01):
        f = secant_breakpoints(np.square, 0.0, 1.0, max_error=bound)
        n = int(np.ceil(1 / (2 * np.sqrt(bound))))    # h^2/4 <= bound
        assert f.n_cells == n
        assert max(r.max_error for r in error_report(np.square, f, 0.0, 1.0)) <= bound * 1.0001
    f = secant_breakpoints(cubic, -1.5, 1.5, max_error=0.05)
    assert max(r.max_error for r in error_report(cubic, f, -1.5, 1.5)) <= 0.05 * (1 + 1e-6)
    # one cell fewer cannot reach the bound
    g = secant_breakpoints(cubic, -1.5, 1.5, n_cells=f.n_cells - 1)
    assert max(r.max_error for r in error_report(cubic, g, -1.5, 1.5)) > 0.05


def test_secant_2d_is_continuous_and_exact_on_planes():
    def plane(a, b):
        return 3 * a - 2 * b + 1

    f = secant_linearise_2d(plane, [0.0, 1.0, 2.0], [0.0, 0.5, 1.0])
    assert len(f.pieces) == 8
    a, b = np.meshgrid(np.linspace(0, 2, 9), np.linspace(0, 1, 7))
    assert_allclose(f(a, b), plane(a, b), atol=1e-12)

    def g(a, b):
        return np.sin(a) * b**2

    s = secant_linearise_2d(g, np.linspace(0, 2, 5), np.linspace(-1, 1, 5))
    assert s.max_jump() < 1e-12
    grid = np.linspace(0, 2, 5), np.linspace(-1, 1, 5)
    for a0 in grid[0]:
        for b0 in grid[1]:
            assert_allclose(s(a0, b0), g(a0, b0), atol=1e-12)
    rep = error_report(g, s, (0, -1), (2, 1))
    assert len(rep) == 32
    assert 0.01 < max(r.max_error for r in rep) < 0.2


def test_tangent_2d_2_20_2_21_touches_at_centres():
    def g(a, b):
        return a * b + a**2

    def grad(a, b):
        return b + 2 * a, a

    t = tangent_linearise_2d(g, grad, [0.0, 1.0, 2.0], [0.0, 2.0])
    assert len(t.pieces) == 2
    assert_allclose(t(0.5, 1.0), g(0.5, 1.0))
    assert_allclose(t.pieces[1].k, grad(1.5, 1.0))
    # the tangents disagree on the grid line a = 1: jump |(g tangent I) - (II)| > 0
    assert t.max_jump() > 0.1
    assert np.isnan(t(5.0, 5.0))


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='exactly one of n_cells and max_error'):
        secant_breakpoints(cubic, 0, 1)
    with pytest.raises(ValueError, match='lo < hi'):
        secant_breakpoints(cubic, 1, 0, n_cells=2)
    with pytest.raises(ValueError, match='cross at'):
        # tangents of v^3 at -1 and 0.6 cross at -1.27, left of both points
        tangent_linearise(lambda v: v**3, lambda v: 3 * v**2, [-1.0, 0.6])
    with pytest.raises(ValueError, match='increasing'):
        tangent_linearise(np.sin, np.cos, [1.0, 0.0])
    f = tangent_linearise(np.sin, np.cos, [0.0, 3.0], breaks='midpoint')
    assert isinstance(f, PiecewiseAffine1D) and f.breaks == (1.5,)
