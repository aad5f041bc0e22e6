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
``diagnostics``.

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
``_in_flight`` and the publish lateness past the due time (µs) go to ``diagnostics`` (1 Hz) and the close log.
The plant's ``command_timeout`` must exceed the round trip (2·delay + jitter + transport), or its watchdog and
stale check discard the delayed answers.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from sensor_msgs.msg import JointState

from ballscrew_ros.loop import realtime
from ballscrew_ros.loop.impairment import LOST, DelayQueue, Impairment, Link
from ballscrew_ros.nodes import common as c
from ballscrew_ros.nodes.parameters import LOOP_PARAMS, Param
from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns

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


class RelayNode(c.LoopNode):
    def __init__(self, stop: c.StopFlag) -> None:
        super().__init__("relay", stop, PARAMS)
        self.T_ns = c.period_ns(self.p["rate_hz"])
        self.impairment = impairment_from_params(self.p.values)
        self.realtime = self.p["mode"] == "realtime"
        self.link = None if self.realtime else Link(self.impairment, self.T_ns)
        self.k = -1  # last plant sample handled
        self.waiting: JointState | None = None  # state forwarded to the controller, answer pending
        self.last_reply: JointState | None = None
        qos = c.stream_qos(self.p["qos"])
        self.to_plant = self.create_publisher(JointState, "torque_command", qos)
        self.to_ctrl = self.create_publisher(JointState, "impaired/joint_states", qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        # realtime: the relay forwards the serialized messages untouched (raw), reading only their stamps
        on_command = self._rt_on_command if self.realtime else self._on_command
        self.create_subscription(JointState, "impaired/torque_command", on_command, qos, raw=self.realtime)
        self._qos = qos
        self.thread: threading.Thread | None = None
        if self.realtime:
            self._setup_realtime()
        steady = RclpyClock(clock_type=ClockType.STEADY_TIME)  # sim time runs only once the plant has started
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        # subscribe to the plant only once the controller is connected: the plant starts when it has its
        # subscribers, and a state forwarded to no one would stall the lockstep until the plant's resend
        self._gate = self.create_timer(0.01, self._connect, clock=steady)
        self.loop = c.LoopProcess(self, self.p.values)
        self.get_logger().info(f"relay: mode={self.p['mode']} {self.impairment.as_dict()}")

    def _connect(self) -> None:
        if self.to_ctrl.get_subscription_count() >= 1 and self.count_publishers("impaired/torque_command") >= 1:
            self._gate.cancel()
            on_state = self._rt_on_state if self.realtime else self._on_state
            self.create_subscription(JointState, "joint_states", on_state, self._qos, raw=self.realtime)
            self.get_logger().info("relay: controller connected, relaying")

    # ---------------------------------------------------------------------------------------- lockstep
    def _on_state(self, msg: JointState) -> None:
        k = c.sample_index(c.ns_from_stamp(msg.header.stamp), self.T_ns)
        if k == self.k:  # a lockstep resend: repeat what we did
            if self.waiting is not None:
                self.to_ctrl.publish(self.waiting)
            elif self.last_reply is not None:
                self.to_plant.publish(self.last_reply)
            return
        if self.waiting is not None and k == self.k + 1:  # a lockstep plant waits for our answer: never happens
            self.get_logger().warn(
                f"relay: plant sample {k} before sample {self.k} was answered: is the plant in realtime mode? "
                "then start the relay with mode:=realtime",
                throttle_duration_sec=5.0,
            )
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
        k = c.sample_index(c.ns_from_stamp(msg.header.stamp), self.T_ns)
        if k != self.k:
            return  # a duplicate answer to an earlier sample
        u = float(msg.effort[0])
        self.waiting = None
        self.link.send_command(k, u if math.isfinite(u) else math.nan)
        self._reply(k)

    def _reply(self, k: int) -> None:
        cmd = JointState(name=[c.JOINT], effort=[self.link.hold(k)])
        cmd.header.stamp = c.stamp_from_ns(k * self.T_ns)
        self.last_reply = cmd
        self.to_plant.publish(cmd)

    # ---------------------------------------------------------------------------------------- realtime
    def _setup_realtime(self) -> None:
        paths, imp, reorder = self.p["paths"], self.impairment, self.p["reorder"]
        # per path: the delay queue (None = unimpaired, forwarded at once) and where it goes
        self.queues: dict[str, DelayQueue | None] = {
            "states": DelayQueue(imp.state, imp.seed, 0, reorder) if paths in ("state", "both") else None,
            "commands": DelayQueue(imp.command, imp.seed, 1, reorder) if paths in ("command", "both") else None,
        }
        self.outputs = {"states": self.to_ctrl, "commands": self.to_plant}
        self.forwarded = {"states": 0, "commands": 0}  # unimpaired path: messages forwarded at once
        self.lateness = realtime.Durations()  # wake-up past the due time
        self._cv = threading.Condition()
        self._closing = False
        self.thread = threading.Thread(target=self._delay_loop, name="relay-delay-line", daemon=True)
        self.thread.start()

    def _rt_on_state(self, data: bytes) -> None:
        recv = time.perf_counter_ns()
        self.k = c.sample_index(cdr_stamp_ns(data), self.T_ns)
        self._rt_offer("states", recv, self.k, data)

    def _rt_on_command(self, data: bytes) -> None:
        recv = time.perf_counter_ns()
        self._rt_offer("commands", recv, c.sample_index(cdr_stamp_ns(data), self.T_ns), data)

    def _rt_offer(self, path: str, recv: int, k: int, msg: bytes) -> None:
        """Executor side: forward an unimpaired message at once, or enqueue it (never blocks on the delay)."""
        queue = self.queues[path]
        if queue is None:
            self.forwarded[path] += 1
            self.outputs[path].publish(msg)
            return
        with self._cv:
            due = queue.offer(recv, k, msg)
            if due != LOST and due == self._next_due():  # the new head: the thread may sleep past it
                self._cv.notify()

    def _next_due(self) -> int | None:
        dues = [d for q in self.queues.values() if q is not None and (d := q.next_due()) is not None]
        return min(dues) if dues else None

    def _delay_loop(self) -> None:
        try:
            self._delay_loop_inner()
        except Exception as exc:  # a dead delay line must not leave a silent, healthy-looking node
            self.get_logger().error(f"relay: delay line failed: {exc!r}")
            self.exit_code = 1
            self.stop.set()

    def _delay_loop_inner(self) -> None:
        """Sleep to the earliest deadline (perf_counter_ns), publish what is due, in due order."""
        paths = [p for p, q in self.queues.items() if q is not None]
        while True:
            with self._cv:
                while True:
                    if self._closing:
                        return
                    now = time.perf_counter_ns()
                    due = self._next_due()
                    if due is not None and due <= now:
                        break
                    self._cv.wait(0.1 if due is None else (due - now) * 1e-9)
                batch = [(d, p, item) for p in paths for d, item in self.queues[p].pop_due(now)]
                batch.sort(key=lambda entry: entry[0])  # stable: arrival order within a path on equal due times
                for d, _, _ in batch:
                    self.lateness.add(now - d)
            for _, path, msg in batch:
                self.outputs[path].publish(msg)

    def realtime_counts(self) -> dict[str, Any]:
        """Per path sent / delivered / lost / reordered / in_flight, and the publish lateness (µs)."""
        out: dict[str, Any] = {}
        with self._cv:
            for path, queue in self.queues.items():
                if queue is None:
                    n = self.forwarded[path]
                    counts = {"sent": n, "delivered": n, "lost": 0, "reordered": 0, "in_flight": 0}
                else:
                    counts = {**queue.counts, "in_flight": queue.in_flight}
                out.update({f"{path}_{key}": value for key, value in counts.items()})
            if len(self.lateness):
                out.update({f"lateness_us_{k}": round(v, 1) for k, v in self.lateness.percentiles_us().items()})
        return out

    # ------------------------------------------------------------------------------------------ common
    def counts(self) -> dict[str, Any]:
        return self.realtime_counts() if self.realtime else dict(self.link.counts)

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f"{self.get_namespace().rstrip('/')}/relay", hardware_id="ballscrew_ros")
        status.message = f"{'realtime, ' if self.realtime else ''}sample {self.k}"
        values = {**self.counts(), **self.loop.stats()}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = c.stamp_from_ns(max(self.k, 0) * self.T_ns)
        self.pub_diag.publish(msg)

    def close(self) -> None:
        if self.thread is not None:
            with self._cv:
                self._closing = True
                self._cv.notify()
            self.thread.join(timeout=2.0)
        self.get_logger().info(f"relay: done at sample {self.k}: {self.counts()}; {self.loop.gc_summary()}")


def main(args: list[str] | None = None) -> int:
    return c.run_node(RelayNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
