"""``run_node`` (:mod:`ballscrew_ros.nodes.spin`): a node whose middleware teardown hangs after its own close
still ends, with its exit code and one warning line, instead of waiting for its supervisor's SIGKILL; a node
whose supervisor was killed ends even if its stop hangs. Both timeouts are shortened through their environment
settings (the production defaults are 5 s and 10 s); a bad setting is refused at start."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest
from conftest import alive

from ballscrew_ros.nodes.spin import ORPHAN_TIMEOUT, TEARDOWN_TIMEOUT

SHORT = {TEARDOWN_TIMEOUT[0]: "1.0", ORPHAN_TIMEOUT[0]: "1.5"}
"""The two timeouts of the tests (s)."""

HANGS = textwrap.dedent(
    """
    import time
    from rclpy.node import Node
    from ballscrew_ros.nodes import spin

    class Hangs(Node):
        exit_code = 3

        def __init__(self, stop):
            super().__init__("hangs")
            stop.set()  # spin returns at once

        def close(self):
            print("closed", flush=True)

        def destroy_node(self):
            time.sleep(60)  # a teardown that never ends

    raise SystemExit(spin.run_node(Hangs, []))
    """
)


@pytest.mark.ros
def test_a_teardown_that_hangs_ends_the_process_with_its_code(ros_domain: int) -> None:
    env = {**os.environ, **SHORT}
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-c", HANGS], capture_output=True, text=True, timeout=60, check=False,
                          env=env)  # fmt: skip
    took = time.monotonic() - t0
    assert done.returncode == 3, done.stderr
    assert done.stdout.strip() == "closed"
    assert "teardown took over 1 s" in done.stderr
    assert 1.0 <= took < 30.0  # not the 60 s hang


@pytest.mark.parametrize("value", ["0", "-1", "nan", "soon"])
def test_a_bad_timeout_setting_is_refused_at_start(value: str, ros_domain: int) -> None:
    env = {**os.environ, TEARDOWN_TIMEOUT[0]: value}
    done = subprocess.run([sys.executable, "-c", HANGS], capture_output=True, text=True, timeout=60, check=False,
                          env=env)  # fmt: skip
    assert done.returncode == 2 and done.stdout == "", (done.stdout, done.stderr)
    assert (
        done.stderr.strip() == f"error: BALLSCREW_TEARDOWN_TIMEOUT must be a number of seconds > 0, got {value!r}"
    )


STOP_HANGS = textwrap.dedent(
    """
    import time
    from rclpy.node import Node
    from ballscrew_ros.nodes import spin

    class StopHangs(Node):
        def __init__(self, stop):
            super().__init__("stop_hangs")
            print("up", flush=True)

        def close(self):
            print("closing", flush=True)
            time.sleep(120)  # a stop that never ends

    raise SystemExit(spin.run_node(StopHangs, []))
    """
)

SUPERVISOR = textwrap.dedent(
    """
    import functools, os, subprocess, sys, time
    from ballscrew_ros.graph.process import die_with_parent
    child = subprocess.Popen([sys.executable, "-c", sys.argv[1]], preexec_fn=functools.partial(die_with_parent,
                             os.getpid()))
    print(child.pid, flush=True)
    time.sleep(300)
    """
)


@pytest.mark.ros
def test_a_node_whose_supervisor_is_killed_exits_even_if_its_stop_hangs(ros_domain: int) -> None:
    import signal

    sup = subprocess.Popen([sys.executable, "-c", SUPERVISOR, STOP_HANGS], stdout=subprocess.PIPE, text=True,
                           env={**os.environ, **SHORT})  # fmt: skip
    child = int(sup.stdout.readline())
    assert sup.stdout.readline().strip() == "up"  # the child's node is up
    t0 = time.monotonic()
    os.kill(sup.pid, signal.SIGKILL)
    sup.wait(10)
    while alive(child) and time.monotonic() - t0 < 60:
        time.sleep(0.1)
    assert not alive(child), "the node outlived its supervisor"
    assert 1.5 <= time.monotonic() - t0 < 40.0  # it waited for its stop, then not for the 120 s hang


STUCK_IN_C = textwrap.dedent(
    """
    import ctypes, signal
    from rclpy.node import Node
    from ballscrew_ros.nodes import spin

    class StuckInC(Node):
        def __init__(self, stop):
            super().__init__("stuck_in_c")
            print("up", flush=True)

    def stuck(node, stop):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        ctypes.CDLL(None).sleep(120)  # in C, the GIL released: no Python signal handler ever runs here

    raise SystemExit(spin.run_node(StuckInC, [], spin=stuck))
    """
)


@pytest.mark.ros
def test_a_node_stuck_in_c_code_exits_when_its_supervisor_is_killed(ros_domain: int) -> None:
    """A node whose main thread is blocked in C code with SIGINT/SIGTERM masked (a hang in the middleware) still
    ends ``orphan`` s after its supervisor is gone. (CPython ran the handler here anyway, so this passes without
    the parent watch too: the watch is the backstop for a main thread that runs no handler at all.)"""
    import signal

    sup = subprocess.Popen([sys.executable, "-c", SUPERVISOR, STUCK_IN_C], stdout=subprocess.PIPE, text=True,
                           stderr=subprocess.PIPE, env={**os.environ, **SHORT})  # fmt: skip
    child = int(sup.stdout.readline())
    assert sup.stdout.readline().strip() == "up"
    t0 = time.monotonic()
    os.kill(sup.pid, signal.SIGKILL)
    sup.wait(10)
    while alive(child) and time.monotonic() - t0 < 60:
        time.sleep(0.1)
    assert not alive(child), "the node outlived its supervisor"
    assert 1.5 <= time.monotonic() - t0 < 20.0  # the orphan timeout (1.5 s here), not the 120 s hang


def test_a_node_started_by_hand_is_not_supervised() -> None:
    """No PR_SET_PDEATHSIG (``ros2 run``, ``nohup``): the parent watch is not armed, so a node that outlives its
    shell keeps running."""
    from ballscrew_ros.nodes.spin import supervised

    code = "from ballscrew_ros.nodes.spin import supervised; print(supervised())"
    plain = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    child = textwrap.dedent(
        """
        import functools, os, subprocess, sys
        from ballscrew_ros.graph.process import die_with_parent
        code = "from ballscrew_ros.nodes.spin import supervised; print(supervised())"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                             preexec_fn=functools.partial(die_with_parent, os.getpid()))
        print(out.stdout.strip())
        """
    )
    under = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, check=True)
    assert (plain.stdout.strip(), under.stdout.strip(), supervised()) == ("False", "True", False)


SIGNAL_STORM = textwrap.dedent(
    """
    import signal, time
    from ballscrew_ros.nodes.spin import StopFlag

    stop, got = StopFlag(), []

    def handler(signum, _frame):
        got.append(signum)
        stop.set(signum)

    signal.signal(signal.SIGUSR1, handler)
    print("ready", flush=True)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        stop.set()  # the main thread inside set() when a signal, and a second one, interrupt it
    print("done", len(got), stop.signal, flush=True)
    """
)


def test_the_stop_flag_takes_signals_that_interrupt_its_own_set() -> None:
    """A signal handler that sets the stop flag may run while the main thread is inside ``set`` (from a callback,
    or from a first handler that a second signal interrupts). A flag built on ``threading.Event`` deadlocks there
    on its lock (an orphaned controller was found blocked in nested handlers on one lock; this storm hangs such a
    flag); the lock-free flag takes every signal and keeps the first one's number."""
    import signal

    proc = subprocess.Popen([sys.executable, "-c", SIGNAL_STORM], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    t0, sent = time.monotonic(), 0
    while time.monotonic() - t0 < 1.5 and proc.poll() is None:
        os.kill(proc.pid, signal.SIGUSR1)
        sent += 1
    out, _ = proc.communicate(timeout=30)
    done, received, first = out.split()
    assert done == "done" and 0 < int(received) <= sent and first == str(int(signal.SIGUSR1)), out
