"""Executable ``scenario``: one command runs a graph of nodes into a bag.

``scenario NAME --bag DIR`` or ``scenario --graph FILE.yaml --bag DIR``; ``scenario --list``.

1. The graph is a graph file (:mod:`pwa_bringup.graph`): ``NAME`` is the shipped file
   ``share/pwa_bringup/graphs/NAME.yaml`` (the built-in scenarios, generated from
   ``mode_switch.scenarios`` and ``diode_circuit.scenarios`` by
   ``python -m pwa_bringup.params --write``), ``--graph`` any user's file.
2. Every node's parameters are resolved from its parameter files (sections matched as rcl
   does), the graph's inline values, ``--params-file`` and the options below, checked against
   the node's parameter table where one is known, and written to ``<DIR>.run/params.yaml``.
3. A run id (random integer in [1, 2**53 - 1], or ``--run-id``) is drawn and passed to every
   node as ``-p run_id:=N``; the run gets a ROS domain of its own (``--domain N`` pins one):
   an id no other run on this machine holds (``flock`` on ``/tmp/pwa_hybrid_domains/<id>.lock``,
   as ``scripts/ws.sh`` does), so two runs never share a bag.
4. The nodes start as separate processes (the stepper last), each behind its host's command
   prefix (``--host NAME=PREFIX``, e.g. ``--host plant='ip netns exec h1'``), or all in this
   process with ``--composed``. Where the host has fewer CPUs than processes, each group of
   the graph's ``placement`` runs on a CPU of its own (``--placement auto``, the default;
   :mod:`pwa_bringup.placement`). The launcher waits for the stepper, gives the others
   ``--grace`` s to leave, then SIGINTs, SIGTERMs and SIGKILLs what is left. SIGINT or SIGTERM
   to ``scenario`` is forwarded to the stepper (which ends the run ABORTED, so the others
   leave on their own and the bag records that status), then to whatever is still running
   after ``--grace`` s (then the same bounded escalation).
5. ``<DIR>.run/run.json`` records the run: run id, domain, steps, simulated and wall time,
   real-time factor, every node's exit status, message counts, and ``complete`` with its
   ``reason`` from :func:`pwa_runtime.completion.completion` (never from a message count).

The bag is ``DIR`` (``DIR/metadata.yaml``, ``DIR/DIR.mcap``); the run's files (run.json,
params.yaml, one log per node) are in the sibling directory ``DIR.run``. Bad input (unknown
scenario, broken graph or parameter file, an existing bag) is one line on stderr and exit 2;
exit 0 only for a complete run whose nodes all exited 0, 1 otherwise.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import random
import secrets
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pwa_runtime.cpu_latency import CpuLatencyError, CpuLatencyRequest, idle_state
from pwa_runtime.topics import MAX_RUN_ID

from .graph import (
    Graph,
    GraphError,
    _nearest,
    list_shipped_graphs,
    load_graph,
    params_file_doc,
    resolve_parameters,
    shipped_graph,
)
from .placement import Placement, plan_placement

__all__ = ['DOMAIN_LOCKS', 'NODES', 'PARTICIPANTS', 'RUN_ID_MAX', 'check_parameters',
           'container_command', 'draw_run_id', 'find_executable', 'hold_domain', 'main',
           'node_command', 'parse_container', 'plan_run', 'process_labels', 'recorder_expect',
           'run_composed', 'run_dir_of', 'run_processes', 'scenario_parameters',
           'write_params_file']

RUN_ID_MAX = MAX_RUN_ID   # contract item 1: the largest integer a float64 holds exactly
DOMAIN_LOCKS = Path('/tmp/pwa_hybrid_domains')   # shared with scripts/ws.sh, pwa_runtime.testing
#: Domain ids the launcher picks from: 1..100, as scripts/ws.sh (0 is everyone's default;
#: ROS 2 documents 0..101 as safe on Linux; 101..230 are the test helpers').
DOMAIN_RANGE = range(1, 101)

#: The hydraulic graph: (package, executable, node name), the stepper last.
NODES = (('pwa_bringup', 'recorder', 'recorder'),
         ('mode_switch', 'supervisor', 'supervisor'),
         ('pwa_controller', 'controller', 'controller'),
         ('pwa_plant', 'hydraulic_plant', 'hydraulic_plant'))

#: executable -> (module, class) of its participant, for --composed and containers
PARTICIPANTS = {
    'recorder': ('pwa_bringup.recorder', 'RecorderNode'),
    'supervisor': ('mode_switch.node', 'SupervisorNode'),
    'controller': ('pwa_controller.node', 'ControllerNode'),
    'hydraulic_plant': ('pwa_plant.node', 'PlantNode'),
    'pwa_model_plant': ('pwa_plant.model_node', 'ModelPlantNode'),
    'diode_rig': ('diode_circuit.node', 'DiodeRigNode'),
}

#: launcher option -> parameter, set on the stepper
STEPPER_OPTIONS = ('model', 'seed', 't_end', 'real_time_factor', 'clock_every', 'spin_wait')
#: launcher option -> parameter, set on every node whose table declares it
NODE_OPTIONS = ('supervisor_lag', 'storage', 'spin', 'record_batch')


def scenario_parameters(name: str, model: str = 'full_order', seed: int | None = None,
                        t_end: float | None = None, supervisor_lag: int = 0,
                        real_time_factor: float = 0.0, storage: str = 'mcap',
                        spin: str = 'fast', clock_every: int = 1,
                        record_batch: int | None = None) -> dict[str, dict[str, Any]]:
    """Per-node parameters of a hydraulic scenario, derived from its ``ScenarioSpec``.

    The plant, controller and supervisor built from these parameters are the ones
    ``mode_switch.scenarios.make_plant/make_controller/make_supervisor`` build, so the graph
    runs the same loop as ``run_scenario``. The shipped graph and parameter files of the
    hydraulic scenarios are generated from this function (``pwa_bringup.params``).
    ``record_batch``: batched recording (default
    :data:`~pwa_runtime.batching.GRAPH_RECORD_BATCH`; 0 = per message).
    """
    from mode_switch.scenarios import DT, get_spec, make_sensors
    from pwa_runtime.batching import GRAPH_RECORD_BATCH

    spec = get_spec(name)
    sensors = make_sensors(spec)
    ff = {None: 'preset', True: 'on', False: 'off'}[spec.feed_forward]
    batch = GRAPH_RECORD_BATCH if record_batch is None else int(record_batch)
    common = {'dt': DT, 'spin': spin, 'record_batch': batch}
    return {
        'hydraulic_plant': {
            **common, 'params_set': spec.params, 'model': model,
            'environment': spec.environment, 'sensors': sensors is not None,
            'noise': list(sensors.noise) if sensors is not None else [0.0] * 7,
            'seed': int(spec.seed if seed is None else seed),
            't_end': float(spec.t_end if t_end is None else t_end),
            'min_subscribers': 3, 'real_time_factor': float(real_time_factor),
            'clock_every': int(clock_every)},
        'supervisor': {**common, 'scenario': spec.name, 'relay': 'scenario'},
        'controller': {
            **common, 'law': 'hybrid_hydraulic', 'gain_preset': spec.gains,
            'feed_forward': ff, 'params_set': spec.params, 'compensator': True,
            'lpf_cutoff_hz': float(spec.lpf_cutoff_hz), 'u_max': float(spec.u_max),
            'with_setpoint': True, 'supervisor_lag': int(supervisor_lag)},
        'recorder': {'storage': storage, 'spin': spin, 'record_batch': batch},
    }


def recorder_expect(executables: set[str]) -> list[str]:
    """Lockstep topics of a built-in graph that must hold every step (the recorder's gate)."""
    return (['measurement'] + (['setpoint'] if 'supervisor' in executables else [])
            + (['command'] if 'controller' in executables else []))


def _table_for(package: str, executable: str) -> Any:
    """The parameter table of a known executable (None for one we do not know)."""
    import importlib

    from .params import TABLES

    entry = TABLES.get(executable)
    if entry is None or entry[0] != package:
        return None
    return importlib.import_module(entry[1]).PARAMS


def check_parameters(params: dict[str, dict[str, Any]],
                     tables: dict[str, Any] | None = None) -> None:
    """Check every node's parameters against its table (``ValueError`` names the culprit)."""
    if tables is None:
        from .params import tables as all_tables

        tables = all_tables()
    for node, values in params.items():
        if node in tables:
            tables[node].check(values)


def write_params_file(params: dict[str, dict[str, Any]], path: Path,
                      shared: dict[str, Any] | None = None) -> Path:
    """Write a ROS parameter file with ``/**/<node>`` sections (and ``/**`` for ``shared``),
    so that it still applies under a namespace (floats stay floats)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(params_file_doc(params, shared), sort_keys=False,
                                   default_flow_style=None))
    return path


def find_executable(package: str, exe: str) -> str:
    """``<prefix>/<package>/lib/<package>/<exe>`` from AMENT_PREFIX_PATH / COLCON_PREFIX_PATH
    (per-package prefixes) or an isolated install root; ``FileNotFoundError`` otherwise."""
    tried = []
    for var in ('AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH'):
        for prefix in filter(None, os.environ.get(var, '').split(os.pathsep)):
            for cand in (Path(prefix) / 'lib' / package / exe,
                         Path(prefix) / package / 'lib' / package / exe):
                tried.append(str(cand))
                if cand.is_file() and os.access(cand, os.X_OK):
                    return str(cand)
    raise FileNotFoundError(f'executable {package}/{exe} not found (source install/setup.bash'
                            f'; tried {len(tried)} paths)')


def draw_run_id(rng: random.Random | None = None) -> int:
    """A fresh run id, uniform in [1, 2**53 - 1] (``secrets`` unless ``rng`` is given)."""
    return (rng.randrange(RUN_ID_MAX) if rng is not None else secrets.randbelow(RUN_ID_MAX)) + 1


def run_dir_of(bag: Path) -> Path:
    """The run's directory beside the bag (``<bag>.run``; ``pwa_bringup.bagio.run_dir``)."""
    try:
        from .bagio import run_dir
    except ImportError:     # before the bags helper's contract lands
        return bag.with_name(bag.name + '.run')
    return Path(run_dir(bag))


# -- the run's ROS domain -----------------------------------------------------------------

class DomainBusy(RuntimeError):
    """The pinned domain is held by another run, or every domain of the range is."""


def hold_domain(pinned: int | None = None) -> tuple[int, int]:
    """Lock a ROS domain id for this run: ``(domain, fd)``; close ``fd`` to release it.

    ``pinned``: that id or :class:`DomainBusy`; else a free id of :data:`DOMAIN_RANGE` in
    random order. The lock is an ``flock`` on ``DOMAIN_LOCKS/<id>.lock``, the same files
    ``scripts/ws.sh`` and ``pwa_runtime.testing.isolated_ros_domain`` lock.
    """
    DOMAIN_LOCKS.mkdir(parents=True, exist_ok=True)
    ids = [pinned] if pinned is not None else random.sample(DOMAIN_RANGE, len(DOMAIN_RANGE))
    for dom in ids:
        fd = os.open(DOMAIN_LOCKS / f'{dom}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return dom, fd
    if pinned is not None:
        raise DomainBusy(f'ROS domain {pinned} is in use by another run on this machine '
                         f'({DOMAIN_LOCKS}/{pinned}.lock is locked); leave out --domain to '
                         'get a free one')
    raise DomainBusy(f'every ROS domain {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1} is in '
                     'use by another run on this machine')


# -- planning a run -----------------------------------------------------------------------

@dataclass
class RunPlan:
    """What will be started: the graph, each node's checked parameters, the run's ids."""

    graph: Graph
    params: dict[str, dict[str, Any]]
    run_id: int
    hosts: dict[str, list[str]] = field(default_factory=dict)


def plan_run(graph: Graph, options: dict[str, Any] | None = None,
             sets: list[tuple[str, str, Any]] = (), extra_files: list[Path] = (),
             run_id: int | None = None, hosts: dict[str, list[str]] | None = None) -> RunPlan:
    """Resolve and check every node's parameters (``GraphError`` names node and parameter).

    ``options``: launcher options (:data:`STEPPER_OPTIONS`, :data:`NODE_OPTIONS`; None =
    keep the graph's value); ``sets``: ``(node, parameter, value)`` from ``--set``.
    """
    resolved = resolve_parameters(graph, extra_files)
    tables = {n.name: _table_for(n.package, n.executable) for n in graph.nodes}
    hosts = dict(hosts or {})
    for n in graph.nodes:
        if n.host is not None and n.host not in hosts:
            raise GraphError(f'node {n.name!r}: host {n.host!r} has no --host '
                             f'{n.host}=PREFIX (given: {", ".join(hosts) or "none"})')
    for opt, value in (options or {}).items():
        if value is None:
            continue
        if opt in STEPPER_OPTIONS:
            resolved[graph.stepper].set(opt, value, False)
            continue
        targets = [n for n, t in tables.items() if t is not None and opt in t.names]
        if not targets:
            raise GraphError(f'--{opt.replace("_", "-")}: no node of graph {graph.name!r} '
                             f'has a parameter {opt!r}')
        for n in targets:
            resolved[n].set(opt, value, False)
    for node, name, value in sets:
        if node not in resolved:
            raise GraphError(f'--set {node}.{name}: graph {graph.name!r} has no node {node!r} '
                             f'(nodes: {", ".join(resolved)}){_nearest(node, resolved)}')
        resolved[node].set(name, value, False)
    params: dict[str, dict[str, Any]] = {}
    for n in graph.nodes:
        r, table = resolved[n.name], tables[n.name]
        values = dict(r.values)
        if table is not None:
            # as ROS does: a wildcard section's value reaches only nodes that declare it
            values = {k: v for k, v in values.items()
                      if k in table.names or k == 'use_sim_time' or k not in r.wildcard}
            if n.name == graph.recorder and graph.expect and 'expect' in table.names:
                values.setdefault('expect', list(graph.expect))
            own = {k: v for k, v in values.items() if k != 'use_sim_time'}
            try:
                checked = table.check(own)
            except ValueError as exc:
                raise GraphError(f'graph {graph.name!r}, node {n.name!r} '
                                 f'({n.package}/{n.executable}): {exc}') from None
            values = {k: (checked[k] if k in checked else v) for k, v in values.items()}
        if 'use_sim_time' in values and not isinstance(values['use_sim_time'], bool):
            raise GraphError(f'graph {graph.name!r}, node {n.name!r}: use_sim_time must be '
                             f'true or false, got {values["use_sim_time"]!r}')
        if 'run_id' in values:
            raise GraphError(f'graph {graph.name!r}, node {n.name!r}: run_id is drawn by the '
                             'launcher per run (use --run-id to pin it)')
        params[n.name] = values
    rid = draw_run_id() if run_id is None else int(run_id)
    if not 1 <= rid <= RUN_ID_MAX:
        raise GraphError(f'--run-id must be in [1, 2**53 - 1], got {rid}')
    return RunPlan(graph, params, rid, hosts)


def node_command(plan: RunPlan, node: str, params_file: Path, bag: Path,
                 env: dict[str, str]) -> list[str]:
    """The command line of one node: its host's prefix, the executable, ``--ros-args``."""
    n = plan.graph.node(node)
    cmd = [find_executable(n.package, n.executable), '--ros-args', '-r', f'__node:={n.name}',
           '--params-file', str(params_file), '-p', f'run_id:={plan.run_id}']
    for src, dst in n.remaps:
        cmd += ['-r', f'{src}:={dst}']
    if n.name == plan.graph.recorder:
        cmd += ['-p', f'bag:={bag}']
    prefix = plan.hosts.get(n.host, []) if n.host is not None else []
    if prefix:
        # the prefix may start a new environment (ssh): carry the run's ROS settings along
        keep = [f'{k}={env[k]}' for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                          'ROS_STATIC_PEERS') if env.get(k)]
        cmd = [*prefix, 'env', *keep, *cmd]
    return cmd


# -- running ------------------------------------------------------------------------------

@dataclass
class _Proc:
    node: str
    popen: subprocess.Popen
    log: Path
    returncode: int | None = None
    affinity: list[int] | None = None   # read back once it runs
    signals: list[str] = field(default_factory=list)


class _Interrupt:
    """SIGINT/SIGTERM to the launcher: remembered, then forwarded to the nodes."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._saved: dict[int, Any] = {}

    def install(self) -> _Interrupt:
        for s in (signal.SIGINT, signal.SIGTERM):
            self._saved[s] = signal.signal(s, self._handler)
        return self

    def _handler(self, signum: int, _frame: Any) -> None:
        if self.signal is None:
            self.signal = signum

    def restore(self) -> None:
        for s, h in self._saved.items():
            signal.signal(s, h)

    @property
    def name(self) -> str | None:
        return None if self.signal is None else signal.Signals(self.signal).name


def _stop(procs: list[_Proc], grace: float, first: int = signal.SIGINT) -> None:
    seq = [(signal.SIGINT, 'SIGINT'), (signal.SIGTERM, 'SIGTERM'), (signal.SIGKILL, 'SIGKILL')]
    seq = [s for s in seq if s[0] >= first or s[0] == signal.SIGKILL]
    for sig, name in seq:
        alive = [p for p in procs if p.popen.poll() is None]
        if not alive:
            return
        for p in alive:
            p.signals.append(name)
            p.popen.send_signal(sig)
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(p.popen.poll() is None for p in alive):
            time.sleep(0.02)


def _preexec(nice: int, pin: frozenset[int] | None):
    if not nice and pin is None:
        return None

    def setup() -> None:   # in the child, before exec: inherited by every thread it starts
        if nice:
            os.nice(nice)
        if pin is not None:
            os.sched_setaffinity(0, pin)
    return setup


def parse_cpus(text: str, graph: Graph) -> tuple[str, frozenset[int]]:
    """``NODE=LIST`` of ``--cpus``: LIST as taskset writes it (``0``, ``0,1``, ``0-3``)."""
    name, sep, spec = text.partition('=')
    if not sep or not name or not spec:
        raise GraphError(f'--cpus {text!r}: expected NODE=CPUS (e.g. recorder=1 or '
                         'controller=0,1)')
    names = [n.name for n in graph.nodes]
    if name not in names:
        raise GraphError(f'--cpus {text!r}: no node {name!r} in graph {graph.name!r} '
                         f'(nodes: {", ".join(names)})')
    cpus: set[int] = set()
    for part in spec.split(','):
        lo, dash, hi = part.partition('-')
        try:
            a, b = int(lo), int(hi if dash else lo)
        except ValueError:
            raise GraphError(f'--cpus {text!r}: {part!r} is not a CPU number or range') from None
        if a < 0 or b < a:
            raise GraphError(f'--cpus {text!r}: {part!r} is not a CPU range')
        cpus.update(range(a, b + 1))
    usable = os.sched_getaffinity(0)
    if not cpus <= usable:
        raise GraphError(f'--cpus {text!r}: CPU {min(cpus - usable)} is not usable here '
                         f'(usable: {",".join(map(str, sorted(usable)))})')
    return name, frozenset(cpus)


def parse_container(text: str, graph: Graph) -> tuple[str, ...]:
    """``NODE,NODE,...`` of ``--container``: nodes of ``graph`` that can share a process."""
    names = tuple(x.strip() for x in text.split(',') if x.strip())
    if not names:
        raise GraphError(f'--container {text!r}: expected NODE,NODE,...')
    for name in names:
        try:
            n = graph.node(name)
        except (KeyError, GraphError):
            raise GraphError(f'--container {text!r}: graph {graph.name!r} has no node '
                             f'{name!r} (its nodes: {", ".join(x.name for x in graph.nodes)})'
                             ) from None
        if n.executable not in PARTICIPANTS:
            raise GraphError(f'--container: node {name!r} ({n.package}/{n.executable}) cannot '
                             f'share a process (known: {", ".join(sorted(PARTICIPANTS))})')
        if n.host is not None:
            raise GraphError(f'--container: node {name!r} runs on host {n.host!r}; a '
                             'container runs on this machine')
    if len(set(names)) != len(names):
        raise GraphError(f'--container {text!r}: a node named twice')
    return names


def container_command(plan: RunPlan, names: Sequence[str], params_file: Path, bag: Path,
                      intra_process: bool = True) -> list[str]:
    """The command line of a container process holding the nodes ``names``."""
    cmd = [find_executable('pwa_bringup', 'container'), '--params-file', str(params_file),
           '--run-id', str(plan.run_id), '--intra-process', 'on' if intra_process else 'off']
    for name in names:
        n = plan.graph.node(name)
        if n.name == plan.graph.recorder:
            cmd += ['--bag', str(bag)]
        for src, dst in n.remaps:
            cmd += ['--remap', f'{n.name}:{src}:={dst}']
    return cmd + [f'{name}={plan.graph.node(name).executable}' for name in names]


def process_labels(graph: Graph, containers: Sequence[Sequence[str]] = ()
                   ) -> list[tuple[str, tuple[str, ...]]]:
    """(label, nodes) of every process a run starts, in the graph's order: a node outside
    the containers under its own name, then ``container-<i>`` with its nodes."""
    grouped = {name for g in containers for name in g}
    out = [(n.name, (n.name,)) for n in graph.nodes if n.name not in grouped]
    return out + [(f'container-{i}', tuple(g)) for i, g in enumerate(containers)]


def run_processes(plan: RunPlan, params_file: Path, bag: Path, out: Path, timeout: float,
                  grace: float = 5.0, echo: bool = False, recorder_nice: int = 0,
                  env: dict[str, str] | None = None,
                  cpus: dict[str, frozenset[int]] | None = None,
                  interrupt: _Interrupt | None = None,
                  containers: Sequence[Sequence[str]] = (),
                  intra_process: bool = True,
                  placed: dict[str, frozenset[int]] | None = None) -> dict[str, Any]:
    """Start every node as its own process, wait for the stepper, stop the rest.

    ``containers``: groups of nodes that share a process each (:mod:`pwa_bringup.container`,
    intra-process delivery between them unless ``intra_process`` is False); their log is
    ``container-<i>.log`` and each node's status is the container's.

    ``recorder_nice`` > 0 starts the recorder (all its threads, DDS's too) at that
    niceness, so that on a machine with fewer cores than processes the lockstep chain
    gets the CPU first; the recorder catches up while the others wait. ``cpus`` maps node
    names to the CPUs the node (every thread of it) may run on (``sched_setaffinity``; see
    ``parse_cpus``); ``placed`` maps process labels (a node's name, ``container-<i>``) to
    CPUs the same way (:func:`pwa_bringup.placement.plan_placement`). Each process's
    affinity is read back once it runs (``affinity`` of the result, per node). The nodes run
    in a session of their own: a Ctrl-C in the terminal reaches only the launcher, which forwards
    it (once) to every node.
    """
    if not 0 <= int(recorder_nice) <= 19:
        raise ValueError(f'recorder_nice must be in 0 .. 19, got {recorder_nice}')
    env = dict(os.environ if env is None else env)
    procs: list[_Proc] = []
    graph = plan.graph
    # (label, command, niceness, CPUs, nodes): one per process, the stepper's last
    entries = []
    for label, nodes in process_labels(graph, containers):
        if label.startswith('container-'):   # a node's name has no '-' (a ROS name)
            cmd, nice = container_command(plan, nodes, params_file, bag, intra_process), 0
            pin = None
        else:
            cmd = node_command(plan, label, params_file, bag, env)
            nice = int(recorder_nice) if label == graph.recorder else 0
            pin = (cpus or {}).get(label)
        entries.append((label, cmd, nice,
                        pin if pin is not None else (placed or {}).get(label), nodes))
    entries.sort(key=lambda e: graph.stepper in e[4])
    members = {label: nodes for label, _c, _n, _p, nodes in entries}
    try:
        for label, cmd, nice, pin, _nodes in entries:
            log = out / f'{label}.log'
            with log.open('w') as fh:
                fh.write('# ' + shlex.join(cmd) + '\n')
                fh.flush()
                popen = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, env=env,
                                         start_new_session=True,
                                         preexec_fn=_preexec(nice, pin))
            procs.append(_Proc(label, popen, log))
            try:   # what the process was given (exec has happened: Popen returned)
                procs[-1].affinity = sorted(os.sched_getaffinity(popen.pid))
            except OSError:   # already gone: its exit status says why
                pass
        t_end = time.monotonic() + timeout
        stepper = procs[-1]
        while time.monotonic() < t_end:
            if interrupt is not None and interrupt.signal is not None:
                break
            if stepper.popen.poll() is not None:
                break
            if any(p.popen.poll() is not None and p.popen.returncode != 0 for p in procs[:-1]):
                break
            time.sleep(0.05)
        if interrupt is not None and interrupt.signal is not None:
            # the stepper first: it ends the run ABORTED, and the listeners (the recorder
            # too, which records that status) leave on it; then whatever is left
            _stop([stepper], grace, first=interrupt.signal)
            deadline = time.monotonic() + grace
            while time.monotonic() < deadline and any(p.popen.poll() is None for p in procs):
                time.sleep(0.05)
            _stop(procs, grace, first=interrupt.signal)
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(p.popen.poll() is None for p in procs):
            time.sleep(0.05)
    finally:
        _stop(procs, grace)
    statuses, affinity = {}, {}
    for p in procs:
        p.returncode = p.popen.wait()
        for name in members[p.node]:
            statuses[name] = {'exit_code': p.returncode, 'signals': p.signals,
                              'log': p.log.name}
            affinity[name] = p.affinity
            if p.node != name:
                statuses[name]['container'] = p.node
        if echo:
            sys.stderr.write(p.log.read_text())
    return {'nodes': statuses, 'stepper': graph.stepper, 'affinity': affinity}


def run_composed(plan: RunPlan, params_file: Path, bag: Path, domain: int,
                 intra_process: bool = True) -> dict[str, Any]:
    """All nodes in this process, one spin loop (``--composed``); ``intra_process``:
    see :func:`pwa_runtime.node.spin`."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from pwa_runtime.node import StopFlag, spin

    from .container import node_cli, participant_factory

    factories = []
    for n in plan.graph.nodes:
        if n.executable not in PARTICIPANTS or n.host is not None:
            raise GraphError(f'node {n.name!r}: {n.package}/{n.executable} cannot run '
                             f'--composed (known: {", ".join(sorted(PARTICIPANTS))}; '
                             'no host)')
        factories.append((n, participant_factory(n.executable)))
    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx, domain_id=domain,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag().install()
    parts: list = []
    try:
        for n, factory in factories:
            cli = node_cli(n.name, params_file, plan.run_id, n.remaps)
            parts.append(factory(ctx, cli, bag=str(bag)) if n.name == plan.graph.recorder
                         else factory(ctx, cli))
        mode = plan.params[plan.graph.stepper].get('spin', 'fast')
        spin_stats = spin(parts, mode=mode, stop=stop, context=ctx,
                          intra_process=intra_process).as_dict()
        for p in parts:
            close = getattr(p, 'close', None)
            if close is not None:
                close()
        statuses = {n.name: {'exit_code': int(p.exit_code) if p.finished else 130,
                             'signals': [signal.Signals(stop.signal).name] if stop.set else []}
                    for (n, _f), p in zip(factories, parts)}
    finally:
        for p in parts:
            p.node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    out = {'nodes': statuses, 'stepper': plan.graph.stepper, 'spin': spin_stats}
    stepper = parts[[n.name for n, _f in factories].index(plan.graph.stepper)]
    out['linger'] = getattr(stepper, 'linger', None)
    if stop.set:
        out['interrupted'] = signal.Signals(stop.signal).name
    return out


# -- what the bag says --------------------------------------------------------------------

def _by_name(arrays: dict, name: str) -> Any:
    return next((a for t, a in arrays.items() if t.rsplit('/', 1)[-1] == name), None)


def _stepper_info(bag: Path, topics: list[str], stepper: str, run_id: int) -> dict[str, Any]:
    """The stepper's run_info parameters (the one of this run if the ids are there)."""
    from pwa_runtime.topics import RUN_INFO_TOPIC

    from .bagio import iter_messages

    found: dict[str, Any] = {}
    info_topics = [t for t in topics if t.rsplit('/', 1)[-1] == RUN_INFO_TOPIC]
    if not info_topics:
        return found
    try:
        for _topic, _type, _t, msg in iter_messages(bag, info_topics):
            try:
                info = json.loads(msg.data)
            except (ValueError, AttributeError):
                continue
            if not isinstance(info, dict) or info.get('node') != stepper:
                continue
            p = info.get('parameters')
            if not isinstance(p, dict):
                continue
            if info.get('run_id', p.get('run_id')) in (None, 0, run_id) or not found:
                found = dict(p)
                if isinstance(info.get('timing'), dict):   # the stepper's end-of-run one
                    found['_timing'] = info['timing']
    except Exception:   # an unreadable bag: completion says why
        return {}
    return found


def run_facts(bag: Path, plan: RunPlan, wall: float) -> dict[str, Any]:
    """run.json's account of the run, read back from the bag; ``complete`` and ``reason``
    from :func:`pwa_runtime.completion.completion` (the one definition)."""
    from .bagio import bag_counts, needs_reindex, read_arrays

    facts: dict[str, Any] = {'reindexed': needs_reindex(bag)}
    try:
        counts = bag_counts(bag)  # re-indexes a bag whose recorder was killed
        arrays = read_arrays(bag)
    except Exception as exc:   # noqa: BLE001 -- any unreadable bag is one line in run.json
        facts.update(messages={}, steps=0, state='UNKNOWN', complete=False,
                     reason=f'bag unreadable: {type(exc).__name__}: {exc}')
        return facts
    facts['messages'] = counts
    rid = plan.run_id
    mine = {}
    for topic, a in arrays.items():
        if 'run' in a.fields:
            mine[topic] = a.data[a['run'] == rid]
        else:
            mine[topic] = a.data
    status = _by_name(arrays, 'run_status')
    rows = []
    if status is not None:
        rows = [dict(zip(status.fields, r)) for r in status.data]
        own = [r for r in rows if r.get('run', rid) == rid]
        if own:
            last = own[-1]
            facts['state'] = {0: 'RUNNING', 1: 'DONE', 2: 'ABORTED'}.get(
                int(last['state']), 'UNKNOWN')
            facts['steps'] = int(last['steps'])
            facts['faults'] = int(last['faults'])
            facts['wall_time_s'] = float(last['wall_s'])   # step 0 to the end of the run
    facts.setdefault('state', 'UNKNOWN')
    facts.setdefault('steps', 0)
    facts.setdefault('wall_time_s', float('nan'))
    dt = plan.params[plan.graph.stepper].get('dt', 5e-4)
    facts['sim_time_s'] = facts['steps'] * dt
    facts['wall_time_total_s'] = wall        # launcher start to end, start-up included
    run_wall = facts['wall_time_s']
    facts['real_time_factor'] = facts['sim_time_s'] / run_wall if run_wall > 0 else float('nan')
    info = _stepper_info(bag, list(counts), plan.graph.stepper, rid)
    expected = info.get('steps')
    # the stepper's own account: wait for the graph before step 0, the run, the pacing
    facts['timing'] = info.get('_timing')
    facts['expected_steps'] = expected
    expect = list(plan.graph.expect) or ['measurement']
    steps_of: dict[str, Any] = {}
    for name in expect:
        a = _by_name(arrays, name)
        if a is not None:
            steps_of[name] = mine[a.topic][:, a.fields.index('k')].tolist()
    try:
        from pwa_runtime.completion import completion
    except ImportError:
        facts['complete'] = False
        facts['reason'] = 'pwa_runtime.completion is not installed: completeness unknown'
        return facts
    verdict = completion(rid, expected, rows, steps_of, expect)
    facts['complete'] = bool(verdict.complete)
    facts['reason'] = verdict.reason
    facts['completion'] = verdict.as_dict()
    return facts


# -- command line -------------------------------------------------------------------------

def _parse_set(text: str) -> tuple[str, str, Any]:
    node, sep, rest = text.partition('.')
    name, sep2, value = rest.partition('=')
    if not (sep and sep2 and node and name):
        raise GraphError(f'--set {text!r}: expected NODE.PARAMETER=VALUE')
    try:
        return node, name, yaml.safe_load(value)
    except yaml.YAMLError:
        raise GraphError(f'--set {text!r}: the value is not a YAML scalar or list') from None


def _parse_host(text: str) -> tuple[str, list[str]]:
    name, sep, prefix = text.partition('=')
    if not sep or not name:
        raise GraphError(f'--host {text!r}: expected NAME=PREFIX (e.g. plant=ip netns exec h1)')
    try:
        return name, shlex.split(prefix)
    except ValueError as exc:
        raise GraphError(f'--host {text!r}: {exc}') from None


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:     # one line, exit 2 (no usage block)
        self.exit(2, f'error: {message} (scenario --help)\n')


def _cpu_latency(a: argparse.Namespace) -> CpuLatencyRequest | None:
    """The PM QoS request of ``--cpu-latency`` (held until closed), or None; sets
    ``a.cpu_latency_us`` (the value held) and ``a.cpu_latency_note`` (why auto holds none).
    Like ``ros2_control_node``, which asks for SCHED_FIFO when it may and goes on without:
    auto holds 0 us where the device may be written and says so, and nothing elsewhere."""
    a.cpu_latency_us, a.cpu_latency_note = None, None
    if a.cpu_latency == 'none':
        return None
    if a.cpu_latency == 'auto':
        try:
            req = CpuLatencyRequest(0).open()
        except CpuLatencyError as exc:
            a.cpu_latency_note = f'auto: none held ({exc})'
            return None
    else:
        try:
            us = int(a.cpu_latency)
        except ValueError:
            raise CpuLatencyError(f"--cpu-latency must be auto, none or microseconds, got "
                                  f"{a.cpu_latency!r}") from None
        req = CpuLatencyRequest(us).open()
    a.cpu_latency_us = req.us
    return req


def _placement(a: argparse.Namespace, plan: RunPlan) -> Placement:
    """Where ``--placement`` puts the processes of this run (:mod:`.placement`)."""
    graph = plan.graph
    why = None
    if a.placement == 'none':
        why = '--placement none'
    elif a.composed:
        why = '--composed: one process'
    elif a.cpu_map:
        why = '--cpus pins the nodes it names, and no others'
    elif plan.hosts:
        why = "nodes run behind --host prefixes: this host's CPUs are not theirs"
    elif plan.params[graph.stepper].get('spin_wait', 0) > 0:
        why = ('the stepper busy-waits (spin_wait): the nodes that share its CPU would '
               'wait behind it')
    if why is not None:
        return Placement(note=f'{why}: left to the scheduler' if graph.placement else '')
    return plan_placement(graph.placement, process_labels(graph, a.containers),
                          sorted(os.sched_getaffinity(0)), f'graph {graph.name}')


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog='scenario', description=__doc__.split('\n\n')[0])
    ap.add_argument('name', nargs='?', help='built-in scenario (scenario --list)')
    ap.add_argument('--graph', type=Path, help='graph file to run instead of a built-in')
    ap.add_argument('--list', action='store_true', help='list the built-in scenarios')
    ap.add_argument('--bag', type=Path, help='bag directory (created; run files in DIR.run)')
    ap.add_argument('--model', default=None,
                    help="the stepper's model (hydraulic: full_order | reduced | pwa; "
                         'diode: polynomial | pwa)')
    ap.add_argument('--seed', type=int, default=None, help="noise seed (default: the graph's)")
    ap.add_argument('--composed', action='store_true', help='all nodes in one process')
    ap.add_argument('--container', action='append', default=[], metavar='NODE,NODE,...',
                    help='run these nodes in one process (a container; repeatable), the '
                         'others each in its own: --container hydraulic_plant,supervisor,'
                         'controller composes the lockstep chain and records apart')
    ap.add_argument('--intra-process', default='on', choices=('on', 'off'),
                    help='with --composed or --container: hand the lockstep messages '
                         'between the nodes inside the process, as rclcpp intra-process '
                         'communication does '
                         '(DDS still carries them to any reader outside it); off: every '
                         'message through DDS (pwa_runtime.intra)')
    ap.add_argument('--t-end', type=float, default=None, help='shorter run [s]')
    ap.add_argument('--storage', default=None, choices=('mcap', 'sqlite3'))
    ap.add_argument('--supervisor-lag', type=int, default=None, choices=(0, 1),
                    help='1 = the fast setting: the supervisor runs one step behind the '
                         'controller, 2 instead of 3 inter-process hops per step '
                         '(benchmarks/README.md: its speed-up and its cost at contact)')
    ap.add_argument('--real-time-factor', type=float, default=None,
                    help='pace to the wall clock (0 = as fast as possible)')
    ap.add_argument('--spin', default=None, choices=('fast', 'executor'))
    ap.add_argument('--clock-every', type=int, default=None,
                    help='publish /clock every n-th step (1: every step)')
    ap.add_argument('--spin-wait', type=float, default=None, metavar='S',
                    help="the stepper polls for each command S seconds before it sleeps "
                         "(a busy wait that keeps one core; for hosts where the PM QoS "
                         "request of --cpu-latency cannot be held: benchmarks/README.md)")
    ap.add_argument('--record-batch', type=int, default=None, metavar='N',
                    help='batched recording: the stepper, supervisor and controller hand the '
                         'recorder their messages of N steps in one record_batch message '
                         '(0: per message; default: the graph\'s, 50 for the built-in '
                         'graphs; pwa_runtime.batching); the bag is the same')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='set one parameter of one node (YAML value); repeatable')
    ap.add_argument('--params-file', action='append', default=[], type=Path,
                    metavar='FILE', help='extra ROS parameter file, applied after the '
                                         "graph's; repeatable")
    ap.add_argument('--run-id', type=int, default=None,
                    help='pin the run id (default: a random one in [1, 2**53 - 1])')
    ap.add_argument('--domain', type=int, default=None, metavar='N',
                    help='ROS_DOMAIN_ID of the run (default: a free one, locked for the run)')
    ap.add_argument('--host', action='append', default=[], metavar='NAME=PREFIX',
                    help="command prefix for the graph's nodes with host NAME, e.g. "
                         "--host plant='ip netns exec h1'; repeatable")
    ap.add_argument('--recorder-nice', type=int, default=0, choices=range(20),
                    metavar='0..19',
                    help='niceness of the recorder process (separate processes only; '
                         'benchmarks/README.md: its speed-up on 2 cores)')
    ap.add_argument('--cpus', action='append', default=[], metavar='NODE=CPUS',
                    help='CPU affinity of one node (every thread of its process), e.g. '
                         'recorder=1 or hydraulic_plant=0; repeatable (separate processes '
                         'only; benchmarks/README.md: the lockstep chain on one core)')
    ap.add_argument('--placement', default='auto', choices=('auto', 'none'),
                    help="auto (default): where this host has fewer CPUs than the graph has "
                         "processes, pin each of the graph file's placement groups to a CPU "
                         "of its own (pwa_bringup.placement; the built-in graphs: the stepper "
                         "with the supervisor, the controller with the recorder); none: leave "
                         "them to the scheduler. Off with --composed, --cpus, --host or "
                         "--spin-wait")
    ap.add_argument('--cpu-latency', default='auto', metavar='auto|none|US',
                    help='hold a PM QoS CPU wake-up latency request of US microseconds '
                         '(/dev/cpu_dma_latency; 0: idle cores poll instead of halting) for '
                         'the run; needs write access to the device (root, or a udev rule). '
                         'auto (default): 0 us if the device may be written, else nothing; '
                         'none: leave the host alone. benchmarks/README.md: what it does to '
                         'the lockstep on a VM')
    ap.add_argument('--timeout', type=float, default=3600.0, help='wall-clock limit [s]')
    ap.add_argument('--grace', type=float, default=5.0,
                    help='seconds each node gets to leave before the next signal')
    ap.add_argument('--echo-logs', action='store_true', help="print the nodes' logs")
    return ap


def _load(a: argparse.Namespace) -> Graph:
    if a.graph is not None and a.name is not None:
        raise GraphError('give a scenario NAME or --graph FILE, not both')
    if a.graph is None and a.name is None:
        raise GraphError('give a scenario NAME (scenario --list) or --graph FILE')
    return load_graph(a.graph if a.graph is not None else shipped_graph(a.name))


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``scenario``."""
    a = _parser().parse_args(argv)
    if a.list:
        for name in list_shipped_graphs():
            g = load_graph(shipped_graph(name))
            print(f'{name:16s} {g.description}')
        return 0
    latency = None
    try:
        graph = _load(a)
        if a.bag is None:
            raise GraphError('--bag DIR is required')
        bag = a.bag
        rdir = run_dir_of(bag)
        for d, what in ((bag, '--bag'), (rdir, 'the run directory')):
            if d.exists() and (not d.is_dir() or any(d.iterdir())):
                raise GraphError(f'{what} {d} exists and is not empty')
        options = {'model': a.model, 'seed': a.seed, 't_end': a.t_end,
                   'real_time_factor': a.real_time_factor, 'clock_every': a.clock_every,
                   'spin_wait': a.spin_wait, 'supervisor_lag': a.supervisor_lag,
                   'storage': a.storage, 'spin': a.spin,
                   'record_batch': a.record_batch}
        hosts = dict(_parse_host(h) for h in a.host)
        if a.composed and hosts:
            raise GraphError('--composed runs every node in this process: no --host')
        cpus = dict(parse_cpus(c, graph) for c in a.cpus)
        if a.composed and cpus:
            raise GraphError('--composed runs every node in this process: no --cpus '
                             '(taskset -c LIST scenario ... pins the whole process)')
        a.cpu_map = cpus
        if a.composed and a.container:
            raise GraphError('--composed runs every node in this process: no --container')
        # the graph file's containers (nodes with `container: NAME`), then --container's
        a.containers = [] if a.composed else [
            parse_container(','.join(names), graph) for names in graph.containers.values()]
        a.containers += [parse_container(c, graph) for c in a.container]
        seen: set[str] = set()
        for group in a.containers:
            twice = seen.intersection(group)
            if twice:
                raise GraphError(f'--container: node {sorted(twice)[0]!r} is in two containers')
            seen.update(group)
            pinned = [n for n in group if n in cpus]
            if pinned:
                raise GraphError(f'--container: node {pinned[0]!r} has --cpus; pin the '
                                 'container with taskset, or leave the node out')
            if a.recorder_nice and graph.recorder in group and len(group) > 1:
                raise GraphError(f'--recorder-nice: the recorder {graph.recorder!r} shares a '
                                 'container; the niceness would slow its other nodes too')
            if a.spin_wait and graph.stepper in group and len(group) > 1:
                raise GraphError(f'--spin-wait: the stepper {graph.stepper!r} shares a '
                                 'container; its commands come from the same loop')
        if a.spin_wait and a.composed:
            raise GraphError('--spin-wait: --composed runs the stepper in one loop with '
                             'the node that answers it; there is no wait to poll through')
        plan = plan_run(graph, options, [_parse_set(s) for s in a.set], a.params_file,
                        a.run_id, hosts)
        if not a.composed:
            for n in graph.nodes:
                find_executable(n.package, n.executable)
        latency = _cpu_latency(a)
        domain, lock_fd = hold_domain(a.domain)
    except (GraphError, DomainBusy, FileNotFoundError, CpuLatencyError) as exc:
        if latency is not None:
            latency.close()
        print(f'error: {exc}', file=sys.stderr)
        return 2
    try:
        return _run(a, plan, bag, rdir, domain)
    finally:
        os.close(lock_fd)
        if latency is not None:
            latency.close()


def _run(a: argparse.Namespace, plan: RunPlan, bag: Path, rdir: Path, domain: int) -> int:
    graph = plan.graph
    if bag.exists():
        bag.rmdir()   # rosbags refuses an existing directory
    if rdir.exists():
        rdir.rmdir()
    rdir.mkdir(parents=True)
    params_file = write_params_file(plan.params, rdir / 'params.yaml')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    if not plan.hosts:
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    where = ('composed' if a.composed else 'processes' + ''.join(
        f', container-{i} ({"+".join(g)})' for i, g in enumerate(a.containers)))
    print(f'scenario {graph.name}: {where}, run id {plan.run_id}, ROS_DOMAIN_ID={domain}, '
          f'bag {bag}, run files {rdir}', file=sys.stderr)
    if a.cpu_latency_us is not None:
        print(f'scenario: CPU wake-up latency request of {a.cpu_latency_us} us held for the run '
              '(PM QoS; --cpu-latency none leaves the host alone)', file=sys.stderr)
    elif a.cpu_latency_note:
        print(f'scenario: no CPU wake-up latency request ({a.cpu_latency_note}); RTF on a VM '
              'is lower (benchmarks/README.md)' + (
                  '; --spin-wait 0.0015 has the stepper poll for its commands instead'
                  if not (a.composed or a.containers or a.spin_wait) else ''), file=sys.stderr)
    placement = _placement(a, plan)
    if placement.note:
        print(f'scenario: placement: {placement.note}' + (
            ' (--placement none leaves them to the scheduler)' if placement.applied else ''),
            file=sys.stderr)
    wall = time.monotonic()
    interrupt = _Interrupt().install()
    try:
        if a.composed:
            saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID',
                                                    'ROS_AUTOMATIC_DISCOVERY_RANGE')}
            os.environ.update({k: env[k] for k in saved if k in env})
            try:
                interrupt.restore()   # the composed spin loop has its own stop flag
                result = run_composed(plan, params_file, bag, domain,
                                      intra_process=a.intra_process == 'on')
            except GraphError as exc:
                print(f'error: {exc}', file=sys.stderr)
                return 2
            finally:
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
        else:
            result = run_processes(plan, params_file, bag, rdir, a.timeout, grace=a.grace,
                                   echo=a.echo_logs, recorder_nice=a.recorder_nice,
                                   env=env, interrupt=interrupt, cpus=a.cpu_map,
                                   containers=a.containers,
                                   intra_process=a.intra_process == 'on',
                                   placed=placement.cpus)
            if interrupt.name:
                result['interrupted'] = interrupt.name
    except FileNotFoundError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    finally:
        interrupt.restore()
    wall = time.monotonic() - wall
    report: dict[str, Any] = {
        'scenario': graph.name, 'graph': str(graph.path) if graph.path else None,
        'run_id': plan.run_id, 'ros_domain_id': domain, 'composed': a.composed,
        'containers': [list(g) for g in a.containers],
        'intra_process': a.intra_process == 'on' if a.composed or a.containers else None,
        'hosts': {h: shlex.join(p) for h, p in plan.hosts.items()},
        'recorder_nice': 0 if a.composed else a.recorder_nice,
        'cpus': {n: sorted(c) for n, c in a.cpu_map.items()},
        'placement': a.placement, 'placement_note': placement.note,
        'placement_cpus': {p: sorted(c) for p, c in placement.cpus.items()},
        # every process's CPU affinity as read back once it ran (None: gone before that)
        'affinity': result.get('affinity'),
        'cpu_latency': a.cpu_latency, 'cpu_latency_us': a.cpu_latency_us,
        'cpu_latency_note': a.cpu_latency_note, 'host_idle': idle_state(),
        'model': plan.params[graph.stepper].get('model'),
        'seed': plan.params[graph.stepper].get('seed'),
        'interrupted': result.get('interrupted')}
    if bag.exists():
        report.update(run_facts(bag, plan, wall))
    else:
        report.update(complete=False, reason=f'no bag was written to {bag}', steps=0,
                      state='UNKNOWN', wall_time_total_s=wall)
    if report['interrupted']:
        report['complete'] = False
        report['reason'] = f'interrupted by {report["interrupted"]}: {report["reason"]}'
    report['nodes'] = result['nodes']
    if 'spin' in result:
        report['spin'] = result['spin']
    if result.get('linger') is not None:
        report['linger'] = result['linger']
    from .analyze import _nan_to_none

    (rdir / 'run.json').write_text(json.dumps(_nan_to_none(report), indent=2, sort_keys=True,
                                              allow_nan=False))
    codes = {n: s['exit_code'] for n, s in result['nodes'].items()}
    rtf = report.get('real_time_factor', float('nan'))
    print(f'{report["steps"]} steps ({report["state"]}), complete {report["complete"]} '
          f'({report["reason"]}), real-time factor {rtf:.3f}, exit codes {codes}',
          file=sys.stderr)
    if not bag.exists():
        print(f'error: no bag was written to {bag}; logs in {rdir}', file=sys.stderr)
        return 1
    ok = report['complete'] and all(c == 0 for c in codes.values())
    return 0 if ok and not report['interrupted'] else 1


if __name__ == '__main__':
    sys.exit(main())
