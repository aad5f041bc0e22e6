"""A node executable's command line: ``--help`` prints the node's parameter table (from its ``Param`` table) and
exits 0 before rclpy starts; an argument that is not rclpy's is refused with one ``error:`` line and exit 2;
rclpy's own forms after ``--ros-args`` (``-p``, ``-r __ns:=``, ``--params-file``, ``--log-level``) still work.

The help and refusal cases run with ``ROS_DOMAIN_ID=abc``, on which ``rclpy.init`` fails: a node that started
rclpy (a context, and ``live`` its WebSocket port) would say so and exit 2 instead."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ballscrew_ros.nodes.parameters import _shown, node_params

ROOT = Path(__file__).resolve().parents[1]
NODES = ("plant", "controller", "reference", "relay", "manager", "live")
"""The executables with a parameter table (the recorder parses its own options)."""

NO_ROS = {**os.environ, "ROS_DOMAIN_ID": "abc"}
"""An environment in which rclpy cannot start."""


def _run(args: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    argv = [sys.executable, "-m", "ballscrew_ros", *args]
    return subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=ROOT, env=env or NO_ROS)


@pytest.mark.parametrize("exe", NODES)
def test_help_lists_every_declared_parameter_and_starts_nothing(exe: str) -> None:
    run = _run([exe, "--help"])
    assert run.returncode == 0 and run.stderr == "", run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].startswith(f"usage: ballscrew_ros {exe} [-h] [--ros-args"), lines[0]
    params = node_params(importlib.import_module(f"ballscrew_ros.nodes.{exe}"))
    assert params, exe
    for p in params:
        row = [ln for ln in lines if ln.startswith(f"  {p.name} ")]
        assert len(row) == 1, (p.name, run.stdout)
        assert row[0].split()[1] == _shown(p.default).split()[0], row[0]
        for constraint in p.constraints():
            assert constraint in row[0], (constraint, row[0])
        assert p.description.split()[0] in lines[lines.index(row[0]) + 1], p.description
    assert "autostart" in run.stdout or exe in ("manager", "live")  # a lifecycle node's own parameter


def test_help_comes_before_ros_args_and_h_is_its_short_form() -> None:
    """``-h`` before ``--ros-args`` is help even if what follows would be refused; after it, rcl has no
    ``--help``: an unknown ROS argument, one line, exit 2 (no traceback)."""
    short = _run(["plant", "-h", "--ros-args", "-p", "bad"])
    assert short.returncode == 0 and "rate_hz" in short.stdout, short.stdout + short.stderr
    late = _run(["plant", "--ros-args", "-p", "rate_hz:=500", "--help"])
    assert late.returncode == 2 and late.stdout == "", late.stdout + late.stderr
    assert late.stderr.splitlines() == [late.stderr.strip()], late.stderr
    assert late.stderr.startswith("error: unknown ROS argument --help after --ros-args"), late.stderr


REFUSED = [
    (["plant", "--bogus"], "--bogus"),
    (["controller", "fsmc", "--ros-args", "-p", "lam:=50.0"], "fsmc"),
    (["live", "--ros-args", "-p", "port:=0", "--", "--port", "0"], "--port 0"),
]


@pytest.mark.parametrize(("args", "extra"), REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_an_argument_that_is_not_rclpys_is_refused_in_one_line(args: list[str], extra: str) -> None:
    run = _run(args)
    assert run.returncode == 2 and run.stdout == "", run.stdout + run.stderr
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr, run.stderr
    assert run.stderr.startswith(f"error: unrecognized argument{'s' * (' ' in extra)}: {extra} ("), run.stderr


def test_the_recorder_keeps_its_own_options(tmp_path: Path) -> None:
    """The recorder has options, no parameter table: argparse's help and refusal, before rclpy too."""
    assert _run(["recorder", "--help"]).returncode == 0
    bogus = _run(["recorder", "-o", str(tmp_path / "bag"), "--bogus"])
    assert bogus.returncode == 2 and "unrecognized arguments: --bogus" in bogus.stderr, bogus.stderr
    assert not (tmp_path / "bag").exists()


@pytest.mark.ros
@pytest.mark.parametrize("quiet", [False, True], ids=["info", "log-level warn"])
def test_rclpys_arguments_still_reach_the_node(ros_domain: int, tmp_path: Path, quiet: bool) -> None:
    """``-p``, ``-r __ns:=``, ``--params-file`` and ``--log-level`` as rclpy takes them: a plant at 500 Hz in
    /x, its duration from the file, runs 100 samples and exits 0 (with ``--log-level warn``: no INFO line)."""
    params = tmp_path / "plant.yaml"
    params.write_text("/x/plant:\n  ros__parameters:\n    duration: 0.2\n", encoding="utf-8")
    ros = ["-p", "rate_hz:=500", "-p", "wait_for_subscribers:=0", "-p", "wait_for_answer:=false", "-r",
           "__ns:=/x", "--params-file", str(params), *(["--log-level", "warn"] if quiet else [])]  # fmt: skip
    run = _run(["plant", "--ros-args", *ros], env=dict(os.environ))
    out = run.stdout + run.stderr
    assert run.returncode == 0 and "Traceback" not in out, out
    if quiet:
        assert "[INFO]" not in out, out
    else:
        assert "[x.plant]: plant: done after 100 samples (0.2 s simulated)" in out, out
