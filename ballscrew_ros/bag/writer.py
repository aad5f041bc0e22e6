"""rosbag2 bag folder writer (``metadata.yaml`` + ``.mcap``) on rosbags, with bounded crash loss and drop counts.

* Format: rosbags' rosbag2 :class:`~rosbags.rosbag2.Writer` with ``StoragePlugin.MCAP`` and metadata version 9,
  the version ROS 2 Jazzy's rosbag2 writes and reads (``ros2 bag info`` / ``ros2 bag play``). Each channel carries
  its ``ros2msg`` schema (full message definition), so Foxglove / PlotJuggler decode the file on their own.
* Optional zstd chunk compression (``CompressionMode.STORAGE``: the MCAP chunks are compressed, as rosbag2 does).
* Crash loss is bounded: a chunk is closed and flushed to the OS every ``chunk_bytes`` or every ``chunk_seconds``,
  so a SIGKILL loses at most the open chunk; ``ballscrew_ros.bag.recover`` rebuilds a bag from the complete ones.
* The writer holds the folder's lock (:mod:`ballscrew_ros.bag.lock`) for its life: ``bag recover`` refuses it.
* A failed write (a full disk) ends the recording, not the process: the file is cut back to its last complete
  chunk, the disk-full reserve freed, and :meth:`BagWriter.close` closes the bag there (``stats.error``).
* Writes happen on a background thread fed by a queue (:meth:`BagWriter.put` only enqueues), so a subscription
  callback never waits for compression or disk.
* Every stamped message's ``header.stamp`` is read from its CDR bytes (no deserialization) and counted per topic
  from k = 0 (:mod:`ballscrew_ros.bag.stats`).
"""

from __future__ import annotations

import contextlib
import json
import queue
import shutil
import threading
import time
from collections import defaultdict
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import Any, ClassVar

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.lock import BagLock
from ballscrew_ros.bag.stats import RecordingStats, StampCounter, TopicStats

ROSBAG2_VERSION = 9
"""rosbag2 metadata version written: Jazzy's (8 is Iron's; Jazzy reads both)."""

RUN_DESCRIPTION_KEY = "ballscrew_ros.run_description"
RECORDER_STATS_KEY = "ballscrew_ros.recorder_stats"
"""``custom_data`` keys of ``metadata.yaml`` (and the MCAP ``rosbag2`` metadata record) written on close."""

CHUNK_BYTES = 256 * 1024
"""Bytes at which a chunk of a bag is closed and flushed (``--chunk-kib``): what a crash can lose at most."""

DISK_RESERVE = 256 * 1024
"""Bytes of the disk-full reserve (a recorder's): what closing the bag needs after a write failed for lack of
space — schemas, channels, the metadata record, ``metadata.yaml`` — plus :data:`RESERVE_PER_CHUNK` per chunk."""
RESERVE_PER_CHUNK = 256
"""Reserve per complete chunk: its chunk index in the summary (about 150 bytes with 7 channels)."""

_TYPESTORE: Typestore | None = None


def typestore() -> Typestore:
    """The ROS 2 Jazzy type store (message definitions and RIHS01 hashes of the standard messages)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def describe_error(exc: BaseException, path: Path) -> str:
    """One line for a failed write: the OS's reason and the file (``No space left on device writing …``)."""
    if isinstance(exc, OSError):
        return f"{exc.strerror or exc} writing {getattr(exc, 'filename', None) or path}"
    return f"{type(exc).__name__}: {exc} writing {path}"


class _ChunkedMcap(McapWriter):
    """rosbags' MCAP storage with a smaller chunk bound and a flush after every chunk (crash-safe chunks)."""

    chunk_bytes = CHUNK_BYTES

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        super().write(connection, timestamp, data)
        if self.chunk.bio.tell() >= self.chunk_bytes:
            self.close_chunk()

    def close_chunk(self) -> None:
        super().close_chunk()
        self.bio.flush()

    def has_messages(self) -> bool:
        return bool(self.chunk.msgs)


class _Rosbag2Writer(Writer):
    STORAGE_PLUGINS: ClassVar = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _ChunkedMcap}


@dataclass(frozen=True, slots=True)
class _Mark:
    """Everything a bag counts, as of the end of its last complete chunk (the file offset after it)."""

    offset: int
    chunks: int
    channel_stats: dict[int, int]
    time_range: tuple[int, int]
    counts: dict[int, int]
    timestamps: tuple[int, int]
    received: list[int]
    stamps: list[int]
    bytes: int


_STOP = object()


class BagWriter:
    """Write raw CDR messages to a new rosbag2 MCAP bag folder ``path``; use as a context manager.

    ``add_topic`` registers a topic (standard Jazzy types, or pass ``msgdef``/``rihs01``); ``put`` enqueues one
    serialized message with its log time (ns) and returns at once; ``close`` drains the queue, finalizes the bag
    (summary, ``metadata.yaml``) and returns the :class:`RecordingStats`. ``threaded=False`` writes synchronously.
    ``reserve``: keep the disk-full reserve (:data:`DISK_RESERVE`; a recorder does); ``wall_clock=False``: the
    stats carry no wall duration (a bag rebuilt from another, whose recording time this writer does not know).
    After a failed write :attr:`error` says why; later messages are discarded (counted) and ``close`` closes the
    bag at its last complete chunk.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        compress: bool = True,
        chunk_bytes: int = CHUNK_BYTES,
        chunk_seconds: float = 0.5,
        threaded: bool = True,
        reserve: bool = False,
        wall_clock: bool = True,
    ) -> None:
        if chunk_bytes < 1024:
            raise ValueError(f"chunk_bytes must be >= 1024, got {chunk_bytes}")
        if not chunk_seconds > 0.0:
            raise ValueError(f"chunk_seconds must be > 0, got {chunk_seconds}")
        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f"{self.path} exists already; a bag is never overwritten")
        self._writer = _Rosbag2Writer(self.path, version=ROSBAG2_VERSION, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        storage = self._writer.storage
        assert isinstance(storage, _ChunkedMcap)
        storage.chunk_bytes = chunk_bytes
        self._storage = storage
        try:
            self._bag_lock = BagLock(self.path, "recording", DISK_RESERVE if reserve else 0)
            storage.bio.flush()  # the MCAP header on disk: the first complete prefix
        except OSError:
            with contextlib.suppress(OSError):
                self._writer.abort()
            shutil.rmtree(self.path, ignore_errors=True)  # created just now (it did not exist)
            raise
        self._reserve = reserve
        self.chunk_seconds = chunk_seconds
        self.wall_clock = wall_clock
        self._lock = threading.Lock()
        self._connections: list[Connection] = []
        self._counters: list[StampCounter | None] = []
        self._received: list[int] = []
        self.custom_data: dict[str, str] = {}
        self.error: str | None = None
        self.finalized = False
        self._discarded = 0
        self._bytes = 0
        self._max_backlog = 0
        self._t0 = time.monotonic()
        self._last_chunk = self._t0
        self._closed = False
        self._mark = self._take_mark()
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        if threaded:
            self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
            self._thread.start()

    @property
    def thread_id(self) -> int | None:
        """Kernel thread id of the writer thread (None if unthreaded)."""
        return self._thread.native_id if self._thread is not None else None

    # --- registration -------------------------------------------------------------------------------------
    def add_topic(
        self,
        topic: str,
        msgtype: str,
        *,
        qos: Qos | None = None,
        stamped: bool = False,
        trajectory: bool = False,
        period_ns: int | None = None,
        msgdef: str | None = None,
        rihs01: str | None = None,
    ) -> int:
        """Register ``topic`` of ``msgtype``; returns the handle for :meth:`put`. ``stamped``: count k·T gaps;
        ``trajectory``: of the messages' points (a JointTrajectory of one point per sample)."""
        if msgdef is None:
            store = typestore()
            if msgtype not in store.fielddefs:
                raise ValueError(f"message type {msgtype!r} is not a ROS 2 Jazzy type known to rosbags")
        with self._lock:
            connection = self._writer.add_connection(
                topic,
                msgtype,
                typestore=typestore() if msgdef is None else None,
                msgdef=msgdef,
                rihs01=rihs01,
                offered_qos_profiles=[qos] if qos is not None else [],
            )
            self._connections.append(connection)
            self._counters.append(StampCounter(topic, period_ns, trajectory) if stamped else None)
            self._received.append(0)
            return len(self._connections) - 1

    def set_period_all(self, period_ns: int) -> None:
        """Tell the gap counters of the stamped topics the sample period T (else the median spacing is used)."""
        with self._lock:
            for counter in self._counters:
                if counter is not None:
                    counter.period_ns = int(period_ns)

    def set_period(self, handle: int, period_ns: int) -> None:
        """The stamp period of one stamped topic (``/clock`` runs slower than the samples)."""
        with self._lock:
            counter = self._counters[handle]
            if counter is not None:
                counter.period_ns = int(period_ns)

    # --- writing ------------------------------------------------------------------------------------------
    def put(self, handle: int, log_time_ns: int, data: bytes) -> None:
        """Enqueue one serialized CDR message (thread-safe, returns at once); discarded after a failed write."""
        if self.error is not None:
            self._discarded += 1
        elif self._thread is None:
            with self._lock:
                self._guarded(self._write, handle, log_time_ns, data)
                self._guarded(self._maybe_close_chunk)
        else:
            self._queue.put((handle, log_time_ns, data))

    def _guarded(self, step: Any, *args: Any) -> None:
        """``step(*args)`` under the lock; a failure ends the recording at the last complete chunk."""
        if self.error is not None:
            self._discarded += bool(args)
            return
        try:
            step(*args)
        except Exception as exc:  # a full disk, an I/O error: the bag is cut back, never the process killed
            self._fail(exc)

    def _write(self, handle: int, log_time_ns: int, data: bytes) -> None:
        self._writer.write(self._connections[handle], log_time_ns, data)
        self._received[handle] += 1
        self._bytes += len(data)
        counter = self._counters[handle]
        if counter is not None:
            counter.add_message(data)
        if len(self._storage.chunks) != self._mark.chunks:  # this message closed a chunk
            self._mark = self._take_mark()

    def _maybe_close_chunk(self) -> None:
        now = time.monotonic()
        if now - self._last_chunk >= self.chunk_seconds:
            self._last_chunk = now
            if self._storage.has_messages():
                self._storage.close_chunk()
                self._mark = self._take_mark()

    def _take_mark(self) -> _Mark:
        """The state after the last complete chunk; grows the disk-full reserve with the summary it needs."""
        st, w = self._storage, self._writer
        mark = _Mark(st.bio.tell(), len(st.chunks), dict(st.channel_stats),
                     (st.message_start_time, st.message_end_time), dict(w.counts),
                     (w.min_timestamp, w.max_timestamp), list(self._received),
                     [len(c.stamps) if c else 0 for c in self._counters], self._bytes)  # fmt: skip
        self._mark = mark
        if self._reserve:
            need = DISK_RESERVE + RESERVE_PER_CHUNK * len(st.chunks)
            if need > self._bag_lock.reserved:
                self._bag_lock.grow(need + 64 * RESERVE_PER_CHUNK)  # OSError on a full disk: ends at this mark
        return mark

    def _fail(self, exc: BaseException) -> None:
        """Record why, cut the file back to the last complete chunk, give the reserve back to the disk."""
        if self.error is None:
            self.error = describe_error(exc, self._storage.path)
        self._rollback()
        self._bag_lock.free_reserve()

    def _rollback(self) -> None:
        st, w, m = self._storage, self._writer, self._mark
        with contextlib.suppress(Exception):
            st.bio.close()  # may still flush part of its buffer: cut below
        try:
            st.bio = st.path.open("r+b")
            st.bio.truncate(m.offset)
            st.bio.seek(m.offset)
        except OSError:
            st.bio = BytesIO()  # nothing more reaches the file; close() leaves it as it is
        del st.chunks[m.chunks :]
        st.channel_stats = {cid: m.channel_stats.get(cid, 0) for cid in st.channel_stats}
        st.message_start_time, st.message_end_time = m.time_range
        st.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
        w.counts = {cid: m.counts.get(cid, 0) for cid in w.counts}
        w.min_timestamp, w.max_timestamp = m.timestamps
        self._received = m.received + [0] * (len(self._received) - len(m.received))
        for counter, n in zip(self._counters, m.stamps + [0] * len(self._counters), strict=False):
            if counter is not None:
                del counter.stamps[n:]
        self._bytes = m.bytes

    def _run(self) -> None:
        get = self._queue.get
        while True:
            try:
                item = get(timeout=self.chunk_seconds / 2)
            except queue.Empty:
                with self._lock:
                    self._guarded(self._maybe_close_chunk)
                continue
            if item is _STOP:
                return
            with self._lock:
                backlog = self._queue.qsize()
                self._max_backlog = max(self._max_backlog, backlog)
                self._guarded(self._write, *item)
                while backlog > 0:  # drain what is there under one lock
                    nxt = get()
                    if nxt is _STOP:
                        self._queue.put(_STOP)
                        break
                    self._guarded(self._write, *nxt)
                    backlog -= 1
                self._guarded(self._maybe_close_chunk)

    # --- finishing ----------------------------------------------------------------------------------------
    def stats(self) -> RecordingStats:
        wall = time.monotonic() - self._t0 if self.wall_clock else None
        out = RecordingStats(str(self.path), bytes=self._bytes, max_backlog=self._max_backlog, wall_s=wall,
                             error=self.error, discarded=self._discarded)  # fmt: skip
        for conn, counter, received in zip(self._connections, self._counters, self._received, strict=True):
            out.topics[conn.topic] = counter.stats(received) if counter else TopicStats(conn.topic, received)
        out.messages = sum(self._received)
        return out

    def close(self, check: bool = True) -> RecordingStats:
        """Drain the queue, finalize the bag (MCAP summary + ``metadata.yaml``) and return the stats. After a
        failed write the bag is closed at its last complete chunk; ``check`` then raises BagError (else the
        reason is in ``stats.error``, and ``finalized`` says whether the summary and metadata could be written)."""
        if self._closed:
            raise RuntimeError(f"bag {self.path} is closed already")
        self._closed = True
        if self._thread is not None:
            self._queue.put(_STOP)
            self._thread.join()
        with self._lock:
            while not self._queue.empty():  # what the thread left after a failed write
                self._discarded += self._queue.get_nowait() is not _STOP
            stats = self._finalize()
        self._bag_lock.release()
        if check and self.error is not None:
            raise BagError(f"{self.error}; the bag {self.path} is incomplete")
        return stats

    def _finalize(self) -> RecordingStats:
        """Summary and ``metadata.yaml``; once more from the last complete chunk with the reserve freed if that
        fails; if that fails too, the file is left cut at its last complete chunk (``bag recover`` reads it)."""
        for attempt in range(2):
            stats = self.stats()
            try:
                for key, value in {**self.custom_data, RECORDER_STATS_KEY: json.dumps(stats.as_dict())}.items():
                    self._writer.set_custom_data(key, value)
                self._writer.close()
                self.finalized = True
                return stats
            except Exception as exc:
                if self._writer.storage is None:  # the .mcap is whole, only metadata.yaml failed
                    self.error = self.error or describe_error(exc, self._writer.metapath)
                    self._writer.metapath.with_suffix(".yaml.tmp").unlink(missing_ok=True)
                    return self.stats()
                self._fail(exc)
                if attempt:
                    with contextlib.suppress(Exception):
                        self._storage.bio.close()
                    self._writer.metapath.with_suffix(".yaml.tmp").unlink(missing_ok=True)
        return self.stats()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        if not self._closed:
            self.close(check=exc[0] is None)
