"""Open-loop experiments of A.5-A.6 on circuit V.3 with the identified diode."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import equilibria, load_circuit
from diode_circuit.diode import load_kappa
from diode_circuit.experiments import (
    HIGH_V,
    LOW_V,
    hysteresis_sweep,
    min_amplitude,
    min_width,
    pulse_switching,
    pulse_train,
)

P = load_circuit()
H = load_kappa()


def test_10hz_sweep_shows_two_level_hysteresis():
    s = hysteresis_sweep(P, H)
    # low < 0.1 V and high > 0.4 V (A.5), joined by fast jumps
    assert s.low_v < LOW_V
    assert s.high_v > HIGH_V
    # the jump up happens well above the jump down: a hysteresis of several volts
    assert s.switch_up_v - s.switch_down_v > 5.0
    # dynamic thresholds lie outside the static ones (v + R h(v) = u has 3 roots between)
    v = np.linspace(0.0, 0.6, 60001)
    g = v + P.R * H(v)
    up_static = g[np.argmax(np.diff(g) < 0)]
    assert s.switch_up_v > up_static
    assert s.switch_down_v < 1.6


def test_offset_5v_is_bistable():
    assert equilibria(P, H, 5.0).size == 3
    assert equilibria(P, H, 8.0).size == 1


def test_table_a5_corners():
    # Fig. A.12: 5 V / 32 % switches both ways; Fig. A.15: 3.4 V / 18 % does not
    assert pulse_switching(P, H, 5.0, 5.0, 0.32).success
    bad = pulse_switching(P, H, 5.0, 3.4, 0.18)
    assert not bad.success
    # at 3.4 V the down pulse reaches 1.6 V, above the switch-down voltage: it stays high
    assert bad.switched[0] and not bad.switched[1]


def test_minimum_pulse_width_and_amplitude():
    w = min_width(P, H, amplitude=5.0)
    assert w == pytest.approx(0.14, abs=0.005)
    assert not pulse_switching(P, H, 5.0, 5.0, w - 0.01).success
    a = min_amplitude(P, H, width=0.32)
    assert a == pytest.approx(4.2, abs=0.05)     # offset 5 V: 5 - a below ~1.1 V
    assert a > 3.4     # the thesis' 3.4 V fails too (A.6)


def test_pulse_train_shape_and_bad_width():
    u, edges = pulse_train(5.0, 5.0, 0.2, 0.1)
    np.testing.assert_allclose(u(np.array([0.01, 0.03, 0.06, 0.08])), [10.0, 5.0, 0.0, 5.0])
    np.testing.assert_allclose(edges(0.1), [0.02, 0.05, 0.07])
    with pytest.raises(ValueError, match='width = 0.6'):
        pulse_train(5.0, 5.0, 0.6)
