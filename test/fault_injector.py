"""A misbehaving controller process for test_faults: answers lockstep ``joint_states`` with a fixed script of
bad and good ``torque_command`` messages (real rclpy, its own process and DDS participant).

For each new sample k < N it publishes, in this order (one writer: DDS keeps the order): an empty effort, a
two-element effort, a command stamped for the older sample k − 1 (out of order), then the answer of sample k
from :func:`answer` — NaN, +inf or −1e12 on some samples, else a finite torque. A repeated sample (a lockstep
resend) is not answered again, so the plant's counters have exact expected values (:func:`expected_counts`).

Usage: ``python test/fault_injector.py N`` (stop with SIGINT/SIGTERM).
"""

from __future__ import annotations

import math
import signal
import sys

T_NS = 1_000_000
STALE_TORQUE = 50.0
WRONG_LENGTH = [9.0, 9.0]


def answer(k: int) -> float:
    """The torque command answering sample k (N·m): NaN / +inf / −1e12 on k mod 10 = 3 / 5 / 7."""
    bad = {3: math.nan, 5: math.inf, 7: -1e12}
    return bad.get(k % 10, 12.0 * math.sin(2.0 * math.pi * k / 100.0))


def script(k: int) -> list[tuple[int, list[float]]]:
    """(stamped sample, effort) of every message published on receiving sample k, in publish order."""
    out: list[tuple[int, list[float]]] = [(k, []), (k, list(WRONG_LENGTH))]
    if k > 0:
        out.append((k - 1, [STALE_TORQUE]))
    out.append((k, [answer(k)]))
    return out


def expected_counts(n: int) -> dict[str, int]:
    """What the plant must count after answering samples 0..n−1 with :func:`script`."""
    return {
        "nonfinite": sum(not math.isfinite(answer(k)) for k in range(n)),
        "saturated": sum(answer(k) == -1e12 for k in range(n)),
        "malformed": 2 * n,
        "stale": n - 1,
    }


def main(argv: list[str]) -> int:
    import rclpy
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import (
        JOINT,
        ns_from_stamp,
        sample_index,
        stamp_from_ns,
        stream_qos,
    )
    from ballscrew_ros.nodes.spin import make_executor

    n = int(argv[0])
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.append(True))
    node = rclpy.create_node("fault_injector")
    pub = node.create_publisher(JointState, "torque_command", stream_qos())
    answered: set[int] = set()

    def on_state(msg: JointState) -> None:
        k = sample_index(ns_from_stamp(msg.header.stamp), T_NS)
        if k in answered or k >= n:
            return
        answered.add(k)
        for stamp_k, effort in script(k):
            cmd = JointState(name=[JOINT], effort=effort)
            cmd.header.stamp = stamp_from_ns(stamp_k * T_NS)
            pub.publish(cmd)

    executor = make_executor()
    executor.add_node(node)
    subscribed = False
    while not stop and rclpy.ok():
        # subscribe only once the plant reads our commands: an answer sent to no one would stall the lockstep
        if not subscribed and pub.get_subscription_count() >= 1:
            node.create_subscription(JointState, "joint_states", on_state, stream_qos())
            subscribed = True
            print("fault_injector: plant connected", flush=True)
        executor.spin_once(timeout_sec=0.02)
    print(f"fault_injector: answered {len(answered)} samples", flush=True)
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
