"""The QoS overrides file for ``ros2 bag record`` is current and is what the nodes publish."""

from __future__ import annotations

from pathlib import Path

import yaml

from pwa_bringup.rosbag2_qos import TOPICS, main, overrides

ROOT = Path(__file__).resolve().parents[3]


def test_shipped_file_is_current():
    assert main([str(ROOT)]) == 0, 'run: python -m pwa_bringup.rosbag2_qos --write'
    doc = yaml.safe_load((ROOT / 'src/pwa_bringup/rosbag2/qos_overrides.yaml').read_text())
    assert list(doc) == list(TOPICS)
    assert doc['/measurement'] == {'history': 'keep_last', 'depth': 5000,
                                   'reliability': 'reliable', 'durability': 'transient_local'}
    assert doc['/clock']['durability'] == 'volatile'


def test_overrides_equal_the_profiles_the_stepper_publishes_with():
    # a recorder with these profiles matches every publisher and queues as deep as they do
    from pwa_runtime.graph_testing import ros_context
    from pwa_runtime.params import Param, ParamTable
    from pwa_runtime.stepper import STEPPER_PARAMS, StepperNode
    from pwa_runtime.topics import command_topic, lockstep_topic

    class Node(StepperNode):
        PARAMS_TABLE = ParamTable('qos_probe', (
            Param('t_end', 0.01, 's', 'run length', range=(1e-3, 1.0)),
            Param('dt', 1e-3, 's', 'period', range=(1e-5, 0.1)),
            Param('min_subscribers', 1, '1', 'subscribers', range=(0, 8)),
            *STEPPER_PARAMS))
        MEASUREMENT_SPEC = lockstep_topic('measurement', ('x',), ('m',), 'probe')
        COMMAND_SPEC = command_topic((-1.0, 1.0))

        def build_plant(self, p):
            class P:
                def step(self, u, dt):
                    pass

                def measure(self):
                    return [0.0]
            return P()

    want = overrides()
    from pwa_bringup.rosbag2_qos import _policy

    with ros_context() as ctx:
        n = Node(ctx, [])
        assert _policy(n.pub_meas.qos_profile) == want['/measurement']
        assert _policy(n.pub_status.qos_profile) == want['/run_status']
        assert _policy(n.pub_clock.qos_profile) == want['/clock']
        n.node.destroy_node()
