"""Multiple Lyapunov functions (E.36) along periodic switching (Fig. E.5)."""

from __future__ import annotations

import numpy as np
import pytest

from pwa_controller.design import hydraulic_models as dm
from pwa_controller.design.lyapunov import DEFAULT_W, periodic_switching, periodic_switching_study
from pwa_controller.design.paper_e import load_plant_params
from pwa_controller.gains import GAIN_PRESETS


@pytest.fixture(scope='module')
def setup():
    p = load_plant_params('paper_e')
    consts = dm.hydraulic_constants(p)
    gs = GAIN_PRESETS['paper_e']
    return p, consts, gs


def test_table_e2_end_values_decrease(tmp_path):
    res = periodic_switching_study(periods=4, out_dir=tmp_path)
    assert res.non_increasing
    for mode in (dm.POSITION, dm.FORCE):
        v = np.asarray(res.end_values[mode])
        assert v.size == 4 and np.all(v > 0)
        # every period shrinks L by orders of magnitude (dominant poles -49 and -12 rad/s)
        assert np.all(v[1:] / v[:-1] < 1e-2)
    assert (tmp_path / res.plots[0]).stat().st_size > 10_000
    assert res.W == DEFAULT_W


def test_integrator_reset_at_switch(setup):
    _, consts, gs = setup
    p = setup[0]
    ops = {m: dm.printed_operating_point(p, m) for m in (-1, 1)}
    res = periodic_switching(consts, ops, {m: gs.for_mode(m) for m in ops},
                             durations=(0.1, 0.1), periods=2)
    starts = np.flatnonzero(np.diff(res.t) <= 0) + 1    # a new block starts at each switch
    assert starts.size == 3 and np.all(res.states[4, starts] == 0.0)


def test_unstable_design_is_detected(setup):
    # friction line of Table C.5 cell VI at 0.03 m/s (slope -0.82): the linearised position
    # loop is unstable with the Table E.2 gains, and L(-1) grows period after period
    p, consts, gs = setup
    ops = {dm.POSITION: dm.operating_point(p, dm.POSITION, friction='cell'),
           dm.FORCE: dm.printed_operating_point(p, dm.FORCE)}
    res = periodic_switching(consts, ops, {m: gs.for_mode(m) for m in ops},
                             durations=(0.2, 0.2), periods=4)
    assert not res.non_increasing
    v = res.end_values[dm.POSITION]
    assert v[-1] > v[0]


def test_bad_weights(setup):
    p, consts, gs = setup
    ops = {m: dm.printed_operating_point(p, m) for m in (-1, 1)}
    with pytest.raises(ValueError, match='positive weights'):
        periodic_switching(consts, ops, {m: gs.for_mode(m) for m in ops},
                           W={-1: (1, 0, 1), 1: (1, 1, 1)})
    with pytest.raises(ValueError, match='periods'):
        periodic_switching(consts, ops, {m: gs.for_mode(m) for m in ops}, periods=1)
