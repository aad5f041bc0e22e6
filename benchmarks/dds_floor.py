"""The floor under the realtime loop: a bare rclpy ping-pong at 1 kHz between two processes (prints figures).

    .venv/bin/python benchmarks/dds_floor.py                 # 30 s, reliable, SCHED_FIFO priority 50
    .venv/bin/python benchmarks/dds_floor.py --duration 60 --qos best_effort --priority 0   # normal scheduling

No physics, no control law: the pinger (this process) publishes a ``sensor_msgs/JointState`` on a 1 kHz
wall-clock schedule from a dedicated thread that sleeps to each deadline (as the realtime plant does), the echo
process (EventsExecutor, as every node) answers each with a ``JointState`` of the same stamp, serialized by hand
and published / taken raw as the nodes do (:mod:`ballscrew_ros.wire.cdr`), or typed with ``--typed``. Both
processes put every thread on ``SCHED_FIFO`` at ``--priority`` once their node exists, as the loop nodes do with
``thread_priority`` (:func:`ballscrew_ros.loop.realtime.apply`; 0 = normal scheduling; refused without
CAP_SYS_NICE, then printed). The figures are what any Python rclpy loop on this machine can do at best: wake-up
lateness against the schedule, round trip publish → answer received, and how many periods are missed (the answer
arrives after the next deadline, or never), as the plant counts them. ``benchmarks/loop.py`` runs :func:`measure`
right after each of its realtime runs, at the same priority and load, to compare.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from ballscrew_ros.loop import memory, realtime
from ballscrew_ros.wire import cdr


def _applied(a: realtime.Applied) -> dict[str, Any]:
    return {**a.as_dict(), "threads": a.threads, "warning": a.warning}


def _normal_scheduling_all() -> None:
    """Every thread of this process back on SCHED_OTHER (the caller, e.g. loop.py, spawns normal processes)."""
    for tid in realtime.thread_ids():
        with contextlib.suppress(ProcessLookupError):
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))


def echo(qos_name: str, priority: int, typed: bool = False) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stream_qos
    from ballscrew_ros.nodes.spin import make_executor

    rclpy.init()
    node = rclpy.create_node("floor_echo")
    qos = stream_qos(qos_name)
    pub = node.create_publisher(JointState, "floor_pong", qos)
    if typed:
        out = JointState(name=["screw"], effort=[0.0])

        def on_ping(msg: JointState) -> None:
            out.header.stamp = msg.header.stamp
            out.effort[0] = msg.position[0]
            pub.publish(out)

    else:  # as the nodes do: raw CDR in and out (ballscrew_ros.wire.cdr)
        writer = cdr.JointStateWriter(["screw"], n_effort=1)

        def on_ping(data: bytes) -> None:  # type: ignore[misc]
            stamp, _, position, _, _ = cdr.read_joint_state(data)
            pub.publish(writer.write(stamp, effort=position))

    node.create_subscription(JointState, "floor_ping", on_ping, qos, raw=not typed)
    executor = make_executor()
    executor.add_node(node)
    applied = realtime.apply(realtime.Policy(priority=priority))
    print(json.dumps(_applied(applied)), flush=True)  # read back by the pinger
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


def ping(duration: float, qos_name: str, priority: int = 50, typed: bool = False) -> dict[str, Any]:
    """The pinger's side (an echo process must be running): figures of ``duration`` s of 1 kHz ping-pong.

    Own rclpy context, shut down at the end; this process's threads get ``priority`` for the run and go back to
    normal scheduling after it."""
    import rclpy
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stream_qos
    from ballscrew_ros.nodes.spin import make_executor

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("floor_ping", context=context)
    executor = make_executor(context)
    spinning = threading.Event()
    spinner: threading.Thread | None = None
    gc_watch = memory.GcWatch()
    try:
        qos = stream_qos(qos_name)
        pub = node.create_publisher(JointState, "floor_ping", qos)
        n = round(duration * 1000)
        sent = np.zeros(n, dtype=np.int64)
        recv = np.zeros(n, dtype=np.int64)

        def on_pong(msg: Any) -> None:
            stamp = (
                cdr.stamp_ns(msg)
                if isinstance(msg, bytes)
                else msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            )
            k = stamp // 1_000_000
            if 0 <= k < n and not recv[k]:
                recv[k] = time.perf_counter_ns()

        node.create_subscription(JointState, "floor_pong", on_pong, qos, raw=not typed)
        executor.add_node(node)
        applied = realtime.apply(realtime.Policy(priority=priority))  # DDS threads exist: they get it too
        spinning.set()

        def spin() -> None:
            while spinning.is_set():
                executor.spin_once(timeout_sec=0.05)

        spinner = threading.Thread(target=spin, daemon=True)  # inherits the policy of this thread
        spinner.start()
        deadline = time.monotonic() + 30
        while node.count_subscribers("floor_ping") < 1 or node.count_publishers("floor_pong") < 1:
            if time.monotonic() > deadline:
                raise RuntimeError("echo process did not appear")
            time.sleep(0.05)
        time.sleep(0.5)
        msg = JointState(name=["screw"], position=[0.0])
        writer = cdr.JointStateWriter(["screw"], n_position=1)
        late = np.zeros(n, dtype=np.int64)
        gc_watch.count, gc_watch.longest_ns = [0, 0, 0], [0, 0, 0]  # the collections of the loop only
        origin = time.perf_counter_ns() + 1_000_000
        for k in range(n):
            due = origin + k * 1_000_000
            now = time.perf_counter_ns()
            if due > now:
                time.sleep((due - now) * 1e-9)
            now = time.perf_counter_ns()
            late[k] = now - due
            if typed:
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
                msg.position[0] = float(k)
                sent[k] = time.perf_counter_ns()
                pub.publish(msg)
            else:
                data = writer.write(k * 1_000_000, position=(float(k),))
                sent[k] = time.perf_counter_ns()
                pub.publish(data)
        time.sleep(0.3)
        gc = gc_watch.stats()
    finally:
        spinning.clear()
        if spinner is not None:
            spinner.join(2)
        gc_watch.close()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.try_shutdown()
        if priority > 0:
            _normal_scheduling_all()
    wall = (time.perf_counter_ns() - origin) * 1e-9
    got = recv > 0
    rtt = (recv[got] - sent[got]) * 1e-3 if got.any() else np.array([np.nan])
    # a period is missed if its answer arrives after the next deadline or never (what the plant counts as missed)
    due_next = origin + (np.arange(n) + 1) * 1_000_000
    never = int(np.sum(~got))
    missed = never + int(np.sum(recv[got] > due_next[got]))
    return {
        "periods": n,
        "wall": wall,
        "never": never,
        "missed": missed,
        "lost_fraction": missed / n if n else float("nan"),
        "late_p50": float(np.percentile(late, 50) * 1e-3),
        "late_p99": float(np.percentile(late, 99) * 1e-3),
        "late_max": float(late.max() * 1e-3),
        "rtt_p50": float(np.percentile(rtt, 50)),
        "rtt_p99": float(np.percentile(rtt, 99)),
        "rtt_max": float(np.max(rtt)),
        "rtt_over_1ms": int(np.sum(rtt > 1000.0)),
        "gc_collections": gc["gc_collections"],
        "gc_longest_us": gc["gc_longest_us"],
        "applied": _applied(applied),
    }


def flat_out(steps: int, qos_name: str = "reliable") -> dict[str, Any]:
    """The lockstep floor (an echo process must be running): ``steps`` round trips as fast as they go, the next
    ping sent from the callback of the previous pong (one round trip per step, as a lockstep plant waits for its
    torque). Normal scheduling. Round trips per second and the wall time."""
    import rclpy
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stream_qos
    from ballscrew_ros.nodes.spin import make_executor

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("floor_flat_out", context=context)
    executor = make_executor(context)
    done = threading.Event()
    writer = cdr.JointStateWriter(["screw"], n_position=1)
    try:
        qos = stream_qos(qos_name)
        pub = node.create_publisher(JointState, "floor_ping", qos)

        def on_pong(data: bytes) -> None:
            k = cdr.stamp_ns(data) // 1_000_000 + 1
            if k >= steps:
                done.set()
                return
            pub.publish(writer.write(k * 1_000_000, position=(float(k),)))

        node.create_subscription(JointState, "floor_pong", on_pong, qos, raw=True)
        executor.add_node(node)
        deadline = time.monotonic() + 30
        while node.count_subscribers("floor_ping") < 1 or node.count_publishers("floor_pong") < 1:
            if time.monotonic() > deadline:
                raise RuntimeError("echo process did not appear")
            executor.spin_once(timeout_sec=0.05)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.05)
        t0 = time.perf_counter()
        pub.publish(writer.write(0, position=(0.0,)))
        while not done.is_set() and time.perf_counter() - t0 < 600:
            executor.spin_once(timeout_sec=0.1)
        wall = time.perf_counter() - t0
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.try_shutdown()
    return {"steps": steps, "wall": wall, "round_trips_per_s": steps / wall if done.is_set() else float("nan")}


def with_echo(qos_name: str, priority: int, typed: bool, run: Any) -> tuple[Any, dict[str, Any]]:
    """``run()`` with an echo process up (its scheduling returned beside what ``run`` returns)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    cmd = [sys.executable, os.path.abspath(__file__), "--echo", "--qos", qos_name, "--priority", str(priority)]
    cmd += ["--typed"] if typed else []
    child = subprocess.Popen(cmd, env=os.environ.copy(), stdout=subprocess.PIPE, text=True)
    try:
        r = run()
    finally:
        child.terminate()
        try:
            out, _ = child.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            child.kill()
            out, _ = child.communicate()
    applied: dict[str, Any] = {}
    for line in out.splitlines():
        with contextlib.suppress(ValueError):
            applied = json.loads(line)
    return r, applied


def measure(
    duration: float, qos_name: str = "reliable", priority: int = 50, typed: bool = False
) -> dict[str, Any]:
    """One floor run: start the echo process, ping it for ``duration`` s, stop it. The figures of :func:`ping`,
    with ``echo_applied`` (the echo's scheduling) added.

    ``missed``: periods whose answer came after the next deadline or never; ``lost_fraction`` = missed /
    periods; ``never``: never answered; ``late_*``: wake-up lateness (µs), ``rtt_*``: round trip (µs)."""
    r, r["echo_applied"] = with_echo(qos_name, priority, typed, lambda: ping(duration, qos_name, priority, typed))
    return r


def describe_applied(a: dict[str, Any]) -> str:
    if not a:
        return "n/a"
    text = f"{a['scheduling']} priority {a['priority']} on {a.get('threads', '?')} threads"
    return text + (f" (REFUSED: {a['warning'].split(';')[0]})" if a.get("warning") else "")


def report(r: dict[str, Any], indent: str = "  ") -> list[str]:
    """The figures of :func:`measure`, one line each."""
    return [
        f"{indent}scheduling        pinger {describe_applied(r['applied'])}; "
        f"echo {describe_applied(r['echo_applied'])}",
        f"{indent}wake-up late µs   p50 {r['late_p50']:.0f}  p99 {r['late_p99']:.0f}  max {r['late_max']:.0f}",
        f"{indent}round trip µs     p50 {r['rtt_p50']:.0f}  p99 {r['rtt_p99']:.0f}  max {r['rtt_max']:.0f}  "
        f"(> 1 ms: {r['rtt_over_1ms']})",
        f"{indent}periods           {r['periods']}  missed {r['missed']} ({100 * r['lost_fraction']:.2f} %: "
        f"answer after the next deadline or never; never answered {r['never']})",
        f"{indent}GC (pinger)       {r['gc_collections']:.0f} collections, longest {r['gc_longest_us']:.0f} µs",
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds of 1 kHz ping-pong")
    ap.add_argument("--qos", default="reliable", choices=["reliable", "best_effort"])
    ap.add_argument(
        "--priority", type=int, default=50, help="SCHED_FIFO priority of both processes (1-99); 0 = normal"
    )
    ap.add_argument(
        "--typed", action="store_true", help="typed messages (rclpy conversions) instead of the nodes' raw CDR"
    )
    ap.add_argument("--flat-out", type=int, metavar="STEPS", help="the lockstep floor instead: STEPS round trips "
                    "as fast as they go, normal scheduling")  # fmt: skip
    ap.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    realtime.Policy(priority=args.priority)  # validates the range
    if args.echo:
        return echo(args.qos, args.priority, args.typed)
    if args.flat_out:
        before = os.getloadavg()[0]
        r, _ = with_echo(args.qos, 0, False, lambda: flat_out(args.flat_out, args.qos))
        print(f"flat-out rclpy ping-pong, raw CDR, qos {args.qos}: {r['steps']} round trips in {r['wall']:.2f} s, "
              f"{r['round_trips_per_s']:.0f}/s (load {before:.2f} before)")  # fmt: skip
        return 0
    before = os.getloadavg()[0]
    r = measure(args.duration, args.qos, args.priority, args.typed)
    print(
        f"bare rclpy ping-pong at 1 kHz, {'typed' if args.typed else 'raw CDR'}, {args.duration:g} s, "
        f"qos {args.qos}, priority {args.priority}, "
        f"{os.cpu_count()} cores (load {before:.2f} before, {os.getloadavg()[0]:.2f} after)"
    )
    print("\n".join(report(r)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
