"""rosbag2 bag folder writer (``metadata.yaml`` + ``.mcap``) on rosbags, with bounded crash loss and drop counts.

* Format: rosbags' rosbag2 :class:`~rosbags.rosbag2.Writer` with ``StoragePlugin.MCAP`` and metadata version 9,
  the version ROS 2 Jazzy's rosbag2 writes and reads (``ros2 bag info`` / ``ros2 bag play``). Each channel carries
  its ``ros2msg`` schema (full message definition), so Foxglove / PlotJuggler decode the file on their own.
* Optional zstd chunk compression (``CompressionMode.STORAGE``: the MCAP chunks are compressed, as rosbag2 does).
* Crash loss is bounded: a chunk is closed and flushed to the OS every ``chunk_bytes`` or every ``chunk_seconds``,
  so a SIGKILL loses at most the open chunk; ``ballscrew_ros.bag.recover`` rebuilds a bag from the complete ones.
* Writes happen on a background thread fed by a queue (:meth:`BagWriter.put` only enqueues), so a subscription
  callback never waits for compression or disk.
* Every stamped message's ``header.stamp`` is read from its CDR bytes (no deserialization) and counted per topic:
  stamps are k·T, so the gaps are the messages published but not received (:class:`StampCounter`).
"""

from __future__ import annotations

import itertools
import json
import queue
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns
from ballscrew_ros.wire.cdr import trajectory_stamps

ROSBAG2_VERSION = 9
"""rosbag2 metadata version written: Jazzy's (8 is Iron's; Jazzy reads both)."""

ANSWER_TOPICS = ("torque_command", "controller_state")
"""Stamped with the sample they answer: a gap there can be a sample the controller skipped, not a drop."""

RUN_DESCRIPTION_KEY = "ballscrew_ros.run_description"
RECORDER_STATS_KEY = "ballscrew_ros.recorder_stats"
"""``custom_data`` keys of ``metadata.yaml`` (and the MCAP ``rosbag2`` metadata record) written on close."""

_TYPESTORE: Typestore | None = None


def typestore() -> Typestore:
    """The ROS 2 Jazzy type store (message definitions and RIHS01 hashes of the standard messages)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


@dataclass(slots=True)
class TopicStats:
    """Per-topic counts: ``received`` messages, distinct stamps, and ``missing`` = stamps absent from k·T."""

    topic: str
    received: int = 0
    distinct_stamps: int = 0
    duplicates: int = 0
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None
    period_ns: int | None = None
    expected: int | None = None
    missing: int | None = None


class StampCounter:
    """Counts the k·T stamps of one topic and finds the gaps (messages published but never received)."""

    def __init__(self, topic: str, period_ns: int | None = None, trajectory: bool = False) -> None:
        self.topic = topic
        self.period_ns = period_ns
        self.trajectory = trajectory
        self.stamps: list[int] = []

    def add(self, stamp_ns: int) -> None:
        self.stamps.append(stamp_ns)

    def add_message(self, data: bytes | memoryview) -> None:
        """The stamp of a message, or of each point of a trajectory (stamp + time_from_start)."""
        if self.trajectory:
            self.stamps += trajectory_stamps(bytes(data))
        else:
            self.stamps.append(cdr_stamp_ns(data))

    def stats(self, received: int) -> TopicStats:
        out = TopicStats(self.topic, received=received)
        if not self.stamps:
            return out
        distinct = sorted(set(self.stamps))
        out.distinct_stamps = len(distinct)
        out.duplicates = len(self.stamps) - len(distinct)
        out.first_stamp_ns, out.last_stamp_ns = distinct[0], distinct[-1]
        period = self.period_ns
        if period is None and len(distinct) >= 2:
            diffs = sorted(b - a for a, b in itertools.pairwise(distinct))
            period = diffs[len(diffs) // 2]  # the median spacing is T even with a few gaps
        if period:
            out.period_ns = period
            out.expected = round((distinct[-1] - distinct[0]) / period) + 1
            out.missing = max(0, out.expected - len(distinct))
        return out


@dataclass(slots=True)
class RecordingStats:
    """What a recording got: per-topic stats, totals, wall duration, the largest write-queue backlog."""

    path: str
    topics: dict[str, TopicStats] = field(default_factory=dict)
    messages: int = 0
    bytes: int = 0
    wall_s: float = 0.0
    max_backlog: int = 0

    @property
    def missing(self) -> int:
        return sum(s.missing or 0 for s in self.topics.values())

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["missing"] = self.missing
        return out

    def summary(self) -> str:
        size = f"{self.bytes / 1e6:.2f} MB"
        lines = [f"recorded {self.messages} messages ({size}) in {self.wall_s:.1f} s to {self.path}"]
        for s in self.topics.values():
            gap = "" if s.missing is None else f", expected {s.expected}, missing {s.missing}"
            lines.append(f"  {s.topic}: received {s.received}{gap}")
        answers = sum(s.missing or 0 for t, s in self.topics.items() if t.rsplit("/", 1)[-1] in ANSWER_TOPICS)
        lines.append(f"drops: {self.missing} (largest write backlog {self.max_backlog} messages)")
        if answers:
            lines.append(
                f"  of which {answers} in {'/'.join(ANSWER_TOPICS)}: samples the controller may not have answered "
                "(compare the plant's watchdog count) - the source streams' gaps are the recorder's drops"
            )
        return "\n".join(lines)


class _ChunkedMcap(McapWriter):
    """rosbags' MCAP storage with a smaller chunk bound and a flush after every chunk (crash-safe chunks)."""

    chunk_bytes = 256 * 1024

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


_STOP = object()


class BagWriter:
    """Write raw CDR messages to a new rosbag2 MCAP bag folder ``path``; use as a context manager.

    ``add_topic`` registers a topic (standard Jazzy types, or pass ``msgdef``/``rihs01``); ``put`` enqueues one
    serialized message with its log time (ns) and returns at once; ``close`` drains the queue, finalizes the bag
    (summary, ``metadata.yaml``) and returns the :class:`RecordingStats`. ``threaded=False`` writes synchronously.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        compress: bool = True,
        chunk_bytes: int = 256 * 1024,
        chunk_seconds: float = 0.5,
        threaded: bool = True,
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
        self.chunk_seconds = chunk_seconds
        self._lock = threading.Lock()
        self._connections: list[Connection] = []
        self._counters: list[StampCounter | None] = []
        self._received: list[int] = []
        self.custom_data: dict[str, str] = {}
        self._bytes = 0
        self._max_backlog = 0
        self._t0 = time.monotonic()
        self._last_chunk = self._t0
        self._closed = False
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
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
        """Enqueue one serialized CDR message (thread-safe, returns at once)."""
        if self._error is not None:
            raise RuntimeError(f"bag writer failed: {self._error}") from self._error
        if self._thread is None:
            with self._lock:
                self._write(handle, log_time_ns, data)
                self._maybe_close_chunk()
        else:
            self._queue.put((handle, log_time_ns, data))

    def _write(self, handle: int, log_time_ns: int, data: bytes) -> None:
        self._writer.write(self._connections[handle], log_time_ns, data)
        self._received[handle] += 1
        self._bytes += len(data)
        counter = self._counters[handle]
        if counter is not None:
            counter.add_message(data)

    def _maybe_close_chunk(self) -> None:
        now = time.monotonic()
        if now - self._last_chunk >= self.chunk_seconds:
            self._last_chunk = now
            if self._storage.has_messages():
                self._storage.close_chunk()

    def _run(self) -> None:
        get = self._queue.get
        while True:
            try:
                item = get(timeout=self.chunk_seconds / 2)
            except queue.Empty:
                with self._lock:
                    self._maybe_close_chunk()
                continue
            if item is _STOP:
                return
            try:
                with self._lock:
                    backlog = self._queue.qsize()
                    if backlog > self._max_backlog:
                        self._max_backlog = backlog
                    self._write(*item)
                    while backlog > 0:  # drain what is there under one lock
                        nxt = get()
                        if nxt is _STOP:
                            self._queue.put(_STOP)
                            break
                        self._write(*nxt)
                        backlog -= 1
                    self._maybe_close_chunk()
            except BaseException as exc:  # surface in put()/close(), never die silently
                self._error = exc
                return

    # --- finishing ----------------------------------------------------------------------------------------
    def stats(self) -> RecordingStats:
        out = RecordingStats(str(self.path), bytes=self._bytes, max_backlog=self._max_backlog)
        for conn, counter, received in zip(self._connections, self._counters, self._received, strict=True):
            out.topics[conn.topic] = counter.stats(received) if counter else TopicStats(conn.topic, received)
        out.messages = sum(self._received)
        out.wall_s = time.monotonic() - self._t0
        return out

    def close(self) -> RecordingStats:
        """Drain the queue, finalize the bag (MCAP summary + ``metadata.yaml``) and return the stats."""
        if self._closed:
            raise RuntimeError(f"bag {self.path} is closed already")
        self._closed = True
        if self._thread is not None:
            self._queue.put(_STOP)
            self._thread.join()
        stats = self.stats()
        with self._lock:
            for key, value in self.custom_data.items():
                self._writer.set_custom_data(key, value)
            self._writer.set_custom_data(RECORDER_STATS_KEY, json.dumps(stats.as_dict()))
            self._writer.close()
        if self._error is not None:
            raise RuntimeError(f"bag writer failed: {self._error}") from self._error
        return stats

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        if not self._closed:
            self.close()
