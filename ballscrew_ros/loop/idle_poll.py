"""Busy-looping helper processes: idle pollers beside a real-time graph (bringup ``--idle-poll``) and CPU hogs
for the benchmarks, each gone with its parent."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator

_BUSY_LOOP = (  # PR_SET_PDEATHSIG first, and gone at once if the parent died before it was set
    "import ctypes, os, signal; ctypes.CDLL(None).prctl(1, signal.SIGKILL)\n"
    "if os.getppid() != {parent}: os._exit(0)\n"
    "os.sched_setscheduler(0, os.SCHED_{policy}, os.sched_param(0))\nwhile True: pass"
)


@contextlib.contextmanager
def busy_loops(n: int, policy: str = "IDLE") -> Iterator[list[subprocess.Popen[bytes]]]:
    """``n`` busy-looping processes for the block, killed at its end, and by the kernel if this process dies
    first (``PR_SET_PDEATHSIG``). ``policy`` ``IDLE`` (SCHED_IDLE, below every normal process): idle pollers, so
    the CPUs never halt, as the kernel's ``idle=poll`` does — on a virtual machine a halted vCPU is woken by the
    host for each message, the tail of a loop's latency; ``OTHER``: CPU hogs at normal priority (benchmarks)."""
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for _ in range(n):
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-c", _BUSY_LOOP.format(policy=policy, parent=os.getpid())],
                    start_new_session=True,
                    stdin=subprocess.DEVNULL,
                    stdout=subprocess.DEVNULL,
                )
            )
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(5)
