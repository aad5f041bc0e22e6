"""The floor under the realtime loop: a bare rclpy ping-pong at 1 kHz between two processes (prints figures).

    .venv/bin/python benchmarks/dds_floor.py                 # 30 s, reliable
    .venv/bin/python benchmarks/dds_floor.py --duration 60 --qos best_effort

No physics, no control law: the pinger (this process) publishes a ``sensor_msgs/JointState`` on a 1 kHz
wall-clock schedule from a dedicated thread that sleeps to each deadline (as the realtime plant does), the echo
process (EventsExecutor, as every node) answers each with a ``JointState`` of the same stamp. The figures are what
any Python rclpy loop on this machine can do at best: wake-up lateness against the schedule, round trip
publish → answer received, and how many answers miss the period (arrive after the next deadline). Compare with
``benchmarks/loop.py``'s realtime figures, measured the same way, to see what the plant / controller / reference
add on top.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time

import numpy as np


def echo(qos_name: str) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
    from ballscrew_ros.nodes.common import make_executor, stream_qos

    rclpy.init()
    node = rclpy.create_node("floor_echo")
    qos = stream_qos(qos_name)
    pub = node.create_publisher(JointState, "floor_pong", qos)
    out = JointState(name=["screw"], effort=[0.0])

    def on_ping(msg: JointState) -> None:
        out.header.stamp = msg.header.stamp
        out.effort[0] = msg.position[0]
        pub.publish(out)

    node.create_subscription(JointState, "floor_ping", on_ping, qos)
    executor = make_executor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


def ping(duration: float, qos_name: str) -> dict[str, float]:
    import rclpy
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import make_executor, stream_qos

    rclpy.init()
    node = rclpy.create_node("floor_ping")
    qos = stream_qos(qos_name)
    pub = node.create_publisher(JointState, "floor_ping", qos)
    n = round(duration * 1000)
    sent = np.zeros(n, dtype=np.int64)
    recv = np.zeros(n, dtype=np.int64)

    def on_pong(msg: JointState) -> None:
        k = msg.header.stamp.sec * 1000 + msg.header.stamp.nanosec // 1_000_000
        if 0 <= k < n and not recv[k]:
            recv[k] = time.perf_counter_ns()

    node.create_subscription(JointState, "floor_pong", on_pong, qos)
    executor = make_executor()
    executor.add_node(node)
    spinning = threading.Event()
    spinning.set()

    def spin() -> None:
        while spinning.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    deadline = time.monotonic() + 30
    while node.count_subscribers("floor_ping") < 1 or node.count_publishers("floor_pong") < 1:
        if time.monotonic() > deadline:
            raise SystemExit("echo process did not appear")
        time.sleep(0.05)
    time.sleep(0.5)
    msg = JointState(name=["screw"], position=[0.0])
    late = np.zeros(n, dtype=np.int64)
    origin = time.perf_counter_ns() + 1_000_000
    for k in range(n):
        due = origin + k * 1_000_000
        now = time.perf_counter_ns()
        if due > now:
            time.sleep((due - now) * 1e-9)
        now = time.perf_counter_ns()
        late[k] = now - due
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        msg.position[0] = float(k)
        sent[k] = time.perf_counter_ns()
        pub.publish(msg)
    time.sleep(0.3)
    spinning.clear()
    spinner.join(2)
    wall = (time.perf_counter_ns() - origin) * 1e-9
    got = recv > 0
    rtt = (recv[got] - sent[got]) * 1e-3
    # an answer misses the period if it arrives after the next deadline (what loop.py counts as missed)
    due_next = origin + (np.arange(n) + 1) * 1_000_000
    missed = int(np.sum(~got) + np.sum(recv[got] > due_next[got]))
    return {
        "samples": n,
        "wall": wall,
        "lost": int(np.sum(~got)),
        "missed": missed,
        "late_p50": float(np.percentile(late, 50) * 1e-3),
        "late_p99": float(np.percentile(late, 99) * 1e-3),
        "late_max": float(late.max() * 1e-3),
        "rtt_p50": float(np.percentile(rtt, 50)),
        "rtt_p99": float(np.percentile(rtt, 99)),
        "rtt_max": float(rtt.max()),
        "rtt_over_1ms": int(np.sum(rtt > 1000.0)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds of 1 kHz ping-pong")
    ap.add_argument("--qos", default="reliable", choices=["reliable", "best_effort"])
    ap.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.echo:
        return echo(args.qos)
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    before = os.getloadavg()[0]
    child = subprocess.Popen([sys.executable, __file__, "--echo", "--qos", args.qos], env=os.environ.copy())
    try:
        r = ping(args.duration, args.qos)
    finally:
        child.terminate()
        child.wait(10)
    print(
        f"bare rclpy ping-pong at 1 kHz, {args.duration:g} s, qos {args.qos}, {os.cpu_count()} cores "
        f"(load {before:.2f} before, {os.getloadavg()[0]:.2f} after)"
    )
    print(f"  wake-up late µs   p50 {r['late_p50']:.0f}  p99 {r['late_p99']:.0f}  max {r['late_max']:.0f}")
    print(
        f"  round trip µs     p50 {r['rtt_p50']:.0f}  p99 {r['rtt_p99']:.0f}  max {r['rtt_max']:.0f}  "
        f"(> 1 ms: {r['rtt_over_1ms']})"
    )
    print(f"  samples           {r['samples']}  lost {r['lost']}  missed the period {r['missed']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
