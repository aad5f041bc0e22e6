"""``recorder`` node: every topic of the axis graph, as serialized bytes, into a rosbag2 MCAP bag folder.

Raw subscriptions: the CDR bytes DDS delivered go to :class:`~ballscrew_ros.bag.BagWriter` unchanged, along the
plan of :mod:`ballscrew_ros.bag.plan` (topics, reader QoS, log time: on sim time, the default, the messages' own
stamps, so ``ros2 bag play --clock`` replays a clock that matches the data). The callbacks only enqueue;
compression and disk writes run on the writer thread, at normal priority while the receiving threads run
SCHED_FIFO (``--thread-priority``). ``/diagnostics`` is recorded with the statuses of the recorded axes only
(``hardware_id``). Topics that appear later are added when discovered (every second). On a stop request the samples
still in flight are drained before the bag is closed (benchmarks/recorder_load.py). The latched ``run_description``
messages are recorded and, on close, copied into ``metadata.yaml`` ``custom_data``
(``ballscrew_ros.run_description``); the drop report (received, expected, missing per topic, from k = 0) is logged
at INFO (``--ros-args --log-level warn``, ``bringup --quiet``: not shown), at WARN if samples are missing or the
recording stopped early, and stored as ``ballscrew_ros.recorder_stats``. SIGINT/SIGTERM finalize the bag; after a
SIGKILL, ``python -m ballscrew_ros bag recover DIR`` (refused while the recorder is alive). A
failed write (a full disk) stops the recorder: the bag is closed at its last complete chunk, one ``error:`` line,
exit code 1. An output folder that cannot be created is refused before anything starts. Usage: ``python -m
ballscrew_ros recorder -o DIR [--axes NS ...] [--gate] … [--ros-args -r __ns:=/x]`` (``--help``); ``--axes x y``
records several namespaced axes of one graph into one bag (the §7 circle). ``-o A B C`` records a session of
runs through one graph, one bag each: ``~/split`` (std_srvs/Trigger, the manager's ``runs`` call it between runs)
takes what is pending into the current bag, finalizes it and opens the next.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from ballscrew_ros.bag.plan import RecordingPlan, contract_topics, parse_args, reader_depth
from ballscrew_ros.bag.stats import RecordingStats
from ballscrew_ros.bag.writer import BagWriter, describe_error
from ballscrew_ros.loop import realtime
from ballscrew_ros.nodes.common import LoopProcess, sim_time_by_default
from ballscrew_ros.nodes.parameters import check_overrides
from ballscrew_ros.nodes.spin import StopFlag, make_executor, rcl_message, run_node, unknown_ros_args
from ballscrew_ros.wire.topics import DIAGNOSTICS, TopicSpec


def _message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name``; ValueError if it is not importable."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"message type {msgtype!r} is not importable here") from None


class RecorderNode(Node):
    """Subscribes raw to the graph along a :class:`RecordingPlan` feeding a :class:`BagWriter`; ``close()``
    finalizes and reports."""

    def __init__(self, stop: StopFlag, args: argparse.Namespace) -> None:
        super().__init__("recorder")
        check_overrides(self)  # before the bag exists: a misspelt -p leaves no empty bag behind
        sim_time_by_default(self)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.stop = stop
        self.exit_code = 0
        self.args = args
        self.outputs = list(args.outputs[1:])  # the bags of the session's next runs
        self._open(args.output)
        self.stats: RecordingStats | None = None
        self._subs: dict[str, Any] = {}
        self._route: dict[str, Callable[[bytes], None]] = {}  # topic → the current bag's callback
        for topic, spec in (*contract_topics(self.resolve_topic_name, args.axes), (DIAGNOSTICS.name, DIAGNOSTICS)):
            self._subscribe(topic, spec)  # of /diagnostics, the plan keeps the statuses of the recorded axes
        steady = RclpyClock(clock_type=ClockType.STEADY_TIME)  # sim time may not run yet (or ever)
        if not args.no_discover:
            self.create_timer(1.0, self._discover, clock=steady)
        self._gates: list[Any] = []
        if args.gate:
            self._gate_timer = self.create_timer(0.02, self._open_gate, clock=steady)
        self.create_timer(0.1, self._check_writer, clock=steady)
        if self.outputs:
            from std_srvs.srv import Trigger

            self.create_service(Trigger, "~/split", self._split)
        if args.duration > 0:
            self.create_timer(args.duration, lambda: self.stop.set(), clock=steady)
        values = {"thread_priority": args.thread_priority, "cpu_affinity": args.cpu_affinity,
                  "lock_memory": args.lock_memory}  # fmt: skip
        writer_tid = self.writer.thread_id
        self.loop = LoopProcess(self, values, exclude=[writer_tid] if writer_tid else [])
        self.get_logger().info(
            f"recording {sorted(self._subs)} to {args.output}; log time = "
            f"{'message stamps (sim time)' if self.sim_time else 'wall-clock receive time'}; "
            f"disk writer thread {writer_tid} at normal priority"
        )

    def _open(self, output: Path) -> None:
        """Record into a new bag at ``output`` (ValueError if it cannot be created)."""
        try:
            output.parent.mkdir(parents=True, exist_ok=True)
            self.writer = BagWriter(output, compress=not self.args.no_compress,
                                    chunk_bytes=self.args.chunk_kib * 1024, chunk_seconds=self.args.chunk_seconds,
                                    reserve=True)  # fmt: skip
        except OSError as exc:
            raise ValueError(f"cannot create the bag {output}: {describe_error(exc, output)}") from None
        self.output = output
        self.plan = RecordingPlan(self.writer, self.get_namespace(), self.args.axes, self.sim_time)

    def _routed(self, topic: str) -> Callable[[bytes], None]:
        then = (lambda data: self._on_description(data, topic)) if self.plan.is_description(topic) else None
        return self.plan.callback(topic, then)

    def _subscribe(self, topic: str, spec: TopicSpec, handle: int | None = None) -> None:
        """Raw subscription to ``topic``; reliable unless a publisher offers only best effort (then it would
        never match). ``handle``: the bag topic to keep writing to when re-subscribing."""
        cls = _message_class(spec.msgtype)
        reliable = spec.reliable and not self._best_effort_only(topic)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=reader_depth(spec),
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
        )
        self.plan.add(topic, spec, reliable, handle)
        self._route[topic] = self._routed(topic)
        route = self._route
        self._subs[topic] = self.create_subscription(cls, topic, lambda data: route[topic](data), qos, raw=True)

    def _open_gate(self) -> None:
        """Once every stamped stream has a matched publisher *on this side* (DDS matches a writer to a reader
        and the reader to the writer separately; a volatile reader that matches late misses the first samples,
        as a bag once did), subscribe once more to each axis's joint_states: the plants' start gate."""
        streams = self.plan.gate_streams()
        if not all(self._subs[t].get_publisher_count() >= 1 for t in streams):
            return
        self._gate_timer.cancel()
        from sensor_msgs.msg import JointState

        gate_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        for t in self.plan.gate_topics(streams):
            self._gates.append(self.create_subscription(JointState, t, lambda _d: None, gate_qos, raw=True))
        self.get_logger().info(f"start gate open: {len(self._gates)} axis/axes matched")

    def _best_effort_only(self, topic: str) -> bool:
        offered = self.get_publishers_info_by_topic(topic)
        return bool(offered) and all(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)

    def _on_description(self, data: bytes, topic: str) -> None:
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import String

        if not self.plan.describe(deserialize_message(data, String).data, topic):
            self.get_logger().warning("run_description is not JSON; recorded as is")

    def _discover(self) -> None:
        for topic, reader in list(self.plan.readers.items()):
            if reader.reliable and self._best_effort_only(topic):
                self.get_logger().info(f"{topic} is published best-effort: re-subscribing best-effort")
                self.destroy_subscription(self._subs[topic])
                self._subscribe(topic, reader.spec, reader.handle)
        for topic, types in self.get_topic_names_and_types():
            if not self.plan.discoverable(topic, types, self._subs):
                continue
            try:
                self._subscribe(topic, TopicSpec(topic, types[0], stamped=False, depth=100))
            except ValueError as exc:
                self.get_logger().warning(f"not recording {topic}: {exc}")
                self._subs[topic] = None
                continue
            self.get_logger().info(f"discovered {topic} ({types[0]}), recording it")

    def _check_writer(self) -> None:
        """A failed write (a full disk) ends the recording: stop, and close the bag where it is whole."""
        if self.writer.error is not None and not self.stop.is_set():
            self.get_logger().error(f"recording stopped: {self.writer.error}")
            self.stop.set()

    def drain(self, quiet: float = 0.25, limit: float = 30.0) -> None:
        """Take what DDS still holds for us after the stop request, from each subscription until it gives a
        message published after the stop (what came before is all in: a writer's samples arrive in order) or has
        had nothing for ``quiet`` s, at most ``limit`` s: a recorder that lagged behind under CPU load loses
        nothing, and one stopped in a running graph ends at once (not when the graph goes quiet)."""
        if not self.context.ok():
            return
        stop_ns = time.time_ns()  # a message's source timestamp is its writer's system clock
        pending = {topic: sub for topic, sub in self._subs.items() if sub is not None}
        last = dict.fromkeys(pending, time.monotonic())
        t_end = time.monotonic() + limit
        while pending and time.monotonic() < t_end:
            took = False
            for topic, sub in list(pending.items()):
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                now = time.monotonic()
                if got is None:
                    if now - last[topic] > quiet:
                        del pending[topic]
                    continue
                took, last[topic] = True, now
                self._route[topic](got[0])
                if got[1]["source_timestamp"] > stop_ns:
                    del pending[topic]
            if not took:
                time.sleep(0.005)

    def _take_pending(self) -> None:
        """Take what the subscriptions hold now into the current bag (a session's run boundary: every writer
        has had its samples acknowledged, so they are all here)."""
        for topic, sub in self._subs.items():
            if sub is None:
                continue
            with sub.handle:
                while (got := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    self._route[topic](got[0])

    def _split(self, _request: Any, response: Any) -> Any:
        """``~/split``: the run's bag finalized (what is pending taken first), the next ``-o`` bag opened."""
        if not self.outputs:
            response.success, response.message = False, f"no next bag: -o named {len(self.args.outputs)}"
            return response
        self._take_pending()
        closed, readers = self.output, self.plan.readers
        stats = self._close_bag()
        if stats.error is not None:
            response.success, response.message = False, f"{closed}: {stats.error}"
            self.stop.set()
            return response
        try:
            self._open(self.outputs.pop(0))
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.stop.set()
            return response
        for topic, reader in readers.items():
            self.plan.add(topic, reader.spec, reader.reliable)
            self._route[topic] = self._routed(topic)
        realtime.normal_scheduling(self.writer.thread_id)  # made by a receiving thread: the writer runs normal
        response.success = True
        response.message = f"{closed} closed ({stats.messages} messages); recording {self.output}"
        self.get_logger().info(f"split: {response.message}")
        return response

    def _close_bag(self) -> RecordingStats:
        """Finalize the current bag and log its drop report: INFO (``--log-level warn`` hides it), WARN if the
        bag lacks samples (drops) or the recording stopped early (a failed write)."""
        self.plan.finish()
        stats = self.writer.close(check=False)
        if stats.drops or stats.error is not None:
            self.get_logger().warning(stats.summary())
        else:
            self.get_logger().info(stats.summary())
        return stats

    def close(self) -> None:
        """Drain what is still in flight, stop the subscriptions, finalize the bag, log the drop report."""
        if self.stats is not None:
            return
        if self.writer.error is None:
            self.drain()
        for sub in self._subs.values():
            if sub is not None:
                self.destroy_subscription(sub)
        stats = self.stats = self._close_bag()
        if stats.error is not None:
            self.exit_code = 1
            js = [t for t in stats.topics.values() if t.topic.endswith("/joint_states") and t.last_stamp_ns]
            span = f", samples up to t = {js[0].last_stamp_ns / 1e9:.3f} s" if js else ""
            closed = (
                "metadata.yaml written" if self.writer.finalized else "not finalized: `bag recover` it elsewhere"
            )
            print(f"error: recording stopped: {stats.error}; the bag is closed at its last complete chunk "
                  f"({stats.messages} messages{span}; {closed})", file=sys.stderr, flush=True)  # fmt: skip


def _spin(kind: str) -> Callable[[Node, StopFlag], None]:
    """Spin on rclpy's EventsExecutor (``events``) or SingleThreadedExecutor (``single``) until stopped."""

    def spin(node: Node, stop: StopFlag) -> None:
        from rclpy.executors import SingleThreadedExecutor

        events = kind == "events"
        executor = make_executor(node.context) if events else SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        try:
            while not stop.is_set() and node.context.ok():
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.remove_node(node)
            executor.shutdown(timeout_sec=1.0)
        if isinstance(node, RecorderNode):
            node.close()  # here, so that the exit code says whether the bag was closed whole

    return spin


def main(args: list[str] | None = None) -> int:
    """Record until SIGINT/SIGTERM (or ``--duration``), then drain, finalize and report; exit 0 if finalized."""
    argv = list(sys.argv[1:] if args is None else args)
    try:
        own = remove_ros_args(["recorder", *argv])[1:]  # the ROS arguments checked and split off for argparse
    except rclpy_implementation.UnknownROSArgsError as exc:  # --ros-args --help: argparse's help is before it
        print(f"error: {unknown_ros_args(exc)}", file=sys.stderr)
        return 2
    except rclpy_implementation.RCLError as exc:  # a malformed ROS argument (-p without a NAME:=VALUE)
        print(f"error: {rcl_message(exc)}", file=sys.stderr)
        return 2
    options = parse_args(own, __doc__.split("\n\n")[0])
    return run_node(lambda stop: RecorderNode(stop, options), argv, _spin(options.executor))


if __name__ == "__main__":
    raise SystemExit(main())
