"""``torque_source`` node: an open-loop torque u(t) on ``torque_command``, in place of the controller.

Answers ``joint_states`` sample k (joint ``screw``) with ``torque_command`` stamped t_k carrying u_k of the named
``profile`` (:mod:`ballscrew_ros.loop.torque_profile`): ``ramp`` (u = ±min(rate·τ, cap), optionally released —
zero torque — once the axis has moved ``release`` rad, the break-away test) or ``presliding`` (``cycles`` sine
cycles of ``amplitude`` at each of ``frequencies_hz``). It answers like the controller (one torque_command per
state, a repeated state — a lockstep resend — from the cache), so a lockstep plant steps on its answers exactly as
on the controller's and a realtime plant holds them (eq 5 with u from the profile, no feedback law). Its
``run_description`` names the profile and its parameters (``torque_source``) and, with ``experiment``, what the run
is (``experiment friction`` writes its part there).

A lifecycle node (:mod:`~ballscrew_ros.nodes.lifecycle`): activated, it subscribes to ``joint_states`` once
``torque_command`` has ``wait_for_subscribers`` matched subscribers (the ``wait_for_nodes`` among them: the plant,
a recorder), so the plant's start gate covers it as it covers a controller; deactivated, it answers nothing.
"""

from __future__ import annotations

import json
from typing import Any

from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ballscrew_ros import __version__
from ballscrew_ros.loop.torque_profile import PROFILES, TorqueProfile, TorqueSource, make_profile
from ballscrew_ros.nodes import common as c
from ballscrew_ros.nodes.lifecycle import LoopNode
from ballscrew_ros.nodes.list_params import FloatList, floats
from ballscrew_ros.nodes.parameters import LOOP_PARAMS, Param, wait_for_nodes, wait_for_subscribers
from ballscrew_ros.nodes.reference import experiment_of
from ballscrew_ros.nodes.spin import StopFlag, run_node
from ballscrew_ros.wire import validate
from ballscrew_ros.wire.cdr import JointStateWriter
from ballscrew_ros.wire.topics import JOINT_STATES, RUN_DESCRIPTION, TORQUE_COMMAND

PROFILE_KEYS = {
    "ramp": ("rate", "cap", "release", "hold", "rest", "ramps", "direction", "start_time"),
    "presliding": ("amplitude", "frequencies_hz", "cycles", "start_time"),
}
"""The parameters each profile takes (``frequencies_hz`` is the profile's ``frequencies``)."""

PARAMS = (
    Param("profile", "ramp", "the torque profile", choices=tuple(PROFILES), per_run=True),
    Param("rate", 10.0, "ramp: torque rate (N·m/s)", lo=0.0, hi=1e6, lo_open=True, per_run=True),
    Param("cap", 12.0, "ramp: largest |torque| (N·m), held once reached", lo=0.0, hi=1e6, lo_open=True,
          per_run=True),
    Param("release", 0.0, "ramp: end a ramp (zero torque) once θ moved this far from where it began (rad; the "
          "break-away); 0 = never", lo=0.0, hi=1e3, per_run=True),
    Param("hold", 0.0, "ramp: time the cap is held before the rest (s), if never released", lo=0.0, hi=1e6,
          per_run=True),
    Param("rest", 0.2, "ramp: zero torque after each ramp (s)", lo=0.0, hi=1e6, per_run=True),
    Param("ramps", 1, "ramp: number of ramps, alternating in direction", lo=1, hi=1000, per_run=True),
    Param("direction", 1, "ramp: direction of the first ramp (1 or -1)", lo=-1, hi=1, per_run=True),
    Param("amplitude", 3.0, "presliding: sine amplitude (N·m), below F_S", lo=0.0, hi=1e6, lo_open=True,
          per_run=True),
    FloatList("frequencies_hz", (1.0, 4.0, 16.0, 64.0), "presliding: the sine frequencies in turn (Hz)",
              lo=1e-6, hi=1e4, per_run=True),
    Param("cycles", 3, "presliding: whole sine cycles at each frequency", lo=1, hi=100000, per_run=True),
    Param("start_time", 0.0, "zero torque before this time (s)", lo=0.0, hi=1e6, per_run=True),
    Param("experiment", "", "a JSON object added to the run description as 'experiment' (what this run is, e.g. "
          "a part of `experiment friction`); empty = none", read_only=True),
    wait_for_subscribers(0, "subscribe to joint_states only when torque_command has this many subscribers"),
    wait_for_nodes(topic=TORQUE_COMMAND.name),
    *LOOP_PARAMS,
)  # fmt: skip


def build_profile(values: dict[str, Any]) -> TorqueProfile:
    """The :class:`TorqueProfile` the parameters describe (ValueError, one line, if they do not fit)."""
    kind = values["profile"]
    params = {k: values[k] for k in PROFILE_KEYS[kind]}
    if "frequencies_hz" in params:
        params["frequencies"] = floats(params.pop("frequencies_hz"))
    if kind == "ramp" and params["direction"] not in (1, -1):
        raise ValueError(f"direction must be 1 or -1, got {params['direction']!r}")
    return make_profile(kind, **params)


class TorqueSourceNode(LoopNode):
    """The ROS side of a :class:`TorqueSource`: start gate, the answers, the run description."""

    def __init__(self, stop: StopFlag) -> None:
        super().__init__("torque_source", stop, PARAMS, on_change=build_profile)
        self.experiment = experiment_of(self.p.values)
        self.T_ns = c.period_ns(self.p["rate_hz"])
        self.T = 1.0 / self.p["rate_hz"]
        self.sub_state = None
        self.cleanup()

    def cleanup(self) -> None:
        self.drop(self.sub_state)
        self.sub_state = None
        self._fresh()

    def _fresh(self) -> None:
        self.source = TorqueSource(build_profile(self.p.values))
        self.last: tuple[int, float] | None = None  # the last answer (k, u): a resend is answered from it
        self.answered = 0
        self.rejected = dict.fromkeys(validate.KINDS, 0)

    def configure(self) -> None:
        self.cmd = JointStateWriter([c.JOINT], n_effort=1)
        self.qos = c.stream_qos(self.p["qos"])
        self.pub_cmd = self.create_publisher(JointState, TORQUE_COMMAND.name, self.qos)
        self.pub_desc = self.create_publisher(String, RUN_DESCRIPTION.name, c.LATCHED_QOS)
        self.loop = c.LoopProcess(self, self.p.values)
        self._describe()
        self.get_logger().info(f"torque_source: {self.source.profile.describe()}")

    def activate(self) -> None:
        """Arm: subscribe to joint_states once torque_command has its listeners (answer again, if subscribed)."""
        if self.sub_state is not None:
            return
        gate = c.Gate(self, self.pub_cmd, self.p["wait_for_subscribers"], self.p["wait_for_nodes"])
        self.arm(gate.open, self._subscribe)

    def deactivate(self) -> None:
        self.disarm()
        c.wait_acked(self.pub_cmd)

    def reset_run(self) -> str:
        """Not active: the profile of the current parameters from its start (as a new process)."""
        if self.active:
            raise ValueError("deactivate the torque source first")
        self._fresh()
        self._describe()
        return f"reset: {self.source.profile.describe()}"

    def _subscribe(self) -> None:
        qos = c.stream_qos(self.p["qos"], depth=1)  # the newest state only: a backlog is never answered late
        self.sub_state = self.create_subscription(JointState, JOINT_STATES.name, self._on_state, qos, raw=True)
        self.get_logger().info("torque_source: ready, listening on joint_states")

    def _describe(self) -> None:
        desc: dict[str, Any] = {
            "node": "torque_source",
            "torque_source": self.source.profile.describe(),
            "realtime": self.loop.describe(),
            "version": __version__,
        }
        if self.experiment is not None:
            desc["experiment"] = self.experiment
        self.pub_desc.publish(String(data=json.dumps(desc)))

    def _on_state(self, data: bytes) -> None:
        if not self.active:
            return
        try:
            k, theta, _ = validate.state(data, self.T_ns)
        except validate.Rejected as exc:
            self.rejected[exc.kind] += 1
            self.get_logger().warn(f"{exc.kind} joint_states ({exc}) ignored", throttle_duration_sec=1.0)
            return
        if self.last is not None and self.last[0] == k:  # a lockstep resend: the same answer again
            u = self.last[1]
        else:
            u = self.source.answer(k * self.T, theta)
            self.last = (k, u)
            self.answered += 1
        self.pub_cmd.publish(self.cmd.write(k * self.T_ns, effort=(u,)))

    def finish(self) -> None:
        releases = ", ".join(f"ramp {i} at {t:.4f} s" for i, t in self.source.releases) or "none"
        self.get_logger().info(
            f"torque_source: {self.answered} samples answered; releases: {releases}; rejected {self.rejected}"
        )


def main(args: list[str] | None = None) -> int:
    return run_node(TorqueSourceNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
