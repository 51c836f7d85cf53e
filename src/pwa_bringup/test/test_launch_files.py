"""The shipped launch files are the graph files seen by ``ros2 launch``: parsed with ast
(``launch`` is not installable here), every node, executable, name, parameter file and remap
of the graph is in them, and the stepper's exit shuts the run down."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from pwa_bringup.graph import list_shipped_graphs, load_graph, shipped_graph

SHARE = Path(__file__).resolve().parents[1]


def _const(node):
    return ast.literal_eval(node)


def _file_ref(node) -> str:
    """``PathJoinSubstitution([FindPackageShare('p'), 'rel'])`` -> '$(find-pkg-share p)/rel'."""
    if isinstance(node, ast.Call) and node.func.id == 'PathJoinSubstitution':
        share, rel = node.args[0].elts
        assert share.func.id == 'FindPackageShare'
        return f'$(find-pkg-share {_const(share.args[0])})/{_const(rel)}'
    return _const(node)


def _parse(path: Path):
    tree = ast.parse(path.read_text())
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef)
              and n.name == 'generate_launch_description')
    assigns = {a.targets[0].id: a.value for a in fn.body if isinstance(a, ast.Assign)}
    files = [_file_ref(e) for e in assigns['files'].elts]
    nodes = {}
    for var, call in assigns.items():
        if not (isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'Node'):
            continue
        kw = {k.arg: k.value for k in call.keywords}
        params = kw['parameters'].elts
        assert isinstance(params[0], ast.Starred) and params[0].value.id == 'files'
        own = [_file_ref(p) for p in params[1:] if not isinstance(p, ast.Dict)]
        dicts = [p for p in params[1:] if isinstance(p, ast.Dict)]
        last = {_const(k): v for k, v in zip(dicts[-1].keys, dicts[-1].values)}
        inline = {_const(k): _const(v) for d in dicts[:-1] for k, v in zip(d.keys, d.values)}
        nodes[var] = {'package': _const(kw['package']), 'executable': _const(kw['executable']),
                      'name': _const(kw['name']), 'files': own, 'inline': inline,
                      'remaps': [tuple(r) for r in _const(kw['remappings'])],
                      'run_id': ast.unparse(last['run_id']),
                      'bag': ast.unparse(last['bag']) if 'bag' in last else None}
    ret = next(n for n in fn.body if isinstance(n, ast.Return))
    actions = ret.value.args[0].elts
    order = [a.id for a in actions if isinstance(a, ast.Name)]
    handler = next(a for a in actions if isinstance(a, ast.Call)
                   and a.func.id == 'RegisterEventHandler')
    on_exit = handler.args[0]
    assert on_exit.func.id == 'OnProcessExit'
    ekw = {k.arg: k.value for k in on_exit.keywords}
    emit = ekw['on_exit'].elts[0]
    assert emit.func.id == 'EmitEvent'
    assert emit.keywords[0].value.func.id == 'Shutdown'
    return files, nodes, order, ekw['target_action'].id


@pytest.mark.parametrize('name', list_shipped_graphs())
def test_launch_file_matches_the_graph_file(name):
    graph = load_graph(shipped_graph(name))
    path = SHARE / 'launch' / f'{name}.launch.py'
    files, nodes, order, stepper_var = _parse(path)
    assert files == list(graph.parameter_files)
    assert order == [f'node_{n.name}' for n in graph.nodes]          # same start order
    assert nodes[stepper_var]['name'] == graph.stepper               # its exit shuts down
    assert len(nodes) == len(graph.nodes)
    for n in graph.nodes:
        got = nodes[f'node_{n.name}']
        assert (got['package'], got['executable'], got['name']) == \
            (n.package, n.executable, n.name)
        assert got['files'] == list(n.parameter_files)
        assert got['inline'] == n.parameters
        assert got['remaps'] == list(n.remaps)
        assert got['run_id'] == 'run_id'                            # every node gets it
        assert (got['bag'] is not None) == (n.name == graph.recorder)


def test_a_user_graph_with_files_remaps_and_inline_values(tmp_path):
    import yaml

    from pwa_bringup.launchgen import launch_file_text
    from pwa_bringup.launchgen import main as launchgen_main

    (tmp_path / 'own.yaml').write_text('/**/ctl:\n  ros__parameters: {u_max: 0.5}\n')
    doc = {'format': 1, 'name': 'mine', 'stepper': 'rig', 'recorder': 'rec',
           'nodes': [
               {'name': 'rec', 'package': 'pwa_bringup', 'executable': 'recorder'},
               {'name': 'ctl', 'package': 'pwa_controller', 'executable': 'controller',
                'parameter_files': ['own.yaml'], 'parameters': {'ki': 1.5, 'law': 'x'},
                'remaps': {'command': '/rig1/command'}},
               {'name': 'rig', 'package': 'diode_circuit', 'executable': 'diode_rig'}]}
    (tmp_path / 'g.yaml').write_text(yaml.safe_dump(doc))
    graph = load_graph(tmp_path / 'g.yaml')
    out = tmp_path / 'mine.launch.py'
    assert launchgen_main([str(tmp_path / 'g.yaml'), '-o', str(out)]) == 0
    assert out.read_text().split('\n', 1)[1] == launch_file_text(graph)
    files, nodes, order, stepper_var = _parse(out)
    assert files == [] and order == ['node_rec', 'node_ctl', 'node_rig']
    assert stepper_var == 'node_rig' and nodes['node_rec']['bag'] is not None
    ctl = nodes['node_ctl']
    assert ctl['files'] == [str(tmp_path / 'own.yaml')]
    assert ctl['inline'] == {'ki': 1.5, 'law': 'x'}
    assert ctl['remaps'] == [('command', '/rig1/command')]
    compile(out.read_text(), str(out), 'exec')


def test_launchgen_refuses_a_bad_graph_in_one_line(tmp_path, capsys):
    from pwa_bringup.launchgen import main as launchgen_main

    (tmp_path / 'g.yaml').write_text('format: 1\nnodes: []\n')
    assert launchgen_main([str(tmp_path / 'g.yaml')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and "'nodes' must be a non-empty list" in err
