"""The closed loop of B.6 (Table B.5) with the controller of pwa_controller."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import load_circuit
from diode_circuit.closed_loop import (
    TABLE_B5,
    LoopGains,
    classify,
    make_controller,
    reference_pulse,
    run_closed_loop,
)
from diode_circuit.diode import load_kappa

P = load_circuit()
H = load_kappa()


def test_controller_is_the_b9_law():
    ctl = make_controller()
    u = ctl.step((0.1, 0.002), 0.1, 0.2, 1e-3)
    e = (0.1 - 0.2) * 1e-3
    assert u == pytest.approx(-(10 * 0.1 + 5 * 0.002 + 30000 * e))


def test_small_reference_converges_without_overshoot():
    v = classify(run_closed_loop(P, H, 0.025, t_end=0.1))
    assert v.outcome == 'converged'
    assert v.mean == pytest.approx(0.025, abs=1e-4)
    assert v.overshoot < 1e-4


def test_middle_reference_limit_cycle():
    res = run_closed_loop(P, H, 0.2, t_end=0.1)
    v = classify(res)
    assert v.outcome == 'limit_cycle'
    assert 0.25 < v.amplitude < 0.45
    # period: the unstable focus of cell II, 2 pi / 648 rad/s = 9.7 ms (Table B.6 slope)
    assert v.period == pytest.approx(2 * np.pi / 648.0, rel=0.05)
    # the command swings both ways, about -12 V .. +12 V (B.6.3: "12 V and -6 V")
    assert res.u[:-1].max() > 8 and res.u[:-1].min() < -5


def test_high_reference_converges_after_overshoot():
    v = classify(run_closed_loop(P, H, 0.5, t_end=0.1))
    assert v.outcome == 'converged'
    assert 0.02 < v.overshoot < 0.15


def test_negative_integral_gain_diverges():
    res = run_closed_loop(P, H, 0.2, LoopGains(ki=-30000.0), t_end=0.1)
    assert res.diverged
    assert classify(res).outcome == 'diverged'
    assert res.t[-1] < 0.05


def test_positive_only_command_still_cycles():
    res = run_closed_loop(P, H, 0.2, t_end=0.1, positive_only=True)
    assert res.u[:-1].min() >= 0.0
    assert classify(res).outcome == 'limit_cycle'


def test_reference_outside_the_diode_range_refused():
    with pytest.raises(ValueError, match='r = 0.7'):
        reference_pulse(0.7)
    with pytest.raises(ValueError, match='r = -0.1'):
        run_closed_loop(P, H, -0.1, TABLE_B5)
    with pytest.raises(ValueError, match='ki'):
        LoopGains(ki=float('nan'))
