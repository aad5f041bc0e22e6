"""``plant`` node: the ball-screw axis of eqs (1)-(5) behind ``joint_states``; its loop is :class:`~ballscrew_ros.
loop.plant_loop.PlantLoop`.

Publishes ``joint_states`` (θ, ω, effort = torque held over the interval that ended at the sample; stamp t_k =
k·T; with ``backlash`` > 0 the two-mass axis of §2.1 and a second joint ``table``: x_t, ẋ_t, contact force)
and, as the owner of simulated time, ``/clock`` t_k at every ``rate_hz / clock_rate_hz``-th sample (0 = none, a
graph's second axis); subscribes ``torque_command`` (stamp = the sample it answers; both raw CDR); publishes
``/diagnostics`` (rate, jitter, latency, missed samples, watchdog count; level from :func:`~ballscrew_ros.loop.
plant_loop.plant_level`) once a second and at the end. Services (as gazebo_ros's simulator): ``~/reset`` (state
and simulated time back to the initial values, as a restart), ``~/pause``, ``~/unpause`` (std_srvs/Trigger).
Malformed commands (an effort not of one value) and, in lockstep, answers to a sample already stepped (``stale``)
are counted, warned about and ignored. A lifecycle node (:mod:`~ballscrew_ros.nodes.lifecycle`): activated, it
starts once ``joint_states`` has ``wait_for_subscribers`` matched subscribers, the ``wait_for_nodes`` among them,
and ``torque_command`` a publisher (controllers and references gating their own ``joint_states`` subscription on
their listeners make this cover the whole graph); deactivated, it pauses, as ``~/pause``. ``mode:=lockstep`` steps
one period per answer, the calls of ``sim.simulate``; ``mode:=realtime`` publishes (and resends) state 0 until it
is answered, starts the wall-clock schedule at that answer (``wait_for_answer``; not with
``wait_for_subscribers:=0``) and ticks on a dedicated thread or an executor timer (``scheduler``), the torque of
each period from the command hold (:mod:`ballscrew_ros.loop.hold`: ``hold``, ``command_timeout``, ``max_torque``).
``axis:=FILE`` (:mod:`ballscrew_ros.physics.axis_file`, doc/axis.md) describes the axis instead of ``preset``.
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from ballscrew_ros.loop.health import throttled
from ballscrew_ros.loop.plant_loop import PlantLoop, axis_of, clock_depth, clock_period, describe, plant_level
from ballscrew_ros.nodes import common as c
from ballscrew_ros.nodes.lifecycle import LoopNode
from ballscrew_ros.nodes.parameters import LOOP_PARAMS, Param, wait_for_nodes, wait_for_subscribers
from ballscrew_ros.nodes.spin import StopFlag, run_node
from ballscrew_ros.physics.params import PRESETS, BacklashParams
from ballscrew_ros.wire.topics import CLOCK, JOINT_STATES, RUN_DESCRIPTION, TORQUE_COMMAND

_BL = BacklashParams()  # the coupling's defaults (physics/params.py cites their sources)

PARAMS = (
    Param("mode", "realtime", "realtime: wall-clock 1 kHz loop; lockstep: step only when answered",
          choices=("realtime", "lockstep"), read_only=True),
    Param("preset", "true", "Table 2 friction preset of the simulated axis", choices=tuple(PRESETS),
          read_only=True),
    Param("axis", "", "axis description YAML (doc/axis.md; a path, or a shipped axis: true, nominal, bound): its "
          "mechanics, friction, backlash and encoder replace preset and the coupling and encoder parameters (then "
          "left out), its torque limit sets max_torque; empty = preset and those parameters", read_only=True),
    Param("theta0", 0.0, "initial screw angle θ (rad)", per_run=True),
    Param("omega0", 0.0, "initial speed ω (rad/s)", per_run=True),
    Param("z0", 0.0, "initial bristle deflection z (rad)", per_run=True),
    Param("command_timeout", 0.005, "realtime watchdog: zero torque if no valid command for this long (s)",
          lo=0.0, hi=10.0, lo_open=True),
    Param("max_torque", 100.0, "saturation of the applied torque (N·m)", lo=0.0, hi=1e6, lo_open=True),
    Param("torque_noise", 0.0, "a torque disturbance inside the plant: white noise of this RMS (N·m), a new draw "
          "each sample period, added to the applied torque but not to the effort published (an unmeasured "
          "disturbance); 0 = none", lo=0.0, hi=1e3, read_only=True),
    Param("noise_seed", 0, "seed of torque_noise's draws", lo=0, hi=2**31 - 1, read_only=True),
    Param("encoder_resolution", 0.0, "encoder quantum of θ (rad; the table's scale: l_p times it); 0 = ideal",
          lo=0.0, hi=1.0, read_only=True),
    Param("backlash", 0.0, "deadband between nut and table, total width (m of travel); > 0 makes the axis two "
          "masses (joint_states: screw and table), 0 = the rigid axis of eq (5)", lo=0.0, hi=1e-3, read_only=True),
    Param("backlash_asymmetry", _BL.asymmetry, "split of the deadband: b± = backlash·(1 ± a)/2", lo=-1.0, hi=1.0,
          lo_open=True, hi_open=True, read_only=True),
    Param("axial_stiffness", _BL.stiffness, "axial stiffness k_a of screw, nut and bearings (N/m)", lo=0.0,
          hi=1e12, lo_open=True, read_only=True),
    Param("contact_damping", _BL.damping, "damping c_a across the contact (N·s/m)", lo=0.0, hi=1e9,
          read_only=True),
    Param("table_viscous", _BL.table_viscous, "viscous friction c_t of the table's guides (N·s/m)", lo=0.0,
          hi=1e9, read_only=True),
    Param("duration", 0.0, "stop after this much simulated time (s); 0 = run until stopped", lo=0.0, hi=1e6,
          per_run=True),
    Param("on_finish", "exit", "after duration: exit the process, or deactivate (paused at the end; ~/reset, then "
          "activate, starts the next run: a session's plant)", choices=("exit", "deactivate"), read_only=True),
    wait_for_subscribers(2, "start only when joint_states has this many subscribers (controller, reference, ...)"),
    wait_for_nodes(topic=JOINT_STATES.name),
    Param("hold", "arrival", "realtime: apply a command when it arrives, or from the next tick",
          choices=("arrival", "tick")),
    Param("scheduler", "thread", "realtime: tick from a dedicated sleeping thread or from an executor timer "
          "(EventsExecutor)", choices=("thread", "executor"), read_only=True),
    Param("resend_period", 0.5, "lockstep (and realtime state 0): republish the pending state after this long "
          "without an answer (s)", lo=0.0, hi=60.0, lo_open=True),
    Param("timing_log", "", "realtime: write every command arrival (period, offset ns, sample answered) and "
          "watchdog period to this .npz at the end, for an exact offline replay; empty = off", read_only=True),
    Param("wait_for_answer", True, "realtime: start the wall-clock schedule when state 0 is answered (the loop is "
          "closed)", read_only=True),
    Param("clock_rate_hz", c.CLOCK_RATE_HZ, "rate of /clock in simulated time (Hz; must divide rate_hz); 0 = no "
          "/clock (a second axis of a graph)", lo=0.0, hi=100_000.0, read_only=True),
    *LOOP_PARAMS,
)  # fmt: skip


def clock_qos(clock_every: int) -> QoSProfile:
    """QoS of ``/clock`` (:func:`~ballscrew_ros.loop.plant_loop.clock_depth`): reliable, transient local."""
    depth = clock_depth(clock_every, c.STREAM_DEPTH)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip


class PlantNode(LoopNode):
    """The ROS side of a :class:`PlantLoop`: its start gate, streams, timers and diagnostics."""

    def __init__(self, stop: StopFlag) -> None:
        super().__init__("plant", stop, PARAMS, on_change=lambda values: self._retune(values), sim_time=False)
        self.axis = axis_of(self.p.values, {p.name: p.default for p in PARAMS})
        if self.axis is not None and self.axis.torque_limit is not None:  # the file's limit, shown as max_torque
            result = self.set_parameters([Parameter("max_torque", value=self.axis.torque_limit)])[0]
            if not result.successful:
                raise ValueError(f"axis:={self.p['axis']}: mechanics.torque_limit: {result.reason}")
        self.T_ns = c.period_ns(self.p["rate_hz"])
        self.clock_every = clock_period(self.p["rate_hz"], self.p["clock_rate_hz"])
        self._start_timer = None
        self._deactivate_due = False
        self.cleanup()

    def cleanup(self) -> None:
        """A fresh run (the state of a new process); refused once the run has started (``~/reset`` restarts it)."""
        if getattr(self, "run", None) is not None and self.run.started:
            raise ValueError("the run has started: ~/reset takes it back to its initial state")
        self._new_run()

    def _new_run(self) -> None:
        """A :class:`PlantLoop` from the current parameters."""
        self.run = PlantLoop(self.p.values, self.T_ns, self._emit, self._finish, throttled(self.get_logger().warn),
                             self.axis)  # fmt: skip

    def _retune(self, values: dict[str, Any]) -> None:
        if getattr(self, "run", None) is not None:  # not before the first run (the axis file's max_torque)
            self.run.retune(values)

    def configure(self) -> None:
        qos = c.stream_qos(self.p["qos"])
        self.pub_state = self.create_publisher(JointState, JOINT_STATES.name, qos)
        self.pub_clock = (
            self.create_publisher(Clock, CLOCK.name, clock_qos(self.clock_every)) if self.clock_every else None
        )
        self.pub_desc = self.create_publisher(String, RUN_DESCRIPTION.name, c.LATCHED_QOS)
        self.diagnostics, self.reported = c.Diagnostics(self), {}  # reported: the counts of the last report
        for name, action in (("pause", lambda now: self.run.pause(now)), ("unpause", self._unpause)):
            self.create_service(Trigger, f"~/{name}", self._service(name, action))
        # the hot path is raw CDR (ballscrew_ros.wire.cdr): no message objects built or converted per sample
        self.sub_cmd = self.create_subscription(JointState, TORQUE_COMMAND.name, self._on_command, qos, raw=True)
        self.clock_msg = Clock()
        # the plant is the clock source of sim time: its own timers run on the steady wall clock
        self.steady = steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.create_timer(self.p["resend_period"] / 2, self._resend, clock=steady)
        self.loop = c.LoopProcess(self, self.p.values)
        self._describe()

    def _describe(self) -> None:
        """The latched run description, with the process (pid, host) that runs this plant."""
        desc = {**describe(self.p.values, self.loop.describe(), self.axis), "pid": os.getpid(),
                "host": socket.gethostname()}  # fmt: skip
        self.pub_desc.publish(String(data=json.dumps(desc)))

    def activate(self) -> None:
        """Arm the start gate (first activation) or resume a deactivated run, as ``~/unpause``."""
        if self.run.started:
            self._unpause(time.perf_counter_ns())
            return
        self._gate = c.Gate(self, self.pub_state, self.p["wait_for_subscribers"], self.p["wait_for_nodes"])
        self._start_timer = self.create_timer(0.01, self._try_start, clock=self.steady)
        plant = f"axis={self.p['axis']}" if self.axis else f"preset={self.p['preset']}"
        self.get_logger().info(
            f"plant: mode={self.p['mode']} rate={self.p['rate_hz']:g} Hz {plant} "
            f"waiting for {self.p['wait_for_subscribers']} subscriber(s) of joint_states"
        )

    def deactivate(self) -> None:
        """Pause a started run (as ``~/pause``), or disarm the start gate."""
        if self.run.started:
            self.run.pause(time.perf_counter_ns())
        elif self._start_timer is not None:
            self.destroy_timer(self._start_timer)
            self._start_timer = None

    def _emit(self, data: bytes) -> None:
        """A new state: joint_states first (it is on the critical path), then /clock at every clock_every-th."""
        self.pub_state.publish(data)
        if self.clock_every and not self.run.k % self.clock_every:
            self._publish_clock()

    def _publish_clock(self, k: int | None = None) -> None:
        clock = self.clock_msg.clock
        clock.sec, clock.nanosec = divmod((self.run.k if k is None else k) * self.T_ns, 1_000_000_000)
        self.pub_clock.publish(self.clock_msg)

    def _try_start(self) -> None:
        """Start once joint_states has its subscribers and (unless none are awaited) a torque_command publisher."""
        waited = self.p["wait_for_subscribers"]
        if self.run.started or (waited and self.sub_cmd.get_publisher_count() < 1) or not self._gate.open():
            return
        self.destroy_timer(self._start_timer)
        self._start_timer = None
        schedule_now = self.run.start(waited)
        self.get_logger().info("plant: starting")
        if self.pub_clock is not None:
            self._publish_clock()
        if schedule_now:  # else the schedule starts with the answer to state 0 (_on_command)
            self._start_schedule(time.perf_counter_ns())
        self.pub_state.publish(self.run.state())

    def _start_schedule(self, origin: int) -> None:
        self.run.begin(origin)
        if self.p["scheduler"] == "thread":
            self.run.start_thread(self.stop, self._failed)
        else:  # an executor timer: one run.tick per call, as the thread's
            self._tick_timer = self.create_timer(self.run.T, lambda: self.run.tick(time.perf_counter_ns()),
                                                 clock=self.steady)  # fmt: skip

    def _failed(self, exc: Exception) -> None:
        self.get_logger().error(f"realtime loop failed: {exc!r}")
        self.exit_code = 1
        self.stop.set()

    def _on_command(self, data: bytes) -> None:
        recv = time.perf_counter_ns()
        if self.run.receive(recv, data):
            self._start_schedule(recv)  # the loop is closed: the wall clock starts at this answer
        if self._deactivate_due:
            self._deactivate_finished()

    def _deactivate_finished(self) -> None:
        """``on_finish:=deactivate``, the run done: once its last state and /clock are acknowledged, go inactive
        (on the executor's thread: the realtime loop finishes on its own)."""
        self._deactivate_due = False
        c.wait_acked(self.pub_state, self.pub_clock, self.diagnostics.pub)
        self.trigger_deactivate()

    def _resend(self) -> None:
        if self._deactivate_due:
            self._deactivate_finished()
        if self.run.resend(self.p["resend_period"]):
            self.get_logger().warn(
                f"no answer to sample {self.run.k} yet: republishing it", throttle_duration_sec=5.0
            )
            self.pub_state.publish(self.run.state_bytes())
            if self.pub_clock is not None:  # the last tick again: a reference following /clock resends from it
                self._publish_clock(self.run.k // self.clock_every * self.clock_every)

    def _finish(self) -> None:
        """``duration`` is stepped (called once, by the loop)."""
        self.run.finished = True
        self._wrap_up()
        self.get_logger().info(self.run.summary(self.loop.stats(), self.loop.gc_summary()))
        if self.p["on_finish"] == "deactivate":
            self._deactivate_due = True
        else:
            self.stop.set()

    def _wrap_up(self) -> None:
        self.run.t_end_wall = time.perf_counter_ns()
        self.run.write_timing_log(self.p["timing_log"])
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        level, why = plant_level(self.run, self.reported, time.monotonic())
        message = f"{self.run.status}: {why}" if why else self.run.status
        self.diagnostics.publish(level, message, self.run.stats(self.loop.stats()), self.run.k * self.T_ns, repr)

    # ---------------------------------------------------------------------------------------- services
    def _service(self, name: str, action: Callable[[int], None]) -> Callable[[Any, Any], Any]:
        def serve(_request: Any, response: Any) -> Any:
            action(time.perf_counter_ns())
            response.success, response.message = True, f"{name}: sample {self.run.k}, {self.run.status}"
            self.get_logger().info(f"plant: {response.message}")
            return response

        return serve

    def reset_run(self) -> str:
        """Active: the run back to its initial state (:meth:`PlantLoop.reset`). Not active: a fresh run from the
        current parameters (initial state, duration), started by the next activation."""
        if self.active:
            self.run.reset(time.perf_counter_ns())
            if self.pub_clock is not None and self.run.paused:
                self._publish_clock()  # sim time goes back to 0 now (unpaused, with state 0)
            return f"reset: sample {self.run.k}, {self.run.status}"
        if self.run.thread is not None:
            self.run.thread.join(timeout=2.0)
        self.drop(getattr(self, "_tick_timer", None))
        self._tick_timer = None
        self._new_run()
        self.reported = {}
        self._describe()
        return f"reset: a fresh run of {self.p['duration']:g} s from θ0 = {self.p['theta0']:g} rad"

    def _unpause(self, now: int) -> None:
        pending = self.run.unpause(now)
        if pending is not None:  # lockstep: the pending state again, its answer repeated from the cache
            self.pub_state.publish(pending)

    def finish(self) -> None:
        self.stop.set()
        if self.run.thread is not None:
            self.run.thread.join(timeout=2.0)
        if not self.run.finished:
            self._wrap_up()
        # the last state and /clock must reach every reliable reader (controller, recorders) before the
        # participant goes away, or a loaded reader loses the run's tail; within one deadline for both (a dead
        # reader never acknowledges: the plant must still end well inside its stop limit)
        if not c.wait_acked(self.pub_state, self.pub_clock):
            self.get_logger().warn(f"plant: a reader did not acknowledge the last samples in {c.ACK_TIMEOUT:g} s")
        time.sleep(0.2)  # and the diagnostics


def main(args: list[str] | None = None) -> int:
    return run_node(PlantNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
