"""The scenario launcher: node parameters equal the scenario factories, configs are current,
a short composed run leaves a complete bag and run.json."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pwa_bringup.launcher import SCENARIO_RUNS, check_parameters, main, scenario_parameters

ROOT = Path(__file__).resolve().parents[3]
HYDRAULIC = ('paper-d-003', 'paper-d-007', 'e41', 'e42')


@pytest.mark.parametrize('name', HYDRAULIC)
def test_node_parameters_build_the_scenario_objects(name):
    from mode_switch.node import PARAMS as SUP
    from mode_switch.node import relay_spec_from_params
    from mode_switch.scenarios import get_spec, make_controller, make_plant
    from pwa_controller.node import PARAMS as CTL
    from pwa_controller.node import build_hybrid
    from pwa_plant.node import PARAMS as PLANT
    from pwa_plant.node import build_plant

    params = scenario_parameters(name, seed=3)
    check_parameters(params)
    spec = get_spec(name)
    plant_p = PLANT.check(params['hydraulic_plant'])
    ours, theirs = build_plant(plant_p), make_plant(spec, 'full_order', seed=3)
    ctl_ours, ctl_theirs = build_hybrid(CTL.check(params['controller'])), make_controller(spec)
    assert relay_spec_from_params(SUP.check(params['supervisor']), spec) == spec.relay
    assert plant_p['t_end'] == spec.t_end
    u_seq = 0.2 * np.sin(np.arange(200) / 20.0)
    for u in u_seq:   # same plant, same sensors, same noise draws; same controller
        y1, y2 = ours.measure(), theirs.measure()
        np.testing.assert_array_equal(y1, y2)
        assert ctl_ours.step(y1.tolist(), -1, 0.01, 5e-4) == \
            ctl_theirs.step(y2.tolist(), -1, 0.01, 5e-4)
        ours.step(u, 5e-4)
        theirs.step(u, 5e-4)


def test_bad_parameters_are_named():
    params = scenario_parameters('e41')
    params['controller']['gain_preset'] = 'paper_x'
    with pytest.raises(ValueError, match="node 'controller': parameter 'gain_preset'"):
        check_parameters(params)


def test_generated_configs_and_docs_are_current():
    from pwa_bringup.params import main as params_main

    assert params_main(['--check', str(ROOT)]) == 0, \
        'run: python -m pwa_bringup.params --write'


def test_every_registered_run_has_checked_parameters_and_a_recorder_gate():
    from pwa_bringup.launcher import recorder_expect

    assert set(HYDRAULIC) <= set(SCENARIO_RUNS)
    for name, run in SCENARIO_RUNS.items():
        params = run.parameters()
        assert run.nodes[-1][2] in params, name          # the stepper starts last
        params['recorder']['expect'] = recorder_expect(run)
        check_parameters(params)
        exes = {e for _p, e, _n in run.nodes}
        assert ('setpoint' in params['recorder']['expect']) == ('supervisor' in exes)


def test_short_composed_run_writes_a_complete_bag_and_run_json(tmp_path):
    from pwa_runtime.testing import isolated_ros_domain

    bag = tmp_path / 'bag'
    with isolated_ros_domain():
        code = main(['e41', '--bag', str(bag), '--composed', '--t-end', '0.05'])
    assert code == 0
    run = json.loads((bag / 'run.json').read_text())
    assert run['steps'] == 100 and run['complete'] and run['state'] == 'DONE'
    assert run['messages']['/measurement'] == 100 and run['messages']['/command'] == 100
    assert all(n['exit_code'] == 0 for n in run['nodes'].values())
    assert run['real_time_factor'] > 0
    assert main(['e41', '--bag', str(bag), '--composed']) == 2   # refuses a non-empty DIR


def test_recorder_niceness_out_of_range_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(['e41', '--bag', str(tmp_path / 'bag'), '--recorder-nice', '20'])
    assert exc.value.code == 2
    assert '--recorder-nice' in capsys.readouterr().err
    from pwa_bringup.launcher import run_processes

    with pytest.raises(ValueError, match='recorder_nice'):
        run_processes(SCENARIO_RUNS['e41'], tmp_path / 'p.yaml', tmp_path / 'bag', tmp_path,
                      timeout=1.0, recorder_nice=-1)
    assert not (tmp_path / 'bag').exists()
