"""Helpers shared by the nodes: QoS profiles, stamps, the real-time process, sim time, listened-to checks.

Topic names are relative (a namespace gives a second axis). QoS choice (figures in ``benchmarks/loop.py``): the
1 kHz streams are RELIABLE, KEEP_LAST 1000 (a second of samples: a process stalled for up to a second on a
loaded machine loses nothing), VOLATILE. Over loopback shared memory a reliable sample costs the same as a
best-effort one when nothing is lost, and lockstep needs every sample; the ``qos`` parameter switches the streams
to BEST_EFFORT for comparison. ``run_description`` is TRANSIENT_LOCAL so late joiners (the recorder) get it.
Declared parameters are in :mod:`~ballscrew_ros.nodes.parameters`, the spin loop in :mod:`~ballscrew_ros.nodes.
spin`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ballscrew_ros.loop import memory, realtime
from ballscrew_ros.nodes.parameters import QOS_CHOICES
from ballscrew_ros.wire import topics
from ballscrew_ros.wire.topics import SCREW_JOINT

__all__ = [
    "CLOCK_RATE_HZ", "CONTROLLER_STATE_NAMES", "DIAGNOSTICS_TOPIC", "JOINT", "LATCHED_QOS", "STREAM_DEPTH",
    "Diagnostics", "Gate", "Listened", "LoopProcess", "ns_from_stamp", "period_ns", "sample_index",
    "sim_time_by_default", "stamp_from_ns", "stream_qos",
]  # fmt: skip

JOINT = SCREW_JOINT
"""The joint of reference and torque_command, the first of joint_states (the contract's, :mod:`~ballscrew_ros.wire.
topics`)."""

CONTROLLER_STATE_NAMES = topics.CONTROLLER_STATE_FIELDS
"""Order of the values in ``controller_state.position``."""

CLOCK_RATE_HZ = 100.0
"""Default rate of the plant's ``/clock`` (simulated time). gazebo_ros publishes 10 Hz; the graph's sim-time
nodes only need it to follow the run, and a 1 kHz clock cost each of them a delivery per sample
(doc/measurements.md)."""
STREAM_DEPTH = topics.STREAM_DEPTH


def stream_qos(reliability: str = "reliable", depth: int = STREAM_DEPTH) -> QoSProfile:
    """QoS of the 1 kHz streams (joint_states, reference, torque_command, controller_state)."""
    if reliability not in QOS_CHOICES:
        raise ValueError(f"qos must be one of {QOS_CHOICES}, got {reliability!r}")
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


def latched_qos(depth: int = 1) -> QoSProfile:
    """Reliable, transient local, the last ``depth`` values: a late joiner still gets them."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip


LATCHED_QOS = latched_qos()
"""QoS of ``run_description``: the last value is kept for late-joining subscribers."""


# --------------------------------------------------------------------------------------------- stamps


def stamp_from_ns(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (exact)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def period_ns(rate_hz: float) -> int:
    """Sample period in integer ns; the rate must give a whole number of ns (1 kHz → 1,000,000)."""
    p = round(1e9 / rate_hz)
    if p <= 0 or abs(p * rate_hz - 1e9) > 1e-6 * 1e9:
        raise ValueError(f"rate_hz={rate_hz!r} does not give a whole number of nanoseconds per sample")
    return p


def sample_index(ns: int, period: int) -> int:
    """Sample number k of a stamp on the grid t_k = k·T (stamps are exact multiples of the period)."""
    return (ns + period // 2) // period


# ------------------------------------------------------------------------------------ real-time loop


class LoopProcess:
    """The real-time state of a loop node's process: the policy applied (:func:`realtime.apply`) and the GC
    pauses since start-up (:class:`memory.GcWatch`, after :func:`memory.freeze_heap`).

    Built at the end of a node's ``__init__``, once its start-up work is done: what start-up allocated is frozen
    out of the collections, and the DDS threads rclpy created with the node get the policy with the main thread.
    ``exclude`` are kernel thread ids to leave at normal priority (a disk writer).
    """

    def __init__(self, node: Node, values: dict[str, Any], exclude: Sequence[int] = ()) -> None:
        policy = realtime.Policy(
            priority=values["thread_priority"],
            cpus=tuple(values["cpu_affinity"] or ()),
            lock_memory=values["lock_memory"],
        )
        self.frozen = memory.freeze_heap()
        self.gc = memory.GcWatch()
        self.applied = realtime.apply(policy, exclude)
        if self.applied.warning:
            node.get_logger().warning(self.applied.warning)
        a = self.applied
        node.get_logger().info(
            f"{node.get_name()}: {a.scheduling} priority {a.priority} on {a.threads} threads, "
            f"CPUs {a.cpus}, memory {'locked' if a.memory_locked else 'pageable'}"
        )

    def describe(self) -> dict[str, Any]:
        """The applied policy, for ``run_description``."""
        return self.applied.as_dict()

    def stats(self) -> dict[str, Any]:
        """Policy and GC figures, for ``diagnostics``."""
        return {**self.applied.as_dict(), **self.gc.stats()}

    def gc_summary(self) -> str:
        g = self.gc.stats()
        return f"GC {g['gc_collections']:.0f} collections, longest {g['gc_longest_us']:.0f} µs"


def sim_time_by_default(node: Node) -> None:
    """Run ``node`` on sim time (the plant's ``/clock``) unless ``use_sim_time`` was given on the command line or
    in a params file: a simulator's nodes are expected on sim time (gazebo_ros)."""
    if "use_sim_time" not in node._parameter_overrides:  # what --ros-args / --params-file set for this node
        node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])


# ---------------------------------------------------------------------------------------- diagnostics

DIAGNOSTICS_TOPIC = topics.DIAGNOSTICS.name
"""Absolute, as rqt_robot_monitor and diagnostic_aggregator read it; ``hardware_id`` tells the axes apart."""


class Diagnostics:
    """The node's status on ``/diagnostics``: ``name`` = its fully qualified name (``/x/plant``), ``hardware_id``
    = its axis namespace (``/``, ``/x``), level and message from the loop's level function."""

    def __init__(self, node: Node) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        self._array, self._status, self._kv = DiagnosticArray, DiagnosticStatus, KeyValue
        self.name, self.hardware_id = node.get_fully_qualified_name(), node.get_namespace()
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topics.DIAGNOSTICS.depth)

    def publish(
        self, level: int, message: str, values: dict[str, Any], stamp_ns: int, fmt: Callable[[Any], str] = str
    ) -> None:
        """One status of ``values`` (each formatted by ``fmt``), stamped ``stamp_ns``."""
        status = self._status(name=self.name, hardware_id=self.hardware_id, level=bytes([level]), message=message)
        status.values = [self._kv(key=k, value=fmt(v)) for k, v in values.items()]
        msg = self._array(status=[status])
        msg.header.stamp = stamp_from_ns(stamp_ns)
        self.pub.publish(msg)

    def flush(self, timeout: float = 1.0) -> None:
        """Wait until every reader acknowledged the statuses sent (a node's last one, before its process ends)."""
        from rclpy.duration import Duration

        self.pub.wait_for_all_acked(Duration(seconds=timeout))


ACK_TIMEOUT = 5.0
"""s a node waits for its last samples to be acknowledged (at the end of a run, before it exits or pauses)."""


def wait_acked(*publishers: Any, timeout: float = ACK_TIMEOUT) -> bool:
    """Wait until every reliable reader acknowledged what each of ``publishers`` (None: skipped) sent, at most
    ``timeout`` s in all (a reader that died never answers: its writer must not be held for each publisher in
    turn): a run's last samples reach every recorder before the next run starts or the participant goes away.
    Whether all were acknowledged."""
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    acked = True
    for pub in publishers:
        if pub is not None:
            left = max(deadline - time.monotonic(), 0.0)
            acked = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and acked
    return acked


# --------------------------------------------------------------------------------------- spin and main


JOIN_GRACE = 1.0
"""s a start gate waits, once the graph's own listeners are there, for the other subscribers already discovered
(a recorder or viewer started beforehand) to be matched too; one that never matches (incompatible QoS) only delays
the start by this much."""


class Gate:
    """A start gate on ``publisher``: ``count`` matched subscribers, every node of the comma-separated ``names``
    (fully qualified, ``/ns/name``) among them, and every other subscriber already discovered on the topic
    matched as well (for at most :data:`JOIN_GRACE` s): a recorder started well before the run (discovered by
    then) is matched on the writer's side before the first sample, while one from outside never opens the gate.
    (A volatile reader still misses what comes before it has matched the writer on its own side; a busy host can
    delay that, and such a recorder's drop report counts it. The graph's own recorders gate the run themselves.)"""

    def __init__(self, node: Node, publisher: Any, count: int, names: str = "") -> None:
        self.node, self.publisher, self.count = node, publisher, count
        self.names = [n.strip() for n in names.split(",") if n.strip()]
        self._since: float | None = None  # when the graph's own listeners were first all there

    def _own(self) -> bool:
        if self.publisher.get_subscription_count() < self.count:
            return False
        if not self.names:
            return True
        infos = self.node.get_subscriptions_info_by_topic(self.publisher.topic_name)
        present = {f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos}
        return all(n in present for n in self.names)

    def open(self) -> bool:
        """Whether the gate is open now (checked by the node's gate timer)."""
        if not self._own():
            self._since = None
            return False
        now = time.monotonic()
        self._since = now if self._since is None else self._since
        seen = self.node.count_subscribers(self.publisher.topic_name)
        return self.publisher.get_subscription_count() >= seen or now - self._since > JOIN_GRACE


class Listened:
    """Whether ``publisher`` has matched subscribers (:attr:`value`), re-checked at 20 Hz on the steady clock: a
    1 kHz stream nobody reads is not serialized. :meth:`refresh` checks at once (at a start gate)."""

    def __init__(self, node: Node, publisher: Any, period: float = 0.05) -> None:
        self._publisher = publisher
        self.value = True
        node.create_timer(period, self.refresh, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))

    def refresh(self) -> None:
        self.value = self._publisher.get_subscription_count() > 0
