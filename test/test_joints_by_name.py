"""Joints are read by name, never by position (JointState and JointTrajectory are keyed by name): a message that
lists another joint first still gives the ``screw``'s values, and one without ``screw`` is malformed — in the
nodes' validation (rclpy's own serialization as input), in a bag read back, and in ``analyze`` on that bag."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.wire import validate

pytestmark = pytest.mark.numeric

serialization = pytest.importorskip("rclpy.serialization")
T_NS = 1_000_000


def joint_state(k: int, name: list[str], position=(), velocity=(), effort=()) -> bytes:
    from sensor_msgs.msg import JointState

    msg = JointState(name=name, position=list(position), velocity=list(velocity), effort=list(effort))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * T_NS, 1_000_000_000)
    return serialization.serialize_message(msg)


def trajectory(k: int, joints: list[str], positions: list[float]) -> bytes:
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    zeros = [0.0] * len(joints)
    point = JointTrajectoryPoint(positions=positions, velocities=zeros, accelerations=zeros)
    msg = JointTrajectory(joint_names=joints, points=[point])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * T_NS, 1_000_000_000)
    return serialization.serialize_message(msg)


@pytest.mark.fault(
    "joint by name",
    happens="joints are read by name, not place: a JointState or JointTrajectory listing another joint first still"
    " gives the screw's values (in the nodes' validation, a bag, `analyze`); one without `screw` is malformed",
    counted="malformed (the nodes' kind, the bag's count per topic), left out of the run",
)
def test_states_references_and_commands_are_read_by_joint_name() -> None:
    assert validate.state(joint_state(3, ["other", "screw"], [9.0, 1.5], [8.0, 2.5]), T_NS) == (3, 1.5, 2.5)
    assert validate.state(joint_state(3, ["screw", "table"], [1.5, 7.0], [2.5, 6.0]), T_NS, "table") == (
        3,
        7.0,
        6.0,
    )
    with pytest.raises(validate.Rejected, match="no joint 'screw'") as exc:
        validate.state(joint_state(3, ["other"], [9.0], [8.0]), T_NS)
    assert exc.value.kind == "malformed"
    assert validate.reference(trajectory(5, ["other", "screw"], [9.0, 0.25]), T_NS) == [(5, 0.25, 0.0, 0.0)]
    with pytest.raises(validate.Rejected, match="no joint 'screw'"):
        validate.reference(trajectory(5, ["other"], [9.0]), T_NS)
    assert validate.command(joint_state(2, ["other", "screw"], effort=[9.0, 0.5]), T_NS, 4) == (2, 0.5)
    for bad in (joint_state(2, [], effort=[0.5]), joint_state(2, ["screw"], effort=[0.5, 1.0])):
        with pytest.raises(validate.Rejected) as exc:
            validate.command(bad, T_NS, 4)
        assert exc.value.kind == "malformed"


@pytest.mark.fault("joint by name")
def test_a_bag_and_analyze_read_the_screw_whatever_its_place(tmp_path: Path, capsys) -> None:
    from ballscrew_ros.bag import BagWriter, load
    from ballscrew_ros.cli.analyze import main
    from ballscrew_ros.physics.params import MECHANICS
    from ballscrew_ros.wire.cdr import JointStateWriter, TrajectoryWriter

    n, bag = 200, tmp_path / "other_first"
    theta_r = 1e-3 / MECHANICS.l_p  # a 1 mm step's screw angle
    writer, setpoint = BagWriter(bag), TrajectoryWriter("screw", 1, T_NS)  # the package's CDR, as recorded
    two, lone = JointStateWriter(["other", "screw"], 2, 2, 2), JointStateWriter(["other"], 1, 1, 1)
    answer = JointStateWriter(["other", "screw"], n_effort=2)
    js = writer.add_topic("/joint_states", "sensor_msgs/msg/JointState", stamped=True)
    ref = writer.add_topic("/reference", "trajectory_msgs/msg/JointTrajectory", stamped=True, trajectory=True)
    cmd = writer.add_topic("/torque_command", "sensor_msgs/msg/JointState", stamped=True)
    for k in range(n):
        theta = theta_r * (1.0 - np.exp(-k / 20.0))
        writer.put(js, k * T_NS, two.write(k * T_NS, (1e3, theta), (0.0, 0.0), (0.0, 0.1)))
        writer.put(ref, k * T_NS, setpoint.write(k * T_NS, [(theta_r, 0.0, 0.0)]))
        writer.put(cmd, k * T_NS, answer.write(k * T_NS, effort=(5.0, 0.1)))
    writer.put(js, n * T_NS, lone.write(n * T_NS, (1e3,), (0.0,), (0.0,)))  # no screw: left out
    writer.close()
    run = load(bag)
    assert run.t.size == n and run.malformed == {"/joint_states": 1}
    np.testing.assert_allclose(run.theta_r, theta_r)
    np.testing.assert_allclose(run.u, 0.1)
    assert main([str(bag), "--json"]) == 0
    (got,) = json.loads(capsys.readouterr().out)
    assert abs(got["max_error_um"] - 1000.0) < 1.0, got  # the step's 1 mm, not the other joint's 1e3 rad
