"""The graph's topic contract (README "Topic contract") as data: names, ROS types, QoS, without rclpy.

Names are relative, so a namespace (``x/``) yields a second axis; ``/clock`` and ``/diagnostics`` are absolute. The
QoS here is what the recorder requests and what a bag's ``offered_qos_profiles`` say, so ``ros2 bag play`` and
``play`` re-offer it.
"""

from __future__ import annotations

from dataclasses import dataclass

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

STREAM_DEPTH = 1000
"""History depth of the 1 kHz streams: 1 s, so a process stalled for up to a second loses no sample."""

IMPAIRED = "impaired/"
"""Prefix of the relay's controller side: it reads ``impaired/torque_command`` and writes ``impaired/joint_states``
(the controller remapped onto them), the plant's own topics on the other side."""


@dataclass(frozen=True, slots=True)
class TopicSpec:
    """One topic of the contract: relative (or absolute) ``name``, ROS ``msgtype``, QoS wanted by the recorder."""

    name: str
    msgtype: str
    reliable: bool = True
    transient_local: bool = False
    depth: int = STREAM_DEPTH
    stamped: bool = True  # the CDR payload starts with a builtin_interfaces/Time (Header.stamp or Clock.clock)
    trajectory: bool = False  # a JointTrajectory of one point per sample: its points' times are the stamps

    def qos(self) -> Qos:
        """The rosbags QoS record written to the bag metadata (what the publisher is expected to offer)."""
        zero = QosTime(0, 0)
        return Qos(
            history=QosHistory.KEEP_LAST,
            depth=1 if self.transient_local else self.depth,
            reliability=QosReliability.RELIABLE if self.reliable else QosReliability.BEST_EFFORT,
            durability=QosDurability.TRANSIENT_LOCAL if self.transient_local else QosDurability.VOLATILE,
            deadline=zero,
            lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False,
        )


SCREW_JOINT = "screw"
TABLE_JOINT = "table"
"""The joints of ``joint_states``: the screw (θ rad, ω rad/s, effort = applied torque N·m) always, the table (x_t
m, ẋ_t m/s, effort = contact force F_c N) on a two-mass axis with backlash only, so a rigid axis' messages are
today's."""

JOINT_STATES = TopicSpec("joint_states", "sensor_msgs/msg/JointState")
REFERENCE = TopicSpec("reference", "trajectory_msgs/msg/JointTrajectory", trajectory=True)
TORQUE_COMMAND = TopicSpec("torque_command", "sensor_msgs/msg/JointState")
CONTROLLER_STATE = TopicSpec("controller_state", "sensor_msgs/msg/JointState")
CONTROLLER_STATE_FIELDS = ("s", "s_c", "u_eq", "u_switch", "torque")
"""The values of ``controller_state.position``, in order (the law's answer: sliding variables, u_eq, u_sw, u)."""
# Reliable like the other streams (the plant's /clock is); the recorder falls back to best effort when a clock
# publisher offers only that.
CLOCK = TopicSpec("/clock", "rosgraph_msgs/msg/Clock")
RUN_DESCRIPTION = TopicSpec("run_description", "std_msgs/msg/String", transient_local=True, stamped=False)
# Absolute, shared by every axis (the nodes' status, 1 Hz; hardware_id = the axis namespace): the recorder keeps
# the statuses of its own axes (bag/plan.py). Unstamped for the drop report: its stamps are not on the sample grid.
DIAGNOSTICS = TopicSpec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", depth=100, stamped=False)

CONTRACT: tuple[TopicSpec, ...] = (
    JOINT_STATES,
    REFERENCE,
    TORQUE_COMMAND,
    CONTROLLER_STATE,
    CLOCK,
    RUN_DESCRIPTION,
)
"""Every topic of one axis's graph, in the order the recorder subscribes to them."""

IGNORED_TOPICS = frozenset({"/rosout", "/parameter_events"})
"""Graph topics the recorder never records when it discovers topics."""


def resolve(name: str, namespace: str = "/") -> str:
    """Absolute topic name of ``name`` under ``namespace`` (``joint_states`` in ``/x`` → ``/x/joint_states``)."""
    if not name:
        raise ValueError("topic name must not be empty")
    if name.startswith("/"):
        return name
    ns = "/" + namespace.strip("/")
    return f"{ns.rstrip('/')}/{name}"


def relative(topic: str) -> str:
    """Contract name of an absolute bag topic: its last element (``/x/joint_states`` → ``joint_states``)."""
    if topic in (CLOCK.name, DIAGNOSTICS.name):
        return topic
    return topic.rsplit("/", 1)[-1]
