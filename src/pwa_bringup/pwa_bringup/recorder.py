"""Node ``recorder``: every message of a run into a rosbag2 (rosbags library).

MCAP by default (``storage: sqlite3`` on request); messages are taken serialised (no
deserialisation) and written with the simulated time of their step as bag timestamp (the
``t`` field of lockstep messages, the stamp of ``/clock``), so a bag of a seeded run is the
same every time. What has been written is made durable every ``flush_period`` s
(:class:`pwa_bringup.bagio.BagWriter`), so a SIGKILL loses at most that much and the bag is
rebuilt by :func:`pwa_bringup.bagio.reindex`. SIGINT/SIGTERM close the bag cleanly.

The run ends with ``run_status`` (DONE/ABORTED, ``steps`` = N): the recorder then waits up to
``done_grace`` s until every lockstep topic holds N messages (messages of different writers
may arrive after the status), writes the counts into the bag's ``custom_data``
(``pwa.steps``, ``pwa.state``, ``pwa.complete``), closes the bag and exits 0.
"""

from __future__ import annotations

import struct
import sys
import time
from collections.abc import Sequence
from typing import Any

from pwa_runtime.params import Param, ParamTable
from pwa_runtime.topics import (
    CLOCK_TOPIC,
    FLOAT64_MULTI_ARRAY,
    QOS_DEPTH,
    RUN_INFO_TOPIC,
    RUN_STATUS,
    STRING,
    RunState,
    clock_qos,
    lockstep_qos,
)

__all__ = ['DEFAULT_TOPICS', 'LOCKSTEP_TOPICS', 'PARAMS', 'RecorderNode', 'f64_head', 'main']

#: Topics counted against the step counter at the end of a run.
LOCKSTEP_TOPICS = ('measurement', 'setpoint', 'command')
DEFAULT_TOPICS = (*LOCKSTEP_TOPICS, RUN_STATUS.name, RUN_INFO_TOPIC, CLOCK_TOPIC)
CLOCK = 'rosgraph_msgs/msg/Clock'

PARAMS = ParamTable('recorder', (
    Param('bag', 'bag', '', 'bag directory to create (must not exist)'),
    Param('storage', 'mcap', '', 'rosbag2 storage plugin', choices=('mcap', 'sqlite3')),
    Param('topics', list(DEFAULT_TOPICS), '', 'topics to record (Float64MultiArray, except '
          '/clock: rosgraph_msgs/Clock and run_info: std_msgs/String)'),
    Param('expect', list(LOCKSTEP_TOPICS), '', 'lockstep topics that must hold one message '
          'per step (counted against run_status.steps)'),
    Param('flush_period', 0.25, 's', 'make written messages durable this often (wall clock)',
          range=(0.0, 60.0)),
    Param('done_grace', 2.0, 's', 'after the end-of-run signal, wait this long at most for '
          'the last messages', range=(0.0, 60.0)),
    Param('spin', 'fast', '', 'spin loop (pwa_runtime.node.spin)',
          choices=('fast', 'executor')),
    Param('batch_period', 0.01, 's', 'wake at most this often and take every queued message '
          '(0: wake per message); saves ~0.1 ms CPU per step (benchmarks/README.md); the '
          'readers queue QOS_DEPTH = 5000 samples (2.5 s at 2 kHz)', range=(0.0, 1.0)),
))

_U32 = struct.Struct('<I')
_DD = struct.Struct('<dd')
_II = struct.Struct('<iI')


def f64_head(raw: bytes | memoryview) -> tuple[float, float]:
    """``(data[0], data[1])`` (``k``, ``t``) of a CDR-serialised Float64MultiArray."""
    pos = 4
    (ndim,) = _U32.unpack_from(raw, pos)
    pos += 4
    for _ in range(ndim):
        (n,) = _U32.unpack_from(raw, pos)
        pos += 4 + n
        pos += (-(pos - 4)) % 4
        pos += 8
    pos += 4
    (count,) = _U32.unpack_from(raw, pos)
    if count < 2:
        return float('nan'), float('nan')
    pos += 4
    pos += (-(pos - 4)) % 8
    return _DD.unpack_from(raw, pos)


def _msgtype(topic: str) -> str:
    if topic.rstrip('/').split('/')[-1] == 'clock':
        return CLOCK
    if topic.rstrip('/').split('/')[-1] == RUN_INFO_TOPIC:
        return STRING
    return FLOAT64_MULTI_ARRAY


class RecorderNode:
    """The recorder participant (see :func:`pwa_runtime.node.spin`)."""

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'recorder', bag: str | None = None) -> None:
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray, String

        from pwa_runtime.node import create_node

        from .bagio import BagWriter

        self.node = create_node(name, context, cli_args=cli_args)
        self.p = p = PARAMS.declare(self.node)
        self.log = self.node.get_logger()
        self.bag_path = bag if bag is not None else p['bag']
        self.writer = BagWriter(self.bag_path, storage=p['storage'],
                                flush_period=p['flush_period'])
        types = {FLOAT64_MULTI_ARRAY: Float64MultiArray, STRING: String, CLOCK: Clock}
        self.fast = []
        self.batch_period = p['batch_period']   # node_runtime.spin: drain queues this often
        self._subs = []
        self.t_ns = 0
        self._types = types
        self._gate_topic = None
        for topic in p['topics']:
            mt = _msgtype(topic)
            name = self.node.resolve_topic_name(topic)   # bags hold absolute names
            self.writer.add_topic(name, mt, transient_local=mt != CLOCK)
            if name.rsplit('/', 1)[-1] == 'measurement':
                self._gate_topic = (topic, name)    # subscribed once the rest is connected
                continue
            self._subscribe(topic, name, mt)
        self._expect = [self.node.resolve_topic_name(t) for t in p['expect']]
        self._gate_on = [s for s in self._subs if s.topic_name in self._expect]
        self.status: tuple[int, int] | None = None   # (state, steps)
        self._t_done = 0.0
        self.finished = False
        self.exit_code = 0
        self.log.info(f'recording {len(p["topics"])} topics to {self.bag_path} '
                      f'({p["storage"]})')

    def _subscribe(self, topic: str, name: str, mt: str) -> None:
        qos = clock_qos() if mt == CLOCK else lockstep_qos(20 if mt == STRING else QOS_DEPTH)
        cb = self._callback(name, mt)
        sub = self.node.create_subscription(self._types[mt], topic, cb, qos, raw=True)
        self._subs.append(sub)
        self.fast.append((sub, cb))

    def _open_gate(self) -> None:
        """Subscribe to the stepper's measurement once every other expected topic has a
        publisher: the stepper counts this subscription before step 0, so the run cannot
        start before the recorder hears every topic."""
        if self._gate_topic is None:
            return
        if all(s.get_publisher_count() >= 1 for s in self._gate_on):
            topic, name = self._gate_topic
            self._gate_topic = None
            self._subscribe(topic, name, FLOAT64_MULTI_ARRAY)
            self.log.info('every expected topic has a publisher: subscribed to measurement')

    def _callback(self, topic: str, mt: str):
        w = self.writer

        if mt == FLOAT64_MULTI_ARRAY:
            is_status = topic.rsplit('/', 1)[-1] == RUN_STATUS.name

            def cb(raw: bytes) -> None:
                try:
                    k, t = f64_head(raw)
                    ns = int(round(t * 1e9))
                except (struct.error, ValueError, OverflowError):
                    ns = self.t_ns   # malformed: keep it, stamped with the last time seen
                if ns < 0:
                    ns = self.t_ns
                w.write(topic, ns, raw)
                if is_status:
                    self._on_status(raw)
        elif mt == CLOCK:
            def cb(raw: bytes) -> None:
                sec, nsec = _II.unpack_from(raw, 4)
                self.t_ns = sec * 1_000_000_000 + nsec
                w.write(topic, self.t_ns, raw)
        else:
            def cb(raw: bytes) -> None:
                w.write(topic, self.t_ns, raw)
        return cb

    def _on_status(self, raw: bytes) -> None:
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import Float64MultiArray

        msg = deserialize_message(raw, Float64MultiArray)
        i_state, i_steps = RUN_STATUS.index('state'), RUN_STATUS.index('steps')
        if len(msg.data) > i_steps and int(msg.data[i_state]) != RunState.RUNNING:
            self.status = (int(msg.data[i_state]), int(msg.data[i_steps]))
            self._t_done = time.monotonic()

    def complete(self) -> bool:
        """True when every expected lockstep topic holds ``steps`` messages."""
        if self.status is None:
            return False
        steps = self.status[1]
        counts = self.writer.counts
        return all(counts[t] >= steps for t in self._expect if t in counts)

    def tick(self, now: float) -> None:
        """Periodic flush; close after the end of the run."""
        if self.finished:
            return
        if self._gate_topic is not None:
            self._open_gate()
        if now - self.writer._last_flush >= self.writer.flush_period:
            self.writer.flush()
        if self.status is not None and (self.complete()
                                        or now - self._t_done > self.p['done_grace']):
            self.close()
            self.finished = True

    def close(self) -> None:
        """Close the bag (idempotent), with the counts against the step counter."""
        if self.writer.closed:
            return
        counts = dict(self.writer.counts)
        if self.status is not None:
            state, steps = self.status
            w = self.writer._writer
            w.set_custom_data('pwa.steps', str(steps))
            w.set_custom_data('pwa.state', RunState(state).name)
            w.set_custom_data('pwa.complete', str(self.complete()).lower())
            short = {t: counts[t] for t in self._expect if t in counts and counts[t] < steps}
            if short:
                self.log.warning(f'bag incomplete: {short} messages for {steps} steps')
        self.writer.close()
        self.log.info(f'bag {self.bag_path} closed: {counts}')


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``recorder``."""
    from pwa_runtime.node import main_wrapper

    return main_wrapper(lambda ctx, _s: [RecorderNode(ctx)], args,
                        lambda parts: parts[0].p['spin'])


if __name__ == '__main__':
    sys.exit(main())
