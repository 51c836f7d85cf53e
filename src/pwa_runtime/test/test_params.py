"""The parameter-table mechanism (pwa_runtime.params), with and without a ROS node."""

from __future__ import annotations

import pytest

from pwa_runtime.params import Param, ParamTable
from pwa_runtime.testing import isolated_ros_domain

TABLE = ParamTable('demo', (
    Param('model', 'full_order', '', 'plant model', choices=('full_order', 'reduced', 'pwa')),
    Param('steps', 100, '1', 'steps to run', range=(1, 10**9)),
    Param('gain', 2.5, '1/m', 'a gain', range=(0.0, 10.0), dynamic=True, source='Table E.2'),
    Param('gains', [1.0, 2.0], '1', 'gain vector', range=(-5.0, 5.0)),
    Param('fields', [], '', 'field names', kind='str[]'),
    Param('pace', False, '', 'pace to the wall clock'),
))


def test_check_converts_and_names_the_offender():
    out = TABLE.check({'steps': 5.0, 'gain': 3, 'fields': ['x', 'f_l']})
    assert out['steps'] == 5 and isinstance(out['steps'], int)
    assert out['gain'] == 3.0 and isinstance(out['gain'], float)
    assert out['model'] == 'full_order' and out['fields'] == ['x', 'f_l']


@pytest.mark.parametrize('values, match', [
    ({'model': 'linear'}, "'model' = 'linear': must be one of"),
    ({'steps': 0}, r"'steps' = 0: outside the range \[1, 1000000000\]"),
    ({'steps': 2.5}, 'must be an integer'),
    ({'gain': float('nan')}, 'must be finite'),
    ({'gains': [1.0, 9.0]}, 'outside the range'),
    ({'pace': 1}, 'must be true or false'),
    ({'nope': 1}, "unknown parameter 'nope'"),
])
def test_bad_values_rejected(values, match):
    with pytest.raises(ValueError, match=match):
        TABLE.check(values)


def test_bad_tables_rejected():
    with pytest.raises(ValueError, match='duplicate'):
        ParamTable('x', (Param('a', 1, '', ''), Param('a', 2, '', '')))
    with pytest.raises(ValueError, match='outside the range'):
        Param('a', 20.0, '', '', range=(0.0, 10.0))


def test_markdown_lists_every_parameter():
    md = TABLE.markdown()
    assert md.count('\n| `') == 6
    assert "| `gain` | `2.5` | 1/m | [0, 10] | yes | a gain (source: Table E.2) |" in md


def test_declare_on_a_node_and_reject_changes():
    import rclpy
    from rclpy.parameter import Parameter

    with isolated_ros_domain():
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        try:
            node = rclpy.create_node(
                'demo', context=ctx, start_parameter_services=False,
                parameter_overrides=[Parameter('steps', value=42)])
            seen = []
            values = TABLE.declare(
                node, on_change=lambda n, v: seen.append((n, v)),
                on_check=lambda b: 'too large for this run' if b.get('gain', 0) > 5.0 else None)
            assert values['steps'] == 42 and values['fields'] == []
            d = node.describe_parameter('gain')
            assert d.floating_point_range[0].to_value == 10.0 and not d.read_only
            assert node.describe_parameter('steps').read_only
            ok = node.set_parameters([Parameter('gain', value=4.0)])[0]
            assert ok.successful and seen == [('gain', 4.0)]
            big = node.set_parameters([Parameter('gain', value=6.0)])[0]
            assert not big.successful and 'too large' in big.reason and len(seen) == 1
            out = node.set_parameters([Parameter('gain', value=11.0)])[0]
            assert not out.successful
            ro = node.set_parameters([Parameter('model', value='pwa')])[0]
            assert not ro.successful
            node.destroy_node()
        finally:
            rclpy.shutdown(context=ctx)


def test_declare_rejects_a_bad_override():
    import rclpy
    from rclpy.parameter import Parameter

    with isolated_ros_domain():
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        try:
            node = rclpy.create_node('demo2', context=ctx, start_parameter_services=False,
                                     parameter_overrides=[Parameter('model', value='linear')])
            with pytest.raises(ValueError, match="node 'demo': parameter 'model'"):
                TABLE.declare(node)
            node.destroy_node()
        finally:
            rclpy.shutdown(context=ctx)
