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


def test_error_statistics_filters_measurement_and_reference_alike():
    """On the E.4.1 outbound ramp (30 mm/s) the position error is ~1e-4 mm, not the 100 Hz
    filter's group delay times the slope (~0.07 mm) that filtering only x would show."""
    import numpy as np

    from mode_switch.scenarios import run_scenario
    from mode_switch.studies import _lowpass, error_statistics, filtered_error

    r = run_scenario('e41', seed=0, t_end=3.0, record_true=True)
    stats = error_statistics([r])
    t = stats['_t']
    on_ramp = t >= 1.0                      # past the start transient, before the contact
    e_mm = stats['_ep'][0][on_ramp] * 1e3
    assert abs(np.mean(e_mm)) < 3e-4
    assert np.mean(np.abs(e_mm)) < 5e-3
    assert abs(stats['pos_err_bias_mm']) < 2e-3
    assert stats['pos_err_mean_mm'] < 0.01
    # the artefact the old statistic measured: only the measurement filtered
    lag_mm = (_lowpass(r.loop['x']) - r.loop.ref_position)[r.loop.t >= 1.0] * 1e3
    assert -0.09 < np.mean(lag_mm) < -0.05          # x lags r by ~2.2 ms at 30 mm/s
    # filtering the error equals filtering both signals (linear filter, same reset)
    both = _lowpass(r.loop['x']) - _lowpass(r.loop.ref_position)
    np.testing.assert_allclose(filtered_error(r.loop['x'], r.loop.ref_position), both,
                               atol=1e-12)


def test_e41_passive_antagonist_adds_load_on_the_ramps_only():
    """E.4.1 with the dragged left cylinder (BDCV in zero position, lines to tank): ~0.1 kN
    of friction/throttling on both ramps, against 0 with the bare hard stop; the switches
    stay within a few ms; the left cylinder's mass and friction damp the contact swing."""
    import pytest

    from mode_switch.scenarios import PASSIVE_ANTAGONIST, run_scenario
    from mode_switch.studies import passive_antagonist_comparison

    assert dict(PASSIVE_ANTAGONIST)['bdcv_opening'] == 1.0
    hard = run_scenario('e41', seed=0, record_true=True)
    c = passive_antagonist_comparison(hard)
    assert c['f_l_ramp_out_hard_stop_n'] == 0.0
    # left friction at 30 mm/s (Table C.5 cell VI, ~90.7 N) plus the BDCV throttling
    assert 90.0 < c['f_l_ramp_out_passive_n'] < 120.0
    assert -120.0 < c['f_l_ramp_back_passive_n'] < -85.0
    assert c['switches_passive'] == 2
    assert abs(c['switch_force_shift_passive_ms']) < 10.0
    assert abs(c['switch_position_shift_passive_ms']) < 10.0
    assert c['overshoot_at_contact_hard_stop_true_n'] == pytest.approx(265.0, abs=30.0)
    assert 0.0 <= c['overshoot_at_contact_passive_true_n'] < 100.0
