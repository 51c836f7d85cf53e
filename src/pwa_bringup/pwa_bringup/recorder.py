"""Node ``recorder``: every message of one run into a rosbag2 (rosbags library).

MCAP by default (``storage: sqlite3`` on request); messages are taken serialised (no
deserialisation) and written with the simulated time of their step as bag timestamp (the
``t`` field of lockstep messages, the stamp of ``/clock``), so a bag of a seeded run is the
same every time. What has been written is made durable every ``flush_period`` s
(:class:`pwa_bringup.bagio.BagWriter`), so a SIGKILL loses at most that much and the bag is
rebuilt by :func:`pwa_bringup.bagio.reindex`.

Trust no message (issue 12). The bookkeeping is :class:`RecordBook` (no rclpy):

* **One run.** With ``run_id`` 0 the recorder binds to the run of the first readable
  ``measurement`` or ``run_status`` (the stepper's topics); every lockstep message of another
  run is rejected (not written) and counted. A message whose ``k, t`` header cannot be read
  is dropped and counted; a ``run_status`` whose state is not 0, 1 or 2 (NaN, 3, -1) or whose
  steps are not an integer is dropped and counted.
* **Stamps** stay in int64 nanoseconds: a ``t`` that is not finite or beyond 2**63 - 1 ns
  (t = 1e10 s) is stamped with the last good time and counted. ``run_info`` is stamped 0
  (the start of the run), whenever it arrives.
* **Order.** Messages are held (:meth:`RecordBook.hold`) until every expected topic has
  passed their step, then written in the order (stamp, topic rank: measurement, /clock,
  setpoint, command, run_status, run_info) -- the publication order within a step -- so
  the bag is the same however the deliveries interleave, per message or batched
  (``record_batch``: the nodes' :mod:`pwa_runtime.batching`, one ``record_batch``
  message per node every N steps instead of one delivery per topic per step; the batched
  topics are then not subscribed). Without any message for ``flush_period`` (at least
  0.1 s) what is held is written: a SIGKILL loses at most about twice that.
* **End.** A DONE/ABORTED ``run_status`` of the run: the recorder waits up to ``done_grace``
  s until every ``expect`` topic holds every step, then closes the bag and exits 0. Without
  any message from the stepper (measurement, run_status, /clock) for ``input_timeout`` s once
  the run started (``first_input_timeout`` before), it closes the bag and exits 1;
  SIGINT/SIGTERM close it too (exit 130). A callback never raises: the bag always gets its
  ``metadata.yaml``.
* **Complete** (:func:`pwa_runtime.completion.completion`, the one definition): the bag's
  ``custom_data`` holds ``pwa.complete`` (``true``/``false``), ``pwa.reason``,
  ``pwa.run_id``, ``pwa.steps`` (expected, from the stepper's ``run_info``), ``pwa.state``,
  ``pwa.expect``, ``pwa.stop`` (why the recorder stopped) and the rejection counts.
"""

from __future__ import annotations

import heapq
import json
import math
import struct
import sys
import time
from collections.abc import Sequence
from typing import Any

from pwa_runtime.batch import decode_batch
from pwa_runtime.batching import BATCH_DEPTH, BATCH_TOPIC
from pwa_runtime.completion import Completion, StepTally, completion, valid_run_id
from pwa_runtime.lockstep import Silence
from pwa_runtime.node import LISTENER_PARAMS
from pwa_runtime.params import Param, ParamTable
from pwa_runtime.topics import (
    CLOCK_TOPIC,
    FLOAT64_MULTI_ARRAY,
    MAX_RUN_ID,
    QOS_DEPTH,
    RUN_INFO_TOPIC,
    RUN_STATUS,
    STRING,
    TopicError,
    cdr_layout,
    clock_qos,
    lockstep_qos,
)

__all__ = ['DEFAULT_TOPICS', 'LOCKSTEP_TOPICS', 'PARAMS', 'RecordBook', 'RecorderNode',
           'close_open_bags', 'f64_head', 'main']

#: Topics counted against the step counter at the end of a run.
LOCKSTEP_TOPICS = ('measurement', 'setpoint', 'command')
DEFAULT_TOPICS = (*LOCKSTEP_TOPICS, RUN_STATUS.name, RUN_INFO_TOPIC, CLOCK_TOPIC)
CLOCK = 'rosgraph_msgs/msg/Clock'
INT64_MAX = 2**63 - 1

PARAMS = ParamTable('recorder', (
    Param('bag', 'bag', '', 'bag directory to create (must not exist)'),
    Param('storage', 'mcap', '', 'rosbag2 storage plugin', choices=('mcap', 'sqlite3')),
    Param('topics', list(DEFAULT_TOPICS), '', 'topics to record (Float64MultiArray, except '
          '/clock: rosgraph_msgs/Clock and run_info: std_msgs/String)'),
    Param('expect', list(LOCKSTEP_TOPICS), '', 'lockstep topics that must hold every step '
          '0 .. N-1 of the run once (N: the stepper run_info steps)'),
    *LISTENER_PARAMS,       # run_id, input_timeout, first_input_timeout
    Param('flush_period', 0.25, 's', 'make written messages durable this often (wall clock)',
          range=(0.0, 60.0)),
    Param('done_grace', 5.0, 's', 'after the end-of-run signal, wait this long at most for '
          'the last messages (the recorder leaves as soon as every expected step is in; a '
          'full reader queue, QOS_DEPTH = 5000 samples, is 2.5 s of a 2 kHz run)',
          range=(0.0, 60.0)),
    Param('spin', 'fast', '', 'spin loop (pwa_runtime.node.spin)',
          choices=('fast', 'executor')),
    Param('record_batch', 0, '1', f'> 0: take the batched topics from the {BATCH_TOPIC} '
          'batches of their publishers (same value on them: pwa_runtime.batching) instead of '
          'one subscription per topic; run_status and run_info stay per message',
          range=(0, 100000)),
    Param('batch_period', 0.01, 's', 'wake at most this often and take every queued message '
          '(0: wake per message); saves ~0.1 ms CPU per step (benchmarks/README.md); the '
          'readers queue QOS_DEPTH = 5000 samples (2.5 s at 2 kHz)', range=(0.0, 1.0)),
))

#: wall-clock seconds without any message after which held messages are written (at least;
#: else flush_period): what arrives later is causally later, and the bag's readers order by
#: stamp, so only a tie (one step) written out of rank could show, and only if a node
#: stalled inside a step for that long. A SIGKILL of the recorder loses at most ~2 periods.
_STALL_S = 0.1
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


def _cdr_string(raw: bytes | memoryview) -> str:
    """The text of a CDR std_msgs/String."""
    (n,) = _U32.unpack_from(raw, 4)
    return bytes(raw[8:8 + max(n - 1, 0)]).decode()


class RecordBook:
    """What the recorder keeps of a run and whether each message belongs to it (no ROS).

    Parameters
    ----------
    expect : sequence of str
        Topics (as written to the bag) that must hold every step of the run.
    run_id : int
        0: bind to the first readable measurement / run_status; else the run to record.
    """

    _BINDING = ('measurement', RUN_STATUS.name)
    _PENDING_MAX = 100_000       # ~10 MB of held messages at most

    def __init__(self, expect: Sequence[str], run_id: int = 0) -> None:
        self.expect = list(expect)
        self.run = int(run_id) if valid_run_id(run_id) else 0
        self.tallies = {t: StepTally() for t in self.expect}
        self.statuses: list[dict[str, float]] = []
        self.final: dict[str, float] | None = None      # the first DONE/ABORTED of the run
        self.steps_by_run: dict[int, int] = {}           # stepper run_info: run id -> steps
        self.t_ns = 0                                    # last good stamp
        self.foreign = 0
        self.unreadable = 0
        self.invalid_status = 0
        self.bad_stamp = 0
        # lockstep messages heard before the run was known (the queues of different topics
        # are drained in any order): (topic, k, run, stamp, raw), written once it is known
        self._pending: list[tuple[str, float, float, int, bytes]] = []
        self.ready: list[tuple[str, int, bytes]] = []   # (topic, stamp, raw) to write now
        self.unbound_early = 0     # beyond _PENDING_MAX before binding: dropped
        self._heads: dict[str, tuple[bytes, tuple[str, ...], int, int, int]] = {}
        # messages to write, held in a heap until every expected topic has passed their
        # stamp: the bag's order is (stamp, topic rank, arrival) whatever the delivery order
        self._held: list[tuple[int, int, bytes, int, str, bytes]] = []
        self._seq = 0
        self._last_ns: dict[str, int] = {}
        self.batches = 0
        self.batch_unreadable = 0       # batches that do not decode (dropped whole)
        self.batch_unknown_topic = 0    # entries of a topic this bag does not record

    # --- the bag's order ---------------------------------------------------------------
    #: within one stamp (a step), the order the stepper, supervisor and controller publish
    RANK = {'measurement': 0, 'clock': 1, 'setpoint': 2, 'command': 3, RUN_STATUS.name: 4,
            RUN_INFO_TOPIC: 5}
    _HOLD_MAX = 50_000

    def hold(self, topic: str, stamp: int, raw: bytes | memoryview) -> None:
        """A message to write: held until :meth:`release` hands it out in bag order."""
        base = topic.rsplit('/', 1)[-1]
        rank = self.RANK.get(base, len(self.RANK))
        raw = bytes(raw)
        self._seq += 1   # the run_info of several nodes: in the order of their text
        heapq.heappush(self._held, (stamp, rank, raw if base == RUN_INFO_TOPIC else b'',
                                    self._seq, topic, raw))
        if topic in self.tallies and stamp > self._last_ns.get(topic, -1):
            self._last_ns[topic] = stamp

    def release(self) -> list[tuple[str, int, bytes]]:
        """``(topic, stamp, raw)`` to write now, in bag order: every held message older
        than the step every expected topic has reached (all of them beyond
        :data:`_HOLD_MAX` held: a topic stopped)."""
        held = self._held
        if len(self._last_ns) < len(self.tallies) and len(held) <= self._HOLD_MAX:
            return []
        mark = min(self._last_ns.values()) if self._last_ns else 0
        out = []
        while held and (held[0][0] < mark or len(held) > self._HOLD_MAX):
            stamp, _r, _b, _s, topic, raw = heapq.heappop(held)
            out.append((topic, stamp, raw))
        return out

    def release_all(self) -> list[tuple[str, int, bytes]]:
        """Every held message, in bag order (the end of the run, a stopped topic)."""
        out = []
        while self._held:
            stamp, _r, _b, _s, topic, raw = heapq.heappop(self._held)
            out.append((topic, stamp, raw))
        return out

    @property
    def started(self) -> bool:
        """Some expected topic has been heard (the lockstep chain runs)."""
        return bool(self._last_ns)

    @property
    def held(self) -> int:
        """Messages held for ordering."""
        return len(self._held)

    def batch(self, raw: bytes | memoryview,
              recorded: Sequence[str]) -> list[tuple[str, bytes]] | None:
        """Entries ``(topic, bytes)`` of a record batch whose topic is ``recorded`` (None
        if the batch does not decode: counted, never raised)."""
        try:
            _topics, entries = decode_batch(raw)
        except TopicError:
            self.batch_unreadable += 1
            return None
        self.batches += 1
        out = []
        for topic, _stamp, msg in entries:
            if topic in recorded:
                out.append((topic, msg))
            else:
                self.batch_unknown_topic += 1
        return out

    # --- per message -------------------------------------------------------------------
    def _head(self, topic: str, raw: bytes | memoryview) -> tuple[tuple[str, ...], int, int]:
        """(labels, count, data offset), cached per topic while the layout repeats."""
        c = self._heads.get(topic)
        if c is not None and bytes(raw[:c[4]]) == c[0] and len(raw) >= c[4] + 8 * c[2]:
            return c[1], c[2], c[4]
        labels, count, pos = cdr_layout(raw)
        self._heads[topic] = (bytes(raw[:pos]), labels, count, 0, pos)
        return labels, count, pos

    def _stamp(self, t: float) -> int:
        ns = t * 1e9
        if math.isfinite(ns) and 0.0 <= ns <= INT64_MAX:
            ns_i = min(int(round(ns)), INT64_MAX)
            self.t_ns = ns_i
            return ns_i
        self.bad_stamp += 1
        return self.t_ns

    def lockstep(self, topic: str, raw: bytes | memoryview) -> int | None:
        """A Float64MultiArray message of ``topic``: its bag stamp (ns), or None if it is
        not to be written now: rejected (unreadable header, another run, an invalid
        run_status) or held until the run is known (then in :attr:`ready`)."""
        try:
            labels, count, pos = self._head(topic, raw)
        except TopicError:
            self.unreadable += 1
            return None
        if count != len(labels) or labels[:2] != ('k', 't'):
            self.unreadable += 1
            return None
        vals = struct.unpack_from(f'<{count}d', raw, pos)
        k, t = vals[0], vals[1]
        if not (math.isfinite(k) and k == int(k) and -1 <= k <= MAX_RUN_ID):
            self.unreadable += 1        # a k that cannot be read never stands for a step
            return None
        base = topic.rsplit('/', 1)[-1]
        run = vals[2] if len(labels) > 2 and labels[2] == 'run' else None
        if run is not None:
            if not valid_run_id(run):
                self.unreadable += 1
                return None
            if self.run and run != self.run:
                self.foreign += 1
                return None
        row = dict(zip(labels, vals)) if base == RUN_STATUS.name else None
        if row is not None and not self._status_ok(row):
            self.invalid_status += 1
            return None
        if not self.run and run is not None and base in self._BINDING:
            self._bind(int(run))
        if row is not None:
            self.statuses.append(row)
            if row['state'] != 0 and self.final is None:
                self.final = row
        if not self.run and run is not None:       # an answer before the run is known
            if len(self._pending) < self._PENDING_MAX:
                self._pending.append((topic, k, run, self._stamp(t), bytes(raw)))
            else:
                self.unbound_early += 1
            return None
        tally = self.tallies.get(topic)
        if tally is not None:
            tally.add(k)
        return self._stamp(t)

    def _bind(self, run: int) -> None:
        """The run is known: what was held of it goes to :attr:`ready` and is tallied;
        another run's is rejected and counted."""
        self.run = run
        for topic, k, r, ns, raw in self._pending:
            if r == run:
                if topic in self.tallies:
                    self.tallies[topic].add(k)
                self.ready.append((topic, ns, raw))
            else:
                self.foreign += 1
        self._pending.clear()

    @staticmethod
    def _status_ok(row: dict[str, float]) -> bool:
        st, steps = row.get('state'), row.get('steps')
        return (st in (0.0, 1.0, 2.0) and steps is not None and math.isfinite(steps)
                and steps == int(steps) and 0 <= steps <= MAX_RUN_ID)

    def clock(self, raw: bytes | memoryview) -> int:
        """A rosgraph_msgs/Clock message: its stamp (ns; the last good one if absurd)."""
        try:
            sec, nsec = _II.unpack_from(raw, 4)
        except struct.error:
            self.unreadable += 1
            return self.t_ns
        ns = sec * 1_000_000_000 + nsec
        if sec < 0 or nsec >= 1_000_000_000:
            self.bad_stamp += 1
            return self.t_ns
        self.t_ns = ns
        return ns

    def run_info(self, raw: bytes | memoryview) -> None:
        """A run_info message: remember the stepper's ``steps`` (per run id)."""
        try:
            d = json.loads(_cdr_string(raw))
            steps = d['parameters']['steps']
            rid = int(d.get('run_id', 0) or 0)
        except (ValueError, KeyError, TypeError, struct.error, UnicodeDecodeError,
                RecursionError):
            return
        if isinstance(steps, int) and not isinstance(steps, bool) and steps >= 0:
            self.steps_by_run[rid] = steps

    # --- end of run ----------------------------------------------------------------------
    @property
    def expected_steps(self) -> int | None:
        """N of the bound run (a run_info without run id counts for any run)."""
        if self.run in self.steps_by_run:
            return self.steps_by_run[self.run]
        return self.steps_by_run.get(0)

    def all_steps_in(self) -> bool:
        """Every expected topic holds N distinct steps (the end-of-run wait is over)."""
        n = self.expected_steps
        if n is None:
            return False
        return all(tl.summary(n).missing == 0 for tl in self.tallies.values())

    def verdict(self) -> Completion:
        """The run's :class:`~pwa_runtime.completion.Completion`."""
        return completion(self.run or None, self.expected_steps, self.statuses,
                          self.tallies, expected_topics=self.expect)

    def custom_data(self, stop: str) -> dict[str, str]:
        """The bag's ``custom_data`` (metadata.yaml): the verdict, counts, why it stopped."""
        c = self.verdict()
        reason = c.reason if c.complete or not stop or stop == 'end of run' \
            else f'{c.reason}; recorder stopped: {stop}'
        return {'pwa.complete': str(c.complete).lower(), 'pwa.reason': reason,
                'pwa.run_id': str(self.run), 'pwa.steps': str(c.expected_steps),
                'pwa.state': str(c.state), 'pwa.expect': ','.join(self.expect),
                'pwa.stop': stop, 'pwa.rejected_other_run': str(self.foreign),
                'pwa.unreadable': str(self.unreadable),
                'pwa.invalid_status': str(self.invalid_status),
                'pwa.bad_stamp': str(self.bad_stamp),
                'pwa.batch_unreadable': str(self.batch_unreadable),
                'pwa.batch_unknown_topic': str(self.batch_unknown_topic)}


class RecorderNode:
    """The recorder participant (see :func:`pwa_runtime.node.spin`)."""

    def __init__(self, context: Any = None, cli_args: Sequence[str] | None = None,
                 name: str = 'recorder', bag: str | None = None, stop: Any = None) -> None:
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray, String, UInt8MultiArray

        from pwa_runtime.node import create_node

        from .bagio import BagWriter

        self.node = create_node(name, context, cli_args=cli_args)
        self.p = p = PARAMS.declare(self.node)
        self.log = self.node.get_logger()
        self.bag_path = bag if bag is not None else p['bag']
        if not str(self.bag_path).strip():
            raise ValueError("node 'recorder': parameter bag is empty (give a new directory)")
        self.writer = BagWriter(self.bag_path, storage=p['storage'],
                                flush_period=p['flush_period'])
        types = {FLOAT64_MULTI_ARRAY: Float64MultiArray, STRING: String, CLOCK: Clock}
        self.fast = []
        self.batch_period = p['batch_period']   # node_runtime.spin: drain queues this often
        self._subs = []
        self._types = types
        self._gate_topic = None
        self._stop_flag = stop
        self._expect = [self.node.resolve_topic_name(t) for t in p['expect']]
        self.book = RecordBook(self._expect, p['run_id'])
        self._t_done = 0.0
        # the stepper's silence (its measurement, run_status, /clock; pwa_runtime.lockstep)
        self.silence = Silence(p['first_input_timeout'], p['input_timeout'], time.monotonic())
        self.errors = 0
        self.stop_reason = ''
        self.finished = False
        self.exit_code = 0
        self._t_heard = time.monotonic()
        self._dirty = False      # messages held since the last release
        self._stall_s = max(_STALL_S, p['flush_period'])
        _LIVE.append(self)
        # batched recording: every topic but run_status and run_info comes in the batches
        self.batched: dict[str, str] = {}     # bag topic -> message type
        for topic in p['topics']:
            mt = _msgtype(topic)
            name = self.node.resolve_topic_name(topic)   # bags hold absolute names
            self.writer.add_topic(name, mt, transient_local=mt != CLOCK)
            if p['record_batch'] and name.rsplit('/', 1)[-1] not in (RUN_STATUS.name,
                                                                    RUN_INFO_TOPIC):
                self.batched[name] = mt
                continue
            if name.rsplit('/', 1)[-1] == 'measurement':
                self._gate_topic = (topic, name)    # subscribed once the rest is connected
                continue
            self._subscribe(topic, name, mt)
        self._gate_on = [s for s in self._subs if s.topic_name in self._expect]
        if self.batched:
            # the stepper's start gate counts this subscription (pwa_runtime.stepper); the
            # batch topic is transient-local, so a publisher matched later loses nothing
            cb = self._batch_callback()
            sub = self.node.create_subscription(UInt8MultiArray, BATCH_TOPIC, cb,
                                                lockstep_qos(BATCH_DEPTH), raw=True)
            self._subs.append(sub)
            self.fast.append((sub, cb))
        self.log.info(f'recording {len(p["topics"])} topics to {self.bag_path} '
                      f'({p["storage"]}), run {p["run_id"] or "bound to the first message"}'
                      + (f'; {", ".join(self.batched)} from {BATCH_TOPIC}' if self.batched
                         else ''))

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

    def _write_released(self) -> None:
        """Write what the book releases; called once per spin pass (tick), after every
        queue was drained: a release after each callback would run ahead of the queues the
        pass drains later (a /clock sample behind its step's command)."""
        self._dirty = False
        for item in self.book.release():
            self.writer.write(*item)

    def _handler(self, topic: str, mt: str):
        """``handle(raw)``: one message of ``topic`` through the run's checks into the
        bag's order (the same for a per-message arrival and a batch entry)."""
        book = self.book

        if mt == FLOAT64_MULTI_ARRAY:
            def handle(raw: bytes) -> None:
                ns = book.lockstep(topic, raw)
                if book.ready:                  # held until the run was known
                    for item in book.ready:
                        book.hold(*item)
                    book.ready.clear()
                if ns is not None:
                    book.hold(topic, ns, raw)
                    if book.final is not None and not self._t_done:
                        self._t_done = time.monotonic()
        elif mt == CLOCK:
            def handle(raw: bytes) -> None:
                book.hold(topic, book.clock(raw), raw)
        else:
            # stamped with the start of the run (0), not with the time it happens to arrive
            # (a late-matched reader gets a node's transient-local run_info after step 0):
            # the bag is the same however the deliveries interleave
            def handle(raw: bytes) -> None:
                book.run_info(raw)
                book.hold(topic, 0, raw)
        return handle

    def _batch_callback(self):
        """A record batch: every entry as if it had arrived on its own topic."""
        handlers = {name: self._handler(name, mt) for name, mt in self.batched.items()}
        stepper = {n for n in handlers if n.rsplit('/', 1)[-1] in ('measurement', 'clock')}

        def cb(raw: bytes) -> None:
            if self.writer.closed:
                return
            try:
                entries = self.book.batch(raw, handlers)
                if entries is None:
                    if self.book.batch_unreadable <= 3:
                        self.log.error(f'{BATCH_TOPIC}: a batch that does not decode '
                                       '(dropped, counted)')
                    return
                if any(topic in stepper for topic, _ in entries):
                    self.silence.heard(time.monotonic())
                for topic, msg in entries:
                    handlers[topic](msg)
                self._t_heard = time.monotonic()
                self._dirty = True
            except Exception as exc:  # noqa: BLE001 - a callback must never kill the bag
                self.errors += 1
                if self.errors <= 3:
                    self.log.error(f'{BATCH_TOPIC}: batch not recorded ({type(exc).__name__}'
                                   f': {exc})')
        return cb

    def _callback(self, topic: str, mt: str):
        handle = self._handler(topic, mt)

        # the stepper's topics say it is alive (a controller's watchdog answers do not)
        from_stepper = topic.rsplit('/', 1)[-1] in ('measurement', RUN_STATUS.name, 'clock')

        def cb(raw: bytes) -> None:
            if self.writer.closed:
                return
            if from_stepper:
                self.silence.heard(time.monotonic())
            try:
                handle(raw)
                self._dirty = True
            except Exception as exc:  # noqa: BLE001 - a callback must never kill the bag
                self.errors += 1
                if self.errors <= 3:
                    self.log.error(f'{topic}: message not recorded ({type(exc).__name__}: '
                                   f'{exc})')
        return cb

    def _release_all(self) -> None:
        for item in self.book.release_all():
            self.writer.write(*item)

    def complete(self) -> bool:
        """True when the run is complete by :func:`pwa_runtime.completion.completion`."""
        return self.book.verdict().complete

    def tick(self, now: float) -> None:
        """Periodic flush; close after the end of the run or after input silence."""
        if self.finished:
            return
        if self._gate_topic is not None:
            self._open_gate()
        if self._dirty:
            self._t_heard = now
            self._write_released()
        if self.book.held and self.book.started and now - self._t_heard > self._stall_s:
            self._release_all()     # the graph stopped: what is held goes out in order
        if now - self.writer._last_flush >= self.writer.flush_period:
            self.writer.flush()
        if self._t_done and (self.book.all_steps_in()
                             or now - self._t_done > self.p['done_grace']):
            self._finish('end of run', 0)
            return
        why = None if self._t_done else self.silence.expired(now)
        if why is not None:
            self._finish(why, 1)

    def _finish(self, why: str, code: int) -> None:
        self.stop_reason = why
        if code:
            self.log.error(f'closing the bag: {why}')
        self.close()
        self.finished = True
        self.exit_code = code

    def close(self) -> None:
        """Close the bag (idempotent) with the run's verdict in its custom_data."""
        if self.writer.closed:
            return
        if not self.stop_reason:
            sig = getattr(self._stop_flag, 'signal', None)
            self.stop_reason = ('end of run' if self.finished else
                                f'signal {sig}' if sig else 'stopped (SIGINT/SIGTERM)')
        try:
            self._release_all()
        except Exception as exc:  # noqa: BLE001 - the bag is closed whatever happens
            self.log.error(f'held messages not written ({type(exc).__name__}: {exc})')
        counts = dict(self.writer.counts)
        custom = {}
        try:
            custom = self.book.custom_data(self.stop_reason)
            for key, value in custom.items():
                self.writer.set_custom_data(key, value)
        except Exception as exc:  # noqa: BLE001 - the bag is closed whatever happens
            self.log.error(f'bag verdict failed ({type(exc).__name__}: {exc})')
        self.writer.close()
        verdict = ('complete' if custom.get('pwa.complete') == 'true'
                   else f'INCOMPLETE: {custom.get("pwa.reason", "?")}')
        self.log.info(f'bag {self.bag_path} closed ({verdict}): {counts}')


#: recorders of this process, closed by main() whatever happens
_LIVE: list[RecorderNode] = []


def close_open_bags() -> None:
    """Close the bag of every recorder of this process still open (an entry point's last
    word, whatever happened: ``recorder`` and ``container``)."""
    for rec in _LIVE:
        if not rec.writer.closed:
            rec.close()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``recorder``."""
    from pwa_runtime.node import main_wrapper

    try:
        return main_wrapper(lambda ctx, stop: [RecorderNode(ctx, stop=stop)], args,
                            lambda parts: parts[0].p['spin'], table=PARAMS, about=__doc__)
    finally:
        close_open_bags()


if __name__ == '__main__':
    sys.exit(main())
