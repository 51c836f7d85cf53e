"""CPU placement of a graph's processes (pwa_bringup.placement): the groups go to CPUs of
their own only where the host has fewer CPUs than processes; the built-in graphs' groups.
No ROS."""

from __future__ import annotations

import pytest

from pwa_bringup.graph import list_shipped_graphs, load_graph, shipped_graph
from pwa_bringup.placement import plan_placement, split_cpus

E41_GROUPS = (('hydraulic_plant', 'supervisor'), ('controller', 'recorder'))
E41_PROCESSES = [(n, (n,)) for n in ('recorder', 'supervisor', 'controller', 'hydraulic_plant')]


@pytest.mark.parametrize('cpus, parts, chunks', [
    ([0, 1], 2, [{0}, {1}]),
    ([0, 1, 2], 2, [{0, 1}, {2}]),
    ([2, 5, 7, 9], 2, [{2, 5}, {7, 9}]),
    ([3, 1], 1, [{1, 3}]),
    ([0, 1, 2, 3, 4], 3, [{0, 1}, {2, 3}, {4}]),
])
def test_split_cpus_in_contiguous_chunks(cpus, parts, chunks):
    assert split_cpus(cpus, parts) == [frozenset(c) for c in chunks]


@pytest.mark.parametrize('parts', [0, 3])
def test_split_cpus_refuses_impossible_splits(parts):
    with pytest.raises(ValueError, match=f'cannot split 2 CPUs into {parts} parts'):
        split_cpus([0, 1], parts)


def test_two_cpus_four_processes_one_cpu_per_group():
    p = plan_placement(E41_GROUPS, E41_PROCESSES, [0, 1], 'graph e41')
    assert p.applied
    assert p.cpus == {'hydraulic_plant': {0}, 'supervisor': {0}, 'controller': {1},
                      'recorder': {1}}
    assert p.note == ("graph e41's placement, 2 CPUs for 4 processes: hydraulic_plant, "
                      'supervisor on CPU 0; controller, recorder on CPU 1')


def test_three_cpus_the_first_group_gets_two():
    p = plan_placement(E41_GROUPS, E41_PROCESSES, [0, 1, 2])
    assert p.cpus['hydraulic_plant'] == {0, 1} and p.cpus['recorder'] == {2}
    assert 'on CPUs 0,1;' in p.note


@pytest.mark.parametrize('usable, words', [
    ([0, 1, 2, 3], '4 CPUs for 4 processes: left to the scheduler'),
    (list(range(16)), '16 CPUs for 4 processes'),
    ([0], '1 CPU for 2 placement groups: left to the scheduler'),
])
def test_no_placement_with_enough_cpus_or_too_few(usable, words):
    p = plan_placement(E41_GROUPS, E41_PROCESSES, usable)
    assert not p.applied and p.cpus == {} and words in p.note


def test_a_graph_without_groups_is_left_alone():
    p = plan_placement((), E41_PROCESSES, [0, 1], 'graph mine')
    assert not p.applied and p.note == 'graph mine has no placement'


def test_a_container_gets_the_cpus_of_its_nodes_groups():
    processes = [('supervisor', ('supervisor',)), ('recorder', ('recorder',)),
                 ('container-0', ('controller', 'hydraulic_plant'))]
    p = plan_placement(E41_GROUPS, processes, [0, 1])
    assert p.cpus == {'supervisor': {0}, 'recorder': {1}, 'container-0': {0, 1}}
    # the chain composed and the recorder apart: two processes on two CPUs, not placed
    two = [('recorder', ('recorder',)),
           ('container-0', ('supervisor', 'controller', 'hydraulic_plant'))]
    assert not plan_placement(E41_GROUPS, two, [0, 1]).applied


def test_a_node_in_no_group_is_left_to_the_scheduler():
    processes = [*E41_PROCESSES, ('viewer', ('viewer',))]
    p = plan_placement(E41_GROUPS, processes, [0, 1])
    assert 'viewer' not in p.cpus and p.cpus['controller'] == {1}


@pytest.mark.parametrize('name', list_shipped_graphs())
def test_builtin_graphs_put_the_stepper_and_its_answer_apart(name):
    """Every shipped graph places every node: the stepper and the controller (the node that
    answers it; open-loop graphs have none) in different groups, the supervisor with the
    stepper, the recorder with the controller (measured in benchmarks/README.md, session 8)."""
    g = load_graph(shipped_graph(name))
    assert len(g.placement) == 2
    assert sorted(n for grp in g.placement for n in grp) == sorted(n.name for n in g.nodes)
    first, second = g.placement
    assert g.stepper in first and 'recorder' in second
    assert {n.name for n in g.nodes if n.executable == 'controller'} <= set(second)
    assert {n.name for n in g.nodes if n.executable == 'supervisor'} <= set(first)
