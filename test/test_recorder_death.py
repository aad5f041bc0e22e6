"""The recorder of ``bringup --record`` killed mid-run is named as what died, and the rest of
the graph stops cleanly: the plant waits for the dead reader's acknowledgements once, within its limit (not once
per stream until it is killed), and exits 0. Real processes: bringup as a user runs it, the recorder SIGKILLed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


def _recorder_pid(parent: int) -> int | None:
    for task in os.listdir(f"/proc/{parent}/task"):
        for child in Path(f"/proc/{parent}/task/{task}/children").read_text().split():
            argv = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
            if argv[1:4] == [b"-m", b"ballscrew_ros", b"recorder"]:
                return int(child)
    return None


@pytest.mark.fault(
    "recorder of bringup killed",
    happens="the recorder of `bringup --record` SIGKILLed mid-run is named as what failed, and the rest stops"
    " cleanly within a minute, no traceback (the plant is not blamed)",
    counted="exit 1, `FAILED: recorder` alone; plant and controller exit 0",
)
def test_a_killed_recorder_is_what_failed_and_the_plant_ends_cleanly(ros_domain: int, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    argv = [sys.executable, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration", "120",
            "--record", str(bag)]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline, mcap = time.monotonic() + 60, bag / "bag.mcap"
        while time.monotonic() < deadline and not (mcap.exists() and mcap.stat().st_size > 50_000):  # mid-run
            time.sleep(0.1)
        pid = _recorder_pid(proc.pid)
        assert pid is not None and mcap.stat().st_size > 50_000, "the run never got under way"
        os.kill(pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    failed = [line.rsplit("FAILED: ", 1)[1] for line in err.splitlines() if "FAILED: " in line]
    assert proc.returncode == 1 and failed == ["recorder"], out + err  # bringup's line (a child may share it)
    assert "plant: exit 0" in out and "controller: exit 0" in out, out
    assert "Traceback" not in err, err
