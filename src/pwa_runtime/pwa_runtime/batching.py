"""Batched recording on a lockstep node: the rclpy side of :mod:`pwa_runtime.batch`.

A lockstep publisher node (stepper, supervisor, controller) with parameter ``record_batch``
N > 0 hands the recorder every message it publishes on its lockstep topics (and the
stepper's ``/clock``) in one :data:`BATCH_TOPIC` message every N steps, instead of the
recorder subscribing to each per-step topic (one delivery to the recorder's process per topic
per step). The per-step topics are still published: the peers and ``ros2 bag record`` read
them. Each entry carries the message's serialised bytes and the bag stamp the recorder gives
it (``t`` of a lockstep message, the time of a ``/clock``), so the recorder writes back the
bag per-message recording writes (``pwa_bringup.recorder``).

The batch topic is reliable and transient-local with a deep queue (:data:`BATCH_DEPTH`): a
recorder whose reader matches a publisher late (after step 0) still receives every batch.
What is collected but not yet sent is flushed when the run ends (the node's ``close()``:
DONE/ABORTED seen, SIGINT/SIGTERM, input silence), and at most every
:data:`MAX_HOLD_S` seconds of wall time (a paced run); a SIGKILLed node loses at most the
steps of its open batch.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from .batch import BATCH_MSG_TYPE, BatchBuffer
from .params import Param

__all__ = ['BATCH_DEPTH', 'BATCH_TOPIC', 'GRAPH_RECORD_BATCH', 'MAX_HOLD_S',
           'RECORD_BATCH_PARAM', 'RecordBatcher', 'bag_stamp', 'wait_acked']

#: The one topic every batching node publishes its batches on (the recorder subscribes).
BATCH_TOPIC = 'record_batch'
#: Batches a publisher keeps for a late or slow reader: at N = 50 steps, 2.5 s of batches
#: per 50 steps is 125 s of a 2 kHz run (the per-step topics keep QOS_DEPTH = 5000 samples,
#: 2.5 s); at most ~20 kB per batch of a stepper (N = 50): ~20 MB held at worst.
BATCH_DEPTH = 1000
#: Wall-clock seconds an entry waits at most before its batch is sent (paced, slow runs).
MAX_HOLD_S = 1.0

#: ``record_batch`` of the built-in graphs (every publisher and the recorder): the chain's
#: deliveries per step to the recorder go (benchmarks/README.md, session 5); 50 steps of
#: 0.5 ms are 25 ms of a real-time run. A node's own default stays 0 (per message), so a
#: graph with a publisher of its own that does not batch is still recorded whole.
GRAPH_RECORD_BATCH = 50

RECORD_BATCH_PARAM = Param(
    'record_batch', 0, '1', 'hand the recorder the messages of this many steps in one '
    f'{BATCH_TOPIC} message (0: off, the recorder subscribes to every per-step topic); the '
    'per-step topics are published either way (pwa_runtime.batching)', range=(0, 100000))


def bag_stamp(t: float) -> int:
    """The bag stamp (int64 ns) the recorder gives a message of simulated time ``t`` [s]
    (``pwa_bringup.recorder.RecordBook``: ``round(t * 1e9)``; 0 for an absurd ``t``)."""
    ns = t * 1e9
    return int(round(ns)) if 0.0 <= ns <= 2**63 - 1 else 0


#: how long a leaving node waits for acknowledgements (:func:`wait_acked`); was 2 s, which
#: every run spent at its end waiting for the recorder's already closed reader
ACK_TIMEOUT_S = 0.5


def wait_acked(pub: Any, timeout: float = ACK_TIMEOUT_S) -> None:
    """Before a node leaves: wait (at most ``timeout`` s) until every matched reader has
    acknowledged what ``pub`` sent. A reliable sample a slow reader (the recorder on a loaded
    machine) has not taken from the transport yet is lost when its writer is destroyed.
    A live reader acknowledges within a millisecond of being asked; the wait runs into the
    timeout only for a reader that has already left but whose removal the writer has not
    seen yet (about 1-1.5 s here), which needs nothing more: hence :data:`ACK_TIMEOUT_S`."""
    if pub is None:
        return
    try:
        from rclpy.duration import Duration

        if pub.get_subscription_count() >= 1:
            pub.wait_for_all_acked(Duration(seconds=timeout))
    except Exception:  # noqa: BLE001 - best effort at exit
        pass


class RecordBatcher:
    """A node's batch publisher: collect what it publishes, send every ``every`` steps.

    Parameters
    ----------
    node : rclpy Node
        The publishing node.
    topics : sequence of str
        The topics (as the node names them) whose messages are collected; index = position.
    every : int
        Steps per batch (>= 1).
    """

    def __init__(self, node: Any, topics: Sequence[str], every: int) -> None:
        from std_msgs.msg import UInt8MultiArray

        from .node import lockstep_publisher
        from .topics import lockstep_qos

        assert BATCH_MSG_TYPE == 'std_msgs/msg/UInt8MultiArray'
        if int(every) != every or every < 1:
            raise ValueError(f'record_batch must be an integer >= 1, got {every!r}')
        self.every = int(every)
        names = [node.resolve_topic_name(t) for t in topics]
        # the buffer's own cap is never reached first: a step adds one entry per topic
        self.buffer = BatchBuffer(names, self.every * len(names) + 1)
        self.pub = lockstep_publisher(node, UInt8MultiArray, BATCH_TOPIC,
                                      lockstep_qos(BATCH_DEPTH))
        self._steps = 0
        self._t_first = 0.0
        self.batches = 0
        self.closed = False

    def add(self, index: int, stamp_ns: int, raw: bytes) -> None:
        """One published message (its serialised bytes) of topic ``index``."""
        if self.closed:
            return
        if not len(self.buffer):
            self._t_first = time.monotonic()
        self.buffer.add(index, stamp_ns, raw)

    def end_step(self) -> None:
        """A step's messages are all added: send the batch every ``every`` steps."""
        self._steps += 1
        if self._steps >= self.every:
            self.flush()

    def tick(self, now: float) -> None:
        """Send an open batch that has waited :data:`MAX_HOLD_S` (wall clock)."""
        if len(self.buffer) and now - self._t_first > MAX_HOLD_S:
            self.flush()

    def flush(self) -> None:
        """Send what is collected (nothing if empty)."""
        self._steps = 0
        raw = self.buffer.flush()
        if raw is not None and not self.closed:
            self.pub.publish(raw)
            self.batches += 1

    def close(self, timeout: float = ACK_TIMEOUT_S) -> None:
        """Flush and wait (at most ``timeout`` s) until the recorder has acknowledged."""
        if self.closed:
            return
        self.flush()
        self.closed = True
        wait_acked(self.pub, timeout)
