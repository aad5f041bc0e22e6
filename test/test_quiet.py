"""What the commands say: ``bringup --quiet`` (or ``--ros-args --log-level warn``) keeps its nodes to warnings and
errors before the summary, and refuses any other ROS argument; ``play --wait-for-subscribers`` says once what it
waits for (topics, subscribers, how long), and which topics still had none when the wait ran out."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from test_cli_stops import _line_within

from ballscrew_ros.graph.spec import NodeSpec

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = str(ROOT / "bags" / "samples" / "step_1mm_smc")
BRINGUP = [sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration", "0.5"]


def test_a_node_spec_passes_its_log_levels_after_its_ros_args() -> None:
    assert NodeSpec("live", log_levels=("warn",)).command() == ["live", "--ros-args", "--log-level", "warn"]
    plant = NodeSpec("plant", {"mode": "lockstep"}, "x", log_levels=("warn", "x.plant:=info")).command()
    assert plant[plant.index("-r") :] == ["-r", "__ns:=/x", "-r", "/clock:=/x/clock", "--log-level", "warn",
                                          "--log-level", "x.plant:=info"]  # fmt: skip
    assert "--log-level" not in NodeSpec("plant").command()


REFUSED = [
    (["--ros-args", "-p", "rate_hz:=500"], "after --ros-args bringup takes only --log-level LEVEL, got '-p'"),
    (["--ros-args", "--log-level", "loud"], "--log-level: expected LEVEL or NAME:=LEVEL"),
    (["--ros-args", "--log-level"], "--log-level needs a LEVEL"),
]


@pytest.mark.parametrize(("args", "line"), REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_bringup_refuses_other_ros_arguments_before_any_node_starts(args: list[str], line: str) -> None:
    run = subprocess.run([*BRINGUP, *args], capture_output=True, text=True, timeout=60, cwd=ROOT)
    errors = [ln for ln in run.stderr.splitlines() if "error:" in ln]
    assert run.returncode == 2 and len(errors) == 1 and line in errors[0], run.stdout + run.stderr
    assert "[INFO]" not in run.stderr and "Traceback" not in run.stderr, run.stderr


@pytest.mark.ros
def test_play_says_what_it_waits_for(ros_domain: int) -> None:
    """A long wait is said at once (and cut short by Ctrl-C, exit 0)."""
    argv = [sys.executable, "-m", "ballscrew_ros", "play", SAMPLE, "--wait-for-subscribers", "30"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    assert proc.stderr is not None
    first = _line_within(proc.stderr, 25.0)  # before the wait is over
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=15)
    head = "waiting up to 30 s for 1 subscriber on each of 10 topics (/clock, /controller/transition_event, "
    assert first.startswith(head) and first.rstrip().endswith(f"before playing {SAMPLE}"), first
    assert "/joint_states, " in first and "/torque_command)" in first, first
    assert proc.returncode == 0 and "stopped by signal 2" in err and "no subscriber" not in err, first + err


@pytest.mark.ros
def test_play_says_which_topics_had_no_subscriber_when_the_wait_ran_out(ros_domain: int) -> None:
    argv = [sys.executable, "-m", "ballscrew_ros", "play", SAMPLE, "--topics", "joint_states",
            "--wait-for-subscribers", "1", "--rate", "50"]  # fmt: skip
    run = subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=ROOT, env=dict(os.environ))
    lines = run.stderr.splitlines()
    assert run.returncode == 0 and lines == [
        f"waiting up to 1 s for 1 subscriber on /joint_states before playing {SAMPLE}",
        "no subscriber on /joint_states after 1 s; playing anyway",
        f"played 2001 messages from {SAMPLE}",
    ], run.stderr
