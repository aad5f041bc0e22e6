"""A second graph on the same domain and namespace is refused, in one line naming the first,
before any of its nodes starts; the first runs to its end undisturbed. Real processes in the test's DDS domain:
a bringup beside a running bringup and beside a lone plant (found by its latched run description: pid and host,
as a graph of another host is), and two bringups started at the same moment (found by the host's graph lock)."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # the long runs: ./scripts/test -m slow
ROOT = Path(__file__).resolve().parents[1]
REFUSED = re.compile(r"^error: another graph runs here: pid \d+( on \S+)? has a plant on ROS_DOMAIN_ID \d+")


def _bringup(duration: float) -> subprocess.Popen[str]:
    argv = [sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration", f"{duration:g}"]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)


def _whole(out: str, samples: int) -> bool:
    return f"{samples} samples" in out and "plant: exit 0" in out


@pytest.mark.fault(
    "second graph",
    happens="a second graph on the same domain and namespace (beside a bringup, a lone plant, or started at the"
    " same moment) is refused in one line naming the first (pid, host), before any of its nodes starts; the first"
    " runs to its end",
    counted="nothing, none of its nodes runs (exit 2)",
)
def test_a_second_graph_is_refused_and_the_first_runs_to_its_end(ros_domain: int) -> None:
    first = _bringup(30.0)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and first.poll() is None:  # until its plant steps (a lockstep run)
            time.sleep(0.5)
            second = _bringup(2.0)
            out, err = second.communicate(timeout=60)
            if second.returncode == 2:
                break
        errors = [line for line in err.splitlines() if line.startswith("error:")]
        assert second.returncode == 2 and len(errors) == 1 and REFUSED.match(errors[0]), out + err
        assert f"pid {first.pid}" in errors[0] and "[INFO]" not in err, err  # named, and none of its nodes ran
        out, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 0 and _whole(out, 30000), out + err


@pytest.mark.fault("second graph")
def test_a_plant_running_in_the_domain_is_found_and_named(start_node) -> None:
    plant = start_node("plant", "--ros-args", "-p", "mode:=lockstep", "-p", "thread_priority:=0")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and "configured" not in plant.log():
        time.sleep(0.1)
    run = subprocess.run([sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration",
                          "1"], capture_output=True, text=True, timeout=60, cwd=ROOT)  # fmt: skip
    errors = [line for line in run.stderr.splitlines() if line.startswith("error:")]
    assert run.returncode == 2 and len(errors) == 1 and REFUSED.match(errors[0]), run.stdout + run.stderr
    assert f"pid {plant.pid} on " in errors[0], errors[0]  # the plant's own pid and host


@pytest.mark.fault("second graph")
def test_two_graphs_started_at_once_one_runs_one_is_refused(ros_domain: int) -> None:
    a, b = _bringup(2.0), _bringup(2.0)
    (out_a, err_a), (out_b, err_b) = a.communicate(timeout=120), b.communicate(timeout=120)
    codes = sorted((a.returncode, b.returncode))
    assert codes == [0, 2], out_a + err_a + out_b + err_b
    ran, refused = (out_a, err_b) if a.returncode == 0 else (out_b, err_a)
    assert _whole(ran, 2000), ran
    errors = [line for line in refused.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and REFUSED.match(errors[0]) and "Traceback" not in refused, refused
