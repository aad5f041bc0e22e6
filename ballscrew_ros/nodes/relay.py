"""``relay`` node: the impaired network between plant and controller (:mod:`ballscrew_ros.loop.impairment`).

Sits on the plant's ``joint_states`` / ``torque_command`` and talks to the controller on ``impaired/joint_states``
/ ``impaired/torque_command`` (start the controller with ``--ros-args -r joint_states:=impaired/joint_states
-r torque_command:=impaired/torque_command``; the reference node stays on the plant's ``joint_states``). It
subscribes to the plant only once the controller is connected. Parameters: ``delay_ms``, ``jitter_ms``, ``loss``,
``paths`` (state | command | both), ``seed`` as in the offline sweep; ``mode`` says which plant it serves (no
auto-detection: set it to the plant's mode; default lockstep).

``mode:=lockstep`` (the plant in ``mode:=lockstep``), deterministic: the relay answers every plant sample k
itself, with the torque the :class:`~ballscrew_ros.loop.impairment.Link` says the plant holds over [t_k, t_{k+1});
it forwards state k to the controller only if the link delivers it in order, and then waits for the controller's
answer before answering the plant. Delay, jitter and loss are in simulated time, so the run equals the offline
sweep run with the same seed bit for bit. Counts (lost, stale, timeouts) go to the log at the end and to
``/diagnostics``.

``mode:=realtime`` (the plant in ``mode:=realtime``): a delay line on the wall clock. Each message on an impaired
path is lost with probability ``loss`` or published after ``delay + U[0, jitter]`` from its arrival at the relay;
the n-th message of a path takes the draw of sample n of the offline link (:class:`MessageDraws`, same seed and
streams), so the drop pattern and the delays repeat given the same message sequence. Messages leave in the order
of their due times, so jitter reorders them as a network would; ``reorder`` says what becomes of a message
overtaken by a newer stamp of its path already delivered: ``drop`` (default) discards it, as the offline link's
receivers do and as DDS itself does between a writer and a best-effort reader (so the sweep's stability figures
apply); ``deliver`` publishes it late (the plant applies a late command if it is within its
``command_timeout``; the controller takes a state stamped before one it answered for a plant restart and resets
its law). Either way it is counted ``reordered``. Due messages are published by a dedicated thread that sleeps
to the earliest perf_counter_ns deadline of a heap (the executor only enqueues); the unimpaired direction is
forwarded at once from the callback. Messages are forwarded serialized and untouched (raw subscriptions; only
the stamp is read). Per path, ``<path>_sent`` / ``_delivered`` / ``_lost`` / ``_reordered`` /
``_in_flight`` and the publish lateness past the due time (µs) go to ``/diagnostics`` (1 Hz) and the close log.
The plant's ``command_timeout`` must exceed the round trip (2·delay + jitter + transport), or its watchdog and
stale check discard the delayed answers.
"""

from __future__ import annotations

import time

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from sensor_msgs.msg import JointState

from ballscrew_ros.loop.health import throttled
from ballscrew_ros.loop.relay_link import DelayLineRelay, LockstepRelay, impairment_from_params, relay_level
from ballscrew_ros.nodes import common as c
from ballscrew_ros.nodes.lifecycle import LoopNode
from ballscrew_ros.nodes.parameters import LOOP_PARAMS, Param
from ballscrew_ros.nodes.spin import StopFlag, run_node
from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns
from ballscrew_ros.wire.topics import IMPAIRED, JOINT_STATES, TORQUE_COMMAND

PARAMS = (
    Param("mode", "lockstep", "the plant's mode: lockstep (answer each sample from the seeded link, sim time) or "
          "realtime (wall-clock delay line)", choices=("lockstep", "realtime"), read_only=True),
    Param("delay_ms", 0.0, "minimum one-way delay (ms) of each impaired path", lo=0.0, hi=60_000.0,
          read_only=True),
    Param("jitter_ms", 0.0, "uniform extra delay in [0, jitter] (ms)", lo=0.0, hi=60_000.0, read_only=True),
    Param("loss", 0.0, "probability that a message is lost", lo=0.0, hi=1.0, hi_open=True, read_only=True),
    Param("paths", "both", "impaired direction(s)", choices=("state", "command", "both"), read_only=True),
    Param("seed", 0, "seed of the loss and jitter draws", lo=0, hi=2**31 - 1, read_only=True),
    Param("command_timeout", 0.0, "lockstep: plant-side watchdog of the link (s), zero torque after this "
          "silence; 0 = none (realtime: the plant's own command_timeout applies)", lo=0.0, hi=60.0,
          read_only=True),
    Param("reorder", "drop", "realtime: a message overtaken by a newer one of its path is dropped or delivered "
          "late (both counted)", choices=("drop", "deliver"), read_only=True),
    *LOOP_PARAMS,
)  # fmt: skip


class RelayNode(LoopNode):
    """The ROS side of a :class:`LockstepRelay` or :class:`DelayLineRelay`: streams, gate and diagnostics."""

    def __init__(self, stop: StopFlag) -> None:
        super().__init__("relay", stop, PARAMS)
        self.T_ns = c.period_ns(self.p["rate_hz"])
        self.impairment = impairment_from_params(self.p.values)
        self.realtime = self.p["mode"] == "realtime"
        self.k = -1  # last plant sample seen (realtime) or handled (lockstep)
        self._sub_state = None

    def configure(self) -> None:
        if self.realtime and getattr(self, "relay", None) is not None:
            raise ValueError("a realtime relay is configured once: restart the process")
        qos = c.stream_qos(self.p["qos"])
        self.to_plant = self.create_publisher(JointState, TORQUE_COMMAND.name, qos)
        self.to_ctrl = self.create_publisher(JointState, IMPAIRED + JOINT_STATES.name, qos)
        self.diagnostics, self.reported = c.Diagnostics(self), {}  # reported: the counts of the last report
        if self.realtime:
            outputs = {"states": self.to_ctrl.publish, "commands": self.to_plant.publish}
            self.relay = DelayLineRelay(self.impairment, self.p["paths"], self.p["reorder"], outputs)
            self.relay.start(self._failed)
        else:
            warn = throttled(self.get_logger().warn, periods={"mode": 5.0})
            self.relay = LockstepRelay(self.impairment, self.T_ns, self.to_ctrl.publish, self._reply, warn,
                                       self.get_logger().info)  # fmt: skip
        # realtime: the relay forwards the serialized messages untouched (raw), reading only their stamps
        on_command = self._rt_on_command if self.realtime else self._on_command
        self.create_subscription(JointState, IMPAIRED + TORQUE_COMMAND.name, on_command, qos, raw=self.realtime)
        self._qos = qos
        steady = RclpyClock(clock_type=ClockType.STEADY_TIME)  # sim time runs only once the plant has started
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.loop = c.LoopProcess(self, self.p.values)
        self.get_logger().info(f"relay: mode={self.p['mode']} {self.impairment.as_dict()}")

    def activate(self) -> None:
        # subscribe to the plant only once the controller is connected: the plant starts when it has its
        # subscribers, and a state forwarded to no one would stall the lockstep until the plant's resend
        self.arm(self._controller_connected, self._connect)

    def deactivate(self) -> None:
        self.disarm()
        self.drop(self._sub_state)
        self._sub_state = None

    def _controller_connected(self) -> bool:
        commands = self.count_publishers(IMPAIRED + TORQUE_COMMAND.name)
        return self.to_ctrl.get_subscription_count() >= 1 and commands >= 1

    def _connect(self) -> None:
        on_state = self._rt_on_state if self.realtime else self._on_state
        self._sub_state = self.create_subscription(
            JointState, JOINT_STATES.name, on_state, self._qos, raw=self.realtime
        )
        self.get_logger().info("relay: controller connected, relaying")

    def _failed(self, exc: Exception) -> None:
        self.get_logger().error(f"relay: delay line failed: {exc!r}")
        self.exit_code = 1
        self.stop.set()

    # ---------------------------------------------------------------------------------------- lockstep
    def _on_state(self, msg: JointState) -> None:
        self.relay.state(c.sample_index(c.ns_from_stamp(msg.header.stamp), self.T_ns), msg)
        self.k = self.relay.k

    def _on_command(self, msg: JointState) -> None:
        if msg.effort:
            self.relay.command(c.sample_index(c.ns_from_stamp(msg.header.stamp), self.T_ns), float(msg.effort[0]))

    def _reply(self, k: int, torque: float) -> None:
        cmd = JointState(name=[c.JOINT], effort=[torque])
        cmd.header.stamp = c.stamp_from_ns(k * self.T_ns)
        self.to_plant.publish(cmd)

    # ---------------------------------------------------------------------------------------- realtime
    def _rt_on_state(self, data: bytes) -> None:
        recv = time.perf_counter_ns()
        self.k = c.sample_index(cdr_stamp_ns(data), self.T_ns)
        self.relay.offer("states", recv, self.k, data)

    def _rt_on_command(self, data: bytes) -> None:
        recv = time.perf_counter_ns()
        self.relay.offer("commands", recv, c.sample_index(cdr_stamp_ns(data), self.T_ns), data)

    # ------------------------------------------------------------------------------------------ common
    def _publish_diagnostics(self) -> None:
        counts = self.relay.counts()
        level, why = relay_level(counts, self.reported)
        message = f"{'realtime, ' if self.realtime else ''}sample {self.k}" + (f": {why}" if why else "")
        self.diagnostics.publish(level, message, {**counts, **self.loop.stats()}, max(self.k, 0) * self.T_ns)

    def finish(self) -> None:
        if self.realtime:
            self.relay.close()
        self.get_logger().info(f"relay: done at sample {self.k}: {self.relay.counts()}; {self.loop.gc_summary()}")


def main(args: list[str] | None = None) -> int:
    return run_node(RelayNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
