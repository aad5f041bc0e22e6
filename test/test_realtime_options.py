"""The documented real-time options of bringup (doc/realtime.md), alone and combined, each on a real realtime run
under a watchdog: no thread of the graph may busy-wait at SCHED_FIFO, and each run must end by itself.

A SCHED_FIFO thread that spins on a CPU it is pinned to starves everything else there, signals included (a
SIGKILL stayed pending for minutes). The watchdog is a thread of this process at SCHED_FIFO 99, above every
thread of the graph: once a second it reads each thread's CPU time from /proc, and a SCHED_FIFO thread that ran
for over 90 % of the last second is demoted to SCHED_OTHER (so the run can still end) and reported. A realtime
loop at 1 kHz uses a fraction of that.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
SPIN_SHARE = 0.9  # of one second on one CPU
DEADLINE_S = 90.0
CLK_TCK = os.sysconf("SC_CLK_TCK")


@dataclass
class Watched:
    returncode: int | None = None
    output: str = ""
    spinners: list[str] = field(default_factory=list)
    timed_out: bool = False


def _threads(group: int) -> dict[int, tuple[str, int, int]]:
    """(name, CPU ticks, scheduling policy) of every thread of the processes in process group ``group``."""
    out: dict[int, tuple[str, int, int]] = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        with contextlib.suppress(OSError, ValueError):
            if os.getpgid(int(pid)) != group:
                continue
            for tid in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{tid}/stat") as f:
                    stat = f.read()
                name, rest = stat[stat.index("(") + 1 : stat.rindex(")")], stat[stat.rindex(")") + 2 :].split()
                out[int(tid)] = (name, int(rest[11]) + int(rest[12]), int(rest[38]))  # utime + stime, policy
    return out


def _demote(tid: int) -> None:
    with contextlib.suppress(OSError):
        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))


def run_watched(argv: list[str], env: dict[str, str]) -> Watched:
    """``argv`` in its own process group under the watchdog."""
    result = Watched()
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
        env=env,
        start_new_session=True,
    )

    def watch() -> None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))  # this thread only
        before, t0 = _threads(proc.pid), time.monotonic()
        while proc.poll() is None:
            time.sleep(1.0)
            now = _threads(proc.pid)
            for tid, (name, ticks, policy) in now.items():
                if policy == os.SCHED_FIFO and tid in before and (ticks - before[tid][1]) / CLK_TCK > SPIN_SHARE:
                    result.spinners.append(f"{name} (tid {tid}) at {time.monotonic() - t0:.0f} s")
                    _demote(tid)
            before = now
            if time.monotonic() - t0 > DEADLINE_S and proc.poll() is None:
                result.timed_out = True
                for tid in now:
                    _demote(tid)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    result.output = proc.communicate()[0]
    result.returncode = proc.returncode
    watcher.join(5)
    return result


COMBINATIONS = {  # the command first seen to spin, then every other documented option at once
    "lock-memory and one CPU": ["--lock-memory", "--cpu-affinity", "1"],
    "all the others": ["--thread-priority", "10", "--lock-memory", "--cpu-affinity", "0", "--idle-poll", "--live",
                       "--record", "{tmp}/bag"],
}  # fmt: skip


@pytest.mark.ros
@pytest.mark.fault(
    "real-time options",
    happens="each documented real-time option set of bringup (--lock-memory, --cpu-affinity, --idle-poll,"
    " --thread-priority; with --live, --record) runs to its end by itself, exit 0, under a SCHED_FIFO 99 watchdog",
    counted="SCHED_FIFO threads busy over 90 % of a second (0; the watchdog demotes them)",
)
@pytest.mark.parametrize("options", COMBINATIONS.values(), ids=COMBINATIONS.keys())
def test_a_realtime_option_set_ends_by_itself_with_no_spinning_thread(
    options: list[str], ros_domain: int, tmp_path: Path
) -> None:
    if len(os.sched_getaffinity(0)) < 2 or os.sched_getscheduler(0) != os.SCHED_OTHER:
        pytest.fail("needs CPUs 0 and 1 and normal scheduling here")
    args = ["bringup", "--duration", "1", *(o.format(tmp=tmp_path) for o in options)]
    if "--live" in args:
        args += ["-p", "live:port=0"]  # a free port: tests run side by side
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain)}
    env.pop("BALLSCREW_THREAD_PRIORITY", None)  # the documented default: SCHED_FIFO 50 unless given
    got = run_watched([sys.executable, "-m", "ballscrew_ros", *args], env)
    assert not got.spinners, f"SCHED_FIFO threads spun (demoted): {got.spinners}\n{got.output[-3000:]}"
    assert not got.timed_out, f"not ended after {DEADLINE_S:g} s\n{got.output[-3000:]}"
    assert got.returncode == 0, got.output[-3000:]
    assert "plant: exit 0" in got.output, got.output[-3000:]


SPINNER = """import os, time
os.sched_setaffinity(0, {1})
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
t0 = time.monotonic()
while time.monotonic() - t0 < 3.0:
    pass
print("policy", os.sched_getscheduler(0))
"""


@pytest.mark.fault("real-time options")
def test_the_watchdog_demotes_and_reports_a_spinning_thread() -> None:
    """The check can fail: a thread spinning at SCHED_FIFO 50 on CPU 1 for 3 s is reported and demoted."""
    got = run_watched([sys.executable, "-c", SPINNER], dict(os.environ))
    assert got.returncode == 0 and len(got.spinners) == 1, (got.spinners, got.output)
    assert f"policy {os.SCHED_OTHER}" in got.output, got.output
