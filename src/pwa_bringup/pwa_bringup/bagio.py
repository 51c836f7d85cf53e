"""rosbag2 writing, reading and re-indexing with the ``rosbags`` library (no rclpy).

* :class:`BagWriter` writes MCAP (default) or sqlite3 bags as rosbag2 (Jazzy) writes them --
  ``ros_distro: jazzy`` in the metadata, ``topic_type_hash`` (RIHS01) on every MCAP channel,
  no empty chunk -- and makes what it has written durable every ``flush_period`` seconds
  (MCAP: closes the pending chunk and flushes the file; sqlite3: commits), so a SIGKILL
  loses at most that much. Timestamps are kept within int64 nanoseconds.
* :func:`reindex` rebuilds a bag whose writer died before closing (no ``metadata.yaml``,
  MCAP without summary/footer, sqlite3 without metadata row), as ``ros2 bag reindex`` does:
  the readable messages are copied into a new, properly closed bag of the same storage --
  a copy by default; in place only when asked (``in_place=True``).
* Reading never modifies a bag: an unclosed bag is salvaged into a temporary copy
  (:func:`readable`). A bag that cannot be read raises :class:`BagError`, one line naming the
  bag and what is wrong.
* :func:`read_arrays` reads every Float64MultiArray topic of a bag into a
  :class:`TopicArray` (field names from the bag's own ``layout.dim[0].label``).
* :func:`run_dir` is where a run's files (logs, ``params.yaml``, ``run.json``) go: the sibling
  directory ``<bag>.run/``, so the bag directory holds only what rosbag2 puts there.
"""

from __future__ import annotations

import contextlib
import shutil
import sqlite3
import struct
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    'INT64_MAX',
    'ROS_DISTRO',
    'STORAGES',
    'BagError',
    'BagWriter',
    'TopicArray',
    'bag_counts',
    'bag_metadata',
    'iter_messages',
    'iter_raw',
    'needs_reindex',
    'read_arrays',
    'readable',
    'reindex',
    'run_dir',
    'storage_of',
    'typestore',
]

STORAGES = ('mcap', 'sqlite3')
_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
F64 = 'std_msgs/msg/Float64MultiArray'
#: What rosbag2 of ROS 2 Jazzy writes as ``ros_distro`` (rosbags 0.11.9 writes 'rosbags').
ROS_DISTRO = 'jazzy'
#: rosbag2 timestamps are int64 nanoseconds (rcutils_time_point_value_t).
INT64_MAX = 2**63 - 1

_TYPESTORE = None


class BagError(ValueError):
    """A bag that cannot be read or written; the message is one line naming the bag."""


def run_dir(bag: str | Path) -> Path:
    """The directory of a run's own files (logs, params.yaml, run.json): ``<bag>.run``
    beside the bag directory, never inside it (rosbag2 owns the bag directory)."""
    b = Path(bag)
    return b.parent / f'{b.name}.run'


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


def _jazzy(metadata: str) -> str:
    return metadata.replace('ros_distro: rosbags', f'ros_distro: {ROS_DISTRO}')


_WRITER_CLASS = None


def _writer_class():
    """rosbags' Writer with the three differences from rosbag2 (Jazzy) removed.

    rosbags 0.11.9 has no option for any of them (``Writer.close`` hard-codes
    ``ros_distro: 'rosbags'``; ``McapWriter.add_connection`` writes only
    ``offered_qos_profiles``; ``close_chunk`` writes a chunk holding only schema and channel
    records with ``message_start_time = 2**63 - 1``), so the storage writer is subclassed.
    Its ``write`` is the library's, in fewer Python calls.
    """
    global _WRITER_CLASS
    if _WRITER_CLASS is not None:
        return _WRITER_CLASS
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

    message = struct.Struct('<BQHIQQ')   # opcode, length, channel, sequence, log/publish time

    class JazzyMcapWriter(McapWriter):
        def write(self, connection, timestamp: int, data) -> None:
            """``McapWriter.write`` in one ``struct`` pack: the same message record
            (opcode 0x05, channel id, sequence 0, log and publish time = the stamp) and the
            same bookkeeping (``test_bagio``: the file is byte for byte the library's), at a
            quarter of its cost (0.6 against 2.4 us a message here; a composed loop writes
            four per step)."""
            ns = timestamp
            cid = connection.id
            if ns < self.message_start_time:
                self.message_start_time = ns
            if ns > self.message_end_time:
                self.message_end_time = ns
            self.channel_stats[cid] += 1
            chunk = self.chunk
            if ns < chunk.message_start_time:
                chunk.message_start_time = ns
            if ns > chunk.message_end_time:
                chunk.message_end_time = ns
            bio = chunk.bio
            chunk.msgs[cid].append((ns, bio.tell()))
            n = len(data) if type(data) is bytes else memoryview(data).nbytes
            bio.write(message.pack(0x05, 22 + n, cid, 0, ns, ns))
            bio.write(data)
            if bio.tell() > 2**20:
                self.close_chunk()

        def add_connection(self, connection, offered_qos_profiles: str) -> None:
            meta = BytesIO()
            write_string(meta, 'offered_qos_profiles')
            write_string(meta, offered_qos_profiles)
            write_string(meta, 'topic_type_hash')          # as rosbag2_storage_mcap (Jazzy)
            write_string(meta, connection.digest)
            self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                         connection.ext.serialization_format, meta.getvalue()))
            self.channel_stats[connection.id] = 0
            write_channel(self.chunk.bio, self.channels[-1], self.schemas)

        def spill(self) -> None:
            """Schema/channel records of a chunk without messages go to the file itself
            (legal outside chunks), so no chunk is ever empty."""
            if not self.chunk.msgs and self.chunk.bio.tell():
                self.bio.write(self.chunk.bio.getbuffer())
                self.chunk.bio = BytesIO()

        def close_chunk(self) -> None:
            self.spill()
            if self.chunk.msgs:
                super().close_chunk()

        def close(self, version: int, metadata: str) -> None:
            self.spill()
            super().close(version, _jazzy(metadata))

    class JazzySqlite3Writer(Sqlite3Writer):
        def close(self, version: int, metadata: str) -> None:
            super().close(version, _jazzy(metadata))

    class JazzyWriter(Writer):
        STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: JazzyMcapWriter,
                           StoragePlugin.SQLITE3: JazzySqlite3Writer}

        def close(self) -> None:
            super().close()
            self.metapath.write_text(_jazzy(self.metapath.read_text('utf8')), 'utf8')

    _WRITER_CLASS = JazzyWriter
    return JazzyWriter


def clamp_ns(timestamp_ns: Any, fallback: int = 0) -> int:
    """``timestamp_ns`` as an int in [0, 2**63 - 1]; ``fallback`` if it is not a finite
    number in that range (rosbag2 stamps are int64 ns)."""
    try:
        ns = int(timestamp_ns)
    except (TypeError, ValueError, OverflowError):
        return fallback
    return ns if 0 <= ns <= INT64_MAX else fallback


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

    Raises
    ------
    BagError
        The bag directory exists already.
    """

    def __init__(self, path: str | Path, storage: str = 'mcap', flush_period: float = 0.25):
        if flush_period < 0:
            raise ValueError(f'flush_period must be >= 0 s, got {flush_period}')
        plugin = _storage_plugin(storage)
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'bag directory {self.path} exists already (rosbag2 never '
                           'overwrites a bag: choose a new directory)')
        self.storage = storage
        self.flush_period = float(flush_period)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = _writer_class()(self.path, version=9, storage_plugin=plugin)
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

    def set_custom_data(self, key: str, value: Any) -> None:
        """One ``custom_data`` entry of ``metadata.yaml`` (written at :meth:`close`)."""
        self._writer.set_custom_data(str(key), str(value))

    def write(self, topic: str, timestamp_ns: int, raw: bytes | memoryview) -> None:
        """Append one CDR-serialised message of a registered topic.

        Raises
        ------
        KeyError
            Topic not registered.
        ValueError
            ``timestamp_ns`` outside [0, 2**63 - 1] (rosbag2 stamps are int64 ns).
        """
        conn = self._conns.get(topic)
        if conn is None:
            raise KeyError(f'BagWriter: topic {topic!r} was not registered with add_topic')
        ns = int(timestamp_ns)
        if not 0 <= ns <= INT64_MAX:
            raise ValueError(f'BagWriter: timestamp {ns} ns of {topic!r} outside int64 ns')
        # Writer.write checks list membership of the connection on every call; the storage
        # call is the same without that O(topics) check.
        self._writer.storage.write(conn, ns, raw)
        w = self._writer
        cid = conn.id
        w.counts[cid] += 1
        w.min_timestamp = min(ns, w.min_timestamp)
        w.max_timestamp = max(ns, w.max_timestamp)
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
            st.close_chunk()      # spills schema/channel records; a chunk only with messages
            st.bio.flush()
        else:
            st.conn.commit()
        self._dirty = False

    def close(self) -> None:
        """Close the bag: index, summary and ``metadata.yaml`` (idempotent)."""
        if not self.closed:
            if not sum(self._writer.counts.values()):
                self._writer.min_timestamp = 0     # no message: start 0, duration 0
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
    raise BagError(f'bag {p}: no .mcap or .db3 storage file in it')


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
                struct.error, UnicodeDecodeError, MemoryError, OverflowError):
            pass  # truncated at the kill: everything before it is kept
    return channels, messages


def _salvage_sqlite(file: Path):
    """(connections, messages) committed in a sqlite3 bag file; rows a damaged file cannot
    give (NULL fields, pages lost) are left out, everything read before is kept."""
    con = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
    channels: dict[int, tuple[str, str]] = {}
    messages: list[tuple[int, int, bytes]] = []
    try:
        for i, name, typ in con.execute('SELECT id, name, type FROM topics'):
            if isinstance(i, int) and isinstance(name, str) and isinstance(typ, str):
                channels[i] = (name, typ)
        try:
            for c, t, d in con.execute(
                    'SELECT topic_id, timestamp, data FROM messages ORDER BY id'):
                if isinstance(c, int) and isinstance(t, int) and isinstance(d, bytes):
                    messages.append((c, t, d))
        except sqlite3.DatabaseError:
            pass    # a damaged page: the rows before it are kept
    finally:
        con.close()
    return channels, messages


def reindex(path: str | Path, dest: str | Path | None = None, *,
            in_place: bool = False) -> dict[str, int]:
    """Rebuild a bag (as ``ros2 bag reindex``) into ``dest``; return counts per topic.

    The readable messages of the storage file (MCAP: every complete record; sqlite3: every
    committed row) are written into a new, closed bag of the same storage at ``dest`` (which
    must not exist). The bag at ``path`` is never touched unless ``in_place=True``: then the
    new bag replaces it and the old storage file is kept beside the bag as
    ``<bag>.run/<file>.orig``.

    Raises
    ------
    FileNotFoundError, BagError
        No bag directory or no readable storage file in it.
    """
    p = Path(path)
    if (dest is None) == (not in_place):
        raise ValueError('reindex: give dest (a copy) or in_place=True, not both or neither')
    storage = storage_of(p)
    file = next(p.glob(f'*{_SUFFIX[storage]}'))
    try:
        channels, messages = (_salvage_mcap if storage == 'mcap' else _salvage_sqlite)(file)
    except (sqlite3.Error, OSError, UnicodeDecodeError, ValueError) as exc:
        raise BagError(f'bag {p}: storage file {file.name} unreadable ({_one_line(exc)})'
                       ) from None
    if dest is not None:
        return _rewrite(Path(dest), storage, channels, messages, p)
    tmp_parent = Path(tempfile.mkdtemp(prefix=f'.{p.name}.reindex', dir=p.parent))
    try:
        counts = _rewrite(tmp_parent / p.name, storage, channels, messages, p)
        keep = run_dir(p)
        keep.mkdir(exist_ok=True)
        file.replace(keep / f'{file.name}.orig')
        for side in ('-journal', '-wal', '-shm'):   # sqlite3's, of the old file only
            old = p / f'{file.name}{side}'
            if old.exists():
                old.replace(keep / f'{file.name}{side}.orig')
        (p / 'metadata.yaml').unlink(missing_ok=True)
        for f in (tmp_parent / p.name).iterdir():
            f.replace(p / f.name)
    finally:
        shutil.rmtree(tmp_parent, ignore_errors=True)
    return counts


def _rewrite(dest: Path, storage: str, channels, messages, bag: Path) -> dict[str, int]:
    w = BagWriter(dest, storage=storage, flush_period=1e9)
    for cid in sorted(channels):
        try:
            w.add_topic(*channels[cid])
        except Exception as exc:  # noqa: BLE001 - an unknown type in a foreign bag
            w.close()
            raise BagError(f'bag {bag}: topic {channels[cid][0]!r} of type {channels[cid][1]!r} '
                           f'cannot be re-indexed ({_one_line(exc)})') from None
    for cid, t_ns, raw in messages:
        if cid in channels:
            w.write(channels[cid][0], clamp_ns(t_ns), raw)
    w.close()
    return dict(w.counts)


def _one_line(exc: BaseException) -> str:
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + '...'


@contextlib.contextmanager
def readable(path: str | Path) -> Iterator[tuple[Path, bool]]:
    """``(bag to read, salvaged)``: the bag itself if it was closed, else a re-indexed copy in
    a temporary directory (removed on exit). The bag at ``path`` is never modified."""
    p = Path(path)
    storage_of(p)
    if not needs_reindex(p):
        yield p, False
        return
    with tempfile.TemporaryDirectory(prefix='pwa-salvage-') as tmp:
        copy = Path(tmp) / p.name
        reindex(p, copy)
        yield copy, True


@contextlib.contextmanager
def _reader(path: Path):
    """An open rosbags Reader of the bag (or of its salvaged copy); any failure of the
    reader library on a broken bag becomes one :class:`BagError` line."""
    from rosbags.rosbag2 import Reader

    with readable(path) as (bag, _salvaged):
        try:
            r = Reader(bag)
            r.open()
        except Exception as exc:  # noqa: BLE001 - any reader failure on corrupt bytes
            raise BagError(f'bag {path}: cannot be read ({_one_line(exc)})') from None
        try:
            yield r
        finally:
            with contextlib.suppress(Exception):
                r.close()


def bag_metadata(path: str | Path) -> dict[str, Any]:
    """``rosbag2_bagfile_information`` of ``metadata.yaml`` ({} for an unclosed bag).

    Raises
    ------
    BagError
        ``metadata.yaml`` is not YAML or not a rosbag2 metadata mapping.
    """
    import yaml

    f = Path(path) / 'metadata.yaml'
    if not f.is_file():
        return {}
    try:
        doc = yaml.safe_load(f.read_text('utf8'))
        info = doc['rosbag2_bagfile_information']
        if not isinstance(info, dict):
            raise TypeError('rosbag2_bagfile_information is not a mapping')
    except (yaml.YAMLError, UnicodeDecodeError, KeyError, TypeError, OSError) as exc:
        raise BagError(f'bag {path}: metadata.yaml is corrupt ({_one_line(exc)})') from None
    return info


def bag_counts(path: str | Path) -> dict[str, int]:
    """Message count per topic (of a salvaged copy if the bag was never closed)."""
    with _reader(Path(path)) as r:
        return {c.topic: c.msgcount for c in r.connections}


def iter_raw(path: str | Path, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield ``(topic, msgtype, timestamp_ns, raw CDR)`` in bag order.

    Raises
    ------
    BagError
        The bag (or a record in it) cannot be read.
    """
    want = None if topics is None else set(topics)
    with _reader(Path(path)) as r:
        conns = [c for c in r.connections if want is None or c.topic in want]
        it = r.messages(connections=conns)
        while True:
            try:
                item = next(it)
            except StopIteration:
                return
            except Exception as exc:  # noqa: BLE001 - any reader failure on corrupt bytes
                raise BagError(f'bag {path}: unreadable record ({_one_line(exc)})') from None
            conn, t_ns, raw = item
            yield conn.topic, conn.msgtype, t_ns, raw


def iter_messages(path: str | Path, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, str, int, object]]:
    """Yield ``(topic, msgtype, timestamp_ns, message)`` in bag order, deserialised; a
    message that does not deserialise is skipped."""
    ts = typestore()
    for topic, msgtype, t_ns, raw in iter_raw(path, topics):
        try:
            msg = ts.deserialize_cdr(raw, msgtype)
        except Exception:  # noqa: BLE001, S112 - a corrupt message of a readable bag
            continue
        yield topic, msgtype, t_ns, msg


@dataclass
class TopicArray:
    """One Float64MultiArray topic of a bag as a 2-D array (rows = messages)."""

    topic: str
    fields: tuple[str, ...]
    data: np.ndarray          # shape (messages, fields)
    stamps_ns: np.ndarray     # bag timestamps, ns (int64)
    rejected: list[str] = field(default_factory=list)   # reasons for rows left out

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.fields.index(name)]
        except ValueError:
            raise KeyError(f'bag topic {self.topic!r} has no field {name!r} '
                           f'(fields: {",".join(self.fields) or "none: unlabelled"})'
                           ) from None

    def __contains__(self, name: str) -> bool:
        return name in self.fields

    def __len__(self) -> int:
        return self.data.shape[0]


def decode_f64(raw: bytes | memoryview) -> tuple[tuple[str, ...], np.ndarray]:
    """``(labels, data)`` of a CDR Float64MultiArray; raises ValueError on bad bytes."""
    from pwa_runtime.topics import cdr_layout

    labels, count, pos = cdr_layout(raw)
    return labels, np.frombuffer(raw, dtype='<f8', count=count, offset=pos).astype(np.float64)


def read_arrays(path: str | Path, topics: Sequence[str] | None = None
                ) -> dict[str, TopicArray]:
    """Every Float64MultiArray topic of a bag, field names read from the bag itself.

    The first labelled message fixes a topic's fields; a message whose labels or length
    differ, that has no labels, or that does not decode, is left out and its reason listed
    in :attr:`TopicArray.rejected`.
    """
    rows: dict[str, list] = defaultdict(list)
    stamps: dict[str, list] = defaultdict(list)
    fields: dict[str, tuple[str, ...]] = {}
    rejected: dict[str, list[str]] = defaultdict(list)
    for topic, msgtype, t_ns, raw in iter_raw(path, topics):
        if msgtype != F64:
            continue
        fields.setdefault(topic, ())
        try:
            names, data = decode_f64(raw)
        except ValueError as exc:
            rejected[topic].append(f'message at {t_ns} ns: {_one_line(exc)}')
            continue
        if not names or names == ('',):
            rejected[topic].append(f'message at {t_ns} ns: no field labels '
                                   f'(layout.dim[0].label empty), {data.size} values')
            continue
        if not fields[topic]:
            fields[topic] = names
        if names != fields[topic] or data.size != len(names):
            rejected[topic].append(f'message at {t_ns} ns: labels {",".join(names)!r}, '
                                   f'{data.size} values')
            continue
        rows[topic].append(data)
        stamps[topic].append(min(max(int(t_ns), 0), INT64_MAX))
    return {t: TopicArray(t, fields[t], np.vstack(rows[t]) if rows[t]
                          else np.zeros((0, len(fields[t]))),
                          np.asarray(stamps[t], dtype=np.int64), rejected[t])
            for t in fields}
