"""Executable ``replay``: feed a bag's measurements into a controller node, compare commands.

``replay BAG [--json FILE] [--process] [--atol A]``

The controller runs with the parameters it recorded in the bag (``run_info``), so a bag
replays without its scenario. A driver publishes the recorded ``measurement`` and
``setpoint`` of step k (with the bag's own field names), waits for ``command`` k, then goes
on, in the lockstep protocol; at the end it sends ``run_status`` DONE. The commands are
compared with the recorded ones: a deterministic controller reproduces them bit for bit
(``max_abs_diff`` 0). ``--process`` starts the ``controller`` executable instead of a node
in this process. Exit code 0 if every command matches within ``--atol``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ['main', 'replay_bag']


class _Driver:
    """Publishes recorded inputs step by step and collects the controller's answers."""

    def __init__(self, context: Any, meas, setp, timeout: float) -> None:
        from rclpy.node import Node
        from std_msgs.msg import Float64MultiArray

        from pwa_runtime.topics import TopicSpec, lockstep_qos

        self.node = Node('replay_driver', context=context, start_parameter_services=False)
        qos = lockstep_qos()
        self.meas, self.setp = meas, setp
        self.meas_spec = TopicSpec('measurement', meas.fields, ('',) * len(meas.fields), '')
        self.sp_spec = (TopicSpec('setpoint', setp.fields, ('',) * len(setp.fields), '')
                        if setp is not None else None)
        self.pub_m = self.node.create_publisher(Float64MultiArray, 'measurement', qos)
        self.pub_s = (self.node.create_publisher(Float64MultiArray, 'setpoint', qos)
                      if setp is not None else None)
        self.pub_st = self.node.create_publisher(Float64MultiArray, 'run_status', qos)
        self.sub = self.node.create_subscription(Float64MultiArray, 'command', self.on_command,
                                                 qos, raw=True)
        self.fast = [(self.sub, self.on_command)]
        self.n = min(len(meas), len(setp)) if setp is not None else len(meas)
        self.run = float(meas['run'][0]) if 'run' in meas.fields and len(meas) else 1.0
        self.answers: dict[int, np.ndarray] = {}
        self.labels: tuple[str, ...] = ()
        self.started = False
        self.finished = False
        self.exit_code = 0
        self.timeout = timeout
        self._t_last = time.monotonic()
        self.error = ''

    def _send(self, i: int) -> None:
        from pwa_runtime.topics import RUN_STATUS, RunState, encode_cdr

        if i >= self.n:
            # DONE of the recorded run (field by name: the run id if the layout has one)
            vals = {'k': i, 't': 0.0, 'run': self.run, 'state': int(RunState.DONE),
                    'steps': i, 'faults': 0, 'wall_s': 0.0}
            self.pub_st.publish(encode_cdr(RUN_STATUS, [vals[f] for f in RUN_STATUS.fields]))
            self.finished = True
            return
        self.pub_m.publish(encode_cdr(self.meas_spec, self.meas.data[i]))
        if self.pub_s is not None:
            self.pub_s.publish(encode_cdr(self.sp_spec, self.setp.data[i]))

    def on_command(self, raw: bytes) -> None:
        from pwa_runtime.topics import cdr_layout

        labels, count, pos = cdr_layout(raw)
        data = np.frombuffer(raw, dtype='<f8', count=count, offset=pos).copy()
        self.labels = labels
        k = int(data[0])
        if k < 0 or k in self.answers:
            return
        self.answers[k] = data
        self._t_last = time.monotonic()
        self._send(len(self.answers))

    def tick(self, now: float) -> None:
        if not self.started:
            if self.sub.get_publisher_count() >= 1 and self.pub_m.get_subscription_count() >= 1:
                self.started = True
                self._t_last = now
                self._send(0)
            return
        if not self.finished and now - self._t_last > self.timeout:
            self.error = f'no command for step {len(self.answers)} within {self.timeout:g} s'
            self.finished = True
            self.exit_code = 1


def replay_bag(bag: str | Path, process: bool = False, timeout: float = 10.0,
               atol: float = 0.0) -> dict[str, Any]:
    """Replay ``bag`` through a controller node; return the comparison (see module doc)."""
    import rclpy
    import yaml
    from rclpy.signals import SignalHandlerOptions

    from pwa_runtime.node import StopFlag, spin

    from .analyze import find_topic, run_info
    from .bagio import read_arrays

    arrays = read_arrays(bag)
    tm, ts, tc = (find_topic(arrays, n) for n in ('measurement', 'setpoint', 'command'))
    if tm is None or tc is None:
        raise ValueError(f'bag {bag}: needs measurement and command topics')
    info = run_info(bag).get('controller')
    if info is None:
        raise ValueError(f'bag {bag}: no controller run_info message (parameters) in it')
    meas, cmd = arrays[tm], arrays[tc]
    setp = arrays[ts] if (ts is not None and info.get('with_setpoint', True)) else None
    params = dict(info)
    if info.get('law') == 'state_feedback' and not info.get('measurement_fields'):
        # the controller learns the layout from the stepper's run_info, which a replay does
        # not send: give it the recorded one (its fields after the header k, t, run)
        params['measurement_fields'] = [f for f in meas.fields if f not in ('k', 't', 'run')]
    with tempfile.TemporaryDirectory() as tmp:
        pfile = Path(tmp) / 'controller.yaml'
        pfile.write_text(yaml.safe_dump({'controller': {'ros__parameters': params}}))
        ctx = rclpy.Context()
        rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
        stop = StopFlag().install()
        proc = None
        parts: list = []
        try:
            driver = _Driver(ctx, meas, setp, timeout)
            parts = [driver]
            if process:
                from .launcher import find_executable

                proc = subprocess.Popen([find_executable('pwa_controller', 'controller'),
                                         '--ros-args', '--params-file', str(pfile)],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
            else:
                from pwa_controller.node import ControllerNode

                parts.append(ControllerNode(ctx, ['--ros-args', '--params-file', str(pfile)]))
            wall = time.monotonic()
            spin(parts, stop=stop, context=ctx)
            wall = time.monotonic() - wall
        finally:
            for p in parts:
                p.node.destroy_node()
            rclpy.try_shutdown(context=ctx)
            if proc is not None:
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
    rec = {int(k): i for i, k in enumerate(cmd['k']) if k >= 0}
    ks = sorted(k for k in driver.answers if k in rec)
    iu_rec = cmd.fields.index('u')
    iu = driver.labels.index('u') if driver.labels else 2
    ours = np.array([driver.answers[k][iu] for k in ks])
    theirs = np.array([cmd.data[rec[k], iu_rec] for k in ks])
    diff = np.abs(ours - theirs) if ks else np.zeros(0)
    return {'bag': str(bag), 'steps_replayed': len(ks), 'steps_in_bag': int(meas.data.shape[0]),
            'max_abs_diff': float(diff.max()) if diff.size else float('nan'),
            'mismatches': int((diff > atol).sum()), 'atol': atol,
            'identical': bool(diff.size and (diff == 0).all()), 'wall_s': wall,
            'controller_in': 'process' if process else 'this process',
            'error': driver.error}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``replay``."""
    ap = argparse.ArgumentParser(prog='replay', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', type=Path)
    ap.add_argument('--json', type=Path, default=None)
    ap.add_argument('--process', action='store_true', help='run the controller executable')
    ap.add_argument('--atol', type=float, default=0.0, help='tolerance on |u - u_recorded|')
    ap.add_argument('--timeout', type=float, default=10.0, help='s without an answer')
    a = ap.parse_args(argv)
    try:
        res = replay_bag(a.bag, process=a.process, timeout=a.timeout, atol=a.atol)
    except (FileNotFoundError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'replayed {res["steps_replayed"]} of {res["steps_in_bag"]} steps: max |u - u_bag| = '
          f'{res["max_abs_diff"]:.3g}, {res["mismatches"]} mismatches (atol {a.atol:g})'
          + (f'; {res["error"]}' if res['error'] else ''))
    if a.json is not None:
        from .analyze import _nan_to_none

        a.json.write_text(json.dumps(_nan_to_none(res), indent=2, allow_nan=False))
    ok = res['mismatches'] == 0 and res['steps_replayed'] == res['steps_in_bag'] \
        and not res['error']
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
