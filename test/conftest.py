"""Shared fixtures of the ROS tests: an isolated DDS domain per test, node processes, an in-test rclpy node.

* ``ros_domain`` — a ROS_DOMAIN_ID no other test on this machine holds (a lock file per id under the temp dir,
  so concurrent pytest sessions and workers never talk to each other), with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST set in ``os.environ`` for the test and its child processes;
  :func:`domain_environment` is its body, for the module-scoped fixture of a run that many tests check (as
  :func:`spun_node` is ``ros_node``'s).
* ``start_node`` — ``start_node("plant", "-p", "mode:=lockstep", ...)`` starts ``python -m ballscrew_ros <cmd>``
  as a real process in that domain (output to a log file); every process still running at teardown gets
  SIGINT, then SIGKILL. :class:`NodeProcess` has ``wait``, ``stop`` (SIGINT → exit code) and ``log``.
* ``start_graph`` — ``start_graph(GraphSpec(...))`` starts a graph spec's nodes that way, start gates derived.
* ``ros_node`` — an rclpy node of the test process in that domain, spun on a background thread; use
  :class:`Collector` on it to record messages of a topic.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from forkserver import ForkServer

from ballscrew_ros.graph import spec
from ballscrew_ros.graph.domain import claim_domain
from ballscrew_ros.graph.process import spawn
from ballscrew_ros.graph.spec import GraphSpec
from ballscrew_ros.loop import realtime
from ballscrew_ros.wire.dds import use_profile

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable

# the package's Fast DDS profile with its fast heartbeat, for this process (its rclpy nodes are made before the
# graphs they watch, and a late joiner matches them only at their next announcement) and every child
use_profile(os.environ, heartbeat=True)
# UDP over loopback only, no shared memory: the suite kills nodes on purpose, and a participant killed while it
# opens a Fast DDS shared-memory port leaves the segment half made, on which every later participant of the host
# spins for ever in its creation (boost::interprocess spin_wait in SharedMemGlobal::open_port_internal, seen here;
# eProsima/Fast-DDS#1144, #3490): a hung node that no signal ends. Lockstep runs as fast over UDP here.
os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")


_SLOTS = Path(tempfile.gettempdir()) / "ballscrew_ros_test_slots"


_held = 0  # slots this process holds (a nested request is granted by the outer one)


@contextlib.contextmanager
def cpu_slot(alone: bool = False) -> Iterator[None]:
    """Run the block beside the other pytest workers (a shared slot), or ``alone`` (an exclusive one, waited for
    until every shared slot is free, none given out meanwhile: a turnstile lock ahead of the slot lock). A test
    marked ``wallclock`` (it checks a realtime loop's timing figures, or must act while a flat-out lockstep loop
    runs) runs alone, as on an otherwise idle box; every other test, and the set-up of every module or session
    fixture (a report, a graph run, an install), beside the others. Within one process a nested request is part
    of the outer one (never a deadlock)."""
    global _held
    if _held:
        _held += 1
        try:
            yield
        finally:
            _held -= 1
        return
    _SLOTS.mkdir(exist_ok=True)
    with open(_SLOTS / "turnstile", "w") as turnstile, open(_SLOTS / "slot", "w") as slot:
        fcntl.flock(turnstile, fcntl.LOCK_EX)
        try:
            fcntl.flock(slot, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
        finally:
            if not alone:
                fcntl.flock(turnstile, fcntl.LOCK_UN)
        _held = 1
        try:
            yield
        finally:
            _held = 0
            fcntl.flock(slot, fcntl.LOCK_UN)
            fcntl.flock(turnstile, fcntl.LOCK_UN)


@pytest.fixture(autouse=True)
def _slot(request: pytest.FixtureRequest) -> Iterator[None]:
    with cpu_slot(alone=request.node.get_closest_marker("wallclock") is not None):
        yield


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The wallclock tests first, while no long module fixture (the report) holds a shared slot they would wait
    for with every other worker held at the turnstile behind them; the tests of a module or session fixture (a
    shared run) in one xdist group, so one worker makes it once (``--dist loadgroup``)."""
    items.sort(key=lambda item: item.get_closest_marker("wallclock") is None)
    for item in items:
        defs = getattr(item, "_fixtureinfo", None)
        shared = defs is not None and any(
            d[-1].scope != "function" for n, d in defs.name2fixturedefs.items() if d and n in item.fixturenames
        )
        if shared:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


@pytest.hookimpl(wrapper=True)
def pytest_fixture_setup(fixturedef: pytest.FixtureDef[Any], request: pytest.FixtureRequest) -> Any:
    if fixturedef.scope == "function":
        return (yield)
    with cpu_slot():  # a module or session fixture's work: beside other tests, never beside a wallclock one
        return (yield)


@contextlib.contextmanager
def domain_environment() -> Iterator[int]:
    """A claimed ROS_DOMAIN_ID set in ``os.environ`` (with discovery on this host and normal scheduling) for the
    block, the environment restored after it: the body of :func:`ros_domain` and of a shared run's fixture."""
    # the suite's graphs (many lockstep ones, several at once on 2 cores) run at normal priority; the real-time
    # policy is tested with explicit priorities (test_realtime.py), see realtime.default_priority
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(realtime.PRIORITY_ENV, "0")
        domain, lock = claim_domain()
        mp.setenv("ROS_DOMAIN_ID", str(domain))
        mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        mp.delenv("ROS_LOCALHOST_ONLY", raising=False)
        try:
            yield domain
        finally:
            lock.close()


@pytest.fixture
def ros_domain() -> Iterator[int]:
    with domain_environment() as domain:
        yield domain


FORK = os.environ.get("BALLSCREW_TEST_FORK", "1") != "0"
"""Whether :class:`NodeProcess` forks the package's executables from this worker's fork server (a warm process:
no interpreter start, imports or kernel loads per node) or starts each as a new interpreter
(``BALLSCREW_TEST_FORK=0``)."""


@functools.cache
def fork_server() -> ForkServer:
    """This pytest process's fork server, started on first use; it ends with the process."""
    return ForkServer()


class NodeProcess:
    """One executable of the package running as a child process (stdout+stderr in ``log_path``)."""

    def __init__(self, argv: list[str], log_path: Path, env: dict[str, str] | None = None) -> None:
        self.argv = argv
        self.log_path = log_path
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in stop()
        self._interrupted = False
        if argv[:3] == [PYTHON, "-m", "ballscrew_ros"] and FORK:  # a package executable: forked warm
            self.proc = fork_server().start(argv[3:], dict(env if env is not None else os.environ), log_path)
        elif argv[:3] == [PYTHON, "-m", "ballscrew_ros"]:  # a new interpreter, as bringup starts its nodes
            self.proc = spawn(argv[3:], self._log, env if env is not None else os.environ, cwd=ROOT)
        else:
            self.proc = subprocess.Popen(
                argv, stdout=self._log, stderr=subprocess.STDOUT, env=env, cwd=ROOT, start_new_session=True
            )

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self) -> int | None:
        return self.proc.poll()

    def wait(self, timeout: float) -> int:
        """Exit code; fails the test (with the log) if the process is still running after ``timeout`` s."""
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{self.argv} still running after {timeout} s; log:\n{self.log()}")

    def signal(self, signum: int = signal.SIGINT) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signum)
            self._interrupted |= signum == signal.SIGINT

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT (like Ctrl-C; once), then SIGKILL after ``timeout`` s; the exit code (negative = killed)."""
        if self.proc.poll() is None:
            if not self._interrupted:
                self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode

    def log(self) -> str:
        """Everything the process wrote so far (also after :meth:`stop`)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")


@pytest.fixture
def start_node(ros_domain: int, tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """Start ``python -m ballscrew_ros <command> [args]`` in the test's domain; all stopped at teardown."""
    started: list[NodeProcess] = []

    def start(command: str, *args: str, env: dict[str, str] | None = None) -> NodeProcess:
        argv = [PYTHON, "-m", "ballscrew_ros", command, *args]
        proc = NodeProcess(argv, tmp_path / f"{command}-{len(started)}.log", env={**os.environ, **(env or {})})
        started.append(proc)
        return proc

    yield start
    for proc in reversed(started):  # all at once: a graph of many nodes stops in the time of the slowest
        proc.signal(signal.SIGINT)
    for proc in reversed(started):
        proc.stop()


@pytest.fixture
def start_graph(start_node: Callable[..., NodeProcess]) -> Callable[..., dict[str, NodeProcess]]:
    """Start every node of a :class:`~ballscrew_ros.graph.spec.GraphSpec` in the test's domain, with the start
    gates the spec derives (a test's own subscriptions go in as ``listeners``); the processes by label."""

    def start(graph: GraphSpec, env: dict[str, str] | None = None) -> dict[str, NodeProcess]:
        return {n.label: start_node(*n.command(), env=env) for n in graph.processes()}

    return start


def ros_args(**params: Any) -> list[str]:
    """``--ros-args -p name:=value ...`` for the given parameters."""
    return spec.ros_args(params)


@contextlib.contextmanager
def spun_node(domain: int) -> Iterator[Any]:
    """An rclpy node of the test process (own context) in ``domain``, spun on a background thread."""
    rclpy = pytest.importorskip("rclpy")
    from ballscrew_ros.nodes.spin import make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node(f"test_{os.getpid()}", context=context)
    executor = make_executor(context)
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set() and context.ok():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        stop.set()
        thread.join(5)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.shutdown()


@pytest.fixture
def ros_node(ros_domain: int) -> Iterator[Any]:
    """An rclpy node of the test process (own context) in the test's domain, spun on a background thread."""
    with spun_node(ros_domain) as node:
        yield node


class Collector:
    """Records every message of ``topic`` (reliable, deep queue) as it arrives, with its receive time."""

    def __init__(self, node: Any, msg_type: type, topic: str, depth: int = 10_000) -> None:
        from ballscrew_ros.nodes.common import stream_qos

        self.messages: list[Any] = []
        self.times: list[float] = []
        self._lock = threading.Lock()
        self.sub = node.create_subscription(msg_type, topic, self._on_msg, stream_qos("reliable", depth))

    def _on_msg(self, msg: Any) -> None:
        with self._lock:
            self.messages.append(msg)
            self.times.append(time.monotonic())

    def __len__(self) -> int:
        return len(self.messages)

    def wait_for_stamp(self, stamp: int, timeout: float) -> bool:
        """True once a message stamped ``stamp`` ns or later arrived (polls; False after ``timeout`` s): a run's
        last sample, which may still be on its way to this process's callback when its publisher has exited."""
        return wait_until(lambda: any(stamp_ns(m) >= stamp for m in reversed(self.messages)), timeout)

    def quiet(self, quiet: float = 0.2, timeout: float = 10.0) -> int | None:
        """The count of messages once none arrived for ``quiet`` s (counted from this call or the newest message),
        None if they kept coming for ``timeout`` s: a paused stream proves its pause (a lockstep graph steps
        about 2,000 times in 0.2 s) without a fixed sleep."""
        since, deadline = time.monotonic(), time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                n, newest = len(self.times), max(self.times[-1] if self.times else since, since)
            if time.monotonic() - newest >= quiet:
                return n
            time.sleep(0.01)
        return None

    def wait_for(self, count: int, timeout: float) -> bool:
        """True once ``count`` messages arrived (polls; returns False after ``timeout`` s)."""
        deadline = time.monotonic() + timeout
        while len(self.messages) < count and time.monotonic() < deadline:
            time.sleep(0.01)
        return len(self.messages) >= count


def description_qos() -> Any:
    """The QoS of a ``run_description`` reader: transient local, as the nodes' latched writers, with room for every
    node's message (a depth-1 reader keeps only the last that arrived before its callback ran)."""
    import copy

    from ballscrew_ros.bag.plan import DESCRIPTION_DEPTH
    from ballscrew_ros.nodes.common import LATCHED_QOS

    qos = copy.copy(LATCHED_QOS)
    qos.depth = DESCRIPTION_DEPTH
    return qos


def stamp_ns(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def unique_by_stamp(messages: list[Any]) -> list[Any]:
    """Messages with the first copy of each stamp (a lockstep resend repeats a sample); repeats must be equal."""
    first: dict[int, Any] = {}
    for m in messages:
        key = stamp_ns(m)
        if key in first:
            assert m == first[key], f"a repeat of stamp {key} differs from the first copy"
        else:
            first[key] = m
    return [first[k] for k in sorted(first)]


def observed(messages: list[Any], steps: int, period_ns: int = 1_000_000) -> tuple[Any, list[Any]]:
    """``(k, messages)``: the sample numbers and first copies of the stamped ``messages`` of samples 0..steps,
    which must hold the first and the last sample and at least half of the others. A test's own reader paces
    nothing: beside a flat-out lockstep loop (≈ 5 kHz) on a loaded host it may fall more than the writer's
    1000-sample history behind and miss a stretch (doc/measurements.md, "A starved observer in lockstep"); what
    it did see must then equal the offline loop at the same k (the graph's own readers, which pace the loop,
    count every sample)."""
    import numpy as np

    got = unique_by_stamp([m for m in messages if 0 <= stamp_ns(m) <= steps * period_ns])
    k = np.array([stamp_ns(m) // period_ns for m in got], dtype=int)
    assert len(k) and k[0] == 0 and k[-1] == steps and len(k) >= steps // 2, (k[:3], k[-3:], len(k))
    return k, got


def numeric_values(status: Any) -> dict[str, float]:
    """The numeric key/values of a diagnostic_msgs/DiagnosticStatus (the scheduling policy, a CPU list, ...
    are text and left out)."""
    out = {}
    for kv in status.values:
        try:
            out[kv.key] = float(kv.value)
        except ValueError:
            continue
    return out


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, exited but not reaped, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_until(predicate: Callable[[], bool], timeout: float, interval: float = 0.02) -> bool:
    """Poll ``predicate`` until true (True) or ``timeout`` s pass (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


def strict_json(text: str) -> Any:
    """JSON as RFC 8259 has it: NaN and Infinity are refused (Python's json takes them by default)."""
    import json

    def refuse(constant: str) -> None:
        raise AssertionError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Callable[..., Any]:
    """``run_cli(*argv, cwd=ROOT)``: the captured output (``.out``, ``.err``) of ``python -m ballscrew_ros ARGV``
    run in this process from ``cwd``, which must exit 0 (the command's own entry point, without a new
    interpreter's start-up)."""
    from ballscrew_ros.__main__ import main

    def run(*argv: str, cwd: Path = ROOT) -> Any:
        monkeypatch.chdir(cwd)
        monkeypatch.setattr(sys, "argv", list(sys.argv))  # main() names the command in sys.argv
        capsys.readouterr()
        try:
            code = main(list(argv))
        except SystemExit as exc:  # argparse's --help and refusals
            code = exc.code
        out = capsys.readouterr()
        assert code in (0, None), out.err
        return out

    return run


_SERVICE_CLIENTS: dict[tuple[Any, str], Any] = {}


def service_client(node: Any, srv_type: Any, name: str) -> Any:
    """The client of ``node`` for service ``name``, made on the first call and reused: made ahead of its first
    request, it is matched on the server's side by then (see :func:`call_idempotent`)."""
    key = (node, name)
    if key not in _SERVICE_CLIENTS:
        _SERVICE_CLIENTS[key] = node.create_client(srv_type, name)
    return _SERVICE_CLIENTS[key]


def call_idempotent(client: Any, request: Any, tries: int = 3, wait: float = 5.0) -> Any:
    """The response to ``request`` (one whose repeat changes nothing: get/set parameters, pause) through a service
    ``client``, sent again when no response came within ``wait`` s: a new client's first request or its response
    can be lost while the server has not yet matched the client's topics on its own side (``wait_for_service``
    sees only this side)."""
    for _ in range(tries):
        future = client.call_async(request)
        if wait_until(future.done, wait):
            return future.result()
    raise AssertionError(f"no response from {client.srv_name} after {tries} requests of {wait:g} s")
