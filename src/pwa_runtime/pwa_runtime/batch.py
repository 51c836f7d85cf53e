"""Batches of serialised messages for the recorder: one delivery for many steps (no ROS).

A lockstep node publishes every message of every step on its per-step topic (its peers and
``ros2 bag record`` read those). Recording them there as well costs the chain one delivery
per topic per step to the recorder's process. Instead a node may also append each message it
publishes (its serialised bytes and the bag stamp it is to carry) to a :class:`BatchBuffer`
and hand the recorder the whole batch every ``n`` steps on one topic; the recorder writes the
original messages back, byte for byte, with their stamps, so the bag is the one per-message
recording gives.

Wire format: a ``std_msgs/msg/UInt8MultiArray`` (little-endian CDR, serialised by hand like
:func:`pwa_runtime.topics.encode_cdr`) whose ``layout.dim[0].label`` is
``pwa_batch/1|<topic 0>|<topic 1>|...`` (the resolved names of the topics the entries belong
to) and whose ``data`` is a sequence of entries ``<u8 topic index><i64 stamp ns><u32 length>
<length bytes: the message as serialised on its topic>``.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from .topics import TopicError

__all__ = ['BATCH_MSG_TYPE', 'BATCH_VERSION', 'BatchBuffer', 'decode_batch', 'encode_batch']

BATCH_MSG_TYPE = 'std_msgs/msg/UInt8MultiArray'
BATCH_VERSION = 'pwa_batch/1'
_ENTRY = struct.Struct('<BqI')
_U32 = struct.Struct('<I')
_CDR_HEADER = b'\x00\x01\x00\x00'
_MAX_TOPICS = 255


def _pad4(pos: int) -> int:
    return (-(pos - 4)) % 4   # CDR alignment counts from the end of the 4-byte header


def _prefix(topics: Sequence[str], payload_len: int) -> bytes:
    label = '|'.join((BATCH_VERSION, *topics)).encode() + b'\x00'
    b = bytearray(_CDR_HEADER)
    b += _U32.pack(1) + _U32.pack(len(label)) + label
    b += b'\x00' * _pad4(len(b))
    b += _U32.pack(payload_len) + _U32.pack(payload_len) + _U32.pack(0)   # size, stride, offset
    b += _U32.pack(payload_len)                                           # data length
    return bytes(b)


def encode_batch(topics: Sequence[str], entries: Sequence[tuple[int, int, bytes]]) -> bytes:
    """Serialised UInt8MultiArray holding ``entries`` = ``(topic index, stamp ns, bytes)``."""
    if not 1 <= len(topics) <= _MAX_TOPICS:
        raise ValueError(f'encode_batch: 1..{_MAX_TOPICS} topics, got {len(topics)}')
    for t in topics:
        if not t or '|' in t:
            raise ValueError(f'encode_batch: invalid topic name {t!r}')
    parts = []
    for i, stamp, raw in entries:
        if not 0 <= i < len(topics):
            raise ValueError(f'encode_batch: topic index {i} out of range')
        parts.append(_ENTRY.pack(i, stamp, len(raw)))
        parts.append(bytes(raw))
    payload = b''.join(parts)
    return _prefix(topics, len(payload)) + payload


def decode_batch(raw: bytes | memoryview) -> tuple[tuple[str, ...], list[tuple[str, int, bytes]]]:
    """``(topics, [(topic, stamp ns, bytes), ...])`` of a serialised batch.

    Raises
    ------
    TopicError
        The bytes are not a batch of this version, or an entry is cut short or names a topic
        the batch does not list.
    """
    raw = bytes(raw)
    try:
        if raw[:2] != b'\x00\x01':
            raise TopicError('batch: not little-endian CDR')
        pos = 4
        (ndim,) = _U32.unpack_from(raw, pos)
        if ndim != 1:
            raise TopicError(f'batch: {ndim} layout dimensions, expected 1')
        (n,) = _U32.unpack_from(raw, pos + 4)
        pos += 8
        if n < 1 or pos + n > len(raw) or raw[pos + n - 1] != 0:
            raise TopicError('batch: malformed label')
        label = raw[pos:pos + n - 1].decode()
        pos += n
        pos += _pad4(pos) + 12
        (count,) = _U32.unpack_from(raw, pos)
        pos += 4
    except (struct.error, UnicodeDecodeError) as exc:
        raise TopicError(f'batch: malformed UInt8MultiArray ({exc})') from None
    head = label.split('|')
    if head[0] != BATCH_VERSION or len(head) < 2:
        raise TopicError(f'batch: label {label[:60]!r} is not {BATCH_VERSION}|topics')
    topics = tuple(head[1:])
    # DDS pads a serialised sample to a multiple of 4 bytes: up to 3 bytes after the data
    if not 0 <= len(raw) - pos - count <= 3:
        raise TopicError(f'batch: {count} data bytes announced, {len(raw) - pos} present')
    out = []
    end = pos + count
    while pos < end:
        if pos + _ENTRY.size > end:
            raise TopicError('batch: entry header cut short')
        i, stamp, length = _ENTRY.unpack_from(raw, pos)
        pos += _ENTRY.size
        if i >= len(topics):
            raise TopicError(f'batch: topic index {i}, the batch lists {len(topics)} topics')
        if pos + length > end:
            raise TopicError(f'batch: entry of {length} bytes cut short')
        out.append((topics[i], stamp, raw[pos:pos + length]))
        pos += length
    return topics, out


class BatchBuffer:
    """Collects a node's published messages and hands them out as one batch.

    Parameters
    ----------
    topics : sequence of str
        Resolved names of the topics whose messages are collected (index = position).
    every : int
        Number of :meth:`add` calls per batch (>= 1).
    """

    def __init__(self, topics: Sequence[str], every: int) -> None:
        if int(every) != every or every < 1:
            raise ValueError(f'BatchBuffer: every must be an integer >= 1, got {every!r}')
        self.topics = tuple(topics)
        encode_batch(self.topics, ())   # checks the names
        self.every = int(every)
        self._parts: list[bytes] = []
        self._n = 0
        self.sent = 0     # entries handed out so far

    def add(self, index: int, stamp_ns: int, raw: bytes) -> bytes | None:
        """Collect one message; return a batch to publish when ``every`` are collected."""
        self._parts.append(_ENTRY.pack(index, stamp_ns, len(raw)))
        self._parts.append(raw)
        self._n += 1
        if self._n >= self.every:
            return self.flush()
        return None

    def __len__(self) -> int:
        return self._n

    def flush(self) -> bytes | None:
        """The collected messages as one batch (None if there are none); empties the buffer."""
        if not self._n:
            return None
        payload = b''.join(self._parts)
        self.sent += self._n
        self._parts.clear()
        self._n = 0
        return _prefix(self.topics, len(payload)) + payload
