"""The switching-function study (fig-3.6) in numbers."""

from __future__ import annotations

from mode_switch.studies import switching_study


def test_fig36_counts():
    for seed in range(3):
        r = switching_study(seed)
        assert r['crossings'] == 4
        # the relay chatters: hundreds of switches for 4 crossings (Fig. 3.3)
        assert r['switches_relay'] > 100 * r['crossings']
        # hysteresis band (3000 N) >= noise peak-to-peak: exactly one switch per crossing
        assert r['switches_hysteresis'] == r['crossings']
        # the 20 ms delay filters the chatter, at the price of a late switch (Fig. 3.5)
        assert r['switches_delayed'] <= 2 * r['crossings']
        first_del = r['t'][r['h_delayed'] > 0][0]
        first_rel = r['t'][r['h_relay'] > 0][0]
        assert first_del >= first_rel + 0.02 - 1e-12
