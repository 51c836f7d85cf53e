"""The reproduce entries of diode_circuit: names, keys of issue 8, a quick run."""

from __future__ import annotations

import pytest

from diode_circuit.reproduce_entries import ENTRIES
from pwa_plant.reproduce_api import check_flat

KEYS = {
    'fig-b6': ('kappa', 'max_error_ma', 'peak_v', 'peak_ma', 'valley_v', 'valley_ma'),
    'fig-a10': ('switch_up_v', 'switch_down_v', 'low_v', 'high_v'),
}
# table-a5, fig-b10-b12, fig-b17-b20 and the benchmarks run quick in the workspace-wide
# reproduce test; their numbers are asserted in test_experiments, test_closed_loop and
# test_pwa_model.


def test_entry_names():
    assert [e.name for e in ENTRIES] == ['fig-b6', 'fig-a7-a9', 'fig-a8-b8', 'fig-b16',
                                         'fig-a10', 'table-a5', 'fig-b10-b12', 'fig-b17-b20',
                                         'lmi-pwa', 'bench-diode', 'bench-pwa']


@pytest.mark.parametrize('name', sorted(KEYS))
def test_quick_entries_give_the_issue_keys(name, tmp_path):
    entry = next(e for e in ENTRIES if e.name == name)
    res = entry.run(tmp_path, True)
    check_flat(name, res.ours)
    for key in KEYS[name]:
        assert key in res.ours, key
    for plot in res.plots:
        assert (tmp_path / plot).stat().st_size > 10_000
        assert plot.startswith(name)
    if name == 'fig-a10':
        assert res.ours['low_v'] < res.thesis['low_v']
        assert res.ours['high_v'] > res.thesis['high_v']
        # the true diode: down jump at its static threshold, up jump late (10 Hz sweep)
        assert res.ours['switch_down_v'] == pytest.approx(0.85, abs=0.05)
        assert 8.5 < res.ours['switch_up_v'] < 9.8
    if name == 'fig-b6':
        assert len(res.ours['kappa']) == 5
        assert res.ours['max_error_ma'] < 1.0
        # identified from the smooth diode: the quintic rounds the 4.70 mA peak off
        assert 3.5 < res.ours['peak_ma'] < 4.3 and res.ours['true_peak_ma'] > 4.69
        assert res.expected['switch_up_static_true_v'] == pytest.approx(7.115)
        assert res.ours['switch_up_static_true_v'] == pytest.approx(7.12, abs=0.02)


def test_fig_a8_b8_pulse_responses(tmp_path):
    """V.1 switches in nanoseconds (below one 1 us sample), V.2/V.3 in milliseconds (above
    the 100 us of A.5); the identified model agrees with the true diode within 20 %."""
    entry = next(e for e in ENTRIES if e.name == 'fig-a8-b8')
    res = entry.run(tmp_path, True)
    check_flat(entry.name, res.ours)
    o = res.ours
    assert o['rise_time_v1_s'] == pytest.approx(2.45e-9, rel=0.1)
    assert o['samples_in_rise_v1'] < res.expected['samples_in_rise_v1']
    assert o['rise_time_v2_s'] == pytest.approx(2.2e-3, rel=0.1)
    assert o['rise_time_v3_s'] == pytest.approx(4.7e-3, rel=0.1)
    assert o['rise_time_v3_s'] > 10 * res.expected['rise_time_v3_s']
    assert o['fall_time_v3_s'] == pytest.approx(16.4e-3, rel=0.1)
    for key in ('v1', 'v2', 'v3'):
        # same plateau for every set: u = 10 V on the high branch, x2 = (u - x1) / R
        assert o[f'high_x1_{key}_v'] == pytest.approx(0.508, abs=0.002)
        assert o[f'high_x2_{key}_ma'] == pytest.approx((10 - o[f'high_x1_{key}_v']) / 1.5,
                                                       rel=1e-3)
        assert 0.8 < o[f'rise_ratio_model_{key}'] < 1.1
        assert 0.75 < o[f'fall_ratio_model_{key}'] < 1.0
        assert 0 < o[f'high_x1_diff_model_{key}_mv'] < 15
    assert res.plots == ['fig-a8-b8_pulses.png']
    assert (tmp_path / res.plots[0]).stat().st_size > 10_000
