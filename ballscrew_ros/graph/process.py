"""A node process: a fresh interpreter (``python -m ballscrew_ros <exe> ...``) or a child forked from a warm one.

:func:`preload` imports the node executables and loads what they load at start (the numba-compiled plant
integrator and fuzzy inference, the message type supports) once; a :class:`Forked` child then runs an
executable's ``main()`` in a process of its own, over DDS with its own rclpy context, without paying the
interpreter start, the imports and the numba cache loads (≈ 0.5 s of CPU for a plant or controller). rclpy is
imported by :func:`preload`, never initialised in the parent.
"""

from __future__ import annotations

import functools
import gc
import importlib
import os
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, NoReturn, Protocol

from ballscrew_ros.graph.domain import ROOT

PRELOADED = ("plant", "controller", "reference", "recorder")
"""The executables whose modules :func:`preload` imports."""

_preloaded = False


class Process(Protocol):
    """What a supervisor needs of a node process (:class:`subprocess.Popen` or :class:`Forked`)."""

    pid: int
    returncode: int | None

    def poll(self) -> int | None: ...

    def wait(self, timeout: float | None = None) -> int: ...

    def send_signal(self, sig: int) -> None: ...

    def kill(self) -> None: ...


def preload() -> None:
    """Import the graph's node executables and warm what they use, so forked children start warm. Once per
    process (later calls return at once)."""
    global _preloaded
    if _preloaded:
        return
    from ballscrew_ros.__main__ import COMMANDS

    for exe in PRELOADED:
        importlib.import_module(COMMANDS[exe][0])
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory

    for msg in (DiagnosticArray, Clock, JointState, String, JointTrajectory):
        msg.__class__.__import_type_support__()  # type: ignore[attr-defined]
    from ballscrew_ros.control import warm_up
    from ballscrew_ros.physics.axis import BallScrewPlant

    warm_up(1e-3)
    plant = BallScrewPlant()
    for u in (5.0, -5.0, 0.0):  # break-away, reversal, stick: every path of the integrator
        for _ in range(20):
            plant.step(u, 1e-3)
    gc.collect()  # the children start with a clean heap (frozen at each fork)
    _preloaded = True


def fork_safe() -> bool:
    """A child forked from here can start rclpy: one thread, and no rclpy context of this process is up."""
    if threading.active_count() != 1:
        return False
    rclpy = sys.modules.get("rclpy")
    return rclpy is None or not rclpy.ok()


class Forked:
    """An executable's ``main(command)`` in a child forked from this process (after :func:`preload`), in its
    own session, stdout and stderr to ``log``, environment ``env``, working directory :data:`ROOT`, niceness
    ``nice``; Popen's interface."""

    def __init__(self, command: Sequence[str], log: IO[bytes], env: Mapping[str, str], nice: int = 0) -> None:
        self.args = list(command)
        self.returncode: int | None = None
        self.pid = fork_node(self.args, log.fileno(), env, nice)

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid == self.pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
            time.sleep(0.01)
        return self.returncode  # type: ignore[return-value]

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def fork_node(command: Sequence[str], log_fd: int, env: Mapping[str, str], nice: int = 0) -> int:
    """Fork ``python -m ballscrew_ros *command`` from this (warm) process, its ``main`` in a child of its own
    (:func:`_run_forked`); the child's pid. :class:`Forked` and the tests' fork server start nodes with it."""
    parent = os.getpid()
    sys.stdout.flush()
    sys.stderr.flush()
    # the child's garbage collector leaves this process's objects alone (frozen): a full collection over them
    # would stall the node (and copy the pages it touches)
    gc.freeze()
    try:
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child (its coverage is the node's own)
            _run_forked(command, log_fd, env, parent, nice)
    finally:
        gc.unfreeze()
    return pid


def _run_forked(command: Sequence[str], log_fd: int, env: Mapping[str, str], parent: int, nice: int) -> NoReturn:
    """In the child: ``main(command)`` in a session of its own, bound to die with ``parent`` at niceness
    ``nice``, stdout and stderr to ``log_fd``, environment ``env``, working directory :data:`ROOT`; the process
    then exits with its code."""
    code = 1
    try:
        os.setsid()
        die_with_parent(parent, nice)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log_fd, 1)
        os.dup2(log_fd, 2)
        signal.signal(signal.SIGINT, signal.default_int_handler)  # as a fresh interpreter has them
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.environ.clear()
        os.environ.update(env)
        os.chdir(ROOT)
        from ballscrew_ros.__main__ import main

        code = main(list(command))
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:
        traceback.print_exc()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int, nice: int = 0) -> None:
    """In a new child: SIGTERM when the process that started it dies, SIGKILL included (``PR_SET_PDEATHSIG``;
    the node then shuts down as on Ctrl-C, a recorder finalizing its bag), at once if that happened already;
    then niceness ``nice``."""
    import ctypes

    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:  # the parent died before the prctl
        os.kill(os.getpid(), signal.SIGTERM)
    if nice:
        os.nice(nice)


def spawn(
    command: Sequence[str],
    log: IO[bytes] | None,
    env: Mapping[str, str],
    fork: bool = False,
    nice: int = 0,
    cwd: Path | None = None,
) -> Process:
    """Start ``python -m ballscrew_ros *command`` in its own session (so a terminal's Ctrl-C reaches only the
    supervisor, which forwards it in order), bound to die with this process (:func:`die_with_parent`): forked from
    this process if ``fork`` (after :func:`preload`), else a new interpreter in ``cwd``; output to ``log`` (None:
    this process's stdout and stderr)."""
    if fork:
        if log is None:
            raise ValueError("a forked node needs a log file")
        return Forked(command, log, env, nice)
    return subprocess.Popen(
        [sys.executable, "-m", "ballscrew_ros", *command],
        stdout=log,
        stderr=subprocess.STDOUT if log is not None else None,
        env=dict(env),
        cwd=cwd,
        start_new_session=True,
        preexec_fn=functools.partial(die_with_parent, os.getpid(), nice),
    )
