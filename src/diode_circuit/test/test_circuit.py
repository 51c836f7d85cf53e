"""The circuit (A.6)-(A.7): component sets, equilibria, the stiff integration."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.circuit import (
    CircuitParams,
    CircuitPlant,
    equilibria,
    load_circuit,
    simulate_open_loop,
)
from diode_circuit.diode import load_kappa, load_pwa_diode


def test_component_sets_of_tables_a1_a4():
    v3 = load_circuit()
    assert (v3.R, v3.C, v3.L) == (1500.0, 47e-6, 1e-3)
    ref = load_circuit('reference')
    assert (ref.R, ref.C, ref.L) == (1500.0, 2e-12, 5e-6)
    v1 = load_circuit('V.1')
    assert (v1.C, v1.L) == (12e-12, 4.7e-6)
    with pytest.raises(ValueError, match="'V.9'"):
        load_circuit('V.9')


@pytest.mark.parametrize('field,value', [('R', 0.0), ('C', -47e-6), ('L', float('nan'))])
def test_bad_component_values_refused_naming_the_value(field, value):
    kw = {'R': 1500.0, 'C': 47e-6, 'L': 1e-3, field: value}
    with pytest.raises(ValueError, match=rf'{field} = {value!r}'):
        CircuitParams(**kw)


def test_bistable_at_5v_offset():
    # load line (5 - v)/R meets the PWA characteristic in cells I, II and IV (A.5)
    eq = equilibria(load_circuit(), load_pwa_diode(), 5.0)
    assert eq.size == 3
    np.testing.assert_allclose(eq, [5.0 / (1500 * 0.1026 + 1),
                                    (5.0 - 1500 * 0.0048) / (1 - 1500 * 0.0135),
                                    (5.0 + 1500 * 0.0241) / (1 + 1500 * 0.0563)], rtol=1e-5)


def test_reference_circuit_switches_in_nanoseconds():
    # the stiff reference circuit (R/L = 3e8 1/s, C = 2 pF): a 0.5 V step settles at the
    # low equilibrium within 100 ns; the implicit solver copes with it
    p, h = load_circuit('reference'), load_pwa_diode()
    t, x = simulate_open_loop(p, h, lambda t: 0.5, 1e-7, t_eval=np.array([2e-9, 1e-7]))
    eq = equilibria(p, h, 0.5)
    assert eq.size == 1
    assert x[-1, 0] == pytest.approx(eq[0], abs=1e-4)
    assert abs(x[0, 0] - eq[0]) > 1e-3    # not yet there at 2 ns (time constant L/R ~ 3 ns)


def test_plant_steps_agree_with_one_integration():
    # cross-check: 200 ZOH steps of 0.5 ms against one solve over the same input
    p, h = load_circuit(), load_kappa()
    plant = CircuitPlant(p, h)
    for _ in range(200):
        plant.step(8.0, 5e-4)
    _, x = simulate_open_loop(p, h, lambda t: 8.0, 0.1, t_eval=np.array([0.1]))
    np.testing.assert_allclose(plant.state, x[-1], rtol=1e-5, atol=1e-7)
    # 8 V is above the switch-up voltage: the diode sits on the high branch
    assert plant.state[0] > 0.4
    with pytest.raises(ValueError, match='dt'):
        plant.step(1.0, 0.0)
