"""Diode scenarios for the launcher: parameters the node tables accept, runs that work."""

from __future__ import annotations

import numpy as np
import pytest

from diode_circuit.node import PARAMS as RIG
from diode_circuit.node import settings_from
from diode_circuit.rig import DiodeRig
from diode_circuit.scenarios import DIODE_SCENARIOS, scenario_nodes, scenario_parameters
from pwa_controller.controller import IntegralStateFeedback


@pytest.mark.parametrize('name', sorted(DIODE_SCENARIOS))
def test_parameters_pass_the_node_tables(name):
    from pwa_controller.node import PARAMS as CTL

    params = scenario_parameters(name)
    RIG.check(params['diode_rig'])
    nodes = scenario_nodes(name)
    assert nodes[-1] == ('diode_circuit', 'diode_rig', 'diode_rig')
    if 'controller' in params:
        CTL.check(params['controller'])
        assert ('pwa_controller', 'controller', 'controller') in nodes
    else:
        assert len(nodes) == 2


def test_unstable_scenario_runs_to_its_end():
    # k_i = -30000 diverges; 20 ms keep the numbers finite for the rig and the bag
    p = scenario_parameters('diode-unstable')
    rig = DiodeRig(settings_from(dict(RIG.defaults(), **p['diode_rig'])))
    c = p['controller']
    law = IntegralStateFeedback(c['gains'], c['ki'], c['ff'])
    dt = p['diode_rig']['dt']
    for _ in range(int(round(p['diode_rig']['t_end'] / dt))):
        y = rig.measure()
        rig.step(law.step(y[:2], y[0], y[2], dt), dt)
    y = rig.measure()
    assert np.all(np.isfinite(y))
    assert abs(law.step(y[:2], y[0], y[2], dt)) > 100.0     # diverging command


def test_unknown_scenario_refused():
    with pytest.raises(ValueError, match="'diode-9'"):
        scenario_parameters('diode-9')
