"""``reference`` node: streams θ_r, θ̇_r, θ̈_r (:mod:`ballscrew_ros.loop.trajectory`) on ``reference``, a point a
sample.

Synchronisation (deterministic in both plant modes): the node follows the plant's simulated time, ``/clock``
(``follow:=clock``, default: a tick every ``rate_hz / clock_rate_hz`` samples, 10 by default) or every state
(``follow:=joint_states``, for a plant without ``/clock``); at tick or state k, while the setpoints sent reach no
further than k + ``lookahead`` (default 100), it publishes the next ``chunk`` of them (default 50) as one
JointTrajectory: ``header.stamp`` = t_j of its first point, point i = sample j + i (``time_from_start`` = i·T).
The controller pairs state k with the point for t_k, so it always uses exactly the sample-k reference; with a
lookahead beyond the next tick that setpoint is already there when state k arrives, which keeps the reference hop
out of the state → command latency, and one delivery per chunk and one wake-up per tick (not per sample) take
it off the loop (benchmarks/loop.py). A tick or state going backwards (the plant restarted) or repeated (a
lockstep resend: the plant then repeats its last ``/clock`` too) starts the stream again from that sample.
Changing the reference parameters at run time takes effect for the samples not yet sent (at most ``chunk`` +
``lookahead`` samples later).
A lifecycle node (:mod:`~ballscrew_ros.nodes.lifecycle`): activated, it follows once ``reference`` has
``wait_for_subscribers`` matched subscribers (the controller, a recorder; the named ``wait_for_nodes`` among
them). ``/clock`` is latched (transient local), so a reference that joins after the plant's first tick starts
from it; following ``joint_states``, the plant's start gate covers this hop (:data:`~ballscrew_ros.graph.spec.
LISTENS`).
"""

from __future__ import annotations

import json
import math
from typing import Any

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from ballscrew_ros import __version__
from ballscrew_ros.loop.trajectory import REFERENCES, Reference, Trapezoid, make_reference
from ballscrew_ros.nodes import common as c
from ballscrew_ros.nodes.lifecycle import LoopNode
from ballscrew_ros.nodes.list_params import FloatList, floats
from ballscrew_ros.nodes.parameters import LOOP_PARAMS, Param, axis_lead, wait_for_nodes, wait_for_subscribers
from ballscrew_ros.nodes.spin import StopFlag, run_node
from ballscrew_ros.physics.axis_file import lead_of
from ballscrew_ros.physics.params import TOP_SPEED, TRAVEL
from ballscrew_ros.wire import validate
from ballscrew_ros.wire.cdr import TrajectoryWriter
from ballscrew_ros.wire.topics import CLOCK, JOINT_STATES, REFERENCE, RUN_DESCRIPTION

CHUNK = 50
"""Default setpoints per ``reference`` message: one delivery every 50 ms instead of one per sample (each
delivery costs the controller ≈ 30 µs of rclpy time; doc/measurements.md)."""

PARAMS = (
    Param("type", "step", "reference shape", choices=tuple(REFERENCES)),
    Param(
        "amplitude_mm",
        1.0,
        "amplitude in mm of table travel, within the axis' travel",
        lo=-TRAVEL * 1e3,
        hi=TRAVEL * 1e3,
    ),
    Param("frequency_hz", 1.0 / (2.0 * math.pi), "sine frequency (Hz)", lo=0.0, hi=1000.0, lo_open=True),
    Param("phase", 0.0, "sine phase (rad)", lo=-1e3, hi=1e3),
    Param("start_time", 0.0, "time the step / sine / trapezoid starts (s)", lo=0.0, hi=1e6),
    FloatList(
        "plateau_speeds_mm_s",
        (1.0, -1.0),
        "trapezoid: the plateau speeds in turn (mm/s of table travel, signed; 0 = a dwell)",
        lo=-TOP_SPEED * 1e3,
        hi=TOP_SPEED * 1e3,
    ),
    FloatList(
        "plateau_durations",
        (1.0,),
        "trapezoid: how long each plateau is held (s): one value for all, or one per plateau",
        lo=0.0,
        hi=1e6,
    ),
    Param(
        "ramp_time", 0.05, "trapezoid: shortest S-curve (cosine) speed change between plateaus (s)", lo=0.0, hi=1e3
    ),
    Param(
        "max_acceleration",
        0.0,
        "trapezoid: peak acceleration of a speed change (m/s² of travel; a larger "
        "change takes longer than ramp_time); 0 = no limit",
        lo=0.0,
        hi=1e4,
    ),
    Param(
        "experiment",
        "",
        "a JSON object added to the run description as 'experiment' (what this run is, e.g. "
        "a part of `experiment friction`); empty = none",
        read_only=True,
    ),
    Param(
        "follow",
        "clock",
        "what the stream follows: the plant's /clock ticks, or every joint_states (a plant "
        "with clock_rate_hz:=0 has no /clock)",
        choices=("clock", "joint_states"),
        read_only=True,
    ),
    Param(
        "lookahead",
        100,
        "samples sent ahead of the latest tick or state (more than a clock period)",
        lo=0,
        hi=1000,
        read_only=True,
    ),
    Param(
        "chunk",
        CHUNK,
        "setpoints per reference message (a JointTrajectory of that many points, one per sample)",
        lo=1,
        hi=1000,
        read_only=True,
    ),
    wait_for_subscribers(0, "subscribe to joint_states only when reference has this many subscribers"),
    wait_for_nodes(topic=REFERENCE.name),
    axis_lead("turns the mm of travel into screw angle"),
    *LOOP_PARAMS,
)


def experiment_of(values: dict[str, Any]) -> dict[str, Any] | None:
    """The ``experiment`` parameter as a dict (None if empty); ValueError (one line) unless a JSON object."""
    text = values["experiment"].strip()
    if not text:
        return None
    try:
        out = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"experiment must be a JSON object, got {text[:60]!r} ({exc.msg})") from None
    if not isinstance(out, dict):
        raise ValueError(f"experiment must be a JSON object, got {text[:60]!r}")
    return out


def build_reference(values: dict[str, Any]) -> Reference:
    """The :class:`Reference` the parameters describe (ValueError with the reason if they do not fit): the step
    and sine of ``amplitude_mm``..., the trapezoid of ``plateau_speeds_mm_s`` (mm/s → m/s), ``plateau_durations``,
    ``ramp_time`` and ``max_acceleration``, within the axis' travel."""
    kind, l_p = values["type"], lead_of(values["axis"])
    if kind == "trapezoid":
        ref = make_reference(
            kind,
            l_p=l_p,
            speeds=tuple(v * 1e-3 for v in floats(values["plateau_speeds_mm_s"])),
            durations=floats(values["plateau_durations"]),
            ramp_time=values["ramp_time"],
            max_acceleration=values["max_acceleration"],
            start_time=values["start_time"],
        )
        assert isinstance(ref, Trapezoid)
        reach = ref.reach
        if reach > TRAVEL:
            raise ValueError(f"the trapezoid travels {reach * 1e3:.4g} mm from its start, beyond the axis' "
                             f"±{TRAVEL * 1e3:g} mm")  # fmt: skip
        return ref
    if kind == "step":
        return make_reference(kind, amplitude_mm=values["amplitude_mm"], start_time=values["start_time"], l_p=l_p)
    return make_reference(
        kind,
        l_p=l_p,
        amplitude_mm=values["amplitude_mm"],
        frequency_hz=values["frequency_hz"],
        phase=values["phase"],
        start_time=values["start_time"],
    )


class ReferenceNode(LoopNode):
    def __init__(self, stop: StopFlag) -> None:
        super().__init__("reference", stop, PARAMS, on_change=self._rebuild)
        self.ref = build_reference(self.p.values)
        self.experiment = experiment_of(self.p.values)
        self.T_ns = c.period_ns(self.p["rate_hz"])
        self.T = 1.0 / self.p["rate_hz"]
        self.lookahead = self.p["lookahead"]
        self.writers: dict[int, TrajectoryWriter] = {}  # raw CDR by point count, re-filled in place
        self.sub_state = None
        self.rejected = dict.fromkeys(validate.KINDS, 0)  # joint_states messages that failed validation
        self.cleanup()

    def cleanup(self) -> None:
        self.drop(self.sub_state)
        self.sub_state = None
        self._restart()

    def _restart(self) -> None:
        self.next_k: int | None = None  # first sample not yet published
        self.last_state: int | None = None  # newest joint_states sample seen

    def configure(self) -> None:
        self.qos = c.stream_qos(self.p["qos"])
        self.pub = self.create_publisher(JointTrajectory, REFERENCE.name, self.qos)
        self.pub_desc = self.create_publisher(String, RUN_DESCRIPTION.name, c.LATCHED_QOS)
        self.loop = c.LoopProcess(self, self.p.values)
        self._describe()

    def activate(self) -> None:
        """Arm: follow joint_states once ``reference`` has its listeners (again at once, if subscribed)."""
        if self.sub_state is not None:
            return
        self.arm(
            c.Gate(self, self.pub, self.p["wait_for_subscribers"], self.p["wait_for_nodes"]).open, self._listen
        )

    def deactivate(self) -> None:
        """Stop streaming (the stream restarts from the next state seen), once every reliable reader has what was
        sent; the joint_states subscription stays (states are ignored meanwhile)."""
        self.disarm()
        self.last_state = None
        c.wait_acked(self.pub)

    def reset_run(self) -> str:
        """Not active: the reference of the current parameters, from its first sample (as a new process)."""
        if self.active:
            raise ValueError("deactivate the reference first")
        self._restart()
        self.ref = build_reference(self.p.values)
        self.rejected = dict.fromkeys(validate.KINDS, 0)
        self._describe()
        return f"reset: {self.ref.describe()}"

    def _listen(self) -> None:
        if self.p["follow"] == "clock":  # latched: a tick sent before this match arrives still
            qos = c.latched_qos(10)
            self.sub_state = self.create_subscription(Clock, CLOCK.name, self._on_clock, qos, raw=True)
        else:
            self.sub_state = self.create_subscription(
                JointState, JOINT_STATES.name, self._on_state, self.qos, raw=True
            )

    def _rebuild(self, values: dict[str, Any]) -> None:
        self.ref = build_reference(values)  # raises ValueError → the change is rejected, old reference stays
        if self.configured:
            self._describe()

    def _describe(self) -> None:
        desc = {
            "node": "reference",
            "reference": self.ref.describe(),
            "l_p": self.ref.l_p,  # the lead that turned its mm into screw angle
            "realtime": self.loop.describe(),
            "version": __version__,
        }
        if self.experiment is not None:
            desc["experiment"] = self.experiment
        self.pub_desc.publish(String(data=json.dumps(desc)))

    def _on_clock(self, data: bytes) -> None:
        if not self.active:
            return
        try:
            k = validate.clock(data, self.T_ns)
        except validate.Rejected as exc:  # never followed: it would restart the stream from its time
            self.rejected[exc.kind] += 1
            self.get_logger().warn(f"{exc.kind} /clock ({exc}) ignored", throttle_duration_sec=1.0)
            return
        self._follow(k)

    def _on_state(self, data: bytes) -> None:
        if not self.active:
            return
        try:
            k, _, _ = validate.state(data, self.T_ns)
        except validate.Rejected as exc:  # never followed: it would restart the stream from its stamp
            self.rejected[exc.kind] += 1
            self.get_logger().warn(f"{exc.kind} joint_states ({exc}) ignored", throttle_duration_sec=1.0)
            return
        self._follow(k)

    def _follow(self, k: int) -> None:
        """Tick or state k: send the chunks that reach k + lookahead (from k again if k went back or repeats)."""
        last = k + self.lookahead
        if self.next_k is None or self.last_state is None or k < self.last_state:
            self.next_k = k  # first state, or the plant was restarted from an earlier time
        elif k == self.last_state:  # a repeated state (lockstep resend): the setpoints may have been lost, resend
            self.next_k = k
        self.last_state = k
        sample, T, n = self.ref.sample, self.T, self.p["chunk"]
        while self.next_k <= last:  # one message per ``chunk`` samples
            j = self.next_k
            writer = self.writers.get(n)
            if writer is None:
                writer = self.writers[n] = TrajectoryWriter(c.JOINT, n, self.T_ns)
            self.pub.publish(writer.write(j * self.T_ns, [tuple(sample((j + i) * T)) for i in range(n)]))
            self.next_k = j + n

    def finish(self) -> None:
        self.get_logger().info(f"reference: done at sample {self.last_state}; rejected {self.rejected}")


def main(args: list[str] | None = None) -> int:
    return run_node(ReferenceNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
