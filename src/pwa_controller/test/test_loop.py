"""run_loop sequencing and recording, on a toy plant (the hydraulic runs are tested in
mode_switch/test/test_scenarios.py)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from pwa_controller.controller import HybridController
from pwa_controller.gains import GAIN_PRESETS
from pwa_controller.loop import run_loop

FIELDS = ('x', 'x_dot', 'p_a', 'p_b', 'p_l', 'f_l', 'spool')


class ToyPlant:
    """x_dot = v_max * u (a valve-driven rod without load): velocity 0.56 m/s at full
    opening, as K * Omega / A_bar of Paper E (0.25e-6 * 2230 / 1e-3)."""

    def __init__(self):
        self.t = 0.0
        self.x = 0.0
        self.v = 0.0
        self.received = []

    def measure(self):
        return np.array([self.x, self.v, 0.0, 0.0, 0.0, 0.0, 0.0])

    true_output = measure

    def step(self, u, dt):
        self.received.append(u)
        self.v = 0.5575 * u
        self.x += self.v * dt
        self.t += dt


class ToySupervisor:
    ref_position = 0.0
    ref_force = float('nan')

    def update(self, t, y):
        self.ref_position = 0.03 * t
        return -1, self.ref_position


def test_loop_records_what_it_sends_and_tracks_a_ramp():
    plant = ToyPlant()
    ctl = HybridController(GAIN_PRESETS['paper_e'], None, None)
    fr = []
    res = run_loop(plant, ctl, ToySupervisor(), t_end=1.0, dt=5e-4, fields=FIELDS,
                   progress=fr.append)
    assert res.t.size == 2000
    assert_allclose(res.t[:3], [0.0, 5e-4, 1e-3])
    assert_allclose(res.u, plant.received)
    assert_allclose(res['x'][1:], np.cumsum(0.5575 * np.array(plant.received))[:-1] * 5e-4)
    assert np.all(res.mode == -1)
    # FF + integrator: no steady ramp lag (0.03 m/s ramp), error below 10 um after 1 s
    assert abs(res['x'][-1] - res.ref[-1]) < 1e-5
    assert_allclose(fr[-1], 1.0)
    assert len(fr) == 10
    with pytest.raises(KeyError, match='no field'):
        res['nope']


def test_bad_horizon():
    with pytest.raises(ValueError, match='leaves no step'):
        run_loop(ToyPlant(), HybridController(GAIN_PRESETS['paper_e']), ToySupervisor(),
                 t_end=0.0, fields=FIELDS)
