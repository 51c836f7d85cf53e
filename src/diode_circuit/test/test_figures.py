"""Figs. A.7-A.9 and B.16 in numbers (smooth true diode)."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import equilibria, load_circuit, simulate_open_loop
from diode_circuit.diode import load_pwa_diode
from diode_circuit.physical_diode import load_physical_diode
from diode_circuit.studies import linear_frf, rise_time, secant_cells

H = load_physical_diode()


def _rise(name, t_end):
    t, x = simulate_open_loop(load_circuit(name), H, lambda tt: 10.0, t_end,
                              t_eval=np.linspace(0.0, t_end, 4001))
    return rise_time(t, x[:, 0]), x[-1, 0]


def test_reference_circuit_switches_in_nanoseconds_and_v3_in_milliseconds():
    tr, x_end = _rise('reference', 20e-9)
    assert 0.3e-9 < tr < 3e-9            # A.4: "a few nano-seconds"
    assert x_end == pytest.approx(0.508, abs=0.005)   # the high branch at 10 V
    t3, _ = _rise('V.3', 0.5)
    assert 1e-3 < t3 < 10e-3 and t3 > 100e-6          # slower than ~100 us (A.4)


def test_frf_of_v3_rolls_off_above_100_hz():
    p = load_circuit('V.3')
    eq = equilibria(p, H, 5.0)
    f = np.logspace(0, 4, 801)
    for x1 in (eq[0], eq[-1]):
        H_, f3 = linear_frf(p, H, 5.0, x1, f)
        assert 150.0 < f3 < 600.0
        # analytic DC gain 1 / (1 + R h'(x1))
        assert abs(H_[0]) == pytest.approx(1.0 / (1.0 + p.R * H.slope(x1)), rel=1e-3)


def test_secants_of_the_true_diode_give_back_table_b6():
    d = load_pwa_diode()
    k, off = secant_cells(H, [0.0, *d.breaks, 0.5])
    assert k[0] == pytest.approx(0.1026, rel=0.01)      # fitted through the W1 vertex
    assert k[1] == pytest.approx(-0.0135, rel=0.1)
    assert abs(k[2]) < 1e-3                              # cell III flat (printed 0)
    assert off[1] == pytest.approx(0.0048, rel=0.02)     # d_II as fixed, not 0.048
    with pytest.raises(ValueError, match='does not move'):
        rise_time(np.arange(3.0), np.ones(3))
