"""``controller`` node: one sliding-mode law of :mod:`ballscrew_ros.control` (SMC 9-11, CSMC 14-15, FSMC 17).

Pairs ``joint_states`` sample k with the ``reference`` setpoint stamped t_k and answers with ``torque_command``
(stamp t_k) and ``controller_state`` (s, s_c, u_eq, u_switch, torque; frame_id = active law) — the same
``Controller.compute(t_k, θ_k, ω_k, ref_k)`` call per sample as ``sim.simulate``. A repeated state (a lockstep
resend) is answered again from the cache, never computed twice.

Parameters map onto :class:`ControllerConfig`; gains left unset (``lam``, ``eta``, ``phi``) take the §6 value of
the active law. Setting ``controller`` (or any gain) at run time switches at the next sample, bumplessly
(:func:`switch_controller` carries ξ, e_{k−1} and ẑ over). Invalid values are rejected with the reason from
ControllerConfig's own validation, and the node keeps the old law.
"""

from __future__ import annotations

import json
import math
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from ballscrew_ros import __version__
from ballscrew_ros.control import CONTROLLERS, ControllerConfig, make_controller, switch_controller
from ballscrew_ros.control.config import FRICTION_ESTIMATES, READINGS
from ballscrew_ros.nodes.common import (
    CONTROLLER_STATE_NAMES,
    JOINT,
    LATCHED_QOS,
    QOS_CHOICES,
    Param,
    Params,
    StopFlag,
    ns_from_stamp,
    period_ns,
    run_node,
    sample_index,
    stream_qos,
)
from ballscrew_ros.physics.params import PRESETS
from ballscrew_ros.reference import ReferenceSample

PARAMS = (
    Param("controller", "smc", "active law; switch at run time, bumpless", choices=tuple(CONTROLLERS)),
    Param(
        "lam", None, "λ of eqs (8), (14) (1/s); unset = §6 value (150)", lo=0.0, hi=1e6, lo_open=True, type_=float
    ),
    Param(
        "eta",
        None,
        "η of eq (11): rad/s² (consistent) or N·m; unset = §6 value of the law",
        lo=0.0,
        hi=1e9,
        type_=float,
    ),
    Param(
        "phi", None, "boundary layer φ (rad/s); unset = §6 value (0.1)", lo=0.0, hi=1e6, lo_open=True, type_=float
    ),
    Param("reading", "consistent", "how the unit-gain law becomes torque", choices=READINGS),
    Param("friction_estimate", "feedforward", "f̂ of eq (10)", choices=FRICTION_ESTIMATES),
    Param("sampling_aware", False, "widen φ to c·T·K/Ĵ so the sampled loop is no relay"),
    Param("sampling_c", 0.0, "c of the sampling-aware layer; 0 = law default", lo=0.0, hi=1e3),
    Param("fuzzy_s_scale", 2.0, "FSMC input scale of s (rad/s)", lo=0.0, hi=1e6, lo_open=True),
    Param("fuzzy_sc_scale", 2.0, "FSMC input scale of s_c (rad/s)", lo=0.0, hi=1e6, lo_open=True),
    Param("fuzzy_out_scale", 10.0, "FSMC output scale (N·m)", lo=0.0, hi=1e6, lo_open=True),
    Param("nominal", "nominal", "Table 2 preset of f̂ (hat values)", choices=tuple(PRESETS)),
    Param("bound", "bound", "Table 2 preset of F̃ (tilde values)", choices=tuple(PRESETS)),
    Param("max_torque", 0.0, "saturation in the law (N·m); 0 = none (the plant saturates too)", lo=0.0, hi=1e9),
    Param("rate_hz", 1000.0, "control rate (Hz); must equal the plant's", lo=1.0, hi=100_000.0, read_only=True),
    Param("qos", "reliable", "reliability of the 1 kHz streams", choices=QOS_CHOICES, read_only=True),
)


def config_from_params(values: dict[str, Any]) -> ControllerConfig:
    """The ControllerConfig the node parameters describe (ValueError with the reason if invalid)."""
    overrides: dict[str, Any] = {
        name: values[name]
        for name in (
            "reading",
            "friction_estimate",
            "sampling_aware",
            "fuzzy_s_scale",
            "fuzzy_sc_scale",
            "fuzzy_out_scale",
            "nominal",
            "bound",
        )
    }
    overrides.update({g: values[g] for g in ("lam", "eta", "phi") if values[g] is not None})
    overrides["sampling_c"] = values["sampling_c"] or None
    overrides["max_torque"] = values["max_torque"] or math.inf
    overrides["dt"] = 1.0 / values["rate_hz"]
    return ControllerConfig.for_controller(values["controller"], **overrides)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


class ControllerNode(Node):
    def __init__(self, stop: StopFlag) -> None:
        super().__init__("controller")
        self.stop = stop
        self.p = Params(self, PARAMS, on_change=self._reconfigure)
        self.law = make_controller(self.p["controller"], config_from_params(self.p.values))
        self.T_ns = period_ns(self.p["rate_hz"])
        self.T = 1.0 / self.p["rate_hz"]
        self.refs: dict[int, ReferenceSample] = {}
        self.pending: tuple[int, float, float] | None = None  # state waiting for its reference
        self.last_k = -1
        self.last_answer: tuple[JointState, JointState] | None = None
        qos = stream_qos(self.p["qos"])
        self.pub_cmd = self.create_publisher(JointState, "torque_command", qos)
        self.pub_diag = self.create_publisher(JointState, "controller_state", qos)
        self.pub_desc = self.create_publisher(String, "run_description", LATCHED_QOS)
        self.create_subscription(JointState, "joint_states", self._on_state, qos)
        self.create_subscription(JointTrajectory, "reference", self._on_reference, qos)
        self._describe()
        self.get_logger().info(f"controller: {self.law.name} {self._gains()}")

    def _gains(self) -> str:
        c = self.law.config
        return f"λ={c.lam:g} η={c.eta:g} φ={c.phi:g} reading={c.reading} f̂={c.friction_estimate}"

    def _describe(self) -> None:
        desc = {
            "node": "controller",
            "controller": self.law.name,
            "config": _jsonable(self.law.config.as_dict()),
            "version": __version__,
        }
        self.pub_desc.publish(String(data=json.dumps(desc)))

    def _reconfigure(self, values: dict[str, Any]) -> None:
        if not hasattr(self, "law"):
            return
        config = config_from_params(values)  # ValueError → rejected with the reason, old law kept
        self.law = switch_controller(self.law, values["controller"], config)
        self._describe()
        self.get_logger().info(
            f"controller: switched to {self.law.name} {self._gains()} at sample {self.last_k + 1}"
        )

    # ----------------------------------------------------------------------------------------- samples
    def _on_reference(self, msg: JointTrajectory) -> None:
        if not msg.points:
            return
        pt = msg.points[0]
        k = sample_index(ns_from_stamp(msg.header.stamp), self.T_ns)
        if k <= self.last_k:
            return
        self.refs[k] = ReferenceSample(pt.positions[0], pt.velocities[0], pt.accelerations[0])
        if self.pending is not None and self.pending[0] == k:
            self._answer(*self.pending)

    def _on_state(self, msg: JointState) -> None:
        k = sample_index(ns_from_stamp(msg.header.stamp), self.T_ns)
        if k == self.last_k and self.last_answer is not None:  # a resend: answer again, do not compute twice
            self.pub_cmd.publish(self.last_answer[0])
            return
        if k < self.last_k:
            if k > 0:
                return
            self._restart()  # the plant started over from t = 0
        sample = (k, float(msg.position[0]), float(msg.velocity[0]))
        if k in self.refs:
            self._answer(*sample)
        else:
            self.pending = sample

    def _restart(self) -> None:
        self.get_logger().info("controller: plant restarted at t = 0, resetting the law")
        self.law.reset()
        self.last_k = -1
        self.refs = {k: r for k, r in self.refs.items() if k >= 0}

    def _answer(self, k: int, theta: float, omega: float) -> None:
        self.pending = None
        ref = self.refs.pop(k)
        for old in [j for j in self.refs if j < k]:
            del self.refs[old]
        stamp = JointState().header.stamp
        stamp.sec, stamp.nanosec = divmod(k * self.T_ns, 1_000_000_000)
        try:
            out = self.law.compute(k * self.T, theta, omega, ref)
            values = list(out)
            torque = out.torque
        except ValueError as exc:  # non-finite input: no torque from this law (the plant's guard holds 0)
            self.get_logger().error(f"sample {k}: {exc}", throttle_duration_sec=1.0)
            torque = math.nan
            values = [math.nan] * len(CONTROLLER_STATE_NAMES)
        cmd = JointState(name=[JOINT], effort=[torque])
        cmd.header.stamp = stamp
        diag = JointState(name=list(CONTROLLER_STATE_NAMES), position=[values[i] for i in (1, 2, 3, 4, 0)])
        diag.header.stamp = stamp
        diag.header.frame_id = self.law.name
        self.pub_cmd.publish(cmd)
        self.pub_diag.publish(diag)
        self.last_k = k
        self.last_answer = (cmd, diag)


def main(args: list[str] | None = None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
