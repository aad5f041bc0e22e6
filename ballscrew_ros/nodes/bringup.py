"""``bringup``: plant, controller and reference as separate processes (like the launch file), plus a summary.

``python -m ballscrew_ros bringup --controller fsmc --reference step --duration 5`` starts each node spec of
:func:`node_specs` as ``python -m ballscrew_ros <exe> --ros-args -p ...``, watches the run from an in-process
monitor node (joint_states vs reference by stamp, and the plant's diagnostics), forwards Ctrl-C / SIGTERM to the
children, stops them cleanly when the plant has simulated ``--duration`` seconds, and prints a one-screen
summary. Exit code 0 only if every node ran and stopped cleanly. Extend the graph by appending a
:class:`NodeSpec` (e.g. the recorder) to the list.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from ballscrew_ros.loop import realtime
from ballscrew_ros.physics.params import MECHANICS


@dataclass
class NodeSpec:
    """One process of the graph: executable name, its ROS parameters, and whether its death fails the run."""

    executable: str
    params: dict[str, Any] = field(default_factory=dict)
    required: bool = True
    extra_args: list[str] = field(default_factory=list)

    def argv(self) -> list[str]:
        out = [sys.executable, "-m", "ballscrew_ros", self.executable, *self.extra_args, "--ros-args"]
        for name, value in self.params.items():
            out += ["-p", f"{name}:={str(value).lower() if isinstance(value, bool) else value}"]
        return out


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="ballscrew_ros bringup", description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="smc", help="smc | csmc | fsmc (default smc)")
    ap.add_argument("--reference", default="step", help="reference type: step | sine (default step)")
    ap.add_argument("--amplitude-mm", type=float, default=1.0, help="reference amplitude, mm of travel")
    ap.add_argument("--frequency-hz", type=float, default=1.0 / (2.0 * math.pi), help="sine frequency (Hz)")
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds (default 5)")
    ap.add_argument("--mode", default="realtime", choices=("realtime", "lockstep"))
    ap.add_argument("--qos", default="reliable", choices=("reliable", "best_effort"))
    ap.add_argument("--hold", default="arrival", choices=("arrival", "tick"), help="realtime command hold")
    ap.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="NODE:NAME=VALUE",
        help="extra ROS parameter for one node, e.g. controller:sampling_aware=true (repeatable)",
    )
    realtime.add_arguments(ap, "every node and this monitor; default 50 in realtime, 0 in lockstep")
    ap.add_argument(
        "--idle-poll",
        action="store_true",
        help="keep every CPU from halting for the run (one SCHED_IDLE busy loop per CPU, as idle=poll): on a "
        "virtual machine this takes the vCPU wake-up off the loop's latency, at the cost of full CPU power",
    )
    args = ap.parse_args(argv)
    realtime.policy_from_arguments(ap, args, realtime.default_priority() if args.mode == "realtime" else 0)
    if not (math.isfinite(args.duration) and args.duration > 0):
        ap.error(f"--duration must be > 0, got {args.duration}")
    return args


def realtime_params(args: argparse.Namespace) -> dict[str, Any]:
    """The nodes' real-time parameters from ``--thread-priority`` / ``--cpu-affinity`` / ``--lock-memory``."""
    out: dict[str, Any] = {"thread_priority": args.thread_priority, "lock_memory": args.lock_memory}
    if args.cpu_affinity:
        out["cpu_affinity"] = "[" + ",".join(map(str, args.cpu_affinity)) + "]"
    return out


def node_specs(args: argparse.Namespace) -> list[NodeSpec]:
    """The processes of the run; the monitor of this process is the plant's extra joint_states subscriber."""
    specs = [
        NodeSpec(
            "plant",
            {
                "mode": args.mode,
                "duration": args.duration,
                "qos": args.qos,
                "hold": args.hold,
                "wait_for_subscribers": 3,
            },
        ),
        # each node listens on joint_states only once its outputs are matched (controller → plant; reference →
        # controller + monitor), so the plant's start gate covers the whole graph
        NodeSpec(
            "controller",
            {
                "controller": args.controller,
                "qos": args.qos,
                "wait_for_subscribers": 1,
            },
        ),
        NodeSpec(
            "reference",
            {
                "type": args.reference,
                "amplitude_mm": args.amplitude_mm,
                **({"frequency_hz": args.frequency_hz} if args.reference == "sine" else {}),
                "qos": args.qos,
                "wait_for_subscribers": 2,
            },
        ),
    ]
    for spec in specs:  # every loop process on the same real-time policy (the nodes run on sim time by default)
        spec.params.update(realtime_params(args))
    by_name = {s.executable: s for s in specs}
    for item in args.param:
        try:
            node, rest = item.split(":", 1)
            name, value = rest.split("=", 1)
            by_name[node].params[name] = value
        except (ValueError, KeyError):
            raise SystemExit(
                f"bad --param {item!r}: expected NODE:NAME=VALUE with NODE in {sorted(by_name)}"
            ) from None
    return specs


class Monitor:
    """In-process rclpy node: tracking error per sample (state k vs reference k) and the plant's diagnostics.

    ``track=False``: the plant's diagnostics only (no 1 kHz subscription, so it adds no load to the loop).
    """

    def __init__(self, qos: str, track: bool = True) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        from ballscrew_ros.nodes.common import make_executor, ns_from_stamp, stream_qos

        self._ns = ns_from_stamp
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bringup_monitor", context=self.context)
        self.refs: dict[int, float] = {}  # setpoints waiting for their state, by stamp
        self.states: dict[int, float] = {}  # states waiting for their setpoint
        self.errors: list[tuple[int, float]] = []  # (stamp, θ − θ_r) per sample (rad)
        self.samples = 0
        self.started = False  # the plant's diagnostics report a started loop
        self.controller_stats: dict[str, str] = {}
        self.plant_stats: dict[str, str] = {}
        self.plant_history: list[dict[str, str]] = []  # every plant diagnostics (about one a second)
        self.lock = threading.Lock()
        q = stream_qos(qos, depth=1000)
        if track:
            self.node.create_subscription(JointTrajectory, "reference", self._on_ref, q)
            self.node.create_subscription(JointState, "joint_states", self._on_state, q)
        self.node.create_subscription(DiagnosticArray, "diagnostics", self._on_diag, 10)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while not self.stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_ref(self, msg: Any) -> None:
        t0 = self._ns(msg.header.stamp)
        for point in msg.points:  # one point per sample: stamp + time_from_start
            if len(point.positions):
                self._match(t0 + self._ns(point.time_from_start), theta_r=point.positions[0])

    def _on_state(self, msg: Any) -> None:
        self.samples += 1
        self._match(self._ns(msg.header.stamp), theta=msg.position[0])

    def _match(self, stamp: int, theta: float | None = None, theta_r: float | None = None) -> None:
        """Pair state and setpoint of one stamp, whichever arrives first; unmatched halves expire after 1 s."""
        if theta is not None:
            theta_r = self.refs.pop(stamp, None)
            if theta_r is None:
                self.states[stamp] = theta
        else:
            theta = self.states.pop(stamp, None)
            if theta is None:
                self.refs[stamp] = theta_r
        if theta is not None and theta_r is not None:
            with self.lock:
                self.errors.append((stamp, theta - theta_r))
        for pending in (self.refs, self.states):
            if len(pending) > 2000:
                for old in [s for s in pending if s < stamp - 1_000_000_000]:
                    del pending[old]

    def _on_diag(self, msg: Any) -> None:
        for status in msg.status:
            if status.name.endswith("plant"):
                self.plant_stats = {kv.key: kv.value for kv in status.values}
                self.plant_history.append(self.plant_stats)
                self.started = self.started or status.message != "waiting"
            elif status.name.endswith("controller"):
                self.controller_stats = {kv.key: kv.value for kv in status.values}

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.shutdown()


def summary(args: argparse.Namespace, monitor: Monitor, exits: dict[str, int | None], wall: float) -> str:
    """The one-screen report of a run."""
    l_p = MECHANICS.l_p
    with monitor.lock:
        errors = [e for _, e in sorted(monitor.errors)]
    stats = monitor.plant_stats

    def stat(key: str, fmt: str = "{:.0f}") -> str:
        try:
            return fmt.format(float(stats[key]))
        except (KeyError, ValueError):
            return "n/a"

    lines = [
        f"ballscrew_ros bringup: {args.controller} on {args.reference} {args.amplitude_mm:g} mm, {args.mode}, "
        f"{args.duration:g} s simulated in {wall:.1f} s wall, qos {args.qos}",
    ]
    if errors:
        final = errors[-1] * l_p * 1e6
        worst = max(abs(e) for e in errors) * l_p * 1e6
        lines.append(
            f"  tracking error   final {final:+.3f} µm   max |e| {worst:.3f} µm   ({len(errors)} samples)"
        )
    else:
        lines.append("  tracking error   n/a (no matched samples seen)")
    lines += [
        f"  plant            {stat('samples')} samples, achieved rate {stat('rate_hz', '{:.1f}')} Hz",
        f"  lost / late      missed {stat('missed')}  late {stat('late')}  watchdog {stat('timeouts')}  "
        f"non-finite {stat('nonfinite')}  saturated {stat('saturated')}",
        f"  latency (µs)     p50 {stat('latency_us_p50', '{:.0f}')}  p99 {stat('latency_us_p99', '{:.0f}')}  "
        f"max {stat('latency_us_max', '{:.0f}')}   jitter p99 {stat('jitter_us_p99', '{:.0f}')}",
        "  nodes            "
        + "  ".join(
            f"{name}: {'exit ' + str(code) if code is not None else 'running'}" for name, code in exits.items()
        ),
    ]
    return "\n".join(lines)


def run(specs: list[NodeSpec], args: argparse.Namespace) -> int:
    """Start the processes, supervise until the plant is done or a node dies or a signal, stop all, report."""
    stop = threading.Event()
    received: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        received.append(signum)
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    monitor = Monitor(args.qos)
    # the monitor reads joint_states and reference at 1 kHz: on the nodes' policy, or it lags behind them
    applied = realtime.apply(realtime.Policy(args.thread_priority, tuple(args.cpu_affinity)))
    if applied.warning:
        print(f"warning: {applied.warning}", file=sys.stderr)
    procs: dict[str, subprocess.Popen] = {}
    died: list[str] = []
    t0 = time.monotonic()
    try:
        for spec in specs:
            # own process group: a terminal's Ctrl-C reaches only bringup, which forwards it in order
            procs[spec.executable] = subprocess.Popen(spec.argv(), start_new_session=True, env=os.environ.copy())
        while not stop.is_set():
            time.sleep(0.05)
            plant = procs["plant"].poll()
            if plant is not None:
                if plant != 0:
                    died.append("plant")
                break
            for spec in specs:
                code = procs[spec.executable].poll()
                if code is not None and spec.required:
                    died.append(spec.executable)
                    stop.set()
        wall = time.monotonic() - t0
        time.sleep(0.2)  # let the final diagnostics arrive
        exits: dict[str, int | None] = {}
        for spec in reversed(specs):
            p = procs[spec.executable]
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for spec in specs:
            p = procs[spec.executable]
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
                died.append(f"{spec.executable} (killed)")
            exits[spec.executable] = p.returncode
            if p.returncode != 0 and spec.executable not in died:
                died.append(spec.executable)
        print(summary(args, monitor, exits, wall))
        if died:
            print(f"  FAILED: {', '.join(died)}", file=sys.stderr)
            return 1
        if received:
            print(f"  stopped by signal {received[0]}; all nodes shut down cleanly")
        return 0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
        monitor.close()
        for s, h in previous.items():
            signal.signal(s, h)


def main(args: list[str] | None = None) -> int:
    ns = parse_args(sys.argv[1:] if args is None else args)
    with realtime.busy_loops((os.cpu_count() or 1) if ns.idle_poll else 0):
        return run(node_specs(ns), ns)


if __name__ == "__main__":
    raise SystemExit(main())
