"""rosbag2 writing, reading and re-indexing with the ``rosbags`` library (no rclpy).

* :class:`BagWriter` writes MCAP (default) or sqlite3 bags that ``ros2 bag info`` reads, and
  makes what it has written durable every ``flush_period`` seconds (MCAP: closes the pending
  chunk and flushes the file; sqlite3: commits), so a SIGKILL loses at most that much.
* :func:`reindex` rebuilds a bag whose writer died before closing (no ``metadata.yaml``,
  MCAP without summary/footer, sqlite3 without metadata row), as ``ros2 bag reindex`` does:
  the readable messages are copied into a new, properly closed bag of the same storage.
* :func:`read_arrays` reads every Float64MultiArray topic of a bag into a
  :class:`TopicArray` (field names from the bag's own ``layout.dim[0].label``).
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
import time
from collections import defaultdict
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    'STORAGES',
    'BagWriter',
    'TopicArray',
    'bag_counts',
    'iter_messages',
    'needs_reindex',
    'read_arrays',
    'reindex',
    'storage_of',
    'typestore',
]

STORAGES = ('mcap', 'sqlite3')
_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
F64 = 'std_msgs/msg/Float64MultiArray'

_TYPESTORE = None


def typestore():
    """The rosbags type store of ROS 2 Jazzy (built once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore

        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _storage_plugin(storage: str):
    from rosbags.rosbag2 import StoragePlugin

    if storage not in STORAGES:
        raise ValueError(f'storage must be one of {STORAGES}, got {storage!r}')
    return StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3


def _qos_profiles(reliable: bool = True, transient_local: bool = True, depth: int = 0):
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    from pwa_runtime.topics import QOS_DEPTH

    depth = depth or QOS_DEPTH
    zero = QosTime(0, 0)
    return [Qos(QosHistory.KEEP_LAST, depth,
                QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
                QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
                zero, zero, QosLiveliness.AUTOMATIC, zero, False)]


class BagWriter:
    """A rosbag2 writer that stays readable after its process is killed.

    Parameters
    ----------
    path : str or Path
        Bag directory; must not exist.
    storage : {'mcap', 'sqlite3'}
        Storage plugin; MCAP is the Jazzy default.
    flush_period : float
        Seconds (wall clock) between making written messages durable; 0 flushes on every
        message (slow).
    """

    def __init__(self, path: str | Path, storage: str = 'mcap', flush_period: float = 0.25):
        from rosbags.rosbag2 import Writer

        if flush_period < 0:
            raise ValueError(f'flush_period must be >= 0 s, got {flush_period}')
        self.path = Path(path)
        self.storage = storage
        self.flush_period = float(flush_period)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=9, storage_plugin=_storage_plugin(storage))
        self._writer.open()
        self._conns: dict[str, object] = {}
        self.counts: dict[str, int] = defaultdict(int)
        self._last_flush = time.monotonic()
        self._dirty = False
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, *, transient_local: bool = True) -> None:
        """Register ``topic`` of ``msgtype`` (idempotent)."""
        if topic in self._conns:
            return
        self._conns[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(),
            offered_qos_profiles=_qos_profiles(transient_local=transient_local))
        self.counts.setdefault(topic, 0)
        self._dirty = True

    def write(self, topic: str, timestamp_ns: int, raw: bytes | memoryview) -> None:
        """Append one CDR-serialised message of a registered topic."""
        conn = self._conns.get(topic)
        if conn is None:
            raise KeyError(f'BagWriter: topic {topic!r} was not registered with add_topic')
        # Writer.write checks list membership of the connection on every call; the storage
        # call is the same without that O(topics) check.
        self._writer.storage.write(conn, int(timestamp_ns), raw)
        w = self._writer
        cid = conn.id
        w.counts[cid] += 1
        w.min_timestamp = min(int(timestamp_ns), w.min_timestamp)
        w.max_timestamp = max(int(timestamp_ns), w.max_timestamp)
        self.counts[topic] += 1
        self._dirty = True
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        """Make everything written so far durable (survives SIGKILL of this process)."""
        self._last_flush = time.monotonic()
        if not self._dirty or self.closed:
            return
        st = self._writer.storage
        if self.storage == 'mcap':
            if st.chunk.bio.tell():
                st.close_chunk()
            st.bio.flush()
        else:
            st.conn.commit()
        self._dirty = False

    def close(self) -> None:
        """Close the bag: index, summary and ``metadata.yaml`` (idempotent)."""
        if not self.closed:
            self._writer.close()
            self.closed = True

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def storage_of(path: str | Path) -> str:
    """The storage of a bag directory: 'mcap' or 'sqlite3' (from its storage file)."""
    p = Path(path)
    if not p.is_dir():
        raise FileNotFoundError(f'bag directory {p} does not exist')
    for storage, suffix in _SUFFIX.items():
        if list(p.glob(f'*{suffix}')):
            return storage
    raise ValueError(f'bag {p}: no .mcap or .db3 storage file in it')


def needs_reindex(path: str | Path) -> bool:
    """True if the bag has no ``metadata.yaml`` (its writer never closed it)."""
    return not (Path(path) / 'metadata.yaml').is_file()


def _salvage_mcap(file: Path):
    """(connections, messages) readable from a possibly truncated MCAP file."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, tuple[str, str]] = {}
    channels: dict[int, tuple[str, str]] = {}
    messages: list[tuple[int, int, bytes]] = []
    with file.open('rb') as f:
        reader = StreamReader(f, record_size_limit=1 << 30)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = (rec.name, rec.data.decode())
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, schemas[rec.schema_id][0])
                elif isinstance(rec, Message):
                    messages.append((rec.channel_id, rec.log_time, bytes(rec.data)))
        except (McapError, EOFError, ValueError, KeyError, OSError, IndexError,
                struct.error):
            pass  # truncated at the kill: everything before it is kept
    return channels, messages


def _salvage_sqlite(file: Path):
    """(connections, messages) committed in a sqlite3 bag file."""
    con = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
    try:
        channels = {int(i): (name, typ) for i, name, typ in
                    con.execute('SELECT id, name, type FROM topics')}
        messages = [(int(c), int(t), bytes(d)) for c, t, d in
                    con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')]
    finally:
        con.close()
    return channels, messages


def reindex(path: str | Path) -> dict[str, int]:
    """Rebuild an unclosed bag in place (as ``ros2 bag reindex``) and return counts per topic.

    The readable messages of the storage file (MCAP: every complete chunk; sqlite3: every
    committed row) are written into a new bag of the same storage, which then replaces the
    old one; the old storage file is kept as ``<file>.orig`` next to it.

    Raises
    ------
    FileNotFoundError, ValueError
        No bag directory or no storage file in it.
    """
    p = Path(path)
    storage = storage_of(p)
    file = next(p.glob(f'*{_SUFFIX[storage]}'))
    channels, messages = (_salvage_mcap if storage == 'mcap' else _salvage_sqlite)(file)
    tmp_parent = p.parent / f'.{p.name}.reindex'
    if tmp_parent.exists():
        shutil.rmtree(tmp_parent)
    tmp_parent.mkdir()
    tmp = tmp_parent / p.name
    w = BagWriter(tmp, storage=storage, flush_period=1e9)
    for cid in sorted(channels):
        w.add_topic(*channels[cid])
    for cid, t_ns, raw in messages:
        if cid in channels:
            w.write(channels[cid][0], t_ns, raw)
    w.close()
    counts = dict(w.counts)
    orig = p / f'{file.name}.orig'
    file.replace(orig)
    (p / 'metadata.yaml').unlink(missing_ok=True)
    for f in tmp.iterdir():
        f.replace(p / f.name)
    shutil.rmtree(tmp_parent)
    return counts


def _reader(path: Path):
    from rosbags.rosbag2 import Reader

    if needs_reindex(path):
        reindex(path)
    return Reader(path)


def bag_counts(path: str | Path) -> dict[str, int]:
    """Message count per topic (re-indexing the bag first if it was never closed)."""
    with _reader(Path(path)) as r:
        return {c.topic: c.msgcount for c in r.connections}


def iter_messages(path: str | Path, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, str, int, object]]:
    """Yield ``(topic, msgtype, timestamp_ns, message)`` in bag order, deserialised."""
    ts = typestore()
    with _reader(Path(path)) as r:
        conns = [c for c in r.connections if topics is None or c.topic in set(topics)]
        for conn, t_ns, raw in r.messages(connections=conns):
            yield conn.topic, conn.msgtype, t_ns, ts.deserialize_cdr(raw, conn.msgtype)


@dataclass
class TopicArray:
    """One Float64MultiArray topic of a bag as a 2-D array (rows = messages)."""

    topic: str
    fields: tuple[str, ...]
    data: np.ndarray          # shape (messages, fields)
    stamps_ns: np.ndarray     # bag timestamps, ns
    rejected: list[str] = field(default_factory=list)   # reasons for rows left out

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.fields.index(name)]
        except ValueError:
            raise KeyError(f'bag topic {self.topic!r} has no field {name!r} '
                           f'(fields: {",".join(self.fields)})') from None

    def __len__(self) -> int:
        return self.data.shape[0]


def read_arrays(path: str | Path, topics: Sequence[str] | None = None
                ) -> dict[str, TopicArray]:
    """Every Float64MultiArray topic of a bag, field names read from the bag itself.

    A message whose labels or length differ from the topic's first message is left out and
    its reason listed in :attr:`TopicArray.rejected`.
    """
    rows: dict[str, list] = defaultdict(list)
    stamps: dict[str, list] = defaultdict(list)
    fields: dict[str, tuple[str, ...]] = {}
    rejected: dict[str, list[str]] = defaultdict(list)
    for topic, msgtype, t_ns, msg in iter_messages(path, topics):
        if msgtype != F64:
            continue
        label = msg.layout.dim[0].label if len(msg.layout.dim) else ''
        names = tuple(label.split(',')) if label else ()
        if topic not in fields:
            fields[topic] = names
        data = np.asarray(msg.data, dtype=np.float64)
        if names != fields[topic] or data.size != len(names):
            rejected[topic].append(f'message at {t_ns} ns: labels {label!r}, {data.size} values')
            continue
        rows[topic].append(data)
        stamps[topic].append(t_ns)
    return {t: TopicArray(t, fields[t], np.vstack(rows[t]) if rows[t]
                          else np.zeros((0, len(fields[t]))),
                          np.asarray(stamps[t], dtype=np.int64), rejected[t])
            for t in fields}
