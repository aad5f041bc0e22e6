"""The hand-written CDR of the hot path: rclpy reads it back as the same message, it has rclpy's layout (length,
every byte but the alignment padding, which rclpy leaves uninitialized and this module zeroes), and it reads
rclpy's bytes."""

from __future__ import annotations

import math

import pytest

from ballscrew_ros.wire import cdr

pytestmark = pytest.mark.numeric

serialization = pytest.importorskip("rclpy.serialization")


def _joint_state(stamp_ns: int, name, position=(), velocity=(), effort=(), frame_id: str = ""):
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import JointState

    msg = JointState(name=list(name), position=list(position), velocity=list(velocity), effort=list(effort))
    msg.header.stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    msg.header.frame_id = frame_id
    return msg


CASES = [
    (0, ["screw"], [0.0], [0.0], [0.0], ""),
    (1_234_567_891_000, ["screw"], [0.628], [-3.5e-7], [12.25], ""),
    (5_000_000, ["s", "s_c", "u_eq", "u_switch", "torque"], [1.0, -2.0, 3.5, math.inf, -0.0], [], [], "fsmc"),
    (999_999_999, ["screw"], [], [], [1.0, 2.0, 3.0], "ab"),
    (7, [], [], [], [], "frame_of_length_9"),
    (2**31 * 10**9 - 1, ["a", "bcdefgh"], [1e300], [2.0, 3.0], [math.nan], "x"),
]


@pytest.mark.parametrize("case", CASES)
def test_joint_state_bytes_equal_rclpy(case) -> None:
    stamp, name, pos, vel, eff, frame = case
    from sensor_msgs.msg import JointState

    msg = _joint_state(stamp, name, pos, vel, eff, frame)
    want = serialization.serialize_message(msg)
    got = cdr.encode_joint_state(stamp, name, pos, vel, eff, frame)
    _same_layout(got, want)
    again = serialization.deserialize_message(got, JointState)
    assert (again.name, again.header) == (msg.name, msg.header)
    for a, b in ((again.position, pos), (again.velocity, vel), (again.effort, eff)):
        assert _equal(a, b)
    writer = cdr.JointStateWriter(name, len(pos), len(vel), len(eff), frame)
    writer.write(123, [9.0] * len(pos), [8.0] * len(vel), [7.0] * len(eff))  # re-filled in place ...
    assert writer.write(stamp, pos, vel, eff) == got  # ... and again
    s, n, p, v, e = cdr.read_joint_state(want)
    assert (s, n) == (stamp, name)
    for a, b in ((p, pos), (v, vel), (e, eff)):
        assert _equal(a, b)
    assert cdr.stamp_ns(want) == stamp


def _equal(a, b) -> bool:
    return len(a) == len(b) and all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b, strict=True))


def _same_layout(got: bytes, want: bytes) -> None:
    """Equal bytes outside the alignment padding (zero in ``got``, uninitialized in ``want``); rclpy's buffer may
    run a few uninitialized bytes past the message (its size estimate for empty sequences)."""
    assert len(got) <= len(want) <= len(got) + 8
    differ = [i for i, (x, y) in enumerate(zip(got, want[: len(got)], strict=True)) if x != y]
    assert all(got[i] == 0 for i in differ), differ


def test_trajectory_point_bytes_equal_rclpy() -> None:
    from builtin_interfaces.msg import Time
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    for stamp, (p, v, a) in ((0, (0.0, 0.0, 0.0)), (3_141_000_000, (0.628, -1.5, 1e6))):
        msg = JointTrajectory(joint_names=["screw"])
        msg.header.stamp = Time(sec=stamp // 10**9, nanosec=stamp % 10**9)
        msg.points = [JointTrajectoryPoint(positions=[p], velocities=[v], accelerations=[a])]
        want = serialization.serialize_message(msg)
        got = cdr.encode_trajectory_point(stamp, "screw", p, v, a)
        _same_layout(got, want)
        assert serialization.deserialize_message(got, JointTrajectory) == msg
        assert cdr.read_trajectory(want) == (stamp, [(0, (p,), (v,), (a,))])


def test_trajectory_of_many_points_is_read() -> None:
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=["a", "b"])
    msg.header.stamp.sec = 2
    msg.points = [
        JointTrajectoryPoint(
            positions=[i, -i],
            velocities=[],
            accelerations=[0.5],
            effort=[1.0, 2.0],
            time_from_start=Duration(sec=0, nanosec=i * 1_000_000),
        )
        for i in range(4)
    ]
    stamp, points = cdr.read_trajectory(serialization.serialize_message(msg))
    assert stamp == 2 * 10**9
    assert points == [(i * 1_000_000, (float(i), float(-i)), (), (0.5,)) for i in range(4)]


@pytest.mark.parametrize("cut", [0, 3, 11, 12, 20, 30, 40, 51])
def test_truncated_payloads_are_errors(cut: int) -> None:
    data = cdr.encode_joint_state(5, ["screw"], [1.0], [2.0], [3.0])
    with pytest.raises(cdr.CdrError):
        cdr.read_joint_state(data[:cut])


def test_a_huge_sequence_length_is_an_error() -> None:
    data = bytearray(cdr.encode_joint_state(5, ["screw"], [1.0], [2.0], [3.0]))
    data[36:40] = (10**9).to_bytes(4, "little")  # the position count (after stamp, frame_id, name)
    with pytest.raises(cdr.CdrError):
        cdr.read_joint_state(bytes(data))
