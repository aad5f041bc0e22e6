"""``relay`` node: the impaired network between plant and controller (:mod:`ballscrew_ros.impairment`).

Sits on the plant's ``joint_states`` / ``torque_command`` and talks to the controller on ``impaired/joint_states``
/ ``impaired/torque_command`` (start the controller with ``--ros-args -r joint_states:=impaired/joint_states
-r torque_command:=impaired/torque_command``; the reference node stays on the plant's ``joint_states``).

Lockstep (the plant in ``mode:=lockstep``), deterministic: the relay answers every plant sample k itself, with
the torque the :class:`~ballscrew_ros.impairment.Link` says the plant holds over [t_k, t_{k+1}); it forwards state
k to the controller only if the link delivers it in order, and then waits for the controller's answer before
answering the plant. Delay, jitter and loss are in simulated time, so the run equals the offline sweep run with
the same seed bit for bit. Counts (lost, stale, timeouts) go to the log at the end and to ``diagnostics``.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ballscrew_ros.impairment import Impairment, Link
from ballscrew_ros.nodes.common import (
    JOINT,
    QOS_CHOICES,
    Param,
    Params,
    StopFlag,
    ns_from_stamp,
    period_ns,
    run_node,
    sample_index,
    stamp_from_ns,
    stream_qos,
)

PARAMS = (
    Param(
        "delay_ms", 0.0, "minimum one-way delay (ms) of each impaired path", lo=0.0, hi=60_000.0, read_only=True
    ),
    Param("jitter_ms", 0.0, "uniform extra delay in [0, jitter] (ms)", lo=0.0, hi=60_000.0, read_only=True),
    Param("loss", 0.0, "probability that a message is lost", lo=0.0, hi=1.0, hi_open=True, read_only=True),
    Param("paths", "both", "impaired direction(s)", choices=("state", "command", "both"), read_only=True),
    Param("seed", 0, "seed of the loss and jitter draws", lo=0, hi=2**31 - 1, read_only=True),
    Param(
        "command_timeout",
        0.0,
        "plant-side watchdog (s): zero torque after this silence; 0 = none",
        lo=0.0,
        hi=60.0,
        read_only=True,
    ),
    Param("rate_hz", 1000.0, "sample rate (Hz); must equal the plant's", lo=1.0, hi=100_000.0, read_only=True),
    Param("qos", "reliable", "reliability of the 1 kHz streams", choices=QOS_CHOICES, read_only=True),
)


def impairment_from_params(values: dict) -> Impairment:
    """The :class:`Impairment` the parameters describe (ValueError with the reason)."""
    return Impairment.symmetric(
        values["delay_ms"] * 1e-3,
        values["jitter_ms"] * 1e-3,
        values["loss"],
        values["seed"],
        values["command_timeout"] or None,
        paths=values["paths"],
    )


class RelayNode(Node):
    def __init__(self, stop: StopFlag) -> None:
        super().__init__("relay")
        self.stop = stop
        self.p = Params(self, PARAMS)
        self.T_ns = period_ns(self.p["rate_hz"])
        self.link = Link(impairment_from_params(self.p.values), self.T_ns)
        self.k = -1  # last plant sample handled
        self.waiting: JointState | None = None  # state forwarded to the controller, answer pending
        self.last_reply: JointState | None = None
        qos = stream_qos(self.p["qos"])
        self.to_plant = self.create_publisher(JointState, "torque_command", qos)
        self.to_ctrl = self.create_publisher(JointState, "impaired/joint_states", qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_subscription(JointState, "impaired/torque_command", self._on_command, qos)
        self._qos = qos
        self.create_timer(1.0, self._publish_diagnostics)
        # subscribe to the plant only once the controller is connected: the plant starts when it has its
        # subscribers, and a state forwarded to no one would stall the lockstep until the plant's resend
        self._gate = self.create_timer(0.01, self._connect)
        self.get_logger().info(f"relay: {self.link.impairment.as_dict()}")

    def _connect(self) -> None:
        if self.to_ctrl.get_subscription_count() >= 1 and self.count_publishers("impaired/torque_command") >= 1:
            self._gate.cancel()
            self.create_subscription(JointState, "joint_states", self._on_state, self._qos)
            self.get_logger().info("relay: controller connected, relaying")

    def _on_state(self, msg: JointState) -> None:
        k = sample_index(ns_from_stamp(msg.header.stamp), self.T_ns)
        if k == self.k:  # a lockstep resend: repeat what we did
            if self.waiting is not None:
                self.to_ctrl.publish(self.waiting)
            elif self.last_reply is not None:
                self.to_plant.publish(self.last_reply)
            return
        if k == 0 and self.k > 0:
            self.get_logger().info("relay: plant restarted at t = 0, new link run")
            self.link.reset()
        elif k != self.k + 1:
            self.get_logger().warn(f"relay: plant sample {k} after {self.k}; ignored", throttle_duration_sec=1.0)
            return
        self.k = k
        if self.link.state_answered(k):
            self.waiting = msg
            self.to_ctrl.publish(msg)
        else:
            self._reply(k)

    def _on_command(self, msg: JointState) -> None:
        if self.waiting is None or not msg.effort:
            return
        k = sample_index(ns_from_stamp(msg.header.stamp), self.T_ns)
        if k != self.k:
            return  # a duplicate answer to an earlier sample
        u = float(msg.effort[0])
        self.waiting = None
        self.link.send_command(k, u if math.isfinite(u) else math.nan)
        self._reply(k)

    def _reply(self, k: int) -> None:
        cmd = JointState(name=[JOINT], effort=[self.link.hold(k)])
        cmd.header.stamp = stamp_from_ns(k * self.T_ns)
        self.last_reply = cmd
        self.to_plant.publish(cmd)

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f"{self.get_namespace().rstrip('/')}/relay", hardware_id="ballscrew_ros")
        status.message = f"sample {self.k}"
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self.link.counts.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = stamp_from_ns(max(self.k, 0) * self.T_ns)
        self.pub_diag.publish(msg)

    def close(self) -> None:
        self.get_logger().info(f"relay: done at sample {self.k}: {self.link.counts}")


def main(args: list[str] | None = None) -> int:
    return run_node(RelayNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
