"""Real-time factor of E.4.1 through the node graph, and where the time goes.

Runs ``scenario e41`` (the installed launcher) in several settings and prints, per setting,
the real-time factor of the run (simulated time / wall time from step 0 to the end, taken
from the plant's ``run_status``), and each node's spin-loop split (blocked waiting for the
other nodes / DDS, rcl take, node callbacks incl. core step and publish, executor passes),
parsed from the node logs (separate processes) or run.json (composed). The in-process loop
(``mode_switch.scenarios.run_scenario``, no ROS) is the reference. Also the cost of the
supervisor running one step behind, at contact: the (D.17) figures and the force overshoot
with lag 0 and lag 1.

    source .venv/bin/activate && source install/setup.bash
    python benchmarks/bench_graph.py [--t-end 13] [--only processes,composed]

Settings: processes (the default graph: separate processes, strict lockstep, recorder on with
batched recording, ``record_batch: 50``, and no node on sim time), composed (one process, one
loop, intra-process delivery), composed-dds (the same with every message through DDS, as
before session 6), container (the lockstep chain in one process, a container, the recorder
in its own: ``--container hydraulic_plant,supervisor,controller``) and container-dds,
processes-fast (supervisor one step behind, /clock every 20th step, recorder at
niceness 10) and each of its options alone (processes-lag1, -clock20, -nice10); the plant
busy-waiting 1.5 ms for each command (processes-spin, processes-fast-spin); the defaults
of session 4 one at a time (processes-permessage: ``--record-batch 0``; processes-simtime:
``use_sim_time: true`` on every node) and together (processes-session4, processes-fast-session4,
composed-session4); Fast DDS transports (processes-udp / -shm) and publication modes
(processes-sync / -async: ``RMW_FASTRTPS_PUBLICATION_MODE``); rclpy's SingleThreadedExecutor
instead of the wait-set loop (processes-executor, composed-executor); SCHED_FIFO
(processes-fifo); CPU placement (processes-onecore, -pinned, and the fast setting so). The
launcher's default ``--placement auto`` pins the graph's placement groups where the host has
fewer CPUs than processes (on 2 CPUs: plant and supervisor on CPU 0, controller and
recorder on CPU 1): processes-unplaced and processes-fast-unplaced are the two defaults
with ``--placement none``, as before session 8.
``--repeat N`` runs the chosen settings N times, interleaved, and prints the median RTF of
each (the machine's load moves single figures by +-30 %).

Needs a built workspace. Numbers depend on the machine and its load: the measured figures,
where the time goes and what RTF across processes the project's 2-core VM reaches, with and
without the PM QoS request, are in benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: --set use_sim_time=true on every node of the hydraulic graph (the default before session 5)
_SIM_TIME = [a for n in ('hydraulic_plant', 'supervisor', 'controller', 'recorder')
             for a in ('--set', f'{n}.use_sim_time=true')]
#: the default graph of session 4: per-message recording, every node on /clock
_SESSION4 = ['--record-batch', '0', *_SIM_TIME]
#: the fast setting's options (supervisor one step behind, /clock every 20th, recorder nice 10)
_FAST = ['--supervisor-lag', '1', '--clock-every', '20', '--recorder-nice', '10']
def _pins(**cpu: int) -> list[str]:
    """--cpus NODE=CPU for each node given."""
    return [a for n, c in cpu.items() for a in ('--cpus', f'{n}={c}')]


#: the graph's CPU placement off (the launcher's default, auto, pins it on 2 CPUs)
_UNPLACED = ['--placement', 'none']
#: the lockstep chain of E.4.1 on CPU 0, the recorder on CPU 1
_CHAIN = ('hydraulic_plant', 'supervisor', 'controller')
_PIN_CHAIN = [*(a for n in _CHAIN for a in ('--cpus', f'{n}=0')), '--cpus', 'recorder=1']
#: the fast setting's two-node chain (plant, controller) on CPU 0; supervisor, recorder on 1
_SPLIT = ['--cpus', 'hydraulic_plant=0', '--cpus', 'controller=0', '--cpus', 'supervisor=1',
          '--cpus', 'recorder=1']
#: the plant polls for its command 1.5 ms before it sleeps (the stepper's spin_wait)
_SPIN = ['--spin-wait', '0.0015']
#: every node of E.4.1 on CPU 0
_ONE_CORE = [a for n in (*_CHAIN, 'recorder') for a in ('--cpus', f'{n}=0')]
#: a NAME=value argument of a setting is an environment variable (not a --set value); an
#: argument '@CMD ...' is a command prefix of the launcher (e.g. '@chrt -f 10')
_ENV_ARG = re.compile(r'[A-Z_][A-Z0-9_]*=.*')

SETTINGS = {   # id: launcher options; the default graph records batched, off sim time
    'processes': [],
    'composed': ['--composed'],
    'composed-dds': ['--composed', '--intra-process', 'off'],
    'container': ['--container', 'hydraulic_plant,supervisor,controller'],
    'container-dds': ['--container', 'hydraulic_plant,supervisor,controller',
                      '--intra-process', 'off'],
    'processes-fast': _FAST,
    # the scheduler places the processes (--placement none; the default before session 8)
    'processes-unplaced': _UNPLACED,
    'processes-fast-unplaced': [*_FAST, *_UNPLACED],
    # the plant busy-waits 1.5 ms for each command before it sleeps (stepper spin_wait)
    'processes-spin': _SPIN,
    'processes-fast-spin': [*_FAST, *_SPIN],
    'processes-lag1': ['--supervisor-lag', '1'],
    'processes-clock20': ['--clock-every', '20'],
    'processes-nice10': ['--recorder-nice', '10'],
    # what the defaults of session 5 changed, one at a time and together
    'processes-permessage': ['--record-batch', '0'],
    'processes-simtime': _SIM_TIME,
    'processes-session4': _SESSION4,
    'processes-fast-session4': [*_FAST, *_SESSION4],
    'composed-session4': ['--composed', *_SESSION4],
    'processes-udp': ['FASTDDS_BUILTIN_TRANSPORTS=UDPv4'],
    'processes-shm': ['FASTDDS_BUILTIN_TRANSPORTS=SHM'],
    # SYNCHRONOUS is rmw_fastrtps' default since Humble (ros2/rmw_fastrtps#571, #804): the
    # default graph spelled out, a control of the machine's noise
    'processes-sync': ['RMW_FASTRTPS_PUBLICATION_MODE=SYNCHRONOUS'],
    'processes-async': ['RMW_FASTRTPS_PUBLICATION_MODE=ASYNCHRONOUS'],
    'processes-executor': ['--spin', 'executor'],
    'composed-executor': ['--composed', '--spin', 'executor'],
    # SCHED_FIFO priority 10 for the launcher and every node it starts (all their threads)
    'processes-fifo': ['@chrt -f 10'],
    # CPU placement (--cpus): every node on CPU 0 / the chain on CPU 0, the recorder on 1
    'processes-onecore': _ONE_CORE,
    'processes-fast-onecore': [*_FAST, *_ONE_CORE],
    'processes-pinned': _PIN_CHAIN,
    'processes-fast-pinned': [*_FAST, *_PIN_CHAIN],
    'processes-fast-split': [*_FAST, *_SPLIT],
    # the other groupings of four processes on two CPUs (session 8; the default, auto, is
    # plant + supervisor on CPU 0, controller + recorder on CPU 1)
    'processes-split': _SPLIT,
    'processes-split-pr': _pins(hydraulic_plant=0, recorder=0, supervisor=1, controller=1),
    'processes-fast-split-pr': [*_FAST, *_pins(hydraulic_plant=0, recorder=0, supervisor=1,
                                               controller=1)],
    'processes-fast-split-psr': [*_FAST, *_pins(hydraulic_plant=0, supervisor=0, recorder=0,
                                                controller=1)],
    'processes-fast-split-p': [*_FAST, *_pins(hydraulic_plant=0, supervisor=1, recorder=1,
                                              controller=1)],
    # /clock k before measurement k (for ros2 bag record --use-sim-time): on the chain
    'processes-clockfirst': ['--set', 'hydraulic_plant.clock_first=true'],
}

_SPIN = re.compile(r'\[(\w+)\]: spin \((\w+)\): ([\d.]+) s total, wait ([\d.]+) s, take '
                   r'([\d.]+) s, callbacks ([\d.]+) s, executor ([\d.]+) s, (\d+) messages'
                   r'(?:, \d+ wakeups, cpu ([\d.]+) s \(main thread ([\d.]+) s\))?')


def _run(scenario: str, args: list[str], t_end: float, out: Path) -> dict:
    bag = out / 'bag'
    env = os.environ.copy()
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.update(a.split('=', 1) for a in args if _ENV_ARG.fullmatch(a))   # NAME=value
    args = [a for a in args if not _ENV_ARG.fullmatch(a)]
    prefix = [w for a in args if a.startswith('@') for w in a[1:].split()]   # '@chrt -f 10'
    args = [a for a in args if not a.startswith('@')]
    wall = time.monotonic()
    p = subprocess.run([*prefix, scenario, 'e41', '--bag', str(bag), '--t-end', str(t_end), *args],
                       capture_output=True, text=True, env=env)
    wall = time.monotonic() - wall
    if p.returncode != 0:
        raise RuntimeError(f'scenario failed ({p.returncode}): {p.stderr[-2000:]}')
    from pwa_bringup.launcher import run_dir_of

    run = json.loads((run_dir_of(bag) / 'run.json').read_text())
    run['launcher_wall_s'] = wall
    nodes = {}
    for log in run_dir_of(bag).glob('*.log'):
        for m in _SPIN.finditer(log.read_text()):
            node, _mode, total, wait, take, cbs, exe, msgs, cpu, cpu_main = m.groups()
            if log.stem.startswith('container-'):   # one loop for the container's nodes
                node = f'{log.stem} (' + '+'.join(
                    run['containers'][int(log.stem.split('-')[1])]) + ')'
            nodes[node] = dict(total=float(total), wait=float(wait), take=float(take),
                               callbacks=float(cbs), executor=float(exe), messages=int(msgs),
                               cpu=float(cpu or 'nan'), cpu_main=float(cpu_main or 'nan'))
    if 'spin' in run:
        s = run['spin']
        nodes['(all, one loop)'] = {k: s.get(k, float('nan')) for k in (
            'total', 'wait', 'take', 'callbacks', 'executor', 'messages', 'cpu', 'cpu_main')}
    run['spin_by_node'] = nodes
    from pwa_bringup.analyze import analyze_bag

    res = analyze_bag(bag)
    run['indicators'] = res['indicators']
    run['overshoot_n'] = res.get('details', {}).get('overshoot_at_contact_n')
    run['switches'] = res['switches']
    return run


def _loadavg() -> str:
    try:
        return Path('/proc/loadavg').read_text().split(' ', 1)[0]
    except OSError:
        return '?'


def _print_run(r: dict) -> None:
    steps = r['steps']
    print(f'  RTF {r["real_time_factor"]:.3f} ({steps} steps, {r["wall_time_s"]:.1f} s '
          f'run, {r["launcher_wall_s"]:.1f} s with start-up), complete: {r["complete"]}, '
          f'load average {r["loadavg"][0]} -> {r["loadavg"][1]}')
    if r.get('placement_note'):   # what --placement did (the default, auto) or why not
        print(f'    placement: {r["placement_note"]}')
    for node, s in sorted(r['spin_by_node'].items()):
        per = 1e6 / max(steps, 1)
        print(f'    {node:>18}: per step {s["total"] * per:7.0f} us = wait '
              f'{s["wait"] * per:6.0f} + take {s["take"] * per:5.0f} + callbacks '
              f'{s["callbacks"] * per:5.0f} + executor {s["executor"] * per:4.0f} '
              f'({s["messages"]} messages); CPU {s["cpu"] * per:5.0f} us (main thread '
              f'{s["cpu_main"] * per:4.0f})')
    cpu = sum(s['cpu'] for s in r['spin_by_node'].values()) * 1e6 / max(steps, 1)
    cores = os.cpu_count() or 1
    print(f'    CPU per step, all nodes: {cpu:.0f} us; {cores} cores give {cores * 500} us per '
          f'0.5 ms step, so RTF <= {cores * 500 / cpu:.2f} even with perfect overlap')
    if r.get('overshoot_n') is not None:
        f = r['indicators'].get('force', {})
        print(f'    contact: overshoot {r["overshoot_n"]:.1f} N, force MSE '
              f'{f.get("mse", float("nan")):.6g} N^2')


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument('--t-end', type=float, default=13.0, help='simulated seconds per run')
    ap.add_argument('--only', default='', help=f'comma-separated setting ids of {list(SETTINGS)}')
    ap.add_argument('--repeat', type=int, default=1, help='runs per setting, interleaved')
    ap.add_argument('--json', type=Path, default=None)
    ap.add_argument('--cpu-latency', default='none', metavar='none|US|both',
                    help='the PM QoS CPU latency request of the runs (scenario --cpu-latency '
                         'US); none (default): scenario --cpu-latency none, the host untuned '
                         "(the launcher's own default, auto, holds 0 us where it may); both: "
                         'every setting without and with 0 us, interleaved')
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error(f'--repeat must be >= 1, got {a.repeat}')
    from mode_switch.scenarios import run_scenario
    from pwa_bringup.launcher import find_executable

    scenario = find_executable('pwa_bringup', 'scenario')
    results = {}
    ref = run_scenario('e41', t_end=a.t_end)
    results['in-process loop (no ROS)'] = {
        'real_time_factor': a.t_end / ref.loop.seconds,
        'indicators': {m: {q: ref.indicators[f'{q}_{m}'] for q in ('sse', 'ise', 'mse')}
                       for m in ('position', 'force')},
        'overshoot_n': ref.indicators['overshoot_at_contact_n']}
    print(f'in-process loop: RTF {results["in-process loop (no ROS)"]["real_time_factor"]:.2f}',
          flush=True)
    wanted = [w.strip() for w in a.only.split(',') if w.strip()]
    unknown = set(wanted) - set(SETTINGS)
    if unknown:
        ap.error(f'unknown settings {sorted(unknown)}; known: {list(SETTINGS)}')
    base = [n for n in SETTINGS if not wanted or n in wanted]
    lat = a.cpu_latency
    if lat not in ('none', 'both') and not lat.isdigit():
        ap.error(f'--cpu-latency: none, both or microseconds, got {lat!r}')
    args_of = {}
    for n in base:
        if lat in ('none', 'both'):
            args_of[n] = [*SETTINGS[n], '--cpu-latency', 'none']
        if lat != 'none':
            us = '0' if lat == 'both' else lat
            args_of[f'{n}+lat{us}'] = [*SETTINGS[n], '--cpu-latency', us]
    names = list(args_of)
    from pwa_runtime.cpu_latency import describe, idle_state

    print(f'host: {describe(idle_state())}; load average {_loadavg()}', flush=True)
    rtfs: dict[str, list[float]] = {n: [] for n in names}
    for rep in range(a.repeat):
        for name in names:
            with tempfile.TemporaryDirectory() as tmp:
                print(f'{name} ...' + (f' (run {rep + 1} of {a.repeat})' if a.repeat > 1
                                       else ''), flush=True)
                load0 = _loadavg()
                r = _run(scenario, args_of[name], a.t_end, Path(tmp))
                r['loadavg'] = [load0, _loadavg()]
            results[name if a.repeat == 1 else f'{name}#{rep + 1}'] = r
            rtfs[name].append(r['real_time_factor'])
            _print_run(r)
    if a.repeat > 1:
        print(f'median of {a.repeat} interleaved runs:')
        for name in names:
            v = sorted(rtfs[name])
            print(f'  {name:>22}: RTF {statistics.median(v):.3f} (range {v[0]:.3f} .. '
                  f'{v[-1]:.3f})')
        results['median_rtf'] = {n: statistics.median(v) for n, v in rtfs.items()}
    if a.json is not None:
        a.json.write_text(json.dumps(results, indent=2, default=str))
    return 0


if __name__ == '__main__':
    sys.exit(main())
