"""Recorder throughput, drops and lag at 4 topics × 1 kHz, and analyze time per bag-minute.

    .venv/bin/python benchmarks/recorder_load.py [--duration 60] [--rate 1000] [--executor single|events] [--clock]

Starts the recorder and a publisher process (joint_states, reference, torque_command, controller_state with
k·T stamps, plus /clock with --clock) in a private DDS domain, publishes for ``--duration`` s, stops the recorder
with SIGINT and prints: messages published / recorded / missing, recorder CPU (% of one core, µs per message),
bag size, receive lag (log time − k·T, p50 / p99 / max, ms), then the time of ``load`` + metrics per bag-minute.
Timings on a shared 2-core machine are noisy: compare figures of one run.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PUBLISHER = textwrap.dedent(
    """
    import sys, time, math
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from rosgraph_msgs.msg import Clock
    from builtin_interfaces.msg import Time
    n, rate, clock = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3] == "1"
    T = round(1e9 / rate)
    rclpy.init()
    node = Node("bench_publisher")
    q = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    names = ["joint_states", "reference", "torque_command", "controller_state"] + (["/clock"] if clock else [])
    types = [JointState, JointTrajectory, JointState, JointState, Clock]
    pubs = [node.create_publisher(t, name, q) for name, t in zip(names, types)]
    while any(p.get_subscription_count() == 0 for p in pubs):
        time.sleep(0.01)
    time.sleep(0.5)
    t0 = time.monotonic()
    for k in range(n):
        st = Time(sec=(k * T) // 10**9, nanosec=(k * T) % 10**9)
        js = JointState(name=["screw"], position=[1e-3 * k], velocity=[0.1], effort=[0.5]); js.header.stamp = st
        ref = JointTrajectory(joint_names=["screw"], points=[JointTrajectoryPoint(positions=[1e-3 * k],
              velocities=[0.0], accelerations=[0.0])]); ref.header.stamp = st
        cmd = JointState(name=["screw"], effort=[0.25]); cmd.header.stamp = st
        ctl = JointState(name=["s", "s_c", "u_eq", "u_switch", "torque"], position=[0.1, 0.2, 0.3, 0.4, 0.5])
        ctl.header.stamp = st; ctl.header.frame_id = "smc"
        msgs = [js, ref, cmd, ctl] + ([Clock(clock=st)] if clock else [])
        for p, m in zip(pubs, msgs):
            p.publish(m)
        d = t0 + (k + 1) / rate - time.monotonic()
        if d > 0:
            time.sleep(d)
    print(f"late {max(0.0, time.monotonic() - t0 - n / rate):.3f}", flush=True)
    time.sleep(1.0)
    """
)


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--executor", choices=("single", "events"), default="events")
    ap.add_argument("--clock", action="store_true", help="also publish /clock (5 topics)")
    ap.add_argument("--no-compress", action="store_true")
    args = ap.parse_args()
    from ballscrew_ros.analysis.bag_figures import run_figures
    from ballscrew_ros.bag import iter_messages, load
    from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns

    domain = str(random.randint(201, 230))  # outside test/conftest.py's locked 1..200
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": domain,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": str(ROOT),
    }
    n = round(args.duration * args.rate)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bench"
        script = Path(tmp) / "pub.py"
        script.write_text(PUBLISHER)
        rec_argv = [sys.executable, "-m", "ballscrew_ros", "recorder", "-o", str(bag), "--no-discover",
                    "--executor", args.executor] + (["--no-compress"] if args.no_compress else [])  # fmt: skip
        rec = subprocess.Popen(rec_argv, env=env, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        time.sleep(1.5)
        cpu0, t0 = cpu_seconds(rec.pid), time.monotonic()
        pub = subprocess.run([sys.executable, str(script), str(n), str(args.rate), "1" if args.clock else "0"],
                             env=env, capture_output=True, text=True, check=True)  # fmt: skip
        cpu1, t1 = cpu_seconds(rec.pid), time.monotonic()
        rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=120)
        size = sum(f.stat().st_size for f in bag.iterdir())
        run = load(bag)
        topics = 5 if args.clock else 4
        stats = run.recorder_stats or {}
        recorded = stats.get("messages", 0)

        lags = np.array([lt - cdr_stamp_ns(raw) for tp, _, lt, raw in iter_messages(bag, ["/joint_states"])])
        lag = (lags - lags.min()) * 1e-6
        print(f"recorder ({args.executor} executor), {topics} topics × {args.rate:g} Hz for {args.duration:g} s "
              f"(publisher {pub.stdout.strip()} s behind schedule at the end)")  # fmt: skip
        print(f"  published {topics * n}, recorded {recorded}, "
              f"missing {stats.get('missing')}")  # fmt: skip
        busy = cpu1 - cpu0
        print(
            f"  recorder CPU {100 * busy / (t1 - t0):.1f} % of a core, {busy / (topics * n) * 1e6:.1f} µs/message"
        )
        print(f"  bag {size / 1e6:.2f} MB ({size / (topics * n):.1f} B/message, "
              f"{'uncompressed' if args.no_compress else 'zstd chunks'})")  # fmt: skip
        print(f"  receive lag (joint_states log time − k·T): p50 {np.percentile(lag, 50):.2f} ms, "
              f"p99 {np.percentile(lag, 99):.2f} ms, max {lag.max():.2f} ms")  # fmt: skip
        t_a = time.perf_counter()
        run = load(bag)
        run_figures(run)
        dt = time.perf_counter() - t_a
        minutes = (run.t[-1] - run.t[0]) / 60.0
        per_minute = dt / minutes
        seconds = minutes * 60
        print(f"  analyze (load + metrics): {dt:.2f} s for {seconds:.0f} s of bag, {per_minute:.2f} s per bag-min")
        if rec.returncode != 0:
            print(err, file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
