"""The stepper side of the lockstep protocol as an rclpy participant, generic over the plant.

:class:`StepperNode` owns simulated time: it publishes ``measurement`` k and ``/clock``,
waits for ``command`` k, integrates the plant over one period and goes on, until the run's
``steps`` are done or it must abort (protocol: :mod:`pwa_runtime.topics`; bookkeeping:
:class:`pwa_runtime.lockstep.Stepper`). The plant is any object with ``step(u, dt)`` and
``measure()``; the node knows nothing of hydraulics or diodes.

:data:`STEPPER_PARAMS` are the protocol's own parameters, shared by every stepper node's
parameter table.
"""

from __future__ import annotations

import os
import random
import struct
import time
from collections.abc import Sequence
from typing import Any

from .batching import RECORD_BATCH_PARAM, RecordBatcher, bag_stamp
from .node import RUN_ID_PARAM, lockstep_publisher, lockstep_subscription
from .pacing import Pacer
from .params import Param, ParamTable
from .topics import (
    CLOCK_TOPIC,
    MAX_RUN_ID,
    RUN_STATUS,
    STATUS_WATCHDOG,
    RunState,
    TopicError,
    TopicSpec,
    clock_qos,
    decode_cdr,
    encode_cdr,
    lockstep_header,
)

__all__ = ['MODEL_ERRORS', 'STEPPER_PARAMS', 'StepperNode', 'missing_text']


def missing_text(missing: list[str]) -> str:
    """`` (missing participants: a, b)`` for the start gate's messages, or ''."""
    named = [m for m in missing if not m.endswith('more subscribers')]
    return f' (missing participants: {", ".join(named)})' if named else ''


_CDR_HEADER = b'\x00\x01\x00\x00'
_CLOCK = struct.Struct('<iI')

# the lockstep stepper's own parameters, shared by every stepper node
STEPPER_PARAMS = (
    Param('start_timeout', 30.0, 's', 'wall-clock wait for the other nodes before giving up',
          range=(0.1, 3600.0)),
    Param('command_timeout', 5.0, 's', 'wall-clock wait for the command of a step before '
          'stopping the run', range=(0.01, 3600.0), dynamic=True),
    Param('real_time_factor', 0.0, '1', 'pace simulated time to the wall clock at this '
          'factor; 0 = as fast as possible', range=(0.0, 100.0), dynamic=True),
    Param('clock_every', 1, '1', 'publish /clock every n-th step', range=(1, 100000)),
    Param('clock_first', False, '', 'publish /clock k before measurement k (for `ros2 bag '
          'record --use-sim-time`, which stamps a message with the last /clock it heard); '
          'default after, off the lockstep chain (benchmarks/README.md)'),
    Param('linger', 2.0, 's', 'at the end, wait at most this long for the other nodes to '
          'leave', range=(0.0, 60.0)),
    Param('spin', 'fast', '', 'spin loop (pwa_runtime.node.spin)',
          choices=('fast', 'executor')),
    Param('spin_wait', 0.0, 's', 'poll for the command this long before sleeping in the '
          'wait set (a busy wait, one core: for hosts whose idle CPUs sleep deeply and where '
          'no PM QoS request can be held, benchmarks/README.md session 7); not while paced; '
          '0 = sleep at once', range=(0.0, 0.01)),
    RUN_ID_PARAM,
    Param('participants', [], '', 'node names that must subscribe to measurement before step '
          '0 (the run\'s named participants, from the graph); empty: any min_subscribers '
          'subscribers (a ros2 topic echo counts)', kind='str[]'),
    Param('watchdog_limit', 5, '1', "abort the run after this many of the controller's "
          'watchdog answers in a row (its inputs are missing: a node of the graph is gone)',
          range=(1, 1000000)),
    RECORD_BATCH_PARAM,
)

#: the plant models' failures the stepper turns into an ABORTED run with the reason
MODEL_ERRORS = (RuntimeError, ValueError, FloatingPointError, ArithmeticError)
_GRAPH_CHECK_S = 0.5   # wall-clock period of the duplicate-stepper/-controller check
_SETTLE_S = 0.25       # the start gate must hold this long (discovery of a second stepper)


class StepperNode:
    """The stepper participant of the lockstep protocol (see :func:`pwa_runtime.node.spin`).

    Knows nothing of the plant: a rig node subclasses it and sets

    * ``PARAMS_TABLE`` -- a :class:`~pwa_runtime.params.ParamTable` that includes
      :data:`STEPPER_PARAMS` and the rig's own rows, among them ``dt``, ``t_end`` and
      ``min_subscribers``;
    * ``MEASUREMENT_SPEC`` -- the lockstep :class:`~pwa_runtime.topics.TopicSpec` it publishes;
    * ``COMMAND_SPEC`` -- the declared ``command`` layout it reads
      (:func:`pwa_runtime.topics.command_topic` with the range of ``u`` it can apply);

    and overrides :meth:`build_plant` (an object with ``step(u, dt)`` and ``measure()``) and
    :meth:`describe`. ``hydraulic_plant`` (pwa_plant.node) and ``diode_rig``
    (diode_circuit.node) are the two users.
    """

    PARAMS_TABLE: ParamTable
    MEASUREMENT_SPEC: TopicSpec
    COMMAND_SPEC: TopicSpec

    def build_plant(self, p: dict) -> Any:
        """The plant (``step(u, dt)``, ``measure()``) the parameters ``p`` describe."""
        raise NotImplementedError(f'{type(self).__name__} must define build_plant')

    def describe(self, steps: int) -> str:
        """The start-up log line."""
        return (f'{self.MEASUREMENT_SPEC.name}: {steps} steps of {self.dt * 1e3:g} ms; '
                f'waiting for {self.p["min_subscribers"]} subscribers on '
                f'{self.MEASUREMENT_SPEC.name}')

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str | None = None, plant: Any = None) -> None:
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray

        from .lockstep import Stepper
        from .node import FaultLog, create_node, publish_run_info

        self.node = create_node(name or self.PARAMS_TABLE.node, context, cli_args=cli_args)
        self.p = p = self.PARAMS_TABLE.declare(self.node, on_change=self._on_change)
        self.plant = plant if plant is not None else self.build_plant(p)
        self.dt = p['dt']
        steps = int(round(p['t_end'] / self.dt))
        self.run_id = p['run_id'] or random.SystemRandom().randint(1, MAX_RUN_ID)
        self.stepper = Stepper(self.plant.step, self.plant.measure, self.dt, steps,
                               run=self.run_id)
        self.log = self.node.get_logger()
        self.faults = FaultLog(self.log)
        node = self.node
        self.pub_meas = lockstep_publisher(node, Float64MultiArray, self.MEASUREMENT_SPEC.name)
        self.pub_status = lockstep_publisher(node, Float64MultiArray, RUN_STATUS.name)
        self.pub_clock = lockstep_publisher(node, Clock, CLOCK_TOPIC, clock_qos())
        self.sub_cmd = lockstep_subscription(node, Float64MultiArray, 'command',
                                             self.on_command)
        self._iu = self.COMMAND_SPEC.index('u')
        self._istatus = self.COMMAND_SPEC.index('status')
        self._info = publish_run_info(self.node, dict(p, steps=steps), self.run_id,
                                      (self.MEASUREMENT_SPEC, RUN_STATUS))
        self.fast = [(self.sub_cmd, self.on_command)]
        # batched recording (pwa_runtime.batching): measurement and /clock to the recorder
        self.batcher = (RecordBatcher(node, (self.MEASUREMENT_SPEC.name, CLOCK_TOPIC),
                                      p['record_batch']) if p['record_batch'] else None)
        self.state = 'waiting'
        self.finished = False
        self.exit_code = 0
        self._t_created = time.monotonic()
        self._t_progress = self._t_created
        self._t_end_linger = 0.0
        self._t_linger0 = 0.0
        #: after the run: how long the stepper lingered and what ended it (run.json)
        self.linger: dict[str, Any] | None = None
        self._wall0 = 0.0
        self._due: float | None = None
        self._prepared: tuple | None = None   # step k made ahead of its due time (paced)
        self.pacer: Pacer | None = None           # real_time_factor > 0: due times, lateness
        self._steps = steps
        self.wall_run = float('nan')
        self.watchdog_in_a_row = 0
        self._t_ready: float | None = None
        self._t_graph = 0.0
        self._warned_stepper = False
        self._foreign_run: int | None = None
        self.log.info(f'run id {self.run_id}' + (' (drawn at start)' if not p['run_id']
                                                  else ''))
        self.log.info(self.describe(steps))

    def _on_change(self, name: str, value: Any) -> str | None:
        self.p[name] = value
        return None

    # ------------------------------------------------------------------ protocol
    def _publish_step(self) -> None:
        """Measurement k out now: the one :meth:`_prepare_step` made ahead (a paced step
        whose command came before its due time), or made now."""
        prep = self._prepared
        self._prepared = None
        if prep is None or prep[0] != self.stepper.k:
            prep = self._prepare_step()
        if prep is not None:
            self._send_step(prep)

    def _prepare_step(self) -> tuple | None:
        """Everything of step k but the publish: the measurement, its check, its bytes and
        /clock's; None if the run ended (the model left its plausible range)."""
        s = self.stepper
        k = s.k
        y = s.measurement()
        try:   # never publish a value the receivers would reject (NaN, outside its range)
            self.MEASUREMENT_SPEC.check_values(y)
        except TopicError as exc:
            self._finish(RunState.ABORTED, f'the plant model left its plausible range at '
                                           f'step {k} (t = {s.t:g} s): {exc}')
            return None
        raw = encode_cdr(self.MEASUREMENT_SPEC, y)
        clock = ns = None
        if k % self.p['clock_every'] == 0:   # rosgraph_msgs/Clock, serialised by hand
            ns = int(round(s.t * 1e9))
            sec, nsec = divmod(ns, 1_000_000_000)
            clock = _CDR_HEADER + _CLOCK.pack(sec, nsec)
        return k, y, raw, clock, ns

    def _send_step(self, prep: tuple) -> None:
        # measurement first: it starts the lockstep chain (supervisor, controller); /clock
        # k goes out while they work. Published before it, /clock's delivery to every
        # node's time source (~190 us wall here) sat on the chain's critical path. The
        # nodes' lockstep logic never reads its ROS clock (in fast spin mode /clock is only
        # taken in the executor passes, every 50 ms), and the bag stamps each message with
        # its own t, so the order changes no result.
        _k, y, raw, clock, ns = prep
        b = self.batcher
        # /clock is volatile: a sample no reader is matched to (no node on sim time, no
        # `ros2 bag record /clock`; the recorder gets it in the batches) is not written
        to_dds = clock is not None and self.pub_clock.get_subscription_count() > 0
        if to_dds and self.p['clock_first']:
            self.pub_clock.publish(clock)
        self.pub_meas.publish(raw)
        if to_dds and not self.p['clock_first']:
            self.pub_clock.publish(clock)
        if b is not None:   # the recorder writes them in the bag's order, whatever the order here
            b.add(0, bag_stamp(y[1]), raw)
            if clock is not None:
                b.add(1, ns, clock)
            b.end_step()

    def _finish(self, state: RunState, reason: str) -> None:
        from .node import publish_status

        s = self.stepper
        self.wall_run = time.monotonic() - self._wall0 if self._wall0 else float('nan')
        self._publish_timing()
        if self.batcher is not None:   # the last steps reach the recorder before the status
            self.batcher.flush()
        publish_status(self.pub_status, s.k, self.dt, state, s.k, self.faults.count,
                       self.wall_run, run=self.run_id)
        if state == RunState.DONE:
            rtf = s.k * self.dt / self.wall_run if self.wall_run > 0 else float('nan')
            self.log.info(f'run done: {s.k} steps, {s.k * self.dt:g} s simulated in '
                          f'{self.wall_run:.2f} s wall (real-time factor {rtf:.3f}), '
                          f'{self.faults.count} messages rejected')
        else:
            self.exit_code = 1
            self.log.error(reason)
        self.state = 'linger'
        self._t_linger0 = time.monotonic()
        self._t_end_linger = self._t_linger0 + self.p['linger']

    def _only_finished_peers_listen(self) -> bool:
        """In one process (``--composed``): every reader of the status belongs to a
        participant of this spin loop (``loop_peers``, set by :func:`pwa_runtime.node.spin`)
        that has finished; their nodes leave only after the loop ends, so the subscriber
        count never drops while the stepper lingers (2 s of every composed run before)."""
        peers = [p for p in getattr(self, 'loop_peers', ()) if p is not self]
        if not peers or not all(p.finished for p in peers):
            return False
        local = {(p.node.get_namespace(), p.node.get_name()) for p in peers}
        subs = self.node.get_subscriptions_info_by_topic(self.pub_status.topic_name)
        return all((i.node_namespace, i.node_name) in local for i in subs)

    def timing(self) -> dict[str, Any]:
        """Where the run's wall-clock time went: the wait for the graph before step 0, the
        run itself, and (paced runs) the lateness of the steps (:meth:`Pacer.summary`)."""
        started = bool(self._wall0)
        out: dict[str, Any] = {
            'start_s': (self._wall0 - self._t_created) if started else None,
            'run_s': self.wall_run if started else None,
            'real_time_factor': (self.stepper.k * self.dt / self.wall_run
                                 if started and self.wall_run > 0 else None)}
        if self.pacer is not None:
            out['pacing'] = self.pacer.summary()
        return out

    def _publish_timing(self) -> None:
        """A second run_info, with ``timing``, just before the end-of-run status."""
        from std_msgs.msg import String

        from .node import run_info_text

        t = self.timing()
        self._info.publish(String(data=run_info_text(
            self.node.get_name(), dict(self.p, steps=self._steps), self.run_id,
            (self.MEASUREMENT_SPEC, RUN_STATUS), timing=t)))
        pace = t.get('pacing')
        if pace and pace['steps']:
            self.log.info(f"pacing at real-time factor {self.p['real_time_factor']:g}: "
                          f"lateness median {pace['median_us']:.0f} us, p99 "
                          f"{pace['p99_us']:.0f} us, worst {pace['worst_us']:.0f} us; "
                          f"{pace['misses']} deadline misses in {pace['steps']} steps "
                          f"(period {pace['period_us']:.0f} us)")

    def _model_failed(self, exc: Exception) -> None:
        self._finish(RunState.ABORTED, f'the plant model failed at step {self.stepper.k} '
                                       f'(t = {self.stepper.t:g} s): '
                                       f'{type(exc).__name__}: {exc}')

    def on_command(self, msg: bytes) -> None:
        """Command of step k (serialised): check it, integrate, publish the next measurement.

        A command failing its spec (labels, length, NaN/Inf, ``u`` outside the range the
        plant can apply, ``k``/``run`` no integer) or of another run is dropped and
        counted; a plant model failure ends the run ABORTED with the reason.
        """
        if self.state != 'running':
            if self.state == 'waiting' and self._foreign_run is None:
                try:   # another run's commands on this domain: another stepper runs
                    run = lockstep_header(self.COMMAND_SPEC, msg)[1]
                except TopicError:
                    return
                if run != self.run_id:
                    self._foreign_run = run
            return
        try:
            data = decode_cdr(self.COMMAND_SPEC, msg)
        except TopicError as exc:
            self.faults('invalid', str(exc))
            return
        if data[2] != self.run_id:
            self.faults('foreign run', f'command of run {int(data[2])} (this run is '
                                       f'{self.run_id})')
            return
        k = int(data[0])
        if data[self._istatus] == STATUS_WATCHDOG:
            self.watchdog_in_a_row += 1
            if self.watchdog_in_a_row >= self.p['watchdog_limit']:
                self._finish(RunState.ABORTED,
                             f'{self.watchdog_in_a_row} watchdog answers in a row from the '
                             f'controller at step {self.stepper.k} (watchdog_limit): its '
                             'inputs are missing, a node of the graph is gone')
                return
        else:
            self.watchdog_in_a_row = 0
        try:
            verdict = self.stepper.on_command(k, data[self._iu])
        except MODEL_ERRORS as exc:
            self._model_failed(exc)
            return
        if verdict != 'ok':
            self.faults(verdict, f'command for step {k} while waiting for step '
                                 f'{self.stepper.k}')
            return
        self._t_progress = time.monotonic()
        if self.stepper.done:
            self._finish(RunState.DONE, '')
            return
        pacer = self._pacing(self._t_progress)
        if pacer is None:
            self._publish_step()
            return
        k = self.stepper.k
        if not pacer.ready(k, self._t_progress):
            # early: the step's work now, and at its due time (tick) only the publish; the
            # lateness of a step whose command came in time is then the wake-up and the
            # publish (E.4.1 at real-time factor 1: median 190 -> 150 us, session 8)
            self._prepared = self._prepare_step()
            self._due = pacer.due(k) if self._prepared is not None else None
            return
        self._publish_step()
        pacer.published(k, time.monotonic())

    def _pacing(self, now: float) -> Pacer | None:
        """The pacer of ``real_time_factor`` (None at 0), rebased when the factor changed."""
        rtf = self.p['real_time_factor']
        if rtf <= 0:   # unpaced (from now on): the record of the paced part is kept
            return None
        if self.pacer is None:
            self.pacer = Pacer(self.dt, rtf, self._steps)
            self.pacer.rebase(rtf, self.stepper.k, now)
        elif self.pacer.factor != rtf:
            self.pacer.rebase(rtf, self.stepper.k, now)
        return self.pacer

    @property
    def spin_wait(self) -> float:
        """Seconds the spin loop polls for the command before it sleeps: the parameter
        while the run goes unpaced, else 0."""
        return self.p['spin_wait'] if self.state == 'running' and self.pacer is None else 0.0

    def next_wakeup(self) -> float | None:
        """When the next paced step is due (the spin loop wakes then), or None."""
        return self._due if self.state == 'running' else None

    def subscribers(self) -> tuple[int, list[str]]:
        """(matched subscribers of measurement, what the start gate still misses): the named
        ``participants`` not subscribed yet, or ``['N more subscribers']``. With batched
        recording the recorder subscribes to the batch topic instead of measurement: the
        subscribers of both count."""
        pubs = [self.pub_meas] + ([self.batcher.pub] if self.batcher is not None else [])
        n_sub = sum(pb.get_subscription_count() for pb in pubs)
        names = self.p['participants']
        if names:
            have = {i.node_name for pb in pubs for i in
                    self.node.get_subscriptions_info_by_topic(pb.topic_name)}
            return n_sub, [n for n in names if n not in have]
        short = self.p['min_subscribers'] - n_sub
        return n_sub, [f'{short} more subscribers'] if short > 0 else []

    def _graph_fault(self) -> str | None:
        """A reason to refuse the run: a second stepper or a second command publisher."""
        n_meas = self.node.count_publishers(self.pub_meas.topic_name)
        n_cmd = self.node.count_publishers(self.sub_cmd.topic_name)
        dom = os.environ.get('ROS_DOMAIN_ID', '0')
        if self.state == 'waiting' and self._foreign_run is not None:
            return (f'commands of run {self._foreign_run} on ROS domain {dom}: another '
                    'stepper (a second run) is on this domain; refusing to start a second '
                    'run on it (give each run its own ROS_DOMAIN_ID)')
        if n_cmd > 1:
            return (f'{n_cmd} nodes publish {self.sub_cmd.topic_name} on ROS domain {dom}: a '
                    'second controller (or another run) is on this domain; refusing to '
                    'take commands from two controllers')
        if n_meas > 1:
            if self.state == 'waiting':
                return (f'{n_meas} nodes publish {self.pub_meas.topic_name} on ROS domain '
                        f'{dom}: another stepper (a second run) is on this domain; refusing '
                        'to start a second run on it (give each run its own ROS_DOMAIN_ID)')
            if not self._warned_stepper:
                self._warned_stepper = True
                self.log.warning(f'{n_meas} nodes publish {self.pub_meas.topic_name} on ROS '
                                 f'domain {dom}: another stepper started; this run '
                                 f'({self.run_id}) goes on, its messages carry its run id')
        return None

    def close(self) -> None:
        """At exit: a run stopped before its end (SIGINT/SIGTERM) is ended ABORTED, so
        that the other nodes leave and the recorder closes its bag."""
        if self.state in ('waiting', 'running'):
            self._finish(RunState.ABORTED, f'stopped by a signal at step {self.stepper.k} '
                                           f'of {self.stepper.steps}: run ABORTED')
            try:
                from rclpy.duration import Duration

                self.pub_status.wait_for_all_acked(Duration(seconds=2.0))
            except Exception:  # noqa: BLE001 - best effort at exit
                pass
        if self.batcher is not None:
            self.batcher.close()

    def tick(self, now: float) -> None:
        """Start, pacing, command timeout, linger, the duplicate-node check."""
        if self.state in ('waiting', 'running') and now - self._t_graph >= _GRAPH_CHECK_S:
            self._t_graph = now
            reason = self._graph_fault()
            if reason is not None:
                self._finish(RunState.ABORTED, reason)
                return
        if self.state == 'running':
            if self.batcher is not None:
                self.batcher.tick(now)
            if self._due is not None:
                if now >= self._due:
                    self._due = None
                    self._t_progress = now
                    self._publish_step()
                    if self.pacer is not None:
                        self.pacer.published(self.stepper.k, time.monotonic())
                return
            if now - self._t_progress > self.p['command_timeout']:
                self._finish(RunState.ABORTED,
                             f'no valid command for step {self.stepper.k} within '
                             f'{self.p["command_timeout"]:g} s: stopping the run after '
                             f'{self.stepper.k} steps (is the controller running?)')
        elif self.state == 'waiting':
            n_sub, missing = self.subscribers()
            n_pub = self.sub_cmd.get_publisher_count()
            ready = not missing and n_pub >= 1
            if ready and self._t_ready is None:
                self._t_ready = now
            elif not ready:
                self._t_ready = None
            if ready and now - self._t_ready >= _SETTLE_S:
                reason = self._graph_fault()
                if reason is not None:
                    self._finish(RunState.ABORTED, reason)
                    return
                self.state = 'running'
                self._wall0 = self._t_progress = now
                self.log.info(f'{n_sub} subscribers, {n_pub} command publisher: step 0 '
                              f'({now - self._t_created:.2f} s after start)')
                pacer = self._pacing(now)
                self._publish_step()
                if pacer is not None:
                    pacer.published(0, time.monotonic())
            elif now - self._t_created > self.p['start_timeout']:
                self._finish(RunState.ABORTED,
                             f'gave up after {self.p["start_timeout"]:g} s: measurement has '
                             f'{n_sub} of {self.p["min_subscribers"]} subscribers'
                             f'{missing_text(missing)}, command has {n_pub} of 1 publishers')
        elif self.state == 'linger':
            if now >= self._t_end_linger:
                why = 'linger bound'
            elif self.pub_status.get_subscription_count() == 0:
                why = 'no subscribers left'
            elif self._only_finished_peers_listen():
                why = 'local peers finished'
            else:
                return
            self.linger = {'s': now - self._t_linger0, 'ended_by': why}
            self.log.info(f'leaving after {self.linger["s"]:.2f} s of linger ({why})')
            self.finished = True
