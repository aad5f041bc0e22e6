"""What the recorder says: its drop report is logged at INFO, so ``bringup --quiet --record`` (or ``--ros-args
--log-level warn``) shows only the summary, but at WARN when the bag lacks samples, so a quiet recorder still says
what it lost; a bad ROS argument (``--ros-args --help``, a ``-p`` without a value) is one ``error:`` line and
exit 2, as for the other nodes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from test_bag_safety import _publish
from test_recorder import FakeGraph

from ballscrew_ros.bag.writer import RECORDER_STATS_KEY

ROOT = Path(__file__).resolve().parents[1]
BRINGUP = [sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration", "0.5"]


def _stats(bag: Path) -> dict:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return json.loads(meta["custom_data"][RECORDER_STATS_KEY])


@pytest.mark.ros
def test_a_quiet_bringup_records_and_prints_only_the_summary(ros_domain: int, tmp_path: Path) -> None:
    """The bag and its drop report in the metadata as always; on the terminal only the summary, unless the
    recorder lost samples (a lockstep run does not wait for it: on a busy host it may), then its report (WARN)."""
    bag = tmp_path / "run"
    # --quiet is --ros-args --log-level warn to every node (test_quiet checks the command lines)
    run = subprocess.run([*BRINGUP, "--record", str(bag), "--quiet"], capture_output=True, text=True, timeout=120,
                         cwd=ROOT, env=dict(os.environ))  # fmt: skip
    out = run.stdout + run.stderr
    assert run.returncode == 0 and run.stdout.startswith("ballscrew_ros bringup: smc on step 1 mm"), out
    assert "recorder: exit 0" in run.stdout and "nodes            plant: exit 0" in run.stdout, out
    assert "[INFO]" not in out and "Traceback" not in out, out
    stats = _stats(bag)
    assert stats["topics"]["/joint_states"]["received"] >= 1, stats
    if stats["drops"] == 0:
        assert "recorded " not in run.stderr and "drops:" not in run.stderr, run.stderr
    else:
        assert f"[recorder]: recorded {stats['messages']} messages" in run.stderr, run.stderr
        assert f"drops: {stats['drops']}" in run.stderr, run.stderr


@pytest.mark.ros
def test_a_recorder_that_lost_samples_says_so_at_log_level_warn(start_node, ros_node, tmp_path: Path) -> None:
    """10 of 300 states never published: the report, counting them, is a WARN; nothing at INFO."""
    bag = tmp_path / "bag"
    rec = start_node("recorder", "-o", str(bag), "--no-discover", "--ros-args", "--log-level", "warn")
    graph = FakeGraph(ros_node)
    graph.wait_for_recorder()
    _publish(graph, 300, skip={"joint_states": set(range(100, 110))})
    graph.wait_delivered()
    rec.signal()
    assert rec.wait(30) == 0, rec.log()
    log = rec.log()
    assert _stats(bag)["drops"] == 10, _stats(bag)
    warned = [ln for ln in log.splitlines() if "[WARN]" in ln and "[recorder]: recorded " in ln]
    assert len(warned) == 1 and "[INFO]" not in log and "Traceback" not in log, log
    report = log[log.index(warned[0]) :]
    assert "/joint_states: received 290, expected 300 (t = 0 … 0.299 s), missing 10" in report, report
    assert "\ndrops: 10" in report, report


BAD_ROS_ARGS = [
    (["--ros-args", "--help"], "error: unknown ROS argument --help after --ros-args ("),
    (["-o", "BAG", "--ros-args", "-p"], "error: Failed to parse ROS arguments: Couldn't parse trailing -p flag."),
]


@pytest.mark.parametrize(("args", "line"), BAD_ROS_ARGS, ids=[" ".join(a) for a, _ in BAD_ROS_ARGS])
def test_a_bad_ros_argument_of_the_recorder_is_one_line(tmp_path: Path, args: list[str], line: str) -> None:
    bag = tmp_path / "bag"
    argv = [sys.executable, "-m", "ballscrew_ros", "recorder", *(str(bag) if a == "BAG" else a for a in args)]
    env = {**os.environ, "ROS_DOMAIN_ID": "abc"}  # rclpy cannot start here: the refusal comes before it
    run = subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=ROOT, env=env)
    assert run.returncode == 2 and run.stdout == "", run.stdout + run.stderr
    assert run.stderr.count("\n") == 1 and run.stderr.startswith(line), run.stderr
    assert not bag.exists()
