"""``/diagnostics`` levels: the level functions of the loops (OK / WARN while fault counts rise / ERROR for
non-finite commands or a stall), the recorder's hardware_id filter, and real nodes under injected faults."""

from __future__ import annotations

import math
import time

import pytest
from conftest import Collector, wait_until
from test_plant_loop import MS, Run

from ballscrew_ros.bag.plan import hardware_id
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop.control_loop import COUNTS as CONTROLLER_COUNTS
from ballscrew_ros.loop.control_loop import controller_level
from ballscrew_ros.loop.health import ERROR, OK, WARN, verdict
from ballscrew_ros.loop.plant_loop import STALL_S, plant_level
from ballscrew_ros.loop.relay_link import relay_level

# ------------------------------------------------------------------------------------- level functions


def test_level_warns_while_counts_rise_and_errors_for_error_counts_or_a_stall() -> None:
    before: dict[str, int] = {}
    counts = {"missed": 0, "nonfinite": 0}
    assert verdict(counts, before, ("missed",), ("nonfinite",)) == (OK, "")
    counts["missed"] = 3
    assert verdict(counts, before, ("missed",), ("nonfinite",)) == (WARN, "missed +3")
    assert verdict(counts, before, ("missed",), ("nonfinite",)) == (OK, "")  # no longer rising
    counts["missed"], counts["nonfinite"] = 4, 1
    assert verdict(counts, before, ("missed",), ("nonfinite",)) == (ERROR, "nonfinite +1")
    assert verdict(counts, before, ("missed",), ("nonfinite",), "stalled") == (ERROR, "stalled")


def test_plant_level_watchdog_nonfinite_and_stall() -> None:
    run = Run(mode="realtime", wait_for_answer=False)
    loop, before = run.loop, {}
    assert plant_level(loop, before, time.monotonic()) == (OK, "")  # waiting: never stalled
    loop.start(0)
    loop.begin(time.perf_counter_ns())
    due = lambda: loop.origin + (loop.k_wall + 1) * MS  # noqa: E731 - the next deadline (ticks may be skipped)
    loop.tick(due())  # no command at all: the watchdog zeroes the torque
    lvl, why = plant_level(loop, before, time.monotonic())
    assert lvl == WARN and "timeouts +1" in why and "missed +1" in why
    loop.command(due() - 1, loop.k, math.nan)
    loop.tick(due())
    lvl, why = plant_level(loop, before, time.monotonic())
    assert lvl == ERROR and "nonfinite +1" in why
    assert plant_level(loop, before, time.monotonic()) == (OK, "")
    lvl, why = plant_level(loop, before, time.monotonic() + STALL_S + 0.5)  # no tick for 1.5 s
    assert lvl == ERROR and why.startswith("stalled")
    loop.pause(due())
    assert plant_level(loop, before, time.monotonic() + STALL_S + 0.5) == (OK, "")  # paused is no stall


def test_controller_and_relay_levels() -> None:
    counts, before = dict.fromkeys(CONTROLLER_COUNTS, 0), {}
    counts["samples"] = counts["resets"] = 5  # answering, and restarts, are no faults
    assert controller_level(counts, before) == (OK, "")
    counts["skipped"] += 2
    assert controller_level(counts, before) == (WARN, "skipped +2")
    counts["nonfinite"] += 1
    assert controller_level(counts, before) == (ERROR, "nonfinite +1")
    lockstep = {"states_sent": 9, "states_lost": 4, "states_stale": 0, "timeouts": 0}
    assert relay_level(lockstep, {}) == (OK, "")  # losses are the impairment asked for
    realtime, before = {"states_sent": 9, "states_reordered": 1, "commands_reordered": 0}, {}
    assert relay_level(realtime, before) == (WARN, "states_reordered +1")
    assert relay_level(realtime, before) == (OK, "")


def test_hardware_id_of_a_serialized_array() -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.serialization import serialize_message

    for frame, name, message, hw in (
        ("", "/x/plant", "running", "/x"),
        ("f", "/plant", "", "/"),
        ("ab", "n", "m", ""),
    ):
        msg = DiagnosticArray(status=[DiagnosticStatus(name=name, message=message, hardware_id=hw)])
        msg.header.frame_id = frame
        assert hardware_id(serialize_message(msg)) == hw
    assert hardware_id(serialize_message(DiagnosticArray())) == ""
    assert hardware_id(b"\x00\x01") == ""


def test_a_bag_of_axis_x_keeps_only_the_statuses_of_x(tmp_path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.serialization import serialize_message
    from rosbags.highlevel import AnyReader

    from ballscrew_ros.bag.plan import RecordingPlan
    from ballscrew_ros.bag.writer import BagWriter
    from ballscrew_ros.wire.topics import DIAGNOSTICS

    with BagWriter(tmp_path / "bag", threaded=False) as writer:
        plan = RecordingPlan(writer, "/", ["x"], sim_time=True)
        plan.add(DIAGNOSTICS.name, DIAGNOSTICS, reliable=True)
        record = plan.callback(DIAGNOSTICS.name)
        for axis in ("/x", "/y", "/x", "/", "/xy"):
            status = DiagnosticStatus(name=f"{axis.rstrip('/')}/plant", hardware_id=axis, level=WARN.to_bytes())
            record(serialize_message(DiagnosticArray(status=[status])))
        assert plan.received == [2]
    with AnyReader([tmp_path / "bag"]) as reader:
        kept = [reader.deserialize(raw, DIAGNOSTICS.msgtype) for _, _, raw in reader.messages()]
    assert [m.status[0].hardware_id for m in kept] == ["/x", "/x"] and kept[0].status[0].name == "/x/plant"


# ----------------------------------------------------------------------------------------- real nodes


def _statuses(diagnostics: Collector, name: str) -> list:
    """Every status named ``name`` (a node's fully qualified name) received so far."""
    return [st for m in list(diagnostics.messages) for st in m.status if st.name == name]


def _wait_level(diagnostics: Collector, name: str, wanted: bytes, timeout: float = 10.0):
    """The first status of ``name`` at level ``wanted``; fails with what was seen if none within ``timeout``."""
    found = lambda: [st for st in _statuses(diagnostics, name) if st.level == wanted]  # noqa: E731
    assert wait_until(lambda: found(), timeout), [(st.level, st.message) for st in _statuses(diagnostics, name)]
    return found()[0]


@pytest.mark.ros
def test_a_realtime_plant_without_controller_warns_of_its_watchdog(start_graph, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    plant = start_graph(GraphSpec((NodeSpec("plant", {"wait_for_subscribers": 0}, "lone"),)))["lone.plant"]
    status = _wait_level(diagnostics, "/lone/plant", DiagnosticStatus.WARN)
    assert (
        status.hardware_id == "/lone" and status.message.startswith("running: ") and "timeouts +" in status.message
    )
    assert plant.poll() is None, plant.log()


@pytest.mark.ros
def test_a_lockstep_plant_left_unanswered_reports_a_stall(start_graph, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stream_qos

    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    states = Collector(ros_node, JointState, "joint_states")
    ros_node.create_publisher(JointState, "torque_command", stream_qos())  # a publisher that never answers
    spec = NodeSpec("plant", {"mode": "lockstep"})
    plant = start_graph(GraphSpec((spec,), listeners=(("", "joint_states"),)))["plant"]
    assert states.wait_for(1, 30), plant.log()
    status = _wait_level(diagnostics, "/plant", DiagnosticStatus.ERROR)
    assert status.hardware_id == "/" and "stalled" in status.message
    assert plant.poll() is None, plant.log()


@pytest.mark.ros
def test_non_finite_torque_commands_are_an_error(start_graph, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stream_qos

    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    states = Collector(ros_node, JointState, "joint_states")
    pub = ros_node.create_publisher(JointState, "torque_command", stream_qos())
    spec = NodeSpec("plant", {"command_timeout": 1.0, "wait_for_answer": False})
    plant = start_graph(GraphSpec((spec,), listeners=(("", "joint_states"),)))["plant"]
    assert states.wait_for(1, 30), plant.log()
    errors = lambda: [st for st in _statuses(diagnostics, "/plant") if st.level == DiagnosticStatus.ERROR]  # noqa: E731
    deadline = time.monotonic() + 10
    while not errors() and time.monotonic() < deadline:  # NaN answers to the newest states, until reported
        msg = JointState(name=["screw"], effort=[math.nan])
        msg.header.stamp = states.messages[-1].header.stamp
        pub.publish(msg)
        time.sleep(0.005)
    assert errors(), [(st.level, st.message) for st in _statuses(diagnostics, "/plant")]
    assert "nonfinite +" in errors()[0].message
    assert plant.poll() is None, plant.log()
