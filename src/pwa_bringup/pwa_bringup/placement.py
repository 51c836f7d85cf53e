"""CPU placement of a graph's processes on a host with fewer CPUs than processes.

A graph file may say which of its nodes belong together on one CPU (``placement``, a list
of groups of node names, :mod:`pwa_bringup.graph`). On a host with fewer usable CPUs than
the graph has processes, ``scenario --placement auto`` (the default) pins each group to a
CPU of its own (every thread of each process in it: ``sched_setaffinity`` before exec, as
``taskset -c`` does); where there are as many CPUs as processes, the scheduler places them.

Why groups: a lockstep step is a chain of hand-offs between processes. Two nodes that run one
after the other (the stepper and the node that answers it) are best on two CPUs, so the
receiver starts while the sender finishes its step; a node that works while the stepper
waits for its command (the supervisor one step behind) is best on the stepper's CPU. The
built-in hydraulic graphs put the plant with the supervisor and the controller with the
recorder. E.4.1 on 2 CPUs with the PM QoS request (``benchmarks/README.md``, session 8):
strict lockstep 1.34 -> 1.66, the fast setting 1.52 -> 1.74 (medians of 4 interleaved
runs); the plant with the controller was the worst grouping (1.42).

Pure: no rclpy, no system calls; :func:`plan_placement` takes the usable CPUs and the
processes and returns the CPU set of each process with a one-line account.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

__all__ = ['Placement', 'plan_placement', 'split_cpus']


@dataclass(frozen=True)
class Placement:
    """Where the processes go: ``cpus`` maps a process label to its CPUs (a process not
    in it is left to the scheduler); ``note`` says what was done or why nothing was."""

    cpus: dict[str, frozenset[int]] = field(default_factory=dict)
    note: str = ''

    @property
    def applied(self) -> bool:
        return bool(self.cpus)


def split_cpus(cpus: Sequence[int], parts: int) -> list[frozenset[int]]:
    """``cpus`` (sorted) in ``parts`` contiguous chunks as even as possible, the larger
    chunks first: ``split_cpus([0, 1, 2], 2) == [{0, 1}, {2}]``."""
    cpus = sorted(cpus)
    if parts < 1 or parts > len(cpus):
        raise ValueError(f'cannot split {len(cpus)} CPUs into {parts} parts')
    size, extra = divmod(len(cpus), parts)
    out, i = [], 0
    for p in range(parts):
        n = size + (p < extra)
        out.append(frozenset(cpus[i:i + n]))
        i += n
    return out


def _cpu_text(cpus: frozenset[int]) -> str:
    return ('CPU ' if len(cpus) == 1 else 'CPUs ') + ','.join(str(c) for c in sorted(cpus))


def plan_placement(groups: Sequence[Sequence[str]], processes: Sequence[tuple[str, Sequence[str]]],
                   usable: Sequence[int], graph: str = 'the graph') -> Placement:
    """The CPUs of each process under the graph's ``groups``.

    ``processes``: (label, node names) of every process the launcher starts (a container is
    one process with several nodes); ``usable``: the CPUs this process may run on. With at
    least as many CPUs as processes, or fewer CPUs than groups, nothing is placed (the note
    says why). Otherwise the CPUs are split into one contiguous chunk per group
    (:func:`split_cpus`) and a process gets the chunks of the groups its nodes are in; a
    process none of whose nodes is in a group is not placed.
    """
    if not groups:
        return Placement(note=f'{graph} has no placement')
    n_cpu, n_proc = len(usable), len(processes)
    if n_cpu >= n_proc:
        return Placement(note=f'{n_cpu} CPUs for {n_proc} processes: left to the scheduler')
    if n_cpu < len(groups):
        return Placement(note=f'{n_cpu} CPU{"s" if n_cpu != 1 else ""} for '
                              f'{len(groups)} placement groups: left to the scheduler')
    chunks = split_cpus(usable, len(groups))
    of_node = {name: chunks[i] for i, group in enumerate(groups) for name in group}
    cpus: dict[str, frozenset[int]] = {}
    for label, nodes in processes:
        mine = [of_node[n] for n in nodes if n in of_node]
        if mine:
            cpus[label] = frozenset().union(*mine)
    order = {name: i for i, name in enumerate(n for g in groups for n in g)}
    where: dict[frozenset[int], list[str]] = {}
    for label, _nodes in sorted(processes, key=lambda p: min(order.get(n, len(order))
                                                              for n in p[1])):
        if label in cpus:
            where.setdefault(cpus[label], []).append(label)
    text = '; '.join(f'{", ".join(labels)} on {_cpu_text(c)}'
                     for c, labels in sorted(where.items(), key=lambda kv: min(kv[0])))
    return Placement(cpus, f"{graph}'s placement, {n_cpu} CPUs for {n_proc} processes: {text}")
