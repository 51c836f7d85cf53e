import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_plant.reproduce_api import check_flat
from pwa_plant.thesis.studies import ENTRIES

BY_NAME = {e.name: e for e in ENTRIES}


def test_entries_are_registered_with_pwa_plant():
    from pwa_plant.reproduce_entries import ENTRIES as ALL
    assert {'fig-1.5', 'fig-2.9', 'fig-1.6'} <= {e.name for e in ALL}


def test_fig_1_5_quick(tmp_path):
    r = BY_NAME['fig-1.5'].run(tmp_path, True)
    check_flat('fig-1.5', r.ours)
    o = r.ours
    assert_allclose([o['eig_real'], o['eig_imag']], [r.thesis['eig_real'], r.thesis['eig_imag']],
                    atol=5e-3)
    assert o['growth_mode1'] < 1 and o['growth_mode2'] < 1
    assert o['growth_switched'] > 1e4 and o['growth_reversed'] < 1e-4
    assert_allclose(o['growth_per_quarter'], o['growth_per_quarter_exact'], rtol=1e-9)
    assert_allclose(o['quarter_turn_s'], o['quarter_turn_exact_s'], rtol=1e-9)
    for p in r.plots:
        assert (tmp_path / p).stat().st_size > 1000 and p.startswith('fig-1.5')


def test_fig_2_9_quick(tmp_path):
    r = BY_NAME['fig-2.9'].run(tmp_path, True)
    check_flat('fig-2.9', r.ours)
    o = r.ours
    assert o['n_cells'] == r.thesis['n_cells'] == 3
    assert_allclose(o['max_error'], 1.75, rtol=1e-9)   # b(1.5) - (6.5 * 1.5 - 4)
    assert 0.02 < o['trajectory_error'] < 0.25
    # automatic breakpoints: the optimal 3 secant cells beat the 3 tangents, and a tenth of
    # the error costs 7 cells and shrinks the trajectory error accordingly
    assert o['auto_secant_3_max_error'] < 0.5 * o['max_error']
    assert o['auto_cells_for_tenth_error'] == 7
    assert o['auto_trajectory_error'] < o['trajectory_error'] / 5
    assert (tmp_path / r.plots[0]).exists()


def test_fig_1_6_quick(tmp_path):
    r = BY_NAME['fig-1.6'].run(tmp_path, True)
    check_flat('fig-1.6', r.ours)
    o = r.ours
    assert o['zeno'] == r.thesis['zeno'] == 1
    assert o['jumps'] == 63
    assert 0 < o['t_zeno_analytic'] - o['t_end'] < 1e-4
    assert np.isfinite(o['t_end'])
    # apexes a^2 h0, a^4 h0 (0.64, 0.41 m), exact and in the plotted samples
    assert o['peak_1_m'] == pytest.approx(0.64, abs=1e-6)
    assert o['peak_2_m'] == pytest.approx(r.expected['peak_2_m'], abs=1e-6)
    assert o['peak_2_m'] == pytest.approx(0.4096, abs=1e-6)
    assert o['peak_2_sampled_m'] == pytest.approx(0.4096, abs=1e-4)
    assert (tmp_path / r.plots[0]).exists()
