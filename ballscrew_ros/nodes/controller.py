"""``controller`` node: one sliding-mode law of :mod:`ballscrew_ros.control` (SMC 9-11, CSMC 14-15, FSMC 17).

Pairs ``joint_states`` sample k (joint ``screw``; with ``feedback:=table`` joint ``table`` as x/l_p, the
full-closed loop) with the ``reference`` setpoint stamped t_k and answers with ``torque_command`` (stamp t_k) and
``controller_state`` (s, s_c, u_eq, u_switch, torque; frame_id = active law) — the same ``Controller.compute(t_k,
θ_k, ω_k, ref_k)`` call per sample as ``sim.simulate``. A repeated state (a lockstep
resend) is answered again from the cache, never computed twice.

Parameters map onto :class:`ControllerConfig`; gains left unset (``lam``, ``eta``, ``phi``) take the §6 value of
the active law. A run-time change of ``controller`` (or any gain) is validated at once and applied, bumplessly,
at the next sample computed (:class:`~ballscrew_ros.loop.control_loop.ControlLoop`): that sample is the first
whose ``controller_state`` names the new law, logged and reported as ``switch_sample`` in ``/diagnostics``.

Backlog: ``joint_states`` is read with queue depth ``state_depth`` (default 1), so a controller that fell behind
(a restart into a running realtime loop, a stalled process) answers the newest state and skips the older ones
(counted as ``skipped``; ξ and ẑ then integrate over the gap) instead of answering them late — a late answer is
dead time the plant would apply. In lockstep only one state is ever outstanding, so nothing is skipped. Every
law is run once at start-up (:func:`warm_up`), so neither the first sample nor a switch waits for the compiled
fuzzy inference to load. Time jumps: a state stamp going backwards (the plant restarted) or jumping forward by
more than ``max_gap`` resets the law (ξ = 0, ẑ = ``z_hat0``) instead of integrating across the jump; each reset
is logged and counted (``resets`` in ``diagnostics``, once a second and on every reset or switch). A stall of the
controller's own process for over ``max_gap`` (SIGSTOP, swap-out) is counted (``stalls``): the burst of stale
states it finds is skipped and the law resynchronises bumplessly at the live edge (``resyncs``; ξ with s = 0,
ẑ at its steady state), as :mod:`~ballscrew_ros.loop.control_loop` explains.

A lifecycle node (:mod:`~ballscrew_ros.nodes.lifecycle`). Activated, it subscribes to ``joint_states`` once
``torque_command`` / ``controller_state`` have ``wait_for_subscribers`` / ``wait_for_diag_subscribers`` matched
subscribers (the named ``wait_for_nodes`` / ``wait_for_diag_nodes`` among them), so a plant that waits for its
``joint_states`` subscribers starts only when every listener of the answers (plant, recorder, a test) is matched;
deactivated, it drops that subscription and answers nothing.
"""

from __future__ import annotations

import json
import time

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from ballscrew_ros.control import CONTROLLERS, warm_up
from ballscrew_ros.loop.control_loop import ControlLoop, StallWatch, controller_level
from ballscrew_ros.loop.feedback import FEEDBACKS
from ballscrew_ros.loop.trajectory import ReferenceSample
from ballscrew_ros.nodes import common as c
from ballscrew_ros.nodes.lifecycle import LoopNode
from ballscrew_ros.nodes.parameters import (
    LOOP_PARAMS,
    Param,
    axis_lead,
    config_params,
    wait_for_nodes,
    wait_for_subscribers,
)
from ballscrew_ros.nodes.spin import StopFlag, run_node
from ballscrew_ros.wire import validate
from ballscrew_ros.wire.cdr import JointStateWriter
from ballscrew_ros.wire.topics import CONTROLLER_STATE, JOINT_STATES, REFERENCE, RUN_DESCRIPTION, TORQUE_COMMAND

PARAMS = (
    Param("controller", "smc", "active law; switch at run time, bumpless", choices=tuple(CONTROLLERS)),
    *config_params(),  # the ControllerConfig fields, from their metadata (as the simulate CLI's options)
    Param("feedback", "motor", "what the law is fed back from: the screw's encoder (motor, semi-closed loop) or "
          "the table's scale (table: joint table of joint_states as x/l_p, full-closed)", choices=FEEDBACKS,
          read_only=True),
    Param("z_hat0", 0.0, "initial friction-estimate state ẑ (rad), e.g. the steady deflection on a moving "
          "reference", lo=-1.0, hi=1.0),
    Param("max_gap", 0.1, "a forward jump of the state stamps by more than this (s) resets the law, like a "
          "restart; a stall of this process for longer resynchronises it", lo=0.0, hi=1e6, lo_open=True),
    Param("state_depth", 1, "joint_states queue depth; 1 = answer the newest state only (a backlog is skipped, "
          "never answered late)", lo=1, hi=c.STREAM_DEPTH, read_only=True),
    wait_for_subscribers(0, "subscribe to joint_states only when torque_command has this many subscribers"),
    Param("wait_for_diag_subscribers", 0, "... and controller_state has this many", lo=0, hi=1000,
          read_only=True),
    wait_for_nodes(topic=TORQUE_COMMAND.name),
    wait_for_nodes("wait_for_diag_nodes", CONTROLLER_STATE.name),
    axis_lead("turns the table's reading (feedback:=table) into screw angle and the tracking error into µm"),
    *LOOP_PARAMS,
)  # fmt: skip


class ControllerNode(LoopNode):
    """The ROS side of a :class:`ControlLoop`: start gate, streams, run description and diagnostics."""

    def __init__(self, stop: StopFlag) -> None:
        super().__init__("controller", stop, PARAMS, on_change=lambda values: self.ctl.reconfigure(values))
        self.T_ns = c.period_ns(self.p["rate_hz"])
        self.sub_state = None
        self.cleanup()
        warm_up(self.ctl.T)  # the first sample and a run-time switch must not stall the loop (numba cache load)
        self.stall_watch = StallWatch(lambda: self.ctl.stalled(), lambda: self.p["max_gap"])

    def cleanup(self) -> None:
        """A fresh law and pairing (the state of a new process); no joint_states subscription."""
        self.drop(self.sub_state)
        self.sub_state = None
        self._fresh_law()

    def _fresh_law(self) -> None:
        log = self.get_logger()
        error = lambda message: log.error(message, throttle_duration_sec=1.0)  # noqa: E731
        warn = lambda message: log.warn(message, throttle_duration_sec=1.0)  # noqa: E731  (counted in diagnostics)
        self.ctl = ControlLoop(self.p.values, c.STREAM_DEPTH, warn, error, self._switched)

    def configure(self) -> None:
        # the hot path is raw CDR (ballscrew_ros.wire.cdr): pre-encoded messages re-filled in place per sample
        self.cmd = JointStateWriter([c.JOINT], n_effort=1)
        self.diag: dict[str, JointStateWriter] = {}  # per law: frame_id names it
        self.qos = c.stream_qos(self.p["qos"])
        self.state_qos = c.stream_qos(self.p["qos"], depth=self.p["state_depth"])
        self.pub_cmd = self.create_publisher(JointState, TORQUE_COMMAND.name, self.qos)
        self.pub_diag = self.create_publisher(JointState, CONTROLLER_STATE.name, self.qos)
        self.pub_desc = self.create_publisher(String, RUN_DESCRIPTION.name, c.LATCHED_QOS)
        self.diagnostics, self.reported = c.Diagnostics(self), {}  # reported: the counts of the last report
        self.create_subscription(JointTrajectory, REFERENCE.name, self._on_reference, self.qos, raw=True)
        self.steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_status, clock=self.steady)
        self.diag_listened = c.Listened(self, self.pub_diag)  # controller_state is serialized only if listened to
        self.loop = c.LoopProcess(self, self.p.values)
        self._describe()
        self.get_logger().info(f"controller: {self.ctl.law.name} {self.ctl.gains()}")

    def activate(self) -> None:
        """Arm: subscribe to joint_states once the answers have their listeners; answer again if subscribed."""
        if self.sub_state is not None:
            return
        p = self.p
        gates = (
            c.Gate(self, self.pub_cmd, p["wait_for_subscribers"], p["wait_for_nodes"]),
            c.Gate(self, self.pub_diag, p["wait_for_diag_subscribers"], p["wait_for_diag_nodes"]),
        )
        self.arm(lambda: all([gate.open() for gate in gates]), self._subscribe)  # both: each keeps its grace

    def deactivate(self) -> None:
        """Stop answering, once every reliable reader has what was sent. The joint_states subscription stays
        (states are ignored meanwhile), so a reactivated controller needs no new match."""
        self.disarm()
        c.wait_acked(self.pub_cmd, self.pub_diag)

    def reset_run(self) -> str:
        """Not active: a fresh law and pairing from the current parameters (the state of a new process)."""
        if self.active:
            raise ValueError("deactivate the controller first")
        self._fresh_law()
        self.reported = {}
        self._describe()
        return f"reset: a fresh {self.ctl.law.name} {self.ctl.gains()}"

    def _subscribe(self) -> None:
        self.stall_watch.beat(time.monotonic_ns())
        self.ctl.stall_pending = False  # a start-up stall is no backlog
        self.diag_listened.refresh()
        self.sub_state = self.create_subscription(
            JointState, JOINT_STATES.name, self._on_state, self.state_qos, raw=True
        )
        self.get_logger().info("controller: ready, listening on joint_states")

    def _describe(self) -> None:
        self.pub_desc.publish(String(data=json.dumps(self.ctl.describe(self.loop.describe()))))

    def _switched(self, k: int) -> None:
        self.get_logger().info(f"controller: switched to {self.ctl.law.name} {self.ctl.gains()} at sample {k}")
        if not self.configured:
            return
        self._describe()
        self._publish_status()

    # ----------------------------------------------------------------------------------------- samples
    def _rejected(self, topic: str, exc: validate.Rejected) -> None:
        self.ctl.counts[exc.kind] += 1
        self.get_logger().warn(f"{exc.kind} {topic} ({exc}) ignored", throttle_duration_sec=1.0)

    def _on_reference(self, data: bytes) -> None:
        try:
            points = validate.reference(data, self.T_ns)
        except validate.Rejected as exc:
            return self._rejected("reference", exc)
        pairing = self.ctl.pairing
        for k, position, velocity, acceleration in points:  # point i: sample stamp + time_from_start
            pairing.reference(k, ReferenceSample(position, velocity, acceleration))
        for pair in pairing.drain():
            self._publish(pair.k, *self.ctl.answer(pair))

    def _on_state(self, data: bytes) -> None:
        if not self.active:
            return
        try:
            k, position, velocity = validate.state(data, self.T_ns, self.ctl.joint)
        except validate.Rejected as exc:
            return self._rejected("joint_states", exc)
        ctl, now = self.ctl, time.monotonic_ns()
        self.stall_watch.beat(now)
        if not ctl.admit(k, now):
            return  # the backlog of a stall: skipped until the live edge
        theta, omega = ctl.measured(position, velocity)
        out = ctl.pairing.state(k, theta, omega)
        if out.resend is not None:  # a resend: answer again, do not compute twice
            self._publish(k, *out.resend)
            return
        if out.reset:  # a time jump (the plant restarted, or a gap > max_gap): start the law afresh
            ctl.reset()
            self._publish_status()
        for pair in out.pairs:
            self._publish(pair.k, *ctl.answer(pair))

    def _publish(self, k: int, torque: float, values: list[float]) -> None:
        """torque_command first (the plant waits for it), then controller_state if listened to; stamped t_k."""
        stamp = k * self.T_ns
        self.pub_cmd.publish(self.cmd.write(stamp, effort=(torque,)))
        if not self.diag_listened.value:
            return
        name = self.ctl.law.name
        diag = self.diag.get(name)
        if diag is None:  # frame_id = the active law
            names = c.CONTROLLER_STATE_NAMES
            diag = self.diag[name] = JointStateWriter(names, len(names), frame_id=name)
        self.pub_diag.publish(diag.write(stamp, values))

    def _publish_status(self) -> None:
        level, why = controller_level(self.ctl.counts, self.reported)
        message = f"{self.ctl.law.name}: {why}" if why else self.ctl.law.name
        values = self.ctl.status(self.loop.stats())
        self.diagnostics.publish(level, message, values, max(values["last_sample"], 0) * self.T_ns)

    def finish(self) -> None:
        self.stall_watch.close()
        self._publish_status()
        self.diagnostics.flush()  # the last status reaches bringup's summary before the process ends
        self.get_logger().info(self.ctl.summary(self.loop.gc_summary()))


def main(args: list[str] | None = None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
