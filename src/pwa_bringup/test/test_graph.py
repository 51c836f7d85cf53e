"""Graph files: validation names node and key, parameter sections match as rcl matches them,
the shipped graphs give exactly the parameters of the scenario definitions. No ROS."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pwa_bringup.graph import (
    GraphError,
    graph_doc,
    graph_from_doc,
    key_matches,
    list_shipped_graphs,
    load_graph,
    resolve_parameters,
    shipped_graph,
)
from pwa_bringup.launcher import plan_run

HYDRAULIC = ('paper-d-003', 'paper-d-007', 'e41', 'e42')


def _doc(**over):
    doc = {'format': 1, 'name': 'g', 'stepper': 'rig',
           'nodes': [{'name': 'ctl', 'package': 'pwa_controller', 'executable': 'controller'},
                     {'name': 'rig', 'package': 'diode_circuit', 'executable': 'diode_rig'}]}
    doc.update(over)
    return doc


def _node(**over):
    d = {'name': 'ctl', 'package': 'pwa_controller', 'executable': 'controller'}
    d.update(over)
    return d


@pytest.mark.parametrize('doc, message', [
    (_doc(format=2), "'format' must be 1, got 2"),
    (_doc(stepr='rig'), "unknown key 'stepr'"),
    (_doc(stepper='rgi'), "stepper 'rgi' is not a node of the graph (nodes: ctl, rig); "
                          "did you mean 'rig'?"),
    (_doc(nodes=[]), "'nodes' must be a non-empty list"),
    (_doc(nodes=[_node(paramters={'u_max': 1.0}), _node(name='rig')]),
     "node 'ctl': unknown key 'paramters' (known: name, package, executable, parameters, "
     "parameter_files, remaps, host, container); did you mean 'parameters'?"),
    (_doc(nodes=[_node(container='a b'), _node(name='rig')]),
     "'container' = 'a b' is not a valid ROS name"),
    (_doc(nodes=[{'name': 'ctl', 'executable': 'controller'}, _node(name='rig')]),
     "node 'ctl': missing key 'package'"),
    (_doc(nodes=[_node(), _node()]), 'node names must be unique; repeated: ctl'),
    (_doc(nodes=[_node(name='1ctl'), _node(name='rig')], stepper='rig'),
     "'name' = '1ctl' is not a valid ROS name"),
    (_doc(nodes=[_node(remaps=['a', 'b']), _node(name='rig')]),
     "node 'ctl': 'remaps' must be a mapping from -> to"),
    (_doc(nodes=[_node(remaps={'__node': 'x'}), _node(name='rig')]),
     "use the node's 'name' instead of __node"),
    (_doc(nodes=[_node(parameters=[1]), _node(name='rig')]),
     "node 'ctl': 'parameters' must be a mapping"),
    (_doc(nodes=[_node(host=''), _node(name='rig')]), "node 'ctl': 'host' must be a non-empty"),
    (_doc(expect='measurement'), "'expect' must be a list of strings"),
    (_doc(recorder='rec'), "recorder 'rec' is not a node of the graph"),
    (_doc(placement=[]), "'placement' must be a non-empty list of groups"),
    (_doc(placement={'a': 'rig'}), "'placement' must be a non-empty list of groups"),
    (_doc(placement=[['rig'], []]), 'placement[1] must be a non-empty list of node names'),
    (_doc(placement=['rig']), "placement[0] must be a non-empty list of node names, got 'rig'"),
    (_doc(placement=[['rig', 'ctrl']]), "placement[0]: 'ctrl' is not a node of the graph "
                                        "(nodes: ctl, rig); did you mean 'ctl'?"),
    (_doc(placement=[['rig'], ['ctl', 'rig']]),
     "placement[1]: node 'rig' is already in placement[0]"),
])
def test_bad_graphs_are_named(doc, message):
    with pytest.raises(GraphError) as exc:
        graph_from_doc(doc, 'graph file G')
    assert str(exc.value).startswith('graph file G: ')
    assert message in str(exc.value)
    assert '\n' not in str(exc.value)


def test_graph_round_trip_and_stepper_last(tmp_path):
    doc = _doc(nodes=[_node(name='rig', package='diode_circuit', executable='diode_rig',
                            host='plant', remaps={'command': '/x/command'}),
                      _node(parameters={'u_max': 0.5}, parameter_files=['c.yaml'],
                            container='c')],
               expect=['measurement', 'command'], description='d', source='s',
               placement=[['rig'], ['ctl']])
    g = graph_from_doc(doc, 'G')
    assert [n.name for n in g.nodes] == ['ctl', 'rig']        # the stepper starts last
    assert g.recorder is None and g.hosts == {'plant'}
    assert g.placement == (('rig',), ('ctl',)) and g.containers == {'c': ('ctl',)}
    assert g.node('rig').remaps == (('command', '/x/command'),)
    again = graph_from_doc(graph_doc(g), 'G')
    assert again == g
    path = tmp_path / 'g.yaml'
    path.write_text(yaml.safe_dump(graph_doc(g)))
    assert load_graph(path).nodes == g.nodes


def test_broken_yaml_names_line(tmp_path):
    path = tmp_path / 'g.yaml'
    path.write_text('format: 1\nnodes: [\n  {name: a\n')
    with pytest.raises(GraphError, match=r'graph file .*g.yaml: not valid YAML at line \d+'):
        load_graph(path)


@pytest.mark.parametrize('key, fqn, hit', [
    ('/**', '/controller', True), ('/**', '/rig1/controller', True),
    ('/**/controller', '/controller', True), ('/**/controller', '/rig1/controller', True),
    ('/**/controller', '/rig1/a/controller', True), ('/**/controller', '/ctl2', False),
    ('/**/controller', '/controller2', False), ('controller', '/controller', True),
    ('controller', '/rig1/controller', False), ('/rig1/controller', '/rig1/controller', True),
    ('/rig1/*', '/rig1/controller', True), ('/rig1/*', '/rig2/controller', False),
    ('/*/controller', '/controller', False), ('/*/controller', '/rig1/controller', True),
])
def test_section_keys_match_as_rcl(key, fqn, hit):
    assert key_matches(key, fqn) is hit


def _user_graph(tmp_path, params_text, **node_over):
    (tmp_path / 'p.yaml').write_text(params_text)
    doc = _doc(parameter_files=['p.yaml'])
    doc['nodes'][0].update(node_over)
    path = tmp_path / 'g.yaml'
    path.write_text(yaml.safe_dump(doc))
    return load_graph(path)


def test_parameters_resolve_in_ros_order(tmp_path):
    g = _user_graph(tmp_path, '/**:\n  ros__parameters: {dt: 0.001, spin: executor}\n'
                              '/**/ctl:\n  ros__parameters: {u_max: 0.7, dt: 0.0005}\n',
                    parameters={'u_max': 0.25})
    r = resolve_parameters(g)
    assert r['ctl'].values == {'dt': 0.0005, 'spin': 'executor', 'u_max': 0.25}
    assert r['ctl'].wildcard == {'spin'}
    assert r['rig'].values == {'dt': 0.001, 'spin': 'executor'}
    plan = plan_run(g)
    assert plan.params['ctl'] == {'dt': 0.0005, 'spin': 'executor', 'u_max': 0.25}


def test_wildcard_value_reaches_only_nodes_that_declare_it(tmp_path):
    # ROS: a /** value a node does not declare is not applied to it; a node's own section
    # with an unknown name is a mistake (named, with the known names)
    g = _user_graph(tmp_path, '/**:\n  ros__parameters: {circuit: V.3}\n')
    plan = plan_run(g)
    assert 'circuit' not in plan.params['ctl'] and plan.params['rig']['circuit'] == 'V.3'
    g = _user_graph(tmp_path, '/**/ctl:\n  ros__parameters: {circuit: V.3}\n')
    with pytest.raises(GraphError, match="node 'ctl' .*unknown parameter 'circuit'"):
        plan_run(g)


@pytest.mark.parametrize('text, message', [
    ('/**/clt:\n  ros__parameters: {u_max: 0.5}\n',
     "section '/**/clt' matches no node of graph 'g' (/ctl, /rig); did you mean '/**/ctl'?"),
    ('/**/ctl:\n  parameters: {u_max: 0.5}\n', "must hold exactly one key 'ros__parameters'"),
    ('/**/ctl:\n  ros__parameters: {u_max: 0.5\n', 'not valid YAML at line'),
    ('[1, 2]\n', 'expected a mapping of node sections'),
])
def test_bad_parameter_files_are_named(tmp_path, text, message):
    g = _user_graph(tmp_path, text)
    with pytest.raises(GraphError) as exc:
        resolve_parameters(g)
    assert 'p.yaml' in str(exc.value) and message in str(exc.value)


def test_out_of_range_value_names_graph_node_and_parameter(tmp_path):
    g = _user_graph(tmp_path, '/**/rig:\n  ros__parameters: {t_end: -1.0}\n')
    with pytest.raises(GraphError, match="graph 'g', node 'rig' .*'t_end'"):
        plan_run(g)


def test_every_builtin_scenario_is_a_shipped_graph():
    from diode_circuit.scenarios import DIODE_SCENARIOS

    assert set(list_shipped_graphs()) == set(HYDRAULIC) | set(DIODE_SCENARIOS)
    with pytest.raises(GraphError, match="unknown scenario 'e43' .*did you mean"):
        shipped_graph('e43')


@pytest.mark.parametrize('name', HYDRAULIC)
def test_shipped_hydraulic_graph_gives_the_scenario_parameters(name):
    """scenario NAME runs the shipped file; what it resolves to is exactly what the scenario
    definition gives (checked and converted by the node tables)."""
    from pwa_bringup.launcher import scenario_parameters
    from pwa_bringup.params import tables

    g = load_graph(shipped_graph(name))
    assert [(n.package, n.executable, n.name) for n in g.nodes] == [
        ('pwa_bringup', 'recorder', 'recorder'), ('mode_switch', 'supervisor', 'supervisor'),
        ('pwa_controller', 'controller', 'controller'),
        ('pwa_plant', 'hydraulic_plant', 'hydraulic_plant')]
    assert g.stepper == 'hydraulic_plant' and g.expect == ('measurement', 'setpoint', 'command')
    plan = plan_run(g)
    want = scenario_parameters(name)
    want['recorder']['expect'] = list(g.expect)
    t = tables()
    for node, values in want.items():
        got = dict(plan.params[node])
        assert got.pop('use_sim_time') is False
        assert got == {k: t[node].check(values)[k] for k in values}, node


def test_shipped_diode_graphs_give_the_diode_parameters():
    from diode_circuit.scenarios import DIODE_SCENARIOS, scenario_nodes, scenario_parameters
    from pwa_bringup.params import tables

    t = tables()
    for name in DIODE_SCENARIOS:
        g = load_graph(shipped_graph(name))
        assert tuple((n.package, n.executable, n.name) for n in g.nodes) == \
            scenario_nodes(name)
        plan = plan_run(g)
        for node, values in scenario_parameters(name).items():
            got = {k: v for k, v in plan.params[node].items()
                   if k not in ('use_sim_time', 'expect')}
            assert got == {k: t[node].check(values)[k] for k in values}, (name, node)


def test_launcher_options_go_to_the_stepper_or_the_declaring_nodes():
    g = load_graph(shipped_graph('e41'))
    plan = plan_run(g, {'model': 'pwa', 't_end': 2, 'seed': 7, 'supervisor_lag': 1,
                        'spin': 'executor', 'storage': 'sqlite3'},
                    sets=[('controller', 'u_max', 0.5)], run_id=12345)
    p = plan.params
    assert p['hydraulic_plant']['model'] == 'pwa' and p['hydraulic_plant']['seed'] == 7
    assert p['hydraulic_plant']['t_end'] == 2.0 and isinstance(p['hydraulic_plant']['t_end'],
                                                               float)
    assert p['controller']['supervisor_lag'] == 1 and p['controller']['u_max'] == 0.5
    assert {p[n]['spin'] for n in p} == {'executor'} and p['recorder']['storage'] == 'sqlite3'
    assert plan.run_id == 12345
    rig_only = graph_from_doc(_doc(nodes=[_node(name='rig', package='diode_circuit',
                                                executable='diode_rig')]), 'G')
    with pytest.raises(GraphError, match="--supervisor-lag: no node of graph 'g'"):
        plan_run(rig_only, {'supervisor_lag': 1})
    with pytest.raises(GraphError, match=r'--run-id must be in \[1, 2\*\*53 - 1\]'):
        plan_run(g, run_id=2**53)


def test_extra_params_file_applies_last_and_host_needs_a_mapping(tmp_path):
    g = load_graph(shipped_graph('e41'))
    extra = tmp_path / 'x.yaml'
    extra.write_text('/**/controller:\n  ros__parameters: {lpf_cutoff_hz: 50}\n')
    assert plan_run(g, extra_files=[extra]).params['controller']['lpf_cutoff_hz'] == 50.0
    doc = graph_doc(g)
    doc['nodes'][3]['host'] = 'plant'
    g2 = graph_from_doc(doc, 'G', Path(g.path))
    with pytest.raises(GraphError, match="node 'hydraulic_plant': host 'plant' has no --host"):
        plan_run(g2)
    assert plan_run(g2, hosts={'plant': ['ip', 'netns', 'exec', 'h1']}).hosts['plant'][0] == 'ip'
