"""One supervisor of node processes: start them from their specs, watch them, stop them in order.

bringup, the report's graphs (:func:`ballscrew_ros.graph.run.run_graph`) and the tests start their processes
through it. Every process gets a session of its own (a terminal's Ctrl-C reaches only the supervisor, which
forwards it in order); leaving the ``with`` block kills whatever still runs, so nothing outlives it.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Protocol

from ballscrew_ros.graph.process import Process, spawn
from ballscrew_ros.graph.spec import NodeSpec

STOP_TIMEOUT = 30.0
"""Seconds the nodes SIGINTed at the end of a run have to exit (final statuses, the middleware's teardown) before
they are killed: 1-2 s on an idle box, past 10 s for a live view with a client on a loaded one (a CI run where the
lockstep plant made 487 steps/s)."""


class Flag(Protocol):
    """What :meth:`Supervisor.watch` polls: a ``threading.Event``, or a signal handler's lock-free flag."""

    def is_set(self) -> bool: ...


class Supervisor:
    """The processes of one graph, by label. ``logs``: a folder for one ``<label>.log`` per process (None: the
    children write to this process's stdout/stderr); ``fork``: fork the nodes from this (preloaded) process;
    ``cwd``: the working directory of new interpreters."""

    def __init__(self, logs: Path | None = None, fork: bool = False, cwd: Path | None = None) -> None:
        self.logs, self.fork, self.cwd = logs, fork, cwd
        self.procs: dict[str, Process] = {}
        self.specs: dict[str, NodeSpec] = {}
        self.killed: list[str] = []
        self._files: list[IO[bytes]] = []

    def __enter__(self) -> Supervisor:
        return self

    def __exit__(self, *exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.close()

    def start(self, node: NodeSpec, env: Mapping[str, str], nice: int = 0) -> Process:
        """Start ``node`` with environment ``env`` (niceness ``nice``)."""
        if node.label in self.procs:
            raise ValueError(f"a process named {node.label!r} runs already")
        log = None
        if self.logs is not None:
            log = open(self.logs / f"{node.label}.log", "wb")  # noqa: SIM115 - closed by close()
            self._files.append(log)
        self.procs[node.label] = spawn(node.command(), log, env, self.fork, nice, self.cwd)
        self.specs[node.label] = node
        return self.procs[node.label]

    def labels(self, executable: str) -> list[str]:
        """The labels of the processes of ``executable``, in start order."""
        return [n for n, s in self.specs.items() if s.executable == executable]

    def watch(self, until: Iterable[str], timeout: float | None = None, stop: Flag | None = None) -> list[str]:
        """Wait until every process of ``until`` has exited or ``stop`` is set (returns []), or a required
        process outside ``until`` died (returns their labels). TimeoutError after ``timeout`` s."""
        until = list(until)
        deadline = None if timeout is None else time.monotonic() + timeout
        while any(self.procs[n].poll() is None for n in until):
            if stop is not None and stop.is_set():
                return []
            dead = [
                n
                for n, p in self.procs.items()
                if n not in until and self.specs[n].required and p.poll() is not None
            ]
            if dead:
                return dead
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"the graph did not finish within {timeout:g} s")
            time.sleep(0.05)
        return []

    def stop(self, labels: Iterable[str], timeout: float, kill: bool = True) -> dict[str, int | None]:
        """SIGINT to each running process of ``labels`` (like Ctrl-C), then wait up to ``timeout`` s in all;
        one still running then is killed (``kill``; its label added to :attr:`killed`) or left running. The exit
        codes (None: still running)."""
        labels = list(labels)
        for n in labels:
            self.procs[n].send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        codes: dict[str, int | None] = {}
        for n in labels:
            p = self.procs[n]
            try:
                codes[n] = p.wait(max(deadline - time.monotonic(), 1.0))
            except subprocess.TimeoutExpired:
                if kill:
                    p.kill()
                    p.wait(5)
                    self.killed.append(n)
                codes[n] = p.poll()
        return codes

    def close(self) -> None:
        """Kill every process still running and close the logs."""
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait(5)
        for f in self._files:
            f.close()
        self._files.clear()
