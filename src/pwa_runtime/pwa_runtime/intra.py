"""Intra-process delivery for participants spun in one loop (``--composed``).

rclcpp's ``use_intra_process_comms`` hands a message from a publisher to the subscriptions
of the same process without the middleware; rclpy has no such thing, so a composed graph
paid a Fast DDS write, a take and a wake-up for every hop of its chain inside one process.
:class:`IntraProcess` does what rclcpp does, for the serialised (``publish(bytes)``)
messages of the lockstep topics:

* a publisher of a node of the loop whose topic has a subscription in the loop (same
  resolved name, same message type) hands every ``bytes`` message straight to those
  subscriptions' local queues; :func:`pwa_runtime.node.spin` runs their callbacks in the
  same pass, in publication order;
* the message still goes through DDS when anything outside the loop listens (the
  publisher has more matched subscriptions than the loop's own on that topic: ``ros2 bag
  record``, ``ros2 topic echo``, a node in another process); a loop subscription then also
  gets the DDS copy, which :meth:`Reader.is_copy` recognises (same writer, same bytes, in
  order) and drops;
* everything else is DDS as before: messages from other processes (a wrong or foreign
  sender still meets the participant's checks), message objects (``run_status``,
  ``run_info``), and the graph itself (every publisher and subscription still exists, so
  the stepper's subscriber counts, the duplicate-node checks and ``ros2 topic info`` see
  the graph they saw before).

A transient-local publisher (every lockstep topic) keeps what it did not write to DDS, up
to its depth, and writes it when a reader outside appears: a ``ros2 bag record`` started
after step 0 gets the samples it would have got without intra-process delivery. What
differs from DDS: a local queue has no depth (the lockstep publishes one message per topic
and step, and the loop serves the queues on every pass).

No rclpy import here: the objects are rclpy's (``Publisher``, ``Subscription``), used only
through ``topic_name``, ``msg_type``, ``publish`` and ``get_subscription_count``.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ['IntraProcess', 'Reader']

#: DDS copies of local deliveries a reader remembers (a copy never delivered, e.g. to a
#: subscription whose QoS does not match the writer's, is forgotten after this many; more
#: than a held history of QOS_DEPTH = 5000 written at once)
COPIES_MAX = 16384


class Reader:
    """The local side of one subscription of the loop."""

    __slots__ = ('queue', 'copies', 'copies_dropped')

    def __init__(self) -> None:
        self.queue: deque[bytes] = deque()     # handed over, callback not yet run
        self.copies: deque[bytes] = deque(maxlen=COPIES_MAX)   # also sent through DDS
        self.copies_dropped = 0

    def is_copy(self, raw: bytes) -> bool:
        """True (and forgotten) if ``raw``, taken from DDS, is the copy of a message this
        reader already got locally (DDS delivers one writer's samples in order: usually the
        oldest one remembered)."""
        copies = self.copies
        if not copies:
            return False
        if copies[0] == raw:
            copies.popleft()
            self.copies_dropped += 1
            return True
        try:
            i = copies.index(raw)
        except ValueError:
            return False        # not ours: from another process, goes to the callback
        del copies[i]           # (two writers of the loop on one topic interleave)
        self.copies_dropped += 1
        return True


class IntraProcess:
    """The local deliveries between the participants of one spin loop.

    Parameters
    ----------
    nodes : iterable
        The rclpy nodes of the loop (their ``publishers`` are looked at).
    subscriptions : sequence
        The loop's ``(subscription, callback)`` pairs (each subscription with
        ``topic_name`` and ``msg_type``), in the order the loop serves them. Only raw
        subscriptions (``raw=True``: callbacks that take the serialised bytes, as every
        lockstep node's) get messages handed over; one that wants message objects is a
        reader like any outside the loop, served by DDS.
    previous : IntraProcess, optional
        The loop's deliveries before a participant subscribed late: closed here, what its
        readers hold (queued messages, DDS copies to drop) carries over.
    """

    def __init__(self, nodes: Iterable[Any], subscriptions: Sequence[Any],
                 previous: IntraProcess | None = None) -> None:
        old: dict[Any, Reader] = {}
        self._old_hand_overs: dict[int, _HandOver] = {}
        if previous is not None:
            self._old_hand_overs = {id(p): p.intra_process for p in previous.publishers}
            previous.close()
            old = previous.readers
        self.readers: dict[Any, Reader] = {}
        self._by_topic: dict[tuple[str, Any], list[Reader]] = {}
        self._serve: list[tuple[deque, Any]] = []
        self._subs: list[tuple[Any, Any]] = []    # (subscription, its own callback)
        for sub, cb in subscriptions:
            if not getattr(sub, 'raw', True):
                continue    # wants message objects: DDS delivers to it (counted as outside)
            r = self.readers[sub] = old.get(sub) or Reader()
            self._by_topic.setdefault((sub.topic_name, sub.msg_type), []).append(r)
            self._serve.append((r.queue, cb))
            # the executor's passes (parameter services, every 50 ms) take from these
            # subscriptions too, and call sub.callback: it must drop the copies as well
            own = getattr(sub, 'callback', None)
            if own is not None:
                self._subs.append((sub, own))
                sub.callback = _dropping_copies(r, own)
        self.delivered = previous.delivered if previous is not None else 0
        self.publishers: list[Any] = []
        self.nodes = list(nodes)
        for node in self.nodes:
            for pub in list(node.publishers):
                self._adopt(pub)
            # a publisher created later (the controller's, once it knows the measurement
            # layout) is handed over from its first message
            create = type(node).create_publisher.__get__(node)

            def create_publisher(*args: Any, _create: Any = create, **kw: Any) -> Any:
                return self._adopt(_create(*args, **kw))

            node.create_publisher = create_publisher
        self._queues = [r.queue for r in self.readers.values()]
        self._readers = list(self.readers.values())
        self._old_hand_overs = {}

    def _adopt(self, pub: Any) -> Any:
        readers = self._by_topic.get((pub.topic_name, pub.msg_type))
        if readers:
            _hand_over(pub, readers, self._old_hand_overs.get(id(pub)))
            self.publishers.append(pub)
        return pub

    def reader(self, sub: Any) -> Reader | None:
        """The local side of ``sub`` (None if it is not a loop subscription)."""
        return self.readers.get(sub)

    def pending(self) -> bool:
        """Is a message waiting in a local queue?"""
        for q in self._queues:
            if q:
                return True
        return False

    def copies_due(self) -> bool:
        """Has DDS copies on their way to the loop's readers (a reader outside listens)?
        The loop then takes from DDS on every pass, as it would without intra-process
        delivery: its readers' DDS queues never fill behind the run."""
        for r in self._readers:
            if r.copies:
                return True
        return False

    def outside(self) -> None:
        """Called between messages (the loop's DDS polls): a publisher holding history
        writes it once a reader outside the loop is matched."""
        for pub in self.publishers:
            pub.intra_process.outside_joined()

    def run(self, until: float, clock: Any = time.perf_counter) -> int:
        """Run the callbacks of the queued messages, in the loop's order and each queue
        in publication order, round after round (what a callback publishes is served in
        the same round if its reader comes later, else in the next), until the queues are
        empty or ``clock()`` passes ``until``; returns how many messages were served."""
        n = 0
        serve = self._serve
        while True:
            ran = n
            for q, cb in serve:
                while q:
                    n += 1
                    cb(q.popleft())
            if n == ran or clock() >= until:
                self.delivered += n
                return n

    def close(self) -> None:
        """Give every publisher its own ``publish`` back."""
        for pub in self.publishers:
            pub.__dict__.pop('publish', None)
            pub.__dict__.pop('intra_process', None)
        for node in self.nodes:
            node.__dict__.pop('create_publisher', None)
        for sub, own in self._subs:
            sub.callback = own
        self.publishers = []
        self._subs = []

    def counts(self) -> dict[str, int]:
        """Local deliveries, DDS copies sent and dropped (for run.json's spin figures)."""
        return {'local_messages': self.delivered,
                'dds_copies_sent': sum(p.intra_process.dds for p in self.publishers),
                'dds_copies_dropped': sum(r.copies_dropped for r in self.readers.values())}


def _dropping_copies(reader: Reader, callback: Any) -> Any:
    def cb(msg: Any) -> Any:
        if type(msg) is bytes and reader.is_copy(msg):
            return None
        return callback(msg)
    return cb


class _HandOver:
    """``publish`` of one publisher of the loop (see :class:`IntraProcess`)."""

    def __init__(self, pub: Any, readers: list[Reader], previous: _HandOver | None = None
                 ) -> None:
        self.readers = list(readers)
        self.dds_publish = type(pub).publish.__get__(pub)
        self.count = pub.get_subscription_count
        self.n_local = len(readers)
        self.queues = [r.queue for r in readers]
        self.copies = [r.copies for r in readers]
        self.dds = 0
        # a transient-local publisher: what DDS did not get (nobody outside listened) is
        # kept as its history would have kept it, and written before the next message
        # once a reader outside appears (a `ros2 bag record` started mid-run gets the
        # samples it would have got without intra-process delivery)
        qos = getattr(pub, 'qos_profile', None)
        durability = getattr(getattr(qos, 'durability', None), 'name', '')
        depth = int(getattr(qos, 'depth', 0) or 0)
        self.held: deque[bytes] | None = (deque(maxlen=depth) if durability ==
                                          'TRANSIENT_LOCAL' and depth > 0 else None)
        if previous is not None:    # the loop rebuilt its deliveries (a late subscription)
            self.dds = previous.dds
            if self.held is not None and previous.held is not None:
                self.held.extend(previous.held)
                # a reader of the loop that joined late gets, as DDS would give it, the
                # history DDS never had (what DDS had, DDS delivers to it)
                for r in self.readers:
                    if r not in previous.readers:
                        r.queue.extend(previous.held)

    def __call__(self, msg: Any) -> None:
        if type(msg) is not bytes:
            self.dds_publish(msg)
            return
        for q in self.queues:
            q.append(msg)
        if self.count() > self.n_local:       # a reader outside the loop
            if self.held:
                self.flush_held()
            self._to_dds(msg)
        elif self.held is not None:
            self.held.append(msg)

    def _to_dds(self, msg: bytes) -> None:
        for c in self.copies:
            c.append(msg)
        self.dds += 1
        self.dds_publish(msg)

    def flush_held(self) -> None:
        """Write the held history to DDS (a reader outside has appeared)."""
        held = self.held
        while held:
            self._to_dds(held.popleft())

    def outside_joined(self) -> bool:
        """History held and a reader outside the loop now: write it (between messages)."""
        if self.held and self.count() > self.n_local:
            self.flush_held()
            return True
        return False


def _hand_over(pub: Any, readers: list[Reader], previous: _HandOver | None = None
               ) -> _HandOver:
    """Make ``pub.publish(bytes)`` deliver to ``readers`` (and to DDS if someone outside
    the loop listens); message objects still go through DDS alone. ``previous``: the
    publisher's hand-over before the loop rebuilt its deliveries (its history and counts
    carry over)."""
    h = _HandOver(pub, readers, previous)
    pub.publish = h
    pub.intra_process = h
    return h
