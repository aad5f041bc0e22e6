"""play → recorder round trip over real DDS: the re-recorded bag holds the same bytes, in order, timed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ballscrew_ros.bag import iter_messages, load
from ballscrew_ros.bag.export import write_run

pytestmark = pytest.mark.ros
N = 600


def test_played_bag_recorded_again_equals_the_input(start_node, tmp_path: Path) -> None:
    src = tmp_path / "src"
    k = np.arange(N)
    write_run(src, k / 1000, 1e-3 * k, 2e-3 * k, np.sin(k), omega=np.cos(k), controller_state={"s": -1.0 * k},
              description={"controller": "smc"})  # fmt: skip
    out = tmp_path / "out"
    # wall-clock log times (not the sim-time default): they show play's pacing
    rec = start_node("recorder", "-o", str(out), "--no-discover", "--ros-args", "-p", "use_sim_time:=false")
    play = start_node("play", str(src), "--rate", "2", "--wait-for-subscribers", "20", "--delay", "1",
                      "--topics", "joint_states", "reference", "torque_command", "run_description")  # fmt: skip
    assert play.wait(60) == 0, play.log()
    rec.signal()
    assert rec.wait(20) == 0, rec.log()
    assert "drops: 0" in rec.log()
    original: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _, log_time, raw in iter_messages(src):
        original.setdefault(topic, []).append((log_time, raw))
    again: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _, log_time, raw in iter_messages(out):
        again.setdefault(topic, []).append((log_time, raw))
    assert set(again) == {"/joint_states", "/reference", "/torque_command", "/run_description"}  # --topics
    for topic, msgs in again.items():
        # same bytes in the same order; DDS pads a payload to a multiple of 4 bytes (CDR alignment), zeros only
        assert [raw for _, raw in msgs] == [raw + bytes(-len(raw) % 4) for _, raw in original[topic]], topic
    assert load(out).description == {"controller": "smc"}
    np.testing.assert_array_equal(load(out).theta, load(src).theta)
    span_in = (original["/joint_states"][-1][0] - original["/joint_states"][0][0]) * 1e-9
    span_out = (again["/joint_states"][-1][0] - again["/joint_states"][0][0]) * 1e-9
    assert 0.9 * span_in / 2 < span_out < 1.5 * span_in / 2  # --rate 2: half the recorded duration
