"""bringup's in-process monitor: the tracking error per sample (state k against reference k, each validated)
and the plant's diagnostics, and the one-screen summary of a run."""

from __future__ import annotations

import argparse
import os
import threading
import time
from collections.abc import Mapping
from typing import Any

from ballscrew_ros.graph.spec import MONITOR
from ballscrew_ros.physics.params import MECHANICS
from ballscrew_ros.wire import validate
from ballscrew_ros.wire.topics import DIAGNOSTICS, JOINT_STATES, REFERENCE, RUN_DESCRIPTION
from ballscrew_ros.wire.tracking import TrackingError, TrackingPairs
from ballscrew_ros.wire.validate import KINDS


class Monitor:
    """In-process rclpy node: tracking error per sample (state k vs reference k) and the plant's diagnostics.

    ``track=False``: the plant's diagnostics only (no 1 kHz subscription, so it adds no load to the loop). Of the
    shared ``/diagnostics`` it keeps the statuses of the monitored ``namespace`` (their ``hardware_id``).
    """

    def __init__(self, qos: str, track: bool = True, namespace: str = "/", period_ns: int = 1_000_000) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        from ballscrew_ros.nodes.common import DIAGNOSTICS_TOPIC, stream_qos
        from ballscrew_ros.nodes.spin import make_executor
        from ballscrew_ros.wire.dds import use_profile

        self.T_ns, self.tracking = period_ns, track
        use_profile(os.environ)  # unless the caller chose one: the nodes started after it match it at once
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(MONITOR, context=self.context, namespace=namespace)
        self.hardware_id = self.node.get_namespace()  # the monitored axis: '/', '/x'
        self.pairs = TrackingPairs()  # state k and setpoint k, whichever comes first
        self.tracked = TrackingError()  # θ − θ_r of the pairs, as the controller keeps its own
        self.samples = 0
        self.rejected = dict.fromkeys(KINDS, 0)  # messages of joint_states / reference that failed validation
        self.started = False  # the plant's diagnostics report a started loop
        self.controller_stats: dict[str, str] = {}
        self.plant_stats: dict[str, str] = {}
        self.last_diag = self.last_sample = 0.0  # time.monotonic() of the newest /diagnostics, state or setpoint
        self.lock = threading.Lock()
        q = stream_qos(qos)
        if track:
            self.node.create_subscription(JointTrajectory, REFERENCE.name, self._on_ref, q, raw=True)
            self.node.create_subscription(JointState, JOINT_STATES.name, self._on_state, q, raw=True)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diag, DIAGNOSTICS.depth)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self.stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_ref(self, data: bytes) -> None:
        try:
            points = validate.reference(data, self.T_ns)
        except validate.Rejected as exc:
            self.rejected[exc.kind] += 1
            return
        for k, theta_r, _, _ in points:  # one point per sample
            self._match(k, theta_r=theta_r)

    def _on_state(self, data: bytes) -> None:
        try:
            k, theta, _ = validate.state(data, self.T_ns)
        except validate.Rejected as exc:
            self.rejected[exc.kind] += 1
            return
        self.samples += 1
        self._match(k, theta=theta)

    def _match(self, k: int, theta: float | None = None, theta_r: float | None = None) -> None:
        self.last_sample = time.monotonic()
        pair = self.pairs.state(k, theta) if theta is not None else self.pairs.reference(k, theta_r)
        if pair is not None:
            with self.lock:
                self.tracked.add(k, pair[0] - pair[1])

    def settle(self, samples: bool = False, quiet: float = 0.25, timeout: float = 3.0) -> Monitor:
        """Wait (at most ``timeout`` s) until no ``/diagnostics`` message (and with ``samples`` no state or
        setpoint either) has come for ``quiet`` s: the final statuses of nodes that have just stopped, and the
        backlog of a monitor that fell behind, are taken in before the summary reads them."""
        deadline = time.monotonic() + timeout

        def last() -> float:
            return max(self.last_diag, self.last_sample) if samples else self.last_diag

        while time.monotonic() - last() < quiet and time.monotonic() < deadline:
            time.sleep(0.02)
        return self

    def _on_diag(self, msg: Any) -> None:
        self.last_diag = time.monotonic()
        for status in msg.status:
            if status.hardware_id != self.hardware_id:
                continue
            if status.name.endswith("plant"):
                self.plant_stats = {kv.key: kv.value for kv in status.values}  # the latest only: bounded
                self.started = self.started or not status.message.startswith("waiting")
            elif status.name.endswith("controller"):
                self.controller_stats = {kv.key: kv.value for kv in status.values}

    def another_plant(self, wait: float = 0.6) -> str | None:
        """Who runs a plant in this domain and namespace already (``pid P on HOST``, from its latched run
        description; ``a plant`` if that is not in within 1 s), else None: looked for during ``wait`` s, the
        time for this new participant to be matched with the running ones (the package's DDS profile)."""
        import json

        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        found: list[dict[str, Any]] = []

        def on_description(msg: Any) -> None:
            try:
                desc = json.loads(msg.data)
            except ValueError:
                return
            if isinstance(desc, dict) and desc.get("node") == "plant":
                found.append(desc)

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip
        sub = self.node.create_subscription(String, RUN_DESCRIPTION.name, on_description, qos)
        ns = self.node.get_namespace()
        try:
            deadline, seen = time.monotonic() + wait, False
            while time.monotonic() < deadline and not found:
                seen = seen or ("plant", ns) in self.node.get_node_names_and_namespaces()
                time.sleep(0.02)
            if seen and not found:  # a plant node is there: its description comes with the match
                later = time.monotonic() + 1.0
                while time.monotonic() < later and not found:
                    time.sleep(0.02)
        finally:
            self.node.destroy_subscription(sub)
        if found:
            return f"pid {found[0].get('pid', '?')} on {found[0].get('host', '?')}"
        return "a plant" if seen else None

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.shutdown()


def tracking_line(stats: Mapping[str, Any]) -> str:
    """The summary's tracking line from :meth:`~ballscrew_ros.wire.tracking.TrackingError.values` (or the
    controller's status, which carries them as text): final e and max |e| (µm of travel); the samples k between
    the first and the last that were not tracked are "not seen"."""
    try:
        count, first, last = (int(stats[k]) for k in ("tracked", "tracked_first", "tracked_last"))
        final, worst = float(stats["error_final_um"]), float(stats["error_max_um"])
    except (KeyError, ValueError):
        return "  tracking error   n/a (no controller status)"
    if count == 0:
        return "  tracking error   n/a (no matched samples seen)"
    unseen = max(0, last - first + 1 - count)
    seen = f"{count} samples" + (f", {unseen} not seen" if unseen else "")
    return f"  tracking error   final {final:+.3f} µm   max |e| {worst:.3f} µm   ({seen})"


def _number(value: Any) -> float | int | None:
    """A diagnostics value as a number (nan and inf included), or None if it is text."""
    try:
        x = float(str(value).strip("'\""))
    except ValueError:
        return None
    return int(x) if x.is_integer() and abs(x) < 2**53 else x


def summary_data(
    args: argparse.Namespace, monitor: Monitor, exits: dict[str, int | None], wall: float
) -> dict[str, Any]:
    """The figures of :func:`summary` as data (``bringup --json``): the run, the plant's and the controller's
    final diagnostics as numbers (text values left out), and each node's exit code."""

    def numbers(stats: Mapping[str, Any]) -> dict[str, float | int]:
        return {k: x for k, v in stats.items() if (x := _number(v)) is not None}

    return {
        "run": {"controller": args.controller, "reference": args.reference, "amplitude_mm": args.amplitude_mm,
                "mode": args.mode, "duration_s": args.duration, "qos": args.qos, "wall_s": wall},
        "plant": numbers(monitor.plant_stats),
        "controller": numbers(monitor.controller_stats),
        "exits": exits,
    }  # fmt: skip


def header(args: Any, wall: float) -> str:
    """The summary's first line: law, reference (a trapezoid by its plateau speeds, the others by amplitude),
    mode, simulated and wall time, QoS."""
    if args.reference == "trapezoid":
        what = f"trapezoid {','.join(f'{v:g}' for v in args.plateaus_mm_s)} mm/s"
    else:
        what = f"{args.reference} {args.amplitude_mm:g} mm"
    return (f"ballscrew_ros bringup: {args.controller} on {what}, {args.mode}, {args.duration:g} s simulated in "
            f"{wall:.1f} s wall, qos {args.qos}")  # fmt: skip


def summary(args: argparse.Namespace, monitor: Monitor, exits: dict[str, int | None], wall: float) -> str:
    """The one-screen report of a run."""
    l_p = MECHANICS.l_p
    stats = monitor.plant_stats

    def stat(key: str, fmt: str = "{:.0f}") -> str:
        try:
            return fmt.format(float(stats[key]))
        except (KeyError, ValueError):
            return "n/a"

    sources = [("plant", stats), ("controller", monitor.controller_stats)]
    if monitor.tracking:  # an observer of the streams validates what it reads, too
        sources.append(("monitor", monitor.rejected))

    def rejected(counts: dict[str, Any]) -> str:
        return " / ".join(str(int(float(counts.get(kind, 0)))) for kind in KINDS)

    lines = [header(args, wall)]
    if monitor.tracking:  # a tracking observer's own pairs (benchmarks/loop.py --observer tracking)
        with monitor.lock:
            lines.append(tracking_line(monitor.tracked.values(l_p)))
    else:  # the controller's: the error of every sample it answered
        lines.append(tracking_line(monitor.controller_stats))
    lines += [
        f"  plant            {stat('samples')} samples, achieved rate {stat('rate_hz', '{:.1f}')} Hz",
        f"  lost / late      missed {stat('missed')}  late {stat('late')}  watchdog {stat('timeouts')}  "
        f"non-finite {stat('nonfinite')}  saturated {stat('saturated')}",
        f"  latency (µs)     p50 {stat('latency_us_p50', '{:.0f}')}  p99 {stat('latency_us_p99', '{:.0f}')}  "
        f"max {stat('latency_us_max', '{:.0f}')}   jitter p99 {stat('jitter_us_p99', '{:.0f}')}",
        "  rejected         "
        + "   ".join(f"{who} {rejected(counts)}" for who, counts in sources)
        + "   (malformed / non-finite / out of window)",
        "  nodes            "
        + "  ".join(
            f"{name}: {'exit ' + str(code) if code is not None else 'running'}" for name, code in exits.items()
        ),
    ]
    return "\n".join(lines)
