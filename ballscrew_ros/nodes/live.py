"""``live`` node: the graph on a Foxglove WebSocket server (``ws://127.0.0.1:8765``), for Foxglove to watch live.

Serves :func:`ballscrew_ros.wire.live_channels.channels`: every contract topic of each axis of ``axes`` (and
``/diagnostics``) as a ``cdr`` / ``ros2msg`` channel of the bytes DDS delivered (raw subscriptions: nothing is
decoded per message to forward it), plus the derived JSON channels (tracking error in µm, travel and reference
in mm, the plant's latency, the XY pair of two axes) of :mod:`~ballscrew_ros.wire.live_channels`. A message's
log time is its stamp (simulated time, as in a bag), and the server's time (``time`` capability) follows the
first axis's samples, so a recorded run played to this node (``play --live``) looks like a live one.

The node only listens: it is in no start gate (``graph/spec.py`` LISTENS has no ``live`` entry), subscribes
best effort by default (a slow view never holds a reliable writer of the loop), and the SDK drops the oldest
messages for a client that reads too slowly. ``host`` is loopback unless set (``0.0.0.0``: every interface);
``port`` 0 picks a free port, printed either way. ``mcap:=FILE`` also writes every served channel to an MCAP
file (PlotJuggler opens it with ``share/ballscrew_ros/layouts/ballscrew.plotjuggler.xml``). A malformed message (no
stamp or one before t = 0; a state, reference or ``/diagnostics`` body that does not decode, as a truncated one) is
not served but counted: the first of each topic is logged (WARN), the counts when the node stops.

``run_description`` is latched in ROS (transient local) but the WebSocket protocol has no latching: the node keeps
the last message of each publisher (node) of every axis's ``run_description`` and sends them again when a client
subscribes to that channel (:class:`Latch`), so a viewer that connects mid-run still gets the run's description.
foxglove-sdk's Python API does not name a client's sink, so the resend goes to every subscriber of the channel
(and to the ``mcap`` file): a client subscribed earlier gets the same message again, unchanged.
"""

from __future__ import annotations

import json
import sys
import threading
from collections import Counter
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from ballscrew_ros.nodes.common import STREAM_DEPTH, period_ns, stream_qos
from ballscrew_ros.nodes.parameters import QOS_CHOICES, RATE_HZ, Param, Params
from ballscrew_ros.nodes.spin import StopFlag, run_node
from ballscrew_ros.physics.params import MECHANICS
from ballscrew_ros.wire import live_channels as lc
from ballscrew_ros.wire.cdr import CdrError, stamp_ns
from ballscrew_ros.wire.topics import DIAGNOSTICS, JOINT_STATES, REFERENCE, RUN_DESCRIPTION, resolve

PARAMS = (
    Param("host", "127.0.0.1", "address the WebSocket server binds (loopback; 0.0.0.0 = every interface)",
          read_only=True),
    Param("port", 8765, "WebSocket port (0 = a free one; the URL is printed)", lo=0, hi=65535, read_only=True),
    Param("axes", "", "comma-separated axis namespaces to serve (x, y; / = root); empty = the node's own",
          read_only=True),
    Param("decimation", 1, "derived channels every n-th sample (1 = every sample)", lo=1, hi=100_000,
          read_only=True),
    Param("qos", "best_effort", "reliability of the 1 kHz subscriptions", choices=QOS_CHOICES, read_only=True),
    Param("mcap", "", "also write every served channel to this MCAP file (empty = none)", read_only=True),
    RATE_HZ,
)  # fmt: skip
CLASSES = {"sensor_msgs/msg/JointState": JointState, "trajectory_msgs/msg/JointTrajectory": JointTrajectory,
           "std_msgs/msg/String": String, "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray}  # fmt: skip
TIME_EVERY = 10  # samples between two server-time broadcasts (10 ms at 1 kHz)
LATCHED_DEPTH = 20  # publishers kept per latched channel (as the depth of the latched subscriptions)


class Latch:
    """The latched channels' last message of each publisher, sent again to a client when it subscribes: ROS's
    transient-local durability over the WebSocket server (its ``server_listener``). :meth:`log` logs a message and
    keeps it under its publisher's key (a newer one replaces it); :meth:`on_subscribe` (a server thread) logs the
    kept ones of the subscribed channel again. One lock orders the two, so a subscriber never gets a publisher's
    older message after its newer one."""

    def __init__(self, depth: int = LATCHED_DEPTH) -> None:
        self.depth = depth
        self._lock = threading.Lock()
        self._channels: dict[int, Any] = {}  # channel id -> foxglove.Channel
        self._kept: dict[int, dict[object, tuple[bytes, int]]] = {}  # channel id -> publisher -> (data, log time)

    def log(self, channel: Any, publisher: object, data: bytes, log_time: int) -> None:
        with self._lock:
            kept = self._kept.setdefault(channel.id(), {})
            self._channels[channel.id()] = channel
            kept.pop(publisher, None)
            kept[publisher] = (data, log_time)
            while len(kept) > self.depth:  # the publisher heard from longest ago goes
                kept.pop(next(iter(kept)))
            channel.log(data, log_time=log_time)

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            target = self._channels.get(channel.id)
            for data, log_time in self._kept.get(channel.id, {}).values():
                target.log(data, log_time=log_time)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        return None


class LiveNode(Node):
    def __init__(self, stop: StopFlag) -> None:
        super().__init__("live")
        import foxglove
        from foxglove.websocket import Capability

        self.p = Params(self, PARAMS)
        self.types = get_typestore(Stores.ROS2_JAZZY)  # the message definitions of the schemas
        self.axes = lc.parse_axes(self.p["axes"], self.get_namespace())
        T = period_ns(self.p["rate_hz"])
        self.trackers = {ns: lc.Tracker(T, self.p["decimation"]) for ns in self.axes}
        self.xy = lc.XYPairer(MECHANICS.l_p) if len(self.axes) >= 2 else None
        self.ctx = foxglove.Context()
        self.mcap = foxglove.open_mcap(self.p["mcap"], context=self.ctx) if self.p["mcap"] else None
        self.latch = Latch()
        self.malformed: Counter[str] = Counter()  # per topic: messages ignored as malformed
        try:
            self.server = foxglove.start_server(name="ballscrew_ros", host=self.p["host"], port=self.p["port"],
                                                capabilities=[Capability.Time], server_listener=self.latch,
                                                context=self.ctx)  # fmt: skip
        except RuntimeError as exc:  # port in use, unknown host
            raise ValueError(f"cannot serve on {self.p['host']}:{self.p['port']} ({exc})") from None
        self.chan = {topic: self._channel(topic, kind) for topic, kind in lc.channels(self.axes).items()}
        # reliable: as deep as the writers' history, so a view that falls behind catches up losing nothing
        stream = stream_qos(self.p["qos"], STREAM_DEPTH if self.p["qos"] == "reliable" else 100)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip
        self.subs = []
        for ns in self.axes:
            for spec in lc.FORWARDED:
                topic = resolve(spec.name, ns)
                qos = latched if spec.transient_local else stream
                self._subscribe(spec.msgtype, topic, qos, self._handler(spec.name, ns, topic))
        self._subscribe(DIAGNOSTICS.msgtype, DIAGNOSTICS.name, QoSProfile(depth=100), self._on_diagnostics)
        url = f"ws://{self.p['host']}:{self.server.port}"
        print(f"live: serving {', '.join(self.axes)} on {url}", file=sys.stderr, flush=True)

    def _channel(self, topic: str, kind: str) -> Any:
        import foxglove

        if kind == "json":
            return foxglove.Channel(topic, schema=lc.derived_schema(topic), context=self.ctx)
        schema = foxglove.Schema(
            name=kind, encoding="ros2msg", data=self.types.generate_msgdef(kind, 2)[0].encode()
        )
        return foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self.ctx)

    def _subscribe(self, msgtype: str, topic: str, qos: QoSProfile, cb: Callable[[bytes], None]) -> None:
        self.subs.append(self.create_subscription(CLASSES[msgtype], topic, cb, qos, raw=True))

    def _handler(self, name: str, ns: str, topic: str) -> Callable[[bytes], None]:
        """The raw callback of one forwarded topic of axis ``ns``."""
        log = self.chan[topic].log
        tracker = self.trackers[ns]
        if name == RUN_DESCRIPTION.name:  # unstamped: at the axis's latest sample; latched, for late clients
            channel = self.chan[topic]
            return lambda data: self.latch.log(channel, self._publisher(data), data, tracker.latest_ns)
        if name == JOINT_STATES.name:
            return lambda data: self._on_state(ns, log, data)
        if name == REFERENCE.name:
            return lambda data: self._on_reference(ns, log, data)

        def forward(data: bytes) -> None:
            try:
                stamp = checked_stamp(data)
            except CdrError as exc:  # malformed: nothing to serve
                self._malformed(topic, exc)
                return
            log(data, log_time=stamp)

        return forward

    def _malformed(self, topic: str, why: Exception) -> None:
        """Count a message of ``topic`` ignored as malformed; the first of each topic is said (WARN), the count
        at the end (:meth:`close`)."""
        self.malformed[topic] += 1
        if self.malformed[topic] == 1:
            self.get_logger().warning(f"ignoring a malformed message on {topic} ({why}); later ones are counted")

    def _publisher(self, data: bytes) -> object:
        """Who published a ``run_description``: its JSON's ``node`` (every node of an axis publishes one), else
        the message itself."""
        try:
            desc = json.loads(self.types.deserialize_cdr(data, RUN_DESCRIPTION.msgtype).data)
        except (SerdeError, ValueError):  # malformed, or not JSON
            return data
        node = desc.get("node") if isinstance(desc, dict) else None
        return node if isinstance(node, str) else data

    def _on_state(self, ns: str, log: Callable[..., None], data: bytes) -> None:
        try:
            checked_stamp(data)  # before the tracker keeps it as the axis's time
            sample = self.trackers[ns].on_state(data)
        except CdrError as exc:
            self._malformed(resolve(JOINT_STATES.name, ns), exc)
            return
        stamp = self.trackers[ns].latest_ns
        log(data, log_time=stamp)
        if ns == self.axes[0] and (stamp // self.trackers[ns].period_ns) % TIME_EVERY == 0:
            self.server.broadcast_time(stamp)
        if sample is not None:
            self._derived(ns, sample)

    def _on_reference(self, ns: str, log: Callable[..., None], data: bytes) -> None:
        try:
            stamp = checked_stamp(data)
            samples = self.trackers[ns].on_reference(data)
        except CdrError as exc:
            self._malformed(resolve(REFERENCE.name, ns), exc)
            return
        log(data, log_time=stamp)
        for sample in samples:
            self._derived(ns, sample)

    def _derived(self, ns: str, s: lc.Sample) -> None:
        """The tracking message of a paired sample (and its half of the XY pair)."""
        self.chan[resolve(lc.TRACKING, ns)].log(lc.to_json(lc.TRACKING_FIELDS, s.tracking(MECHANICS.l_p)),
                                                 log_time=s.stamp_ns)  # fmt: skip
        if self.xy is not None and ns in self.axes[:2]:
            xy = self.xy.add(self.axes.index(ns), s)
            if xy is not None:
                self.chan[lc.XY].log(lc.to_json(lc.XY_FIELDS, xy), log_time=s.stamp_ns)

    def _on_diagnostics(self, data: bytes) -> None:
        """Forwarded; the plants' latency figures of the served axes on their ``live/latency`` (1 Hz)."""
        try:
            stamp = checked_stamp(data)
            msg = self.types.deserialize_cdr(data, DIAGNOSTICS.msgtype)
        except (CdrError, SerdeError, ValueError, IndexError, UnicodeDecodeError) as exc:  # e.g. a truncated body
            self._malformed(DIAGNOSTICS.name, exc)
            return
        self.chan[DIAGNOSTICS.name].log(data, log_time=stamp)
        rows = lc.latency_of((s.name, s.hardware_id, [(v.key, v.value) for v in s.values]) for s in msg.status)
        for ns, values in rows.items():
            if ns in self.trackers:
                self.chan[resolve(lc.LATENCY, ns)].log(lc.to_json(lc.LATENCY_FIELDS, values), log_time=stamp)

    def close(self) -> None:
        if self.malformed:
            per = ", ".join(f"{topic} {n}" for topic, n in sorted(self.malformed.items()))
            self.get_logger().warning(f"ignored {self.malformed.total()} malformed messages ({per})")
        self.server.stop()
        if self.mcap is not None:
            self.mcap.close()


def checked_stamp(data: bytes) -> int:
    """:func:`~ballscrew_ros.wire.cdr.stamp_ns` of a message to serve; CdrError before t = 0 too (a log time
    is unsigned)."""
    stamp = stamp_ns(data)
    if stamp < 0:
        raise CdrError(f"stamp {stamp / 1e9:g} s is before t = 0")
    return stamp


def main(args: list[str] | None = None) -> int:
    return run_node(LiveNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
