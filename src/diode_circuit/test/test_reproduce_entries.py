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
    assert [e.name for e in ENTRIES] == ['fig-b6', 'fig-a7-a9', 'fig-b16', 'fig-a10',
                                         'table-a5', 'fig-b10-b12', 'fig-b17-b20', 'lmi-pwa',
                                         'bench-diode', 'bench-pwa']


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
