"""Supervisor: relay + reference plans, switch bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from mode_switch.references import HoldThenCosine, Ramp
from mode_switch.relays import HysteresisRelay
from mode_switch.supervisor import Supervisor


def y(x, f):
    return np.array([x, 0.0, 0.0, 0.0, 0.0, f, 0.0])


def test_switch_to_force_and_back_recomputes_position():
    s = Supervisor(HysteresisRelay(), Ramp(0.03, return_slope=-0.03),
                   HoldThenCosine(3500.0, 1.0, 2.0))
    assert s.update(0.0, y(0.0, 0.0)) == (-1, 0.0)
    assert_allclose(s.update(1.0, y(0.03, 3000.0))[1], 0.03)   # inside the band: stays
    assert s.update(1.1, y(0.03, 3600.0)) == (1, 3500.0)       # F_H = 1600 >= alpha
    assert s.update(1.2, y(0.03, 600.0))[0] == 1               # F_H = -1400 > beta
    mode, ref = s.update(4.0, y(0.031, 400.0))                 # F_H = -1600: back
    assert mode == -1 and ref == pytest.approx(0.031)
    assert_allclose(s.update(5.0, y(0.0, 0.0))[1], 0.001)
    assert s.switch_times == [1.1, 4.0] and s.switch_modes == [1, -1]
    assert np.isfinite(s.ref_force) and np.isfinite(s.ref_position)


def test_initial_state_from_first_sample():
    s = Supervisor(HysteresisRelay(), Ramp(0.03), HoldThenCosine(3500.0, 1.0, 2.0))
    assert s.update(0.0, y(0.1, 4000.0))[0] == 1
    s.reset()
    assert s.update(0.0, y(0.0, 0.0))[0] == -1


def test_bad_parts_refused():
    with pytest.raises(ValueError, match='relay lacks'):
        Supervisor(object(), Ramp(0.03), HoldThenCosine(1.0, 1.0, 1.0))
