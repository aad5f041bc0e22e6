"""Issue 25, case 8 (part): a command whose reader goes away (``bag info DIR | head -1``) stops quietly, as a
shell tool does: exit 128 + SIGPIPE, no BrokenPipeError traceback. Real processes, the reading end closed before
they write."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = str(ROOT / "bags" / "samples" / "step_1mm_smc")


@pytest.mark.parametrize("args", [["bag", "info", SAMPLE], ["analyze", SAMPLE]], ids=["bag info", "analyze"])
def test_a_closed_pipe_ends_a_command_quietly(args: list[str]) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "ballscrew_ros", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=ROOT)  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(60) == 128 + signal.SIGPIPE, err
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
