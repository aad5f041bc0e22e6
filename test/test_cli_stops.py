"""Commands stop cleanly. One whose reader goes away (``bag info DIR | head -1``) stops quietly, as a shell tool
does: exit 128 + SIGPIPE, no BrokenPipeError traceback (real processes, the reading end closed before they write);
``play`` stops on SIGTERM as on SIGINT; ``sweep`` on Ctrl-C prints what finished. And ``--json`` output is JSON."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import strict_json

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = str(ROOT / "bags" / "samples" / "step_1mm_smc")


@pytest.mark.fault(
    "signal or closed pipe to a command",
    happens="a command whose reader goes away (`bag info`, `analyze` into a closed pipe), `play` on SIGINT or"
    " SIGTERM (even in a long --delay), `sweep` on Ctrl-C: each stops cleanly, no traceback; sweep prints the"
    " table of the runs finished",
    counted="exit code 141 (closed pipe), 0 (play), 130 (sweep); sweep's runs finished",
)
@pytest.mark.parametrize("args", [["bag", "info", SAMPLE], ["analyze", SAMPLE]], ids=["bag info", "analyze"])
def test_a_closed_pipe_ends_a_command_quietly(args: list[str]) -> None:
    """The reader gone before the first line: exit 128 + SIGPIPE, no BrokenPipeError traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "ballscrew_ros", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=ROOT)  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(60) == 128 + signal.SIGPIPE, err
    assert "Traceback" not in err and "BrokenPipeError" not in err, err


@pytest.mark.ros
@pytest.mark.fault("signal or closed pipe to a command")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_play_stops_cleanly_on_a_signal_even_in_a_long_wait(ros_domain: int, sig: int) -> None:
    """``play --delay 1e9`` stops on SIGTERM as on SIGINT, with exit 0 and no
    traceback (rclpy's own handlers used to shut its context under a publish: RCLError, exit 1)."""
    proc = subprocess.Popen([sys.executable, "-m", "ballscrew_ros", "play", SAMPLE, "--delay", "1e9"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)  # fmt: skip
    assert proc.stderr is not None
    first = _line_within(proc.stderr, 60.0)  # it says it waits once its subscribers' wait is over
    assert first.startswith("waiting 1e+09 s before playing"), first
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=15)
    err = first + err
    assert proc.returncode == 0 and f"stopped by signal {int(sig)}" in err and "Traceback" not in err, out + err


def _line_within(stream: object, timeout: float) -> str:
    """The next line of a text pipe, or AssertionError after ``timeout`` s."""
    import select

    ready, _, _ = select.select([stream], [], [], timeout)
    assert ready, f"no line within {timeout:g} s"
    return stream.readline()  # type: ignore[attr-defined]


@pytest.mark.fault("signal or closed pipe to a command")
@pytest.mark.slow  # a 72-run sweep on both cores
def test_ctrl_c_in_a_long_sweep_prints_what_finished_and_exits_130() -> None:
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) in a long sweep:
    the runs not started are cancelled, those under way end, the table of the finished ones is printed, exit 130,
    no traceback (it used to wait for every queued run, then print a traceback and no table)."""
    import os

    sweep = [sys.executable, "-m", "ballscrew_ros", "sweep", "--delay-ms", "0,1,2,3,4,5,6,7", "--loss",
             "0,0.01,0.05", "--duration", "10", "--no-progress"]  # fmt: skip
    # as a terminal's foreground job: SIGINT at its default, whatever this process inherited (a shell runs a
    # background job, `cmd &`, with SIGINT ignored, and Python then installs no KeyboardInterrupt for it)
    foreground = "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); " \
        f"os.execv(sys.executable, {sweep!r})"  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", foreground], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT, start_new_session=True)  # fmt: skip
    time.sleep(10.0)  # some runs done, most still queued (72 runs of 10 s take about 45 s here)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    done = [line for line in err.splitlines() if line.startswith("interrupted:")]
    assert proc.returncode == 130 and len(done) == 1 and "Traceback" not in err, out + err
    finished = int(done[0].split()[1])
    assert 0 < finished < 72 and "delay ms" in out, out + err  # the partial table


@pytest.mark.parametrize("args", [["analyze", SAMPLE, "--json"], ["simulate", "--controller", "smc", "--json"]],
                         ids=["analyze", "simulate"])  # fmt: skip
def test_json_output_is_json_with_null_for_a_missing_figure(args: list[str]) -> None:
    """``--json`` is JSON: a figure that is not finite (no reversal in a step run) is
    null, not NaN or Infinity, which JSON parsers reject."""
    run = subprocess.run([sys.executable, "-m", "ballscrew_ros", *args], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    data = strict_json(run.stdout)
    text = run.stdout
    assert "NaN" not in text and "Infinity" not in text and "null" in text, text[:500]
    assert data
