"""``plant`` node: the ball-screw axis of eqs (1)-(5) (:class:`BallScrewPlant`) behind ``joint_states``.

Publishes ``joint_states`` (θ, ω, effort = torque held over the interval that ended at the sample; stamp = sample
time t_k = k·T), subscribes ``torque_command`` (stamp = the sample it answers), publishes ``diagnostics``
(rate, jitter, latency, missed samples, watchdog count) once a second and at the end. A command whose effort is
not exactly one value is ``malformed`` and no answer; in lockstep an answer to an already stepped sample is
``stale`` and ignored; both are counted and warned about.

Start gate: the plant starts once ``joint_states`` has ``wait_for_subscribers`` matched subscribers and its own
``torque_command`` subscription is matched to a publisher (controllers and references that gate their own
``joint_states`` subscription on their listeners make this cover the whole graph).

mode ``lockstep``: publish state k, wait for the command stamped t_k, step one period, publish state k+1 —
deterministic, the same sequence of ``plant.step(u, T)`` calls as ``sim.simulate``. In both modes the plant owns
simulated time: ``/clock`` t_k at every ``rate_hz / clock_rate_hz``-th sample (0 = none, a graph's second axis).
``joint_states`` goes out and ``torque_command`` comes in as raw CDR (:mod:`ballscrew_ros.wire.cdr`).
mode ``realtime``: state 0 is published (and resent) until it is answered — the loop is closed — and the
wall-clock schedule of ``rate_hz`` starts at that answer (``wait_for_answer``; not with
``wait_for_subscribers:=0``); from then on the plant steps on an executor timer or a dedicated thread
(``scheduler``). ``hold:=arrival`` (default)
applies each command from the instant it arrives (the transport delay becomes physical dead time, the step is
split at arrivals); ``hold:=tick`` applies the latest command from the next tick on. No valid command within
``command_timeout`` → zero torque (counted, throttled warning). Non-finite commands are counted and replaced by
zero torque; torque saturates at ±``max_torque``.
"""

from __future__ import annotations

import collections
import json
import threading
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ballscrew_ros import __version__
from ballscrew_ros.loop import realtime
from ballscrew_ros.loop.hold import CommandHold
from ballscrew_ros.nodes import common as c
from ballscrew_ros.nodes.parameters import LOOP_PARAMS, Param, wait_for_nodes, wait_for_subscribers
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.encoder import quantize
from ballscrew_ros.physics.params import MECHANICS, PRESETS, get_preset
from ballscrew_ros.wire.cdr import CdrError, JointStateWriter, read_joint_state

PARAMS = (
    Param("mode", "realtime", "realtime: wall-clock 1 kHz loop; lockstep: step only when answered",
          choices=("realtime", "lockstep"), read_only=True),
    Param("preset", "true", "Table 2 friction preset of the simulated axis", choices=tuple(PRESETS),
          read_only=True),
    Param("theta0", 0.0, "initial screw angle θ (rad)", read_only=True),
    Param("omega0", 0.0, "initial speed ω (rad/s)", read_only=True),
    Param("z0", 0.0, "initial bristle deflection z (rad)", read_only=True),
    Param("command_timeout", 0.005, "realtime watchdog: zero torque if no valid command for this long (s)",
          lo=0.0, hi=10.0, lo_open=True),
    Param("max_torque", 100.0, "saturation of the applied torque (N·m)", lo=0.0, hi=1e6, lo_open=True),
    Param("encoder_resolution", 0.0, "encoder quantum of θ (rad); 0 = ideal", lo=0.0, hi=1.0, read_only=True),
    Param("duration", 0.0, "stop after this much simulated time (s); 0 = run until stopped", lo=0.0, hi=1e6,
          read_only=True),
    wait_for_subscribers(2, "start only when joint_states has this many subscribers (controller, reference, ...)"),
    wait_for_nodes(topic="joint_states"),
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
ACK_TIMEOUT = 5.0  # s the plant's close() waits for its last samples to be acknowledged
RING = 1 << 14  # per-sample bookkeeping (publish and answer times) in a ring of this many samples


def clock_qos(clock_every: int) -> QoSProfile:
    """QoS of ``/clock``: transient local, as gazebo_ros's simulator offers it (a late joiner gets the current
    time at once), reliable, and a history of one second of samples like the streams (gazebo keeps 10), so a
    lockstep run far faster than real time does not overwrite clock messages a recorder has yet to take."""
    depth = max(10, c.STREAM_DEPTH // clock_every)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip


def clock_period(rate_hz: float, clock_rate_hz: float) -> int:
    """Samples between two /clock messages (0: no /clock); the clock rate must divide the sample rate."""
    if clock_rate_hz == 0:
        return 0
    every = round(rate_hz / clock_rate_hz)
    if every < 1 or abs(every * clock_rate_hz - rate_hz) > 1e-9 * rate_hz:
        raise ValueError(f"clock_rate_hz={clock_rate_hz:g} must divide rate_hz={rate_hz:g} (e.g. 10, 100, 1000)")
    return every


class PlantNode(c.LoopNode):
    def __init__(self, stop: c.StopFlag) -> None:
        super().__init__("plant", stop, PARAMS, on_change=self._retune, sim_time=False)
        self.T_ns = c.period_ns(self.p["rate_hz"])
        self.T = 1.0 / self.p["rate_hz"]  # the dt of sim.simulate, so lockstep makes the same step() calls
        self.plant = BallScrewPlant(friction=get_preset(self.p["preset"]), mechanics=MECHANICS,
                                    state=(self.p["theta0"], self.p["omega0"], self.p["z0"]))  # fmt: skip
        scratch = BallScrewPlant(friction=self.plant.friction, mechanics=MECHANICS)
        for u in (0.0, 12.0):  # load / compile the integrator now, not on the first 1 ms tick
            scratch.step(u, self.T)
        self.k = 0
        self.n_steps = round(self.p["duration"] / self.T) if self.p["duration"] > 0 else -1
        self.applied = 0.0  # torque held over the last interval (effort of the state message)
        qos = c.stream_qos(self.p["qos"])
        self.pub_state = self.create_publisher(JointState, "joint_states", qos)
        self.clock_every = clock_period(self.p["rate_hz"], self.p["clock_rate_hz"])
        self.pub_clock = (
            self.create_publisher(Clock, "/clock", clock_qos(self.clock_every)) if self.clock_every else None
        )
        self.pub_desc = self.create_publisher(String, "run_description", c.LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        # the hot path is raw CDR (ballscrew_ros.wire.cdr): no message objects built or converted per sample
        self.sub_cmd = self.create_subscription(JointState, "torque_command", self._on_command, qos, raw=True)
        self.state_writer = JointStateWriter([c.JOINT], 1, 1, 1)
        self.clock_msg = Clock()
        # statistics: missed = a sample not answered within its period; overruns = wall-clock ticks skipped
        names = ("ticks", "missed", "late", "overruns", "timeouts", "nonfinite", "saturated", "resends")
        self.counts = collections.Counter(dict.fromkeys((*names, "malformed", "stale"), 0))
        self.warned: dict[str, float] = {}  # kind -> last warning (monotonic s)
        tracing = bool(self.p["timing_log"]) and self.p["mode"] == "realtime"
        self.hold = CommandHold(self.T_ns, self.T, self.p["max_torque"], self.p["command_timeout"], self.p["hold"],
                                self.counts, self._warn, trace=tracing)  # fmt: skip
        self.jitter, self.latency = realtime.Durations(), realtime.Durations()
        self.published_at = np.zeros(RING, dtype=np.int64)
        self.answered = np.zeros(RING, dtype=bool)
        self.t_start_wall = self.t_end_wall = 0
        self.started = self.finished = False
        # realtime command hand-over: (recv_ns, sample answered, u) appended by the executor thread
        self.arrivals: collections.deque[tuple[int, int, float]] = collections.deque()
        self.thread: threading.Thread | None = None
        self.origin = self.k_wall = 0
        self.waiting_since = 0.0
        self.awaiting_answer = False  # realtime: state 0 published, schedule not started yet
        # the plant is the clock source of sim time: its own timers run on the steady wall clock
        steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self._start_timer = self.create_timer(0.01, self._try_start, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.create_timer(self.p["resend_period"] / 2, self._resend, clock=steady)
        self.loop = c.LoopProcess(self, self.p.values)
        desc = {"node": "plant", **{k: self.p[k] for k in ("mode", "rate_hz", "preset", "clock_rate_hz")},
                "realtime": self.loop.describe(), "version": __version__}  # fmt: skip
        self.pub_desc.publish(String(data=json.dumps(desc)))
        self.get_logger().info(
            f"plant: mode={self.p['mode']} rate={self.p['rate_hz']:g} Hz preset={self.p['preset']} "
            f"waiting for {self.p['wait_for_subscribers']} subscriber(s) of joint_states"
        )

    def _retune(self, values: dict[str, Any]) -> None:
        if hasattr(self, "hold"):  # the run-time parameters of the hold
            self.hold.max_torque, self.hold.command_timeout = values["max_torque"], values["command_timeout"]
            self.hold.hold = values["hold"]

    def _warn(self, kind: str, message: str) -> None:
        """A warning of the command hold, at most one a second per kind."""
        now = time.monotonic()
        if now - self.warned.get(kind, float("-inf")) >= 1.0:
            self.warned[kind] = now
            self.get_logger().warn(message)

    # ------------------------------------------------------------------------------------------ common
    def _state_bytes(self) -> bytes:
        """State k (θ encoder-quantized, ω, effort = torque held over the last interval), stamped t_k, as CDR."""
        theta, omega, _ = self.plant.state
        return self.state_writer.write(
            self.k * self.T_ns, (quantize(theta, self.p["encoder_resolution"]),), (omega,), (self.applied,)
        )

    def _publish_state(self) -> None:
        data = self._state_bytes()
        self.published_at[self.k % RING] = time.perf_counter_ns()
        self.answered[self.k % RING] = False
        self.pub_state.publish(data)

    def _publish_clock(self) -> None:
        """/clock t_k at every ``clock_every``-th sample (t = 0 included)."""
        if self.pub_clock is None or self.k % self.clock_every:
            return
        clock = self.clock_msg.clock
        clock.sec, clock.nanosec = divmod(self.k * self.T_ns, 1_000_000_000)
        self.pub_clock.publish(self.clock_msg)

    def _try_start(self) -> None:
        """Start once joint_states has its subscribers and (unless none are awaited) a torque_command publisher."""
        waited = self.p["wait_for_subscribers"]
        if self.started or not c.listened_by(self, self.pub_state, waited, self.p["wait_for_nodes"]):
            return
        if waited and self.sub_cmd.get_publisher_count() < 1:
            return
        self.started = True
        self._start_timer.cancel()
        self.t_start_wall = time.perf_counter_ns()
        self.get_logger().info("plant: starting")
        self._publish_clock()
        self.waiting_since = time.monotonic()
        realtime_mode = self.p["mode"] == "realtime"
        # realtime: the schedule starts with the answer to state 0 (_on_command), unless no answer is awaited
        self.awaiting_answer = realtime_mode and self.p["wait_for_answer"] and waited > 0
        if realtime_mode and not self.awaiting_answer:
            self._start_schedule(time.perf_counter_ns())
        self._publish_state()

    def _start_schedule(self, origin: int) -> None:
        """Realtime: period k covers [origin + k·T, origin + (k+1)·T] of the wall clock."""
        self.origin = self.t_start_wall = origin  # the achieved rate counts from the closed loop on
        self.k_wall = 0
        if self.p["scheduler"] == "thread":
            self.thread = threading.Thread(target=self._realtime_loop, name="plant-1kHz", daemon=True)
            self.thread.start()
        else:
            steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
            self._tick_timer = self.create_timer(self.T, self._on_tick, clock=steady)

    def _finish(self) -> None:
        if self.finished:
            return
        self.finished = True
        self.t_end_wall = time.perf_counter_ns()
        self._write_timing_log()
        self._publish_diagnostics()
        st = self.stats()
        self.get_logger().info(
            f"plant: done after {self.k} samples ({self.k * self.T:g} s simulated): {st['rate_hz']:.1f} Hz, "
            f"missed {st['missed']}, late {st['late']}, watchdog {st['timeouts']}, "
            f"latency p50/p99 {st['latency_us_p50']:.0f}/{st['latency_us_p99']:.0f} µs, "
            f"jitter p99 {st['jitter_us_p99']:.0f} µs; {self.loop.gc_summary()}"
        )
        self.stop.set()

    def _on_command(self, data: bytes) -> None:
        recv = time.perf_counter_ns()
        try:
            stamp, _, _, _, effort = read_joint_state(data)
            reason = "" if len(effort) == 1 else f"effort of length {len(effort)}, not 1"
        except CdrError as exc:
            reason = str(exc)
        if reason:  # malformed: no answer at all
            self.counts["malformed"] += 1
            self.get_logger().warn(f"malformed torque_command ({reason}) ignored", throttle_duration_sec=1.0)
            return
        u = effort[0]
        k = c.sample_index(stamp, self.T_ns)
        if 0 <= self.k - k < RING and not self.answered[k % RING]:
            self.answered[k % RING] = True
            self.latency.add(recv - int(self.published_at[k % RING]))
        if self.p["mode"] == "lockstep":
            self._lockstep_answer(k, u)
        elif not self.awaiting_answer:
            self.arrivals.append((recv, k, u))
        elif k == 0:  # the loop is closed: start the wall clock at this answer, applied from t = 0
            self.awaiting_answer = False
            self.arrivals.append((recv, k, u))
            self._start_schedule(recv)

    # ---------------------------------------------------------------------------------------- lockstep
    def _lockstep_answer(self, k: int, u: float) -> None:
        if self.finished or k != self.k:
            if k < self.k:  # a duplicate (after a resend) or an answer to a sample already stepped
                self.counts["stale"] += 1
                self.get_logger().warn(f"stale torque_command for sample {k} ignored", throttle_duration_sec=1.0)
            return
        self.applied = self.hold.apply(u)
        self.plant.step(self.applied, self.T)
        self._stepped()

    def _stepped(self) -> None:
        """Sample k is stepped: publish state k+1 (and /clock), finish after ``duration``."""
        self.k += 1
        self.counts["ticks"] += 1
        self.waiting_since = time.monotonic()
        self._publish_state()  # the state first: it is on the critical path, /clock is not
        self._publish_clock()
        if self.k == self.n_steps:
            self._finish()

    def _resend(self) -> None:
        waiting = self.p["mode"] == "lockstep" or self.awaiting_answer
        quiet = time.monotonic() - self.waiting_since > self.p["resend_period"]
        if waiting and self.started and not self.finished and quiet:
            self.get_logger().warn(f"no answer to sample {self.k} yet: republishing it", throttle_duration_sec=5.0)
            self.waiting_since = time.monotonic()
            self.counts["resends"] += 1
            self.pub_state.publish(self._state_bytes())

    # ---------------------------------------------------------------------------------------- realtime
    def _realtime_loop(self) -> None:
        try:
            while not self.stop.is_set() and not self.finished:
                deadline = self.origin + (self.k_wall + 1) * self.T_ns
                now = time.perf_counter_ns()
                if deadline > now:
                    time.sleep((deadline - now) * 1e-9)
                self._on_tick()
        except Exception as exc:  # a dead loop must not leave a silent, healthy-looking node
            self.get_logger().error(f"realtime loop failed: {exc!r}")
            self.exit_code = 1
            self.stop.set()

    def _on_tick(self) -> None:
        """One wall-clock period: step over [S_k, S_{k+1}] (S = origin + k·T), publish state k+1."""
        if self.finished:
            return
        deadline = self.origin + (self.k_wall + 1) * self.T_ns
        now = time.perf_counter_ns()
        if now < deadline:  # a timer that fired early: wait for the schedule
            return
        self.jitter.add(now - deadline)
        for u, dt in self.hold.period(self.k, deadline - self.T_ns, deadline, self.arrivals):
            self.plant.step(u, dt)
        self.applied = self.hold.held
        self.k_wall += 1
        self._stepped()
        if self.finished:
            return
        behind = (time.perf_counter_ns() - self.origin) // self.T_ns - self.k_wall
        if behind > 0:  # overrun of more than a period: skip those wall-clock ticks (sim time does not jump)
            self.counts["overruns"] += int(behind)
            self.k_wall += int(behind)

    # ------------------------------------------------------------------------------------- diagnostics
    def stats(self) -> dict[str, Any]:
        """Loop figures so far: achieved rate, jitter and latency percentiles (µs), counters."""
        end = self.t_end_wall or time.perf_counter_ns()
        elapsed = (end - self.t_start_wall) * 1e-9 if self.started else 0.0
        out: dict[str, Any] = dict(self.counts)
        out.update(samples=self.k, sim_time=self.k * self.T, wall_time=elapsed)
        out.update(self.loop.stats())
        out["rate_hz"] = self.counts["ticks"] / elapsed if elapsed > 0 else 0.0
        out["answered"] = len(self.latency)
        for name, durations in (("jitter_us", self.jitter), ("latency_us", self.latency)):
            for key, v in durations.percentiles_us().items():
                out[f"{name}_{key}"] = v
        return out

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f"{self.get_namespace().rstrip('/')}/plant", hardware_id="ballscrew_ros")
        status.level = DiagnosticStatus.OK
        status.message = "finished" if self.finished else ("running" if self.started else "waiting")
        status.values = [KeyValue(key=k, value=repr(v)) for k, v in self.stats().items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = c.stamp_from_ns(self.k * self.T_ns)
        self.pub_diag.publish(msg)

    def _write_timing_log(self) -> None:
        """The realtime timing of the run (``timing_log``): what an offline replay needs to redo it exactly."""
        if self.hold.trace:
            self.hold.timing_log(self.k).save(self.p["timing_log"])

    def close(self) -> None:
        self.stop.set()
        if self.thread is not None:
            self.thread.join(timeout=2.0)
        if not self.finished:
            self.t_end_wall = time.perf_counter_ns()
            self._write_timing_log()
            self._publish_diagnostics()
        # the last state and /clock must reach every reliable reader (controller, recorders) before the
        # participant goes away, or a loaded reader loses the run's tail. A reader acknowledges in answer to the
        # writer's heartbeat, every 3 s by Fast DDS's default, so the wait allows for more than one period.
        for pub in (self.pub_state, self.pub_clock):
            if pub is not None:
                pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
        time.sleep(0.2)  # and the diagnostics


def main(args: list[str] | None = None) -> int:
    return c.run_node(PlantNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
