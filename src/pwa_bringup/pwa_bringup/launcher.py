"""Executable ``scenario``: one command runs a scenario through the node graph into a bag.

``scenario NAME --bag DIR [--model full_order|reduced|pwa] [--seed N] [--composed]``

1. The node parameters are derived from the scenario's spec (:func:`scenario_parameters`;
   ``mode_switch.scenarios.SCENARIOS`` is the one source of truth, the YAML files in
   ``share/pwa_bringup/config`` are generated from it and checked by a test), checked
   against every node's parameter table, and written to ``DIR/params.yaml``.
2. ``hydraulic_plant``, ``supervisor``, ``controller`` and ``recorder`` start as separate
   processes (``--ros-args --params-file DIR/params.yaml``), or all in this process with
   ``--composed`` (one spin loop).
3. The launcher waits for the plant to end the run, gives the others ``--grace`` s to
   leave, then SIGINTs, SIGTERMs and finally SIGKILLs whatever is left (a killed recorder's
   bag is re-indexed), and writes ``DIR/run.json``: steps, simulated and wall time, real-time
   factor, every node's exit status, message counts.

The bag lands in ``DIR`` itself (``DIR/metadata.yaml``, ``DIR/DIR.mcap``), so ``analyze DIR``
reads it; ``DIR`` must not exist or be empty.

Extra scenarios (the diode runs) register in :data:`SCENARIO_RUNS` with a function that
returns the same per-node parameter mapping and the executables to start.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ['NODES', 'SCENARIO_RUNS', 'ScenarioRun', 'find_executable', 'main',
           'run_composed', 'run_processes', 'scenario_parameters', 'write_params_file']


@dataclass(frozen=True)
class ScenarioRun:
    """How to run one named scenario through the graph.

    ``parameters(model, seed, **options) -> {node_name: {param: value}}``; ``nodes`` lists
    ``(package, executable, node_name)`` in start order (the stepper last, so the others
    are listening when it checks its subscribers); ``tables`` maps node names to their
    :class:`~pwa_runtime.params.ParamTable` (loaded lazily) for the checks.
    """

    name: str
    parameters: Callable[..., dict[str, dict[str, Any]]]
    nodes: tuple[tuple[str, str, str], ...]
    description: str = ''
    composed: Callable[..., list] | None = None


#: The hydraulic graph: (package, executable, node name), the stepper last.
NODES = (('pwa_bringup', 'recorder', 'recorder'),
         ('mode_switch', 'supervisor', 'supervisor'),
         ('pwa_controller', 'controller', 'controller'),
         ('pwa_plant', 'hydraulic_plant', 'hydraulic_plant'))


def scenario_parameters(name: str, model: str = 'full_order', seed: int | None = None,
                        t_end: float | None = None, supervisor_lag: int = 0,
                        real_time_factor: float = 0.0, storage: str = 'mcap',
                        spin: str = 'fast', clock_every: int = 1) -> dict[str, dict[str, Any]]:
    """Per-node parameters of a hydraulic scenario, derived from its ``ScenarioSpec``.

    The plant, controller and supervisor built from these parameters are the ones
    ``mode_switch.scenarios.make_plant/make_controller/make_supervisor`` build, so the graph
    runs the same loop as ``run_scenario``.
    """
    from mode_switch.scenarios import DT, get_spec, make_sensors

    spec = get_spec(name)
    sensors = make_sensors(spec)
    ff = {None: 'preset', True: 'on', False: 'off'}[spec.feed_forward]
    common = {'dt': DT, 'spin': spin}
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
        'recorder': {'storage': storage, 'spin': spin},
    }


def _tables() -> dict[str, Any]:
    import importlib

    out = {}
    for mod, _cls in PARTICIPANTS.values():
        try:
            t = importlib.import_module(mod).PARAMS
        except ImportError:
            continue
        out[t.node] = t
    return out


def _hydraulic_run(name: str) -> ScenarioRun:
    def parameters(**kw: Any) -> dict[str, dict[str, Any]]:
        return scenario_parameters(name, **kw)

    return ScenarioRun(name, parameters, NODES, f'hydraulic scenario {name} '
                       '(mode_switch.scenarios)')


def _diode_runs() -> dict[str, ScenarioRun]:
    """The diode rig's runs (``diode_circuit.scenarios``; diode_circuit is a run dependency)."""
    from diode_circuit.scenarios import DIODE_SCENARIOS, scenario_nodes
    from diode_circuit.scenarios import scenario_parameters as diode_parameters

    def make(name: str) -> ScenarioRun:
        def parameters(**kw: Any) -> dict[str, dict[str, Any]]:
            return diode_parameters(name, **kw)

        return ScenarioRun(name, parameters, scenario_nodes(name),
                           DIODE_SCENARIOS[name].description)

    return {n: make(n) for n in DIODE_SCENARIOS}


SCENARIO_RUNS: dict[str, ScenarioRun] = {
    n: _hydraulic_run(n) for n in ('paper-d-003', 'paper-d-007', 'e41', 'e42')}
SCENARIO_RUNS.update(_diode_runs())

#: executable -> (module, class) of its participant, for --composed
PARTICIPANTS = {
    'recorder': ('pwa_bringup.recorder', 'RecorderNode'),
    'supervisor': ('mode_switch.node', 'SupervisorNode'),
    'controller': ('pwa_controller.node', 'ControllerNode'),
    'hydraulic_plant': ('pwa_plant.node', 'PlantNode'),
    'diode_rig': ('diode_circuit.node', 'DiodeRigNode'),
}


def recorder_expect(run: ScenarioRun) -> list[str]:
    """Lockstep topics the recorder must hear before the run may start (its gate)."""
    exes = {exe for _pkg, exe, _node in run.nodes}
    return (['measurement'] + (['setpoint'] if 'supervisor' in exes else [])
            + (['command'] if 'controller' in exes else []))


def check_parameters(params: dict[str, dict[str, Any]],
                     tables: dict[str, Any] | None = None) -> None:
    """Check every node's parameters against its table (``ValueError`` names the culprit)."""
    tables = _tables() if tables is None else tables
    for node, values in params.items():
        if node in tables:
            tables[node].check(values)


def write_params_file(params: dict[str, dict[str, Any]], path: Path) -> Path:
    """Write ``{node: {ros__parameters: {...}}}`` YAML (floats stay floats)."""
    doc = {node: {'ros__parameters': values} for node, values in params.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(doc, sort_keys=True, default_flow_style=None))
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


@dataclass
class _Proc:
    node: str
    popen: subprocess.Popen
    log: Path
    returncode: int | None = None
    signals: list[str] = field(default_factory=list)


def _stop(procs: list[_Proc], grace: float) -> None:
    for sig, name in ((signal.SIGINT, 'SIGINT'), (signal.SIGTERM, 'SIGTERM'),
                      (signal.SIGKILL, 'SIGKILL')):
        alive = [p for p in procs if p.popen.poll() is None]
        if not alive:
            return
        for p in alive:
            p.signals.append(name)
            p.popen.send_signal(sig)
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(p.popen.poll() is None for p in alive):
            time.sleep(0.02)


def run_processes(run: ScenarioRun, params_file: Path, bag: Path, out: Path,
                  timeout: float, grace: float = 5.0, echo: bool = False,
                  recorder_nice: int = 0) -> dict[str, Any]:
    """Start every node as its own process, wait for the stepper, stop the rest.

    ``recorder_nice`` > 0 starts the recorder (all its threads, DDS's too) at that
    niceness, so that on a machine with fewer cores than processes the lockstep chain
    gets the CPU first; the recorder catches up while the others wait.
    """
    if not 0 <= int(recorder_nice) <= 19:
        raise ValueError(f'recorder_nice must be in 0 .. 19, got {recorder_nice}')
    procs: list[_Proc] = []
    stepper = run.nodes[-1][2]
    try:
        for pkg, exe, node in run.nodes:
            cmd = [find_executable(pkg, exe), '--ros-args', '--params-file', str(params_file)]
            if exe == 'recorder':
                cmd += ['-p', f'bag:={bag}']
            log = out / f'{node}.log'
            fh = log.open('w')
            nice = int(recorder_nice) if exe == 'recorder' else 0
            popen = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL,
                                     preexec_fn=(lambda n=nice: os.nice(n)) if nice else None)
            fh.close()
            procs.append(_Proc(node, popen, log))
        t_end = time.monotonic() + timeout
        plant = procs[-1]
        while time.monotonic() < t_end:
            if plant.popen.poll() is not None:
                break
            dead = [p for p in procs[:-1] if p.popen.poll() is not None
                    and p.popen.returncode != 0]
            if dead:
                break
            time.sleep(0.05)
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(p.popen.poll() is None for p in procs):
            time.sleep(0.05)
    finally:
        _stop(procs, grace)
    statuses = {}
    for p in procs:
        p.returncode = p.popen.wait()
        statuses[p.node] = {'exit_code': p.returncode, 'signals': p.signals,
                            'log': p.log.name}
        if echo:
            sys.stderr.write(p.log.read_text())
    return {'nodes': statuses, 'stepper': stepper}


def run_composed(run: ScenarioRun, params_file: Path, bag: Path,
                 timeout: float) -> dict[str, Any]:
    """All nodes in this process, one spin loop (``--composed``)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from pwa_runtime.node import StopFlag, spin

    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag().install()
    parts: list = []
    try:
        cli = ['--ros-args', '--params-file', str(params_file)]
        if run.composed is not None:
            parts = run.composed(ctx, cli, bag)
        else:
            import importlib

            for _pkg, exe, _node in run.nodes:
                mod, cls = PARTICIPANTS[exe]
                factory = getattr(importlib.import_module(mod), cls)
                parts.append(factory(ctx, cli, bag=str(bag)) if exe == 'recorder'
                             else factory(ctx, cli))
        mode = parts[-1].p.get('spin', 'fast')
        spin_stats = spin(parts, mode=mode, stop=stop, context=ctx).as_dict()
        for p in parts:
            close = getattr(p, 'close', None)
            if close is not None:
                close()
        statuses = {p.node.get_name(): {'exit_code': int(p.exit_code) if p.finished else 130,
                                        'signals': []} for p in parts}
        stepper = parts[-1].node.get_name()
    finally:
        for p in parts:
            p.node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    del timeout
    return {'nodes': statuses, 'stepper': stepper, 'spin': spin_stats}


def _run_facts(bag: Path, params: dict, wall: float, result: dict) -> dict[str, Any]:
    from .bagio import bag_counts, needs_reindex

    facts: dict[str, Any] = {}
    facts['reindexed'] = needs_reindex(bag)
    counts = bag_counts(bag)  # re-indexes a bag whose recorder was killed
    facts['messages'] = counts
    steps = 0
    run_wall = float('nan')
    status_topic = next((t for t in counts if t.rsplit('/', 1)[-1] == 'run_status'), None)
    meas_topic = next((t for t in counts if t.rsplit('/', 1)[-1] == 'measurement'), None)
    if status_topic and counts[status_topic]:
        from .bagio import read_arrays

        st = read_arrays(bag, [status_topic])[status_topic]
        steps = int(st['steps'][-1])
        facts['state'] = ['RUNNING', 'DONE', 'ABORTED'][int(st['state'][-1])]
        facts['faults'] = int(st['faults'][-1])
        run_wall = float(st['wall_s'][-1])
    elif meas_topic:
        steps = counts[meas_topic]
        facts['state'] = 'UNKNOWN'
    dt = next((v['dt'] for v in params.values() if 'dt' in v), 5e-4)
    facts['steps'] = steps
    facts['sim_time_s'] = steps * dt
    facts['wall_time_s'] = run_wall          # step 0 to the end of the run
    facts['wall_time_total_s'] = wall        # launcher start to end, start-up included
    facts['real_time_factor'] = steps * dt / run_wall if run_wall > 0 else float('nan')
    expect = params.get('recorder', {}).get('expect', ['measurement'])
    facts['complete'] = bool(steps) and all(
        counts.get(t, 0) >= steps for t in counts if t.rsplit('/', 1)[-1] in expect)
    return facts


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``scenario``."""
    ap = argparse.ArgumentParser(prog='scenario', description=__doc__.split('\n\n')[0])
    ap.add_argument('name', choices=sorted(SCENARIO_RUNS), help='scenario')
    ap.add_argument('--bag', required=True, type=Path, help='bag directory (created)')
    ap.add_argument('--model', default='full_order', choices=('full_order', 'reduced', 'pwa'))
    ap.add_argument('--seed', type=int, default=None, help="noise seed (default: the spec's)")
    ap.add_argument('--composed', action='store_true', help='all nodes in one process')
    ap.add_argument('--t-end', type=float, default=None, help='shorter run [s]')
    ap.add_argument('--storage', default='mcap', choices=('mcap', 'sqlite3'))
    ap.add_argument('--supervisor-lag', type=int, default=0, choices=(0, 1),
                    help='1 = the fast setting: the supervisor runs one step behind the '
                         'controller, 2 instead of 3 inter-process hops per step '
                         '(benchmarks/README.md: its speed-up and its cost at contact)')
    ap.add_argument('--real-time-factor', type=float, default=0.0,
                    help='pace to the wall clock (0 = as fast as possible)')
    ap.add_argument('--spin', default='fast', choices=('fast', 'executor'))
    ap.add_argument('--clock-every', type=int, default=1,
                    help='publish /clock every n-th step (1: every step)')
    ap.add_argument('--recorder-nice', type=int, default=0, choices=range(20),
                    metavar='0..19',
                    help='niceness of the recorder process (separate processes only; '
                         'benchmarks/README.md: its speed-up on 2 cores)')
    ap.add_argument('--timeout', type=float, default=3600.0, help='wall-clock limit [s]')
    ap.add_argument('--echo-logs', action='store_true', help="print the nodes' logs")
    a = ap.parse_args(argv)
    run = SCENARIO_RUNS[a.name]
    bag = a.bag
    if bag.exists() and any(bag.iterdir()):
        print(f'error: --bag {bag} exists and is not empty', file=sys.stderr)
        return 2
    try:
        params = run.parameters(model=a.model, seed=a.seed, t_end=a.t_end,
                                supervisor_lag=a.supervisor_lag,
                                real_time_factor=a.real_time_factor, storage=a.storage,
                                spin=a.spin, clock_every=a.clock_every)
        if 'recorder' in params:
            params['recorder'].setdefault('expect', recorder_expect(run))
        check_parameters(params)
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    # the bag is DIR itself; logs, parameters and run.json go next to it into DIR too,
    # written after the recorder created DIR (rosbags refuses an existing directory)
    work = bag.parent / f'.{bag.name}.launch'
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    if bag.exists():
        bag.rmdir()
    params_file = write_params_file(params, work / 'params.yaml')
    print(f'scenario {a.name}: {"composed" if a.composed else "processes"}, model {a.model}, '
          f'bag {bag}', file=sys.stderr)
    wall = time.monotonic()
    if a.composed:
        result = run_composed(run, params_file, bag, a.timeout)
    else:
        result = run_processes(run, params_file, bag, work, a.timeout, echo=a.echo_logs,
                               recorder_nice=a.recorder_nice)
    wall = time.monotonic() - wall
    if not bag.exists():
        print(f'error: no bag was written to {bag}; logs in {work}', file=sys.stderr)
        return 1
    facts = _run_facts(bag, params, wall, result)
    for f in work.iterdir():
        shutil.move(str(f), str(bag / f.name))
    work.rmdir()
    report = {'scenario': a.name, 'model': a.model, 'composed': a.composed,
              'recorder_nice': 0 if a.composed else a.recorder_nice,
              'seed': params.get('hydraulic_plant', {}).get('seed'), **facts,
              'nodes': result['nodes']}
    if 'spin' in result:
        report['spin'] = result['spin']
    from .analyze import _nan_to_none

    (bag / 'run.json').write_text(json.dumps(_nan_to_none(report), indent=2, sort_keys=True,
                                             allow_nan=False))
    codes = {n: s['exit_code'] for n, s in result['nodes'].items()}
    print(f'{facts["steps"]} steps ({facts.get("state")}), real-time factor '
          f'{facts["real_time_factor"]:.3f}, exit codes {codes}', file=sys.stderr)
    ok = facts.get('state') == 'DONE' and all(c == 0 for c in codes.values())
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
