"""``recorder`` node: every topic of the axis graph, as serialized bytes, into a rosbag2 MCAP bag folder.

Raw subscriptions (``raw=True``): the CDR bytes DDS delivered go to :class:`~ballscrew_ros.bag.BagWriter`
unchanged (never re-serialized). Log time: on sim time (``use_sim_time``, the default, as every node of the graph)
a stamped message's own stamp (its simulated time), any other message the latest simulated time received, so
``ros2 bag play --clock`` replays a clock that matches the data; with ``-p use_sim_time:=false`` the wall-clock
receive time, as ``ros2 bag record`` does. The callbacks only enqueue; compression and disk writes run on the
writer thread, which stays at normal priority while the receiving threads run SCHED_FIFO (``--thread-priority``,
as the loop nodes' ``thread_priority``). The contract topics (README "Topic
contract", resolved in the node's namespace) are subscribed at start; other topics that appear in the namespace
(e.g. the plant's ``diagnostics``) are added when discovered (every second). Readers are RELIABLE (best effort
if a publisher offers only that) with a 10 000-deep history, spun by rclpy's EventsExecutor; on a stop request
the samples still in flight are drained before the bag is closed (benchmarks/recorder_load.py for the figures).

The run description is recorded as the latched ``run_description`` topic (every publisher's message) and, on
close, copied into ``metadata.yaml`` ``custom_data`` (``ballscrew_ros.run_description``). Drops: the k·T stamps
of the stamped topics are counted; the report (received, expected, missing per topic) is logged on shutdown and
stored as ``custom_data`` ``ballscrew_ros.recorder_stats``. SIGINT/SIGTERM finalize the bag; after a SIGKILL,
``python -m ballscrew_ros bag recover DIR``.

Usage: ``python -m ballscrew_ros recorder -o DIR [--no-compress] [--chunk-kib N] [--chunk-seconds S]
[--duration S] [--no-discover] [--executor events|single] [--axes NS ...] [--thread-priority P]
[--cpu-affinity CPU ...] [--lock-memory] [--ros-args -r __ns:=/x]``.
``--axes x y`` records several namespaced axes of one graph into one bag (the §7 circle: ``/x/…``, ``/y/…``).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from ballscrew_ros.bag.writer import RUN_DESCRIPTION_KEY, BagWriter, RecordingStats
from ballscrew_ros.loop import realtime
from ballscrew_ros.nodes.common import LoopProcess, StopFlag, run_node, sim_time_by_default
from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns
from ballscrew_ros.wire.topics import (
    CLOCK,
    CONTRACT,
    IGNORED_TOPICS,
    JOINT_STATES,
    RUN_DESCRIPTION,
    TopicSpec,
    relative,
)


def _positive(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0


def _message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name``; ValueError if it is not importable."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"message type {msgtype!r} is not importable here") from None


DESCRIPTION_DEPTH = 32
"""History of the transient-local ``run_description`` readers: every node of an axis publishes one latched
message on the same topic, and a depth-1 reader keeps only the last that arrived before the callback ran (a bag
twice lost the reference's); 32 holds every node of a graph."""

READER_DEPTH = 10_000
"""History of each recorder reader: 10 s at 1 kHz. DDS fills it from its own (C++) receive threads, so while
Python is starved of CPU the samples wait here instead of being overwritten (the measured cause of drops)."""


def _qos(spec: TopicSpec) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=DESCRIPTION_DEPTH if spec.transient_local else max(spec.depth, READER_DEPTH),
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
    )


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


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="ballscrew_ros recorder", description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output", type=Path, default=None, help="bag folder to create (must not exist)")
    parser.add_argument("--no-compress", action="store_true", help="no zstd chunk compression")
    parser.add_argument("--chunk-kib", type=int, default=256, help="close a chunk at this size (KiB)")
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
    realtime.add_arguments(parser, "the receiving threads (default 50 or $BALLSCREW_THREAD_PRIORITY; the disk "
                           "writer stays normal)")  # fmt: skip
    args = parser.parse_args(argv)
    realtime.policy_from_arguments(parser, args, realtime.default_priority())
    if args.output is None:
        args.output = Path(time.strftime("bags/run_%Y%m%d_%H%M%S"))
    if args.output.exists():
        parser.error(f"{args.output} exists already; a bag is never overwritten")
    if args.chunk_kib < 1:
        parser.error("--chunk-kib must be >= 1")
    if not args.chunk_seconds > 0:
        parser.error("--chunk-seconds must be > 0")
    if args.duration < 0:
        parser.error("--duration must be >= 0")
    return args


class RecorderNode(Node):
    """Subscribes raw to the graph and feeds a :class:`BagWriter`; ``close()`` finalizes and reports."""

    def __init__(self, stop: StopFlag, args: argparse.Namespace) -> None:
        super().__init__("recorder")
        sim_time_by_default(self)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self._sim_now = [0]  # latest simulated time received (ns): the log time of unstamped messages
        self.stop = stop
        self.exit_code = 0
        args.output.parent.mkdir(parents=True, exist_ok=True)
        self.writer = BagWriter(
            args.output,
            compress=not args.no_compress,
            chunk_bytes=args.chunk_kib * 1024,
            chunk_seconds=args.chunk_seconds,
        )
        self.stats: RecordingStats | None = None
        self._subs: dict[str, Any] = {}
        self._received = [0]  # messages taken so far (one cell, bumped by every callback)
        self._specs: dict[str, tuple[TopicSpec, int, ReliabilityPolicy]] = {}
        self._descriptions: dict[str, dict[str, Any]] = {}
        self._clock_rate: float | None = None  # the plant's clock_rate_hz, from its run_description
        # discovery stays within the recorded axes (other axes of the graph have their own recorders)
        base = self.get_namespace().rstrip("/")
        self._prefixes = tuple(f"{base}/{ns.strip('/')}/" for ns in args.axes) if args.axes else (base + "/",)
        for topic, spec in contract_topics(self.resolve_topic_name, args.axes):
            self._subscribe(topic, spec)
        steady = RclpyClock(clock_type=ClockType.STEADY_TIME)  # sim time may not run yet (or ever)
        if not args.no_discover:
            self.create_timer(1.0, self._discover, clock=steady)
        self._gates: list[Any] = []
        if args.gate:
            self._gate_timer = self.create_timer(0.02, self._open_gate, clock=steady)
        if args.duration > 0:
            self.create_timer(args.duration, lambda: self.stop.set(), clock=steady)
        values = {
            "thread_priority": args.thread_priority,
            "cpu_affinity": args.cpu_affinity,
            "lock_memory": args.lock_memory,
        }
        writer_tid = self.writer.thread_id
        self.loop = LoopProcess(self, values, exclude=[writer_tid] if writer_tid else [])
        self.get_logger().info(
            f"recording {sorted(self._subs)} to {args.output}; log time = "
            f"{'message stamps (sim time)' if self.sim_time else 'wall-clock receive time'}; "
            f"disk writer thread {writer_tid} at normal priority"
        )

    def _subscribe(self, topic: str, spec: TopicSpec, handle: int | None = None) -> None:
        """Raw subscription to ``topic``; reliable unless a publisher offers only best effort (then it would
        never match). ``handle``: the bag topic to keep writing to when re-subscribing."""
        cls = _message_class(spec.msgtype)
        qos = _qos(spec)
        if self._best_effort_only(topic):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if handle is None:
            handle = self.writer.add_topic(
                topic, spec.msgtype, qos=spec.qos(), stamped=spec.stamped, trajectory=spec.trajectory
            )
        put = self.writer.put
        received = self._received
        log_time = self._log_time(spec)
        if relative(topic) == RUN_DESCRIPTION.name:

            def callback(data: bytes) -> None:
                put(handle, log_time(data), data)
                received[0] += 1
                self._on_description(data, topic)

        else:

            def callback(data: bytes) -> None:
                put(handle, log_time(data), data)
                received[0] += 1

        self._subs[topic] = self.create_subscription(cls, topic, callback, qos, raw=True)
        self._specs[topic] = (spec, handle, qos.reliability)

    def _log_time(self, spec: TopicSpec) -> Callable[[bytes], int]:
        """The log time of a message of ``spec``: wall-clock receive time, or on sim time its stamp (stamped
        topics; the latest simulated time then advances with it) or the latest simulated time (the others)."""
        if not self.sim_time:
            return lambda _data: time.time_ns()
        sim_now = self._sim_now
        if not spec.stamped:
            return lambda _data: sim_now[0]

        def stamp(data: bytes) -> int:
            t = cdr_stamp_ns(data)
            if t > sim_now[0]:
                sim_now[0] = t
            return t

        return stamp

    def _open_gate(self) -> None:
        """Once every stamped stream has a matched publisher *on this side* (DDS matches a writer to a reader
        and the reader to the writer separately; a volatile reader that matches late misses the first samples,
        as a bag once did), subscribe once more to each axis's joint_states: the plants' start gate."""
        streams = [t for t, (spec, _, _) in self._specs.items() if spec.stamped and spec in CONTRACT]
        if not all(self._subs[t].get_publisher_count() >= 1 for t in streams):
            return
        self._gate_timer.cancel()
        from sensor_msgs.msg import JointState

        gate_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        for t in streams:
            if relative(t) == JOINT_STATES.name:
                self._gates.append(self.create_subscription(JointState, t, lambda _d: None, gate_qos, raw=True))
        self.get_logger().info(f"start gate open: {len(self._gates)} axis/axes matched")

    def _best_effort_only(self, topic: str) -> bool:
        offered = self.get_publishers_info_by_topic(topic)
        return bool(offered) and all(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)

    def _on_description(self, data: bytes, topic: str) -> None:
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import String

        text = deserialize_message(data, String).data
        try:
            desc = json.loads(text)
        except json.JSONDecodeError:
            self.get_logger().warning("run_description is not JSON; recorded as is")
            return
        if isinstance(desc, dict):
            # per topic and node: the x/ and y/ axes each have a "controller" (the namespace is kept with it)
            namespace = topic.rsplit("/", 1)[0] or "/"
            self._descriptions[f"{namespace}:{desc.get('node', len(self._descriptions))}"] = {
                **desc,
                "namespace": namespace,
            }
            rate = desc.get("rate_hz")
            if _positive(rate):
                self.writer.set_period_all(round(1e9 / rate))
            clock_rate = desc.get("clock_rate_hz", self._clock_rate)
            if _positive(clock_rate):  # the plant's /clock runs at its own rate (set again after set_period_all)
                self._clock_rate = clock_rate
                for spec, handle, _ in self._specs.values():
                    if spec == CLOCK:
                        self.writer.set_period(handle, round(1e9 / clock_rate))

    def _discover(self) -> None:
        for topic, (spec, handle, reliability) in list(self._specs.items()):
            if reliability == ReliabilityPolicy.RELIABLE and self._best_effort_only(topic):
                self.get_logger().info(f"{topic} is published best-effort: re-subscribing best-effort")
                self.destroy_subscription(self._subs[topic])
                self._subscribe(topic, spec, handle)
        for topic, types in self.get_topic_names_and_types():
            if (
                topic in self._subs
                or topic in IGNORED_TOPICS
                or not topic.startswith(self._prefixes)
                or len(types) != 1
            ):
                continue
            if topic.endswith("/_action/status") or "/_action/" in topic:
                continue
            try:
                self._subscribe(topic, TopicSpec(topic, types[0], stamped=False, depth=100))
            except ValueError as exc:
                self.get_logger().warning(f"not recording {topic}: {exc}")
                self._subs[topic] = None
                continue
            self.get_logger().info(f"discovered {topic} ({types[0]}), recording it")

    def drain(self, quiet: float = 0.25, limit: float = 30.0) -> None:
        """Take what DDS still holds for us after the stop request: spin until ``quiet`` s pass without a
        message (at most ``limit`` s), so a recorder that lagged behind under CPU load loses nothing."""
        from rclpy.executors import SingleThreadedExecutor

        if not self.context.ok():
            return
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        last, t_end = self._received[0], time.monotonic() + limit
        t_quiet = time.monotonic() + quiet
        try:
            while time.monotonic() < min(t_end, t_quiet):
                executor.spin_once(timeout_sec=0.02)
                if self._received[0] != last:
                    last, t_quiet = self._received[0], time.monotonic() + quiet
        finally:
            executor.remove_node(self)
            executor.shutdown(timeout_sec=1.0)

    def close(self) -> None:
        """Drain what is still in flight, stop the subscriptions, finalize the bag, log the drop report."""
        if self.stats is not None:
            return
        self.drain()
        for sub in self._subs.values():
            if sub is not None:
                self.destroy_subscription(sub)
        if self._descriptions:
            self.writer.custom_data[RUN_DESCRIPTION_KEY] = json.dumps(list(self._descriptions.values()))
        self.stats = self.writer.close()
        print(self.stats.summary(), file=sys.stderr, flush=True)
        if self.stats.missing:
            self.get_logger().warning(f"{self.stats.missing} messages published but not received")


def _spin(kind: str) -> Callable[[Node, StopFlag], None]:
    """Spin on rclpy's EventsExecutor (``events``) or SingleThreadedExecutor (``single``) until stopped."""

    def spin(node: Node, stop: StopFlag) -> None:
        from rclpy.executors import SingleThreadedExecutor

        if kind == "events":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor(context=node.context)
        else:
            executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        try:
            while not stop.is_set() and node.context.ok():
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.remove_node(node)
            executor.shutdown(timeout_sec=1.0)

    return spin


def main(args: list[str] | None = None) -> int:
    """Record until SIGINT/SIGTERM (or ``--duration``), then drain, finalize and report; exit 0 if finalized."""
    argv = list(sys.argv[1:] if args is None else args)
    options = parse_args(remove_ros_args(["recorder", *argv])[1:])
    return run_node(lambda stop: RecorderNode(stop, options), argv, _spin(options.executor))


if __name__ == "__main__":
    raise SystemExit(main())
