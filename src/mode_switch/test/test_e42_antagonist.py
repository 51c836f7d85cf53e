"""E.4.2 with the antagonist as the thesis describes it (BDCV at a feed-forward opening, PRV
pulsed before it): one switch each way, the rod off the stroke ends in the force phase."""

from __future__ import annotations

import numpy as np
import pytest

from mode_switch.scenarios import run_scenario, scenario_params
from pwa_plant.hydraulics import load_params


def test_e42_parameters_are_the_documented_experiment_settings():
    p = scenario_params('e42')
    assert p.bdcv_opening == 0.14 and p.prv_high == 2.78e6 and p.prv_tau == 0.01
    # 0.5 bar low level: the load force after the pulse (+ ~90 N left friction) stays well
    # under the 500 N release threshold
    assert p.prv_low == 5e4 and p.prv_low * p.A_C + 90.0 < 500.0 - 250.0
    assert p.K_bdcv * p.bdcv_opening == pytest.approx(1.4e-7)
    # 3.6 kN on A_C: above the 3.5 kN switching level, between the force references
    assert 3500.0 < p.prv_high * p.A_C < 4500.0


@pytest.mark.parametrize('seed', [0, 3, 7])   # 7 missed the release with the 2 bar low level
def test_e42_switches_once_each_way_and_stays_inside_the_stroke(seed):
    r = run_scenario('e42', seed=seed, t_end=11.0)
    L = r.loop
    t, m = L.t, L.mode
    changes = np.flatnonzero(np.diff(m) != 0)
    times = t[changes + 1]
    assert [int(m[i + 1]) for i in changes] == [1, -1]
    assert 4.0 < times[0] < 4.3            # PRV high from 4 s (E.4.2)
    assert 10.0 < times[1] < 10.3          # PRV low again after 10 s
    force = (t >= times[0]) & (t < times[1])
    x = L.true('x')[force]
    assert 0.002 < x.min() and x.max() < 0.108     # off both stroke ends (0, x_s = 0.11 m)
    f = L.true('f_l')[force]
    assert f.max() < 4800.0                # no end-stop spike (was 9.8 kN with K_bdcv 1e-6)
    # relative motion while the force is held (E.4.2): the rod travels by centimetres
    assert x.max() - x.min() > 0.03


def test_bdcv_opening_is_validated():
    with pytest.raises(ValueError, match='bdcv_opening'):
        load_params('paper_e', bdcv_opening=0.0)
