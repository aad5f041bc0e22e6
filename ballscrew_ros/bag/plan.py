"""The recorder's plan, pure Python (no rclpy): which topics it subscribes to, with which reader QoS, the log time
of each message, the run descriptions it collects, and its command line.

The contract topics (:data:`~ballscrew_ros.wire.topics.CONTRACT`) are resolved in the node's namespace, or for
each of ``--axes`` (``x`` → ``/x/joint_states``, …, and the axis's own clock ``/x/clock``); discovery adds the
other topics of one type that appear under the recorded axes (never ``/rosout``, ``/parameter_events`` or action
internals). Of the shared ``/diagnostics`` only the statuses of the recorded axes are kept (``hardware_id`` = an
axis namespace; :func:`hardware_id`). A reader is RELIABLE unless every publisher of its topic offers best effort
only (then it would never match). Log time: on sim time a stamped message's own stamp (the latest simulated time
then advances with it), any other message the latest simulated time received; else the wall-clock receive time, as
``ros2 bag record``.
Each ``run_description`` (JSON) is kept per namespace and node; its ``rate_hz`` is the stamp period of the
stamped topics, ``clock_rate_hz`` that of ``/clock``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ballscrew_ros.bag.writer import CHUNK_BYTES, RUN_DESCRIPTION_KEY, BagWriter
from ballscrew_ros.loop import realtime
from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns
from ballscrew_ros.wire.topics import (
    CLOCK,
    CONTRACT,
    DIAGNOSTICS,
    IGNORED_TOPICS,
    JOINT_STATES,
    RUN_DESCRIPTION,
    TopicSpec,
    relative,
)

DESCRIPTION_DEPTH = 32
"""History of the transient-local ``run_description`` readers: every node of an axis publishes one latched
message on the same topic, and a depth-1 reader keeps only the last that arrived before the callback ran (a bag
twice lost the reference's); 32 holds every node of a graph."""

READER_DEPTH = 10_000
"""History of each recorder reader: 10 s at 1 kHz. DDS fills it from its own (C++) receive threads, so while
Python is starved of CPU the samples wait here instead of being overwritten (the measured cause of drops)."""


def _positive(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0


def reader_depth(spec: TopicSpec) -> int:
    """History depth of the reader of ``spec``."""
    return DESCRIPTION_DEPTH if spec.transient_local else max(spec.depth, READER_DEPTH)


def contract_topics(
    resolve: Callable[[str], str], axes: Sequence[str] | None = None
) -> list[tuple[str, TopicSpec]]:
    """(absolute topic, spec) of the contract: in the node's namespace (``resolve``), or for each of ``axes``
    (``x`` → ``/x/joint_states``, …, and the axis's own clock ``/x/clock``, as a lockstep graph of several axes
    remaps it)."""
    if not axes:
        return [(resolve(spec.name), spec) for spec in CONTRACT]
    out = []
    for ns in axes:
        ns = ns.strip("/")
        if not all(part and part[0].isalpha() and part.replace("_", "").isalnum() for part in ns.split("/")):
            raise ValueError(f"axis namespace must be names of letters, digits and _ joined by '/', got {ns!r}")
        out += [(resolve(f"/{ns}/{spec.name.lstrip('/')}"), spec) for spec in CONTRACT]
    return out


def hardware_id(data: bytes) -> str:
    """The ``hardware_id`` of the first status of a DiagnosticArray (CDR); '' if it has none or is malformed."""
    try:
        offset = 12 + int.from_bytes(data[12:16], "little") + 4  # encapsulation, stamp, frame_id
        offset = (offset + 3) & ~3
        if not int.from_bytes(data[offset : offset + 4], "little"):
            return ""
        offset += 5  # status count, level
        for _ in range(2):  # name, message
            offset = (offset + 3) & ~3
            offset += 4 + int.from_bytes(data[offset : offset + 4], "little")
        offset = (offset + 3) & ~3
        n = int.from_bytes(data[offset : offset + 4], "little")
        return data[offset + 4 : offset + 3 + n].decode() if n else ""
    except (UnicodeDecodeError, ValueError):
        return ""


@dataclass
class Reader:
    """One recorded topic: its ``spec``, the bag ``handle`` it writes to and whether its reader is reliable."""

    spec: TopicSpec
    handle: int
    reliable: bool


class RecordingPlan:
    """What the recorder in ``namespace`` records into ``writer``: the :class:`Reader` of each topic
    (:attr:`readers`), the messages taken (:attr:`received`) and the run descriptions (:attr:`descriptions`)."""

    def __init__(self, writer: BagWriter, namespace: str, axes: Sequence[str] | None, sim_time: bool) -> None:
        self.writer, self.sim_time = writer, sim_time
        self.readers: dict[str, Reader] = {}
        self.received = [0]  # messages taken so far (one cell, bumped by every callback)
        self.sim_now = [0]  # latest simulated time received (ns): the log time of unstamped messages
        self.descriptions: dict[str, dict[str, Any]] = {}
        self.clock_rate: float | None = None  # the plant's clock_rate_hz, from its run_description
        # discovery stays within the recorded axes (other axes of the graph have their own recorders)
        base = namespace.rstrip("/")
        self.prefixes = tuple(f"{base}/{ns.strip('/')}/" for ns in axes) if axes else (base + "/",)
        self.hardware_ids = {prefix.rstrip("/") or "/" for prefix in self.prefixes}  # the axes' namespaces

    def add(self, topic: str, spec: TopicSpec, reliable: bool, handle: int | None = None) -> Reader:
        """The reader of ``topic`` (``handle``: the bag topic to keep writing to when re-subscribing)."""
        if handle is None:
            handle = self.writer.add_topic(
                topic, spec.msgtype, qos=spec.qos(), stamped=spec.stamped, trajectory=spec.trajectory
            )
        self.readers[topic] = reader = Reader(spec, handle, reliable)
        return reader

    def callback(self, topic: str, then: Callable[[bytes], None] | None = None) -> Callable[[bytes], None]:
        """The subscription callback of ``topic``: enqueue the message with its log time, count it, ``then``."""
        put, received, handle = self.writer.put, self.received, self.readers[topic].handle
        log_time = self.log_time(self.readers[topic].spec)
        if topic == DIAGNOSTICS.name:  # the statuses of the recorded axes only (hardware_id = their namespace)
            ids = self.hardware_ids

            def diagnostics(data: bytes) -> None:
                if hardware_id(data) in ids:
                    put(handle, log_time(data), data)
                    received[0] += 1

            return diagnostics
        if then is None:

            def callback(data: bytes) -> None:
                put(handle, log_time(data), data)
                received[0] += 1

            return callback

        def callback_then(data: bytes) -> None:
            put(handle, log_time(data), data)
            received[0] += 1
            then(data)

        return callback_then

    @staticmethod
    def is_description(topic: str) -> bool:
        return relative(topic) == RUN_DESCRIPTION.name

    def log_time(self, spec: TopicSpec) -> Callable[[bytes], int]:
        """The log time of a message of ``spec``: wall-clock receive time, or on sim time its stamp (stamped
        topics; the latest simulated time then advances with it) or the latest simulated time (the others)."""
        if not self.sim_time:
            return lambda _data: time.time_ns()
        sim_now = self.sim_now
        if not spec.stamped:
            return lambda _data: sim_now[0]

        def stamp(data: bytes) -> int:
            t = cdr_stamp_ns(data)
            if t > sim_now[0]:
                sim_now[0] = t
            return t

        return stamp

    def gate_streams(self) -> list[str]:
        """The stamped contract streams, whose publishers the start gate waits for."""
        return [t for t, r in self.readers.items() if r.spec.stamped and r.spec in CONTRACT]

    @staticmethod
    def gate_topics(streams: Sequence[str]) -> list[str]:
        """The ``joint_states`` of each axis: one more subscriber each opens the plants' start gate."""
        return [t for t in streams if relative(t) == JOINT_STATES.name]

    def discoverable(self, topic: str, types: Sequence[str], known: Any) -> bool:
        """Whether a discovered ``topic`` (of ``types``), not among ``known``, is recorded from now on."""
        if topic in known or topic in IGNORED_TOPICS or not topic.startswith(self.prefixes) or len(types) != 1:
            return False
        return not (topic.endswith("/_action/status") or "/_action/" in topic)

    def describe(self, text: str, topic: str) -> bool:
        """A ``run_description`` message on ``topic``; False if it is not JSON (then it is only recorded)."""
        try:
            desc = json.loads(text)
        except json.JSONDecodeError:
            return False
        if isinstance(desc, dict):
            # per topic and node: the x/ and y/ axes each have a "controller" (the namespace is kept with it)
            namespace = topic.rsplit("/", 1)[0] or "/"
            key = f"{namespace}:{desc.get('node', len(self.descriptions))}"
            self.descriptions[key] = {**desc, "namespace": namespace}
            rate = desc.get("rate_hz")
            if _positive(rate):
                self.writer.set_period_all(round(1e9 / rate))
            clock_rate = desc.get("clock_rate_hz", self.clock_rate)
            if _positive(clock_rate):  # the plant's /clock runs at its own rate (set again after set_period_all)
                self.clock_rate = clock_rate
                for reader in self.readers.values():
                    if reader.spec == CLOCK:
                        self.writer.set_period(reader.handle, round(1e9 / clock_rate))
        return True

    def finish(self) -> None:
        """Before closing the bag: the run descriptions into its ``custom_data``."""
        if self.descriptions:
            self.writer.custom_data[RUN_DESCRIPTION_KEY] = json.dumps(list(self.descriptions.values()))


def cannot_write(folder: Path) -> str | None:
    """Why no file can be created in the existing ``folder``, else None: tried, since mode bits do not stop root
    (``os.access`` says yes to root on a read-only mount or in /proc)."""
    try:
        tempfile.TemporaryFile(dir=folder).close()
    except OSError as exc:
        return f"cannot write in {folder}: {exc.strerror}"
    return None


def unwritable(output: Path) -> str | None:
    """Why the bag folder ``output`` cannot be created (its nearest existing parent is no folder, or cannot be
    written in), else None: checked before a recorder starts."""
    parent = output.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is not a folder"
    return cannot_write(parent)


def parse_args(argv: list[str], description: str = "") -> argparse.Namespace:
    """The recorder's command line (README "Recording"); exits with the reason on a bad option."""
    parser = argparse.ArgumentParser(prog="ballscrew_ros recorder", description=description)
    parser.add_argument("-o", "--output", type=Path, nargs="+", default=None, metavar="DIR",
                        help="bag folder to create (must not exist); several: one per run of a session, each "
                        "~/split closes one and opens the next")  # fmt: skip
    parser.add_argument("--no-compress", action="store_true", help="no zstd chunk compression")
    parser.add_argument(
        "--chunk-kib", type=int, default=CHUNK_BYTES // 1024, help="close a chunk at this size (KiB)"
    )
    parser.add_argument(
        "--chunk-seconds", type=float, default=0.5, help="…or after this long (s): the crash-loss bound"
    )
    parser.add_argument("--duration", type=float, default=0.0, help="stop after this many wall seconds (0: never)")
    parser.add_argument("--no-discover", action="store_true", help="record only the contract topics")
    parser.add_argument(
        "--axes",
        nargs="+",
        default=None,
        metavar="NS",
        help="record the contract of each of these namespaced axes (e.g. x y: /x/..., /y/..., clock /x/clock)",
    )
    parser.add_argument(
        "--executor",
        choices=("single", "events"),
        default="events",
        help="rclpy executor: events (EventsExecutor, ~50 µs/message) or single (SingleThreadedExecutor, ~2.5×)",
    )
    parser.add_argument(
        "--gate",
        action="store_true",
        help="start gate: once every stream is matched to a publisher on the recorder's side, add one more "
        "joint_states subscriber per axis (plants with wait_for_subscribers one higher then start only when "
        "nothing of the run can be missed)",
    )
    realtime.Policy.add_arguments(parser, "the receiving threads (default 50 or $BALLSCREW_THREAD_PRIORITY; "
                                  "the disk writer stays normal)")  # fmt: skip
    args = parser.parse_args(argv)
    realtime.Policy.from_arguments(parser, args, realtime.default_priority())
    args.outputs = args.output or [Path(time.strftime("bags/run_%Y%m%d_%H%M%S"))]
    if len(set(args.outputs)) != len(args.outputs):
        parser.error("-o: the bag folders of a session must be distinct")
    for output in args.outputs:
        if output.exists():
            parser.error(f"{output} exists already; a bag is never overwritten")
        problem = unwritable(output)
        if problem:
            print(f"error: -o {output}: {problem}", file=sys.stderr)
            raise SystemExit(2)
    args.output = args.outputs[0]
    if args.chunk_kib < 1:
        parser.error("--chunk-kib must be >= 1")
    if not args.chunk_seconds > 0:
        parser.error("--chunk-seconds must be > 0")
    if args.duration < 0:
        parser.error("--duration must be >= 0")
    return args
