"""The recorder as a real process over real DDS: what a real rclpy publisher sent is in the bag, bit for bit
(read back with rosbags and with mcap + mcap_ros2), counted without drops; SIGTERM finalizes; SIGKILL recovers."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from conftest import wait_until
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from ballscrew_ros.bag import BagError, load
from ballscrew_ros.bag.recover import read_complete
from ballscrew_ros.bag.writer import RECORDER_STATS_KEY, RUN_DESCRIPTION_KEY

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
N = 800
T_NS = 1_000_000
TOPICS = ("joint_states", "reference", "torque_command", "controller_state", "/clock")
DESCRIPTION = {"node": "test_publisher", "controller": "fsmc", "rate_hz": 1000.0}


def _expected(k: int) -> dict[str, Any]:
    return {"theta": 1e-3 * k + 0.5, "omega": math.sin(k), "effort": 0.5 * k, "theta_r": 2e-3 * k,
            "omega_r": math.cos(k), "alpha_r": -1.0 * k, "u": 0.25 * k - 1.0,
            "ctl": [k + 0.1, k + 0.2, k + 0.3, k + 0.4, k + 0.5]}  # fmt: skip


class FakeGraph:
    """The contract's five 1 kHz streams + the latched run description, from a real rclpy node."""

    def __init__(self, node: Any) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip
        types = (JointState, JointTrajectory, JointState, JointState, Clock)
        self.pubs = {name: node.create_publisher(t, name, qos) for name, t in zip(TOPICS, types, strict=True)}
        self.desc = node.create_publisher(String, "run_description", latched)
        self.desc.publish(String(data=json.dumps(DESCRIPTION)))

    def wait_delivered(self, timeout: float = 20.0) -> None:
        """Until every message published so far is acknowledged by every reader (in the recorder's queues)."""
        from rclpy.duration import Duration

        for name, pub in (*self.pubs.items(), ("run_description", self.desc)):
            assert pub.wait_for_all_acked(Duration(seconds=timeout)), f"{name}: not acknowledged"

    def wait_for_recorder(self, timeout: float = 20.0) -> None:
        # on sim time the recorder's time source reads /clock too: its recording reader is the second
        want = {name: 2 if name == "/clock" else 1 for name in self.pubs}
        ok = wait_until(lambda: all(p.get_subscription_count() >= want[n] for n, p in self.pubs.items()), timeout)
        assert ok, "the recorder never subscribed"

    def publish(self, n: int, rate_hz: float = 1000.0) -> None:
        from builtin_interfaces.msg import Time
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

        t0 = time.monotonic()
        for k in range(n):
            x = _expected(k)
            stamp = Time(sec=(k * T_NS) // 10**9, nanosec=(k * T_NS) % 10**9)
            js = JointState(name=["screw"], position=[x["theta"]], velocity=[x["omega"]], effort=[x["effort"]])
            js.header.stamp = stamp
            point = JointTrajectoryPoint(positions=[x["theta_r"]], velocities=[x["omega_r"]],
                                         accelerations=[x["alpha_r"]])  # fmt: skip
            ref = JointTrajectory(joint_names=["screw"], points=[point])
            ref.header.stamp = stamp
            cmd = JointState(name=["screw"], effort=[x["u"]])
            cmd.header.stamp = stamp
            ctl = JointState(name=["s", "s_c", "u_eq", "u_switch", "torque"], position=x["ctl"])
            ctl.header.stamp = stamp
            ctl.header.frame_id = "fsmc"
            for name, msg in zip(TOPICS, (js, ref, cmd, ctl, Clock(clock=stamp)), strict=True):
                self.pubs[name].publish(msg)
            delay = t0 + (k + 1) / rate_hz - time.monotonic()
            if delay > 0:
                time.sleep(delay)


def _check_contents(bag: Path, n: int) -> None:
    """Every published value, read by rosbags and by mcap_ros2, and the library's arrays."""
    want = [_expected(k) for k in range(n)]
    with AnyReader([bag]) as reader:
        rows: dict[str, list] = {}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            rows.setdefault(conn.topic, []).append(msg)
    want_counts = {"/joint_states": n, "/reference": n, "/torque_command": n, "/controller_state": n, "/clock": n}
    assert {t: len(v) for t, v in rows.items()} == {**want_counts, "/run_description": 1}
    for k, (js, ref, cmd, ctl, clk) in enumerate(zip(*(rows[t if t[0] == "/" else "/" + t] for t in TOPICS),
                                                      strict=True)):  # fmt: skip
        stamp = js.header.stamp.sec * 10**9 + js.header.stamp.nanosec
        assert stamp == k * T_NS == clk.clock.sec * 10**9 + clk.clock.nanosec
        assert (js.position[0], js.velocity[0], js.effort[0]) == (
            want[k]["theta"],
            want[k]["omega"],
            want[k]["effort"],
        )
        p = ref.points[0]
        assert (p.positions[0], p.velocities[0], p.accelerations[0]) == (want[k]["theta_r"], want[k]["omega_r"],
                                                                          want[k]["alpha_r"])  # fmt: skip
        assert cmd.effort[0] == want[k]["u"] and list(ctl.position) == want[k]["ctl"]
    assert json.loads(rows["/run_description"][0].data) == DESCRIPTION
    with next(bag.glob("*.mcap")).open("rb") as f:
        decoded = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    by_topic: dict[str, list] = {}
    for _, channel, _, msg in decoded:
        by_topic.setdefault(channel.topic, []).append(msg)
    assert {t: len(v) for t, v in by_topic.items()} == {t: len(v) for t, v in rows.items()}
    np.testing.assert_array_equal([m.position[0] for m in by_topic["/joint_states"]], [w["theta"] for w in want])
    np.testing.assert_array_equal([m.effort[0] for m in by_topic["/torque_command"]], [w["u"] for w in want])
    run = load(bag)
    np.testing.assert_array_equal(run.stamps_ns, np.arange(n) * T_NS)
    np.testing.assert_array_equal(run.u, [w["u"] for w in want])
    np.testing.assert_array_equal(run.s_c, [w["ctl"][1] for w in want])
    assert run.controller == "fsmc"


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_recorded_stream_equals_what_was_published(start_node, ros_node, tmp_path: Path, stop_signal) -> None:
    bag = tmp_path / "bag"
    rec = start_node("recorder", "-o", str(bag), "--chunk-kib", "32")
    graph = FakeGraph(ros_node)
    graph.wait_for_recorder()
    graph.publish(N)
    graph.wait_delivered()
    rec.signal(stop_signal)
    assert rec.wait(20) == 0, rec.log()
    log = rec.log()
    assert "drops: 0" in log and "Traceback" not in log
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    stats = json.loads(meta["custom_data"][RECORDER_STATS_KEY])
    assert stats["missing"] == 0
    assert stats["topics"]["/joint_states"]["expected"] == N == stats["topics"]["/joint_states"]["received"]
    # kept with the namespace it came from (a multi-axis recorder has a "controller" per axis)
    assert json.loads(meta["custom_data"][RUN_DESCRIPTION_KEY]) == [{**DESCRIPTION, "namespace": "/"}]
    _check_contents(bag, N)


def test_sigkilled_recorder_bag_is_recovered(start_node, ros_node, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    rec = start_node("recorder", "-o", str(bag), "--chunk-seconds", "0.2")
    graph = FakeGraph(ros_node)
    graph.wait_for_recorder()
    graph.publish(N)
    mcap = bag / "bag.mcap"
    # every message the recorder took is in a closed, flushed chunk chunk_seconds later: wait until all are
    assert wait_until(lambda: len(read_complete(mcap)[2]) == 5 * N + 1, 30, interval=0.2)
    rec.signal(signal.SIGKILL)
    assert rec.wait(10) == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(BagError, match="bag recover"):
        load(bag)
    analyze = [sys.executable, "-m", "ballscrew_ros", "analyze", str(bag)]
    bad = subprocess.run(analyze, capture_output=True, text=True, cwd=ROOT, check=False)
    assert bad.returncode != 0 and "bag recover" in bad.stderr and "Traceback" not in bad.stderr
    cli = [sys.executable, "-m", "ballscrew_ros", "bag", "recover", str(bag)]
    out = subprocess.run(cli, capture_output=True, text=True, cwd=ROOT, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"recovered {5 * N + 1} messages"), out.stdout
    _check_contents(bag, N)
