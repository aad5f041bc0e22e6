"""Foreign bags (bag/foreign.py): any rosbag2 bag with a ``sensor_msgs/JointState`` stream, written here by
rosbags' own Writer (MCAP and sqlite3) under other topic and joint names, in linear units converted with the
lead; the topic and joint picked by default or by name; stamps from the header, else the receive time; a bag
without the stream, several and none chosen, a missing joint or topic each one line (``replay``: exit 2)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.foreign import read_joint_states

TYPES = get_typestore(Stores.ROS2_JAZZY)
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
LEAD = 8.0e-4  # m/rad


def write_joint_bag(
    path: Path,
    storage: str,
    topic: str,
    joints: Sequence[str],
    stamps_ns: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray | None,
    effort: np.ndarray | None,
    stamped: bool = True,
    others: Sequence[tuple[str, str]] = (),
) -> Path:
    """A rosbag2 bag (``storage`` mcap | sqlite3) of JointStates on ``topic``: every joint of ``joints`` with
    the same (position, velocity, effort) columns per sample (velocity / effort None: left empty), the header
    stamped (or left 0, ``stamped`` False; the log time is the stamp either way); and an empty String topic for
    each (topic, type) of ``others`` that is no String (a JointState: one message of joint ``other``)."""
    msgs = TYPES.types
    with Writer(path, version=9, storage_plugin=STORAGES[storage]) as writer:
        conn = writer.add_connection(topic, "sensor_msgs/msg/JointState", typestore=TYPES)
        for other, kind in others:
            c = writer.add_connection(other, kind, typestore=TYPES)
            if kind == "sensor_msgs/msg/JointState":
                msg = msgs[kind](msgs["std_msgs/msg/Header"](msgs["builtin_interfaces/msg/Time"](0, 0), ""),
                                 ["other"], np.zeros(1), np.zeros(1), np.zeros(1))  # fmt: skip
            else:
                msg = msgs[kind]("")
            writer.write(c, 0, TYPES.serialize_cdr(msg, kind))
        n = len(joints)
        for i, ns in enumerate(np.asarray(stamps_ns, dtype=np.int64).tolist()):
            sec, nsec = divmod(ns, 1_000_000_000) if stamped else (0, 0)
            header = msgs["std_msgs/msg/Header"](msgs["builtin_interfaces/msg/Time"](sec, nsec), "base")
            msg = msgs["sensor_msgs/msg/JointState"](
                header,
                list(joints),
                np.full(n, position[i]),
                np.full(n, velocity[i]) if velocity is not None else np.empty(0),
                np.full(n, effort[i]) if effort is not None else np.empty(0),
            )
            writer.write(conn, ns + 1_000_000_000, TYPES.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    return path


def _samples(n: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    k = np.arange(n)
    theta = 0.01 * np.sin(0.1 * k) + 0.3
    return k * 1_000_000, theta, 0.1 * np.cos(0.1 * k), 2.0 - 0.05 * k


@pytest.mark.parametrize("storage", STORAGES)
def test_a_linear_joint_of_a_foreign_bag_is_read_in_the_screws_units(tmp_path: Path, storage: str) -> None:
    """/arm/joint_states, joints slide and gripper, m, m/s, N: θ = x/l_p, ω = ẋ/l_p, τ = F·l_p."""
    stamps, theta, omega, torque = _samples()
    note = [("/arm/note", "std_msgs/msg/String")]
    bag = write_joint_bag(tmp_path / "arm", storage, "/arm/joint_states", ["gripper", "slide"], stamps,
                          LEAD * theta, LEAD * omega, torque / LEAD, others=note)  # fmt: skip
    series = read_joint_states(bag, joint="slide", lead=LEAD)
    assert (series.topic, series.joint, series.lead, len(series)) == ("/arm/joint_states", "slide", LEAD, 50)
    np.testing.assert_array_equal(series.stamps_ns, stamps)
    np.testing.assert_allclose(series.t, stamps * 1e-9, rtol=0, atol=1e-15)
    np.testing.assert_allclose(series.position, theta, rtol=1e-15)
    np.testing.assert_allclose(series.velocity, omega, rtol=1e-15)
    np.testing.assert_allclose(series.effort, torque, rtol=1e-15)
    assert series.description == {} and series.stamped
    rotary = read_joint_states(bag, "arm/joint_states", "gripper")  # no lead: taken as it is
    np.testing.assert_array_equal(rotary.position, LEAD * theta)
    np.testing.assert_array_equal(rotary.effort, torque / LEAD)


def test_stamps_are_the_receive_times_when_no_header_is_stamped_and_a_resend_counts_once(tmp_path: Path) -> None:
    stamps, theta, omega, torque = _samples(10)
    stamps = np.append(stamps, stamps[-1])  # a lockstep resend: the same stamp again
    theta, omega, torque = (np.append(a, a[-1]) for a in (theta, omega, torque))
    stamped = read_joint_states(
        write_joint_bag(tmp_path / "a", "mcap", "/js", ["x"], stamps, theta, omega, torque)
    )
    np.testing.assert_array_equal(stamped.stamps_ns, stamps[:-1])
    unstamped = write_joint_bag(
        tmp_path / "b", "sqlite3", "/js", ["x"], stamps[:-1], theta[:-1], None, None, False
    )
    series = read_joint_states(unstamped)
    assert not series.stamped and series.velocity is None and series.effort is None
    np.testing.assert_array_equal(series.stamps_ns, stamps[:-1] + 1_000_000_000)
    np.testing.assert_array_equal(series.t, stamped.t)
    with pytest.raises(BagError, match=r"joint 'x' of /js in .* has no effort; the applied torque is needed$"):
        series.require_effort()


def test_the_stream_named_joint_states_is_the_default_among_the_commands(tmp_path: Path) -> None:
    """This package's bags: torque_command and controller_state are JointStates too; joint screw by default."""
    stamps, theta, omega, torque = _samples(5)
    others = [("/torque_command", "sensor_msgs/msg/JointState"), ("/run_description", "std_msgs/msg/String")]
    bag = write_joint_bag(tmp_path / "own", "mcap", "/joint_states", ["screw", "table"], stamps, theta, omega,
                          torque, others=others)  # fmt: skip
    series = read_joint_states(bag)
    assert (series.topic, series.joint) == ("/joint_states", "screw")
    np.testing.assert_array_equal(series.position, theta)


@pytest.mark.parametrize(
    ("topics", "kwargs", "message"),
    [
        ([], {}, r"no sensor_msgs/JointState topic \(topics: /chatter\)$"),
        (["/a/joint_states", "/b/joint_states"], {}, r"several JointState topics \(/a/joint_states, "
                                                     r"/b/joint_states\); choose one with --topic$"),
        (["/arm/joint_states"], {"topic": "/nope"}, r"no topic /nope \(JointState topics: /arm/joint_states\)$"),
        (["/arm/joint_states"], {"topic": "/chatter"}, r"topic /chatter is std_msgs/msg/String, not a "),
        (["/arm/joint_states"], {"joint": "elbow"}, r"/arm/joint_states: no joint 'elbow' \(joints: gripper, "
                                                    r"slide\)$"),
        (["/arm/joint_states"], {}, r"several joints \(gripper, slide\); choose one with --joint$"),
    ],
)  # fmt: skip
def test_each_refusal_is_one_line_listing_what_there_is(
    tmp_path: Path, topics: list[str], kwargs: dict[str, str], message: str
) -> None:
    stamps, theta, omega, torque = _samples(3)
    others = [("/chatter", "std_msgs/msg/String"), *((t, "sensor_msgs/msg/JointState") for t in topics[1:])]
    bag = tmp_path / "bag"
    if topics:
        write_joint_bag(bag, "mcap", topics[0], ["gripper", "slide"], stamps, theta, omega, torque, others=others)
    else:  # a bag without a JointState stream at all
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            c = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=TYPES)
            writer.write(
                c, 0, TYPES.serialize_cdr(TYPES.types["std_msgs/msg/String"]("hi"), "std_msgs/msg/String")
            )
    with pytest.raises(BagError, match=message) as err:
        read_joint_states(bag, **kwargs)
    assert "\n" not in str(err.value)


def test_replay_refuses_a_missing_joint_or_topic_in_one_line_exit_2(tmp_path: Path, capsys) -> None:
    from ballscrew_ros.cli import replay

    stamps, theta, omega, _ = _samples(5)
    bag = write_joint_bag(tmp_path / "arm", "sqlite3", "/arm/joint_states", ["slide"], stamps, theta, omega, None)
    for argv, line in (
        (["--joint", "elbow"], f"{bag}: /arm/joint_states: no joint 'elbow' (joints: slide)"),
        (["--topic", "joint_states"], f"{bag}: no topic /joint_states (JointState topics: /arm/joint_states)"),
        ([], f"joint 'slide' of /arm/joint_states in {bag} has no effort; open-loop replay drives the model with "
             "the applied torque"),
        (["--closed-loop"], "the bag's run description names no controller; give one (--controller)"),
        (["--closed-loop", "--controller", "smc"], "the bag's run description has no reference; give one "
                                                   "(--reference)"),
    ):  # fmt: skip
        assert replay.main([str(bag), "--axis", "true", "--lead", str(LEAD), *argv]) == 2
        assert capsys.readouterr().err == f"ballscrew_ros replay: error: {line}\n"
    assert replay.main([str(tmp_path / "none"), "--axis", "true"]) == 2
    assert capsys.readouterr().err.startswith("ballscrew_ros replay: error: ")
