"""A warm process that forks the tests' node processes (as multiprocessing's forkserver, or a zygote).

A node started as a new interpreter pays ≈ 0.5 s of CPU before it steps once (rclpy and numba imports, the
compiled kernels' cache loads), which made process starts most of the suite's CPU. The server imports and warms
what the nodes load (:func:`ballscrew_ros.graph.process.preload`) once per pytest worker; each node is then a
child forked from it that runs ``python -m ballscrew_ros``'s ``main(argv)`` in a process and session of its own,
over DDS with its own rclpy context, as the report's graphs run (:class:`ballscrew_ros.graph.process.Forked`).
The server never starts rclpy and runs one thread, so each fork is safe; it dies with the test process, and its
children with it (``PR_SET_PDEATHSIG``).

Protocol: one JSON object a line. Requests on the server's stdin: ``{"argv", "env", "log"}``; on its stdout the
reply ``{"pid"}`` (or ``{"error"}``) in request order, and ``{"exit": pid, "code": code}`` once a child ends.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import select
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------------------------- the server


def serve() -> None:
    """The server's loop: read requests, fork children, report their exits; ends when stdin closes."""
    import importlib

    from ballscrew_ros.__main__ import COMMANDS
    from ballscrew_ros.graph.process import fork_safe, preload

    preload()  # the loop nodes' modules, kernels and message type supports
    for name in ("manager", "relay", "bringup"):  # the other executables the tests start (live: not its threads)
        importlib.import_module(COMMANDS[name][0])
    assert fork_safe(), "the fork server must run one thread and no rclpy context"
    out = os.fdopen(os.dup(1), "w", buffering=1)
    children: set[int] = set()
    pending = b""
    while True:
        ready, _, _ = select.select([0], [], [], 0.05)
        if ready:
            data = os.read(0, 65536)
            if not data:  # the test process is gone: so are its nodes
                for pid in children:
                    _kill(pid)
                return
            pending += data
            while b"\n" in pending:
                line, pending = pending.split(b"\n", 1)
                try:
                    pid = _fork(json.loads(line), out)
                except Exception as exc:  # a request the server could not fork
                    out.write(json.dumps({"error": repr(exc)}) + "\n")
                    continue
                children.add(pid)
                out.write(json.dumps({"pid": pid}) + "\n")
        while children:
            pid, status = os.waitpid(-1, os.WNOHANG)
            if pid == 0:
                break
            children.discard(pid)
            out.write(json.dumps({"exit": pid, "code": os.waitstatus_to_exitcode(status)}) + "\n")


def _kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)


def _fork(request: dict[str, Any], out: Any) -> int:
    from ballscrew_ros.graph.process import fork_node

    out.flush()
    log = os.open(request["log"], os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        return fork_node(request["argv"], log, request["env"])
    finally:
        os.close(log)


# --------------------------------------------------------------------------------------------- the client


class ForkServer:
    """The test process's side: start the server, fork nodes through it, learn their exit codes."""

    def __init__(self) -> None:
        from ballscrew_ros.graph.process import die_with_parent

        here = Path(__file__).resolve().parent
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(here)])}
        self.server = subprocess.Popen(
            [sys.executable, "-c", "import forkserver; forkserver.serve()"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            cwd=ROOT,
            env=env,
            preexec_fn=functools.partial(die_with_parent, os.getpid()),
        )
        self._lock = threading.Lock()  # one request at a time: replies come in request order
        self._replies: list[dict[str, Any]] = []
        self.codes: dict[int, int] = {}
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.server.stdout is not None
        for line in self.server.stdout:
            msg = json.loads(line)
            with self._changed:
                if "exit" in msg:
                    self.codes[msg["exit"]] = msg["code"]
                else:
                    self._replies.append(msg)
                self._changed.notify_all()
        with self._changed:  # the server is gone
            self._replies.append({"error": f"the fork server exited with {self.server.wait()}"})
            self._changed.notify_all()

    def start(self, argv: list[str], env: dict[str, str], log: Path) -> Served:
        """Fork ``python -m ballscrew_ros *argv`` with environment ``env``, output appended to ``log``."""
        assert self.server.stdin is not None
        with self._lock:
            self.server.stdin.write((json.dumps({"argv": argv, "env": env, "log": str(log)}) + "\n").encode())
            self.server.stdin.flush()
            with self._changed:
                if not self._changed.wait_for(lambda: self._replies, 60):
                    raise RuntimeError("the fork server did not answer within 60 s")
                reply = self._replies.pop(0)
        if "error" in reply:
            raise RuntimeError(f"the fork server could not start {argv}: {reply['error']}")
        return Served(self, reply["pid"], argv)

    def close(self) -> None:
        if self.server.stdin is not None:
            self.server.stdin.close()
        try:
            self.server.wait(10)
        except subprocess.TimeoutExpired:
            self.server.kill()
            self.server.wait(5)


class Served:
    """A child of the fork server, with :class:`subprocess.Popen`'s interface (``poll``, ``wait``, signals)."""

    def __init__(self, server: ForkServer, pid: int, argv: list[str]) -> None:
        self.server, self.pid, self.args = server, pid, argv

    @property
    def returncode(self) -> int | None:
        return self.server.codes.get(self.pid)

    def poll(self) -> int | None:
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        with self.server._changed:
            if not self.server._changed.wait_for(lambda: self.pid in self.server.codes, timeout):
                raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
        return self.server.codes[self.pid]

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            with contextlib.suppress(ProcessLookupError):  # ended, its exit not reported yet
                os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)
