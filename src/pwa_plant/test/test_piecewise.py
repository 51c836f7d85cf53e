import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_plant.pwa import PiecewiseAffine1D


def test_secant_through_points_reproduces_them():
    x = np.array([-1.0, 0.0, 0.5, 2.0])
    y = x**3
    f = PiecewiseAffine1D.from_points(x, y)
    assert_allclose(f(x), y, atol=1e-12)
    assert f.max_jump()[0] < 1e-12
    # beyond the end points the end segments continue: slope (8 - 0.125) / 1.5
    assert_allclose(f(3.0), 8.0 + 5.25 * 1.0, rtol=1e-12)


def test_from_cells_breaks_where_lines_meet():
    # y = x for x < 1, y = 1 for x >= 1: the lines meet at 1
    f = PiecewiseAffine1D.from_cells([1.0, 0.0], [0.0, 1.0])
    assert_allclose(f.breaks, [1.0])
    assert_allclose(f([0.5, 1.5]), [0.5, 1.0])


def test_negative_width_cell_is_refused_with_its_name():
    # Table C.5 as printed (cell IV slope 1.833e3): cell V would have negative width
    k = [1105, -0.254, -3867, 1.833e3, -3867, -0.819, 1105]
    d = [-30.7, -90.8, -147, 0, 147, 90.7, 30.7]
    names = ['I', 'II', 'III', 'IV', 'V', 'VI', 'VII']
    with pytest.raises(ValueError, match='cell III has negative width'):
        PiecewiseAffine1D.from_cells(k, d, names)
    # with the corrected slope 1.833e4 the breaks are ordered: ±0.0066, ±0.0146, ±0.0543 m/s
    k[3] = 1.833e4
    f = PiecewiseAffine1D.from_cells(k, d, names)
    assert_allclose(np.abs(f.breaks), [0.0543, 0.0146, 0.0066, 0.0066, 0.0146, 0.0543],
                    atol=2e-4)


def test_jump_is_reported_where_it_is():
    f = PiecewiseAffine1D((0.0, 1.0), (1.0, 1.0, 1.0), (0.0, 0.0, 0.5))
    jump, where = f.max_jump()
    assert_allclose([jump, where], [0.5, 1.0])
