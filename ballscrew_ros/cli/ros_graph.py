"""Several namespaced axes as one ROS graph of processes, recorded to bags (the report's and the §7 circle's runs).

Each :class:`Axis` is a node triple — ``plant``, ``controller``, ``reference`` — under its own namespace (``/x``,
``/smc_step_1mm``, …; the relative topic names make them independent axes) with its own clock (``/clock`` remapped
to ``/<ns>/clock``, as test/test_nodes_lockstep.py does), and each bag is one ``recorder --axes NS ...`` process,
so a two-axis circle is one bag with ``/x`` and ``/y``. The start needs no probe: every node gates its
``joint_states`` subscription on its matched listeners (controller: plant + recorder on ``torque_command``,
recorder on ``controller_state``; reference: controller + recorder), the recorder adds a fourth ``joint_states``
subscriber once its own readers are matched (``--gate``), and the plant waits for those four, so every stream
is recorded from the first sample. In lockstep (default) each
axis reproduces ``sim.run(controller, reference, duration, start_on_reference=...)`` bit for bit.

The graph gets a ROS_DOMAIN_ID of its own (an flock per id, shared with test/conftest.py) — or, with
``domain_per_bag=True``, each bag's axes and recorder get one, so the runs of one call are separate graphs that
run side by side (no process discovers another run's participants) — and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, and (unless the caller set a Fast DDS profile file) a profile with a
:data:`HEARTBEAT_PERIOD` of 0.1 s for every writer: a plant's close() waits until its last state is acknowledged,
and with Fast DDS's 3 s default heartbeat that wait ran into its 2 s timeout at the end of every graph.

Nodes are started as ``python -m ballscrew_ros <exe> ...`` processes, or with ``fork=True`` forked from the caller
after :func:`preload` (node modules imported, compiled plant and control laws loaded once): the same
executables' ``main()`` in separate processes over DDS, each with its own rclpy context, without paying the
interpreter start, the imports and the numba cache loads per process (≈ 0.5 s of CPU for a plant or controller).
ROS-side tool: rclpy is imported only by :func:`preload`, never initialised in this process.
"""

from __future__ import annotations

import fcntl
import gc
import importlib
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NoReturn, Protocol

from ballscrew_ros.loop.trajectory import Reference

ROOT = Path(__file__).resolve().parents[2]
LOCK_DIR = Path(tempfile.gettempdir()) / "ballscrew_ros_domains"  # shared with test/conftest.py
UNLIMITED_TORQUE = 1e6
"""The plant node's largest ``max_torque`` (N·m): no saturation, like ``sim.run``."""
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")


@dataclass(frozen=True)
class Axis:
    """One namespaced axis of a graph: ``controller`` tracking ``reference`` for ``duration`` s, recorded into
    the bag folder ``bag`` (axes that share a bag share a recorder). Sines start on the reference (plant state,
    bristle state and the controller's friction estimate), as ``sim.run(start_on_reference=True)``."""

    ns: str
    controller: str
    reference: Reference
    duration: float
    bag: Path

    def __post_init__(self) -> None:
        if not _NAME.match(self.ns):
            raise ValueError(
                f"axis namespace must be ROS names (letter, then letters/digits/_) joined by '/', got {self.ns!r}"
            )
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f"duration must be finite and > 0, got {self.duration!r}")

    @property
    def start_on_reference(self) -> bool:
        return self.reference.kind == "sine"

    def remap(self) -> list[str]:
        return ["-r", f"__ns:=/{self.ns}", "-r", f"/clock:=/{self.ns}/clock"]

    def plant_params(self, realtime: bool, margin: float = 0.0) -> dict[str, Any]:
        from ballscrew_ros.physics import lugre
        from ballscrew_ros.physics.params import TRUE

        out: dict[str, Any] = {
            "mode": "realtime" if realtime else "lockstep",
            "duration": self.duration + margin,
            "wait_for_subscribers": 4,  # controller, reference, recorder and the recorder's start gate
            # the offline loop has no actuator limit; the plant node's default 100 N·m could clip a transient
            # of a fast 1 kHz loop and break the bit-for-bit equality with it
            "max_torque": UNLIMITED_TORQUE,
        }
        if self.start_on_reference:
            r0 = self.reference.sample(0.0)
            out.update(theta0=r0.theta, omega0=r0.omega, z0=float(lugre.steady_state_z(r0.omega, TRUE)))
        return out

    def controller_params(self) -> dict[str, Any]:
        from ballscrew_ros.physics import lugre
        from ballscrew_ros.physics.params import NOMINAL

        out: dict[str, Any] = {
            "controller": self.controller,
            "wait_for_subscribers": 2,  # plant + recorder on torque_command
            "wait_for_diag_subscribers": 1,  # recorder on controller_state
        }
        if self.start_on_reference:
            out["z_hat0"] = float(lugre.steady_state_z(self.reference.sample(0.0).omega, NOMINAL))
        return out

    def reference_params(self) -> dict[str, Any]:
        desc = self.reference.describe()
        keep = ("type", "amplitude_mm", "frequency_hz", "phase", "start_time")
        return {
            **{k: v for k, v in desc.items() if k in keep},
            "wait_for_subscribers": 2,  # controller + recorder
        }


def ros_args(params: dict[str, Any]) -> list[str]:
    """``--ros-args -p name:=value ...`` (booleans lower-case)."""
    out = ["--ros-args"]
    for k, v in params.items():
        out += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    return out


def claim_domain() -> tuple[int, IO[str]]:
    """A ROS_DOMAIN_ID in 1..200 no other run or test holds (flock per id); keep the file open while in use."""
    LOCK_DIR.mkdir(exist_ok=True)
    ids = list(range(1, 201))
    random.shuffle(ids)
    for domain in ids:
        f = open(LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held for the run
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        return domain, f
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..200")


PLANT_MARGIN = 0.5
"""Default simulated seconds each plant runs beyond its axis's ``duration`` (readers cut the bags at
``duration``). It dates from plants that exited 0.2 s after their last sample, taking with them what a lagging
recorder had not yet received (measured up to 0.44 s of samples). Since the plant's close() waits until its last
state and /clock are acknowledged by every reliable reader (and, here, every writer heartbeats at
:data:`HEARTBEAT_PERIOD`, so that wait ends in milliseconds) and :func:`run_graph` stops the recorders first, while
every other writer is still alive to resend, a graph needs no margin: the report runs with ``margin=0``."""

HEARTBEAT_PERIOD = 0.1
"""Fast DDS writer heartbeat period (s) of the graph's processes (the library's default is 3 s). A reliable
reader acknowledges only in answer to a heartbeat, so the plant's wait for the acknowledgement of its last state
took up to one period (its 2 s timeout ran out at every graph's end), and a lost sample is resent only after
one."""

_FASTDDS_PROFILE = f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ballscrew_ros_graph_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{round(HEARTBEAT_PERIOD * 1e9)}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""
_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")

LOCKSTEP_NICE = 5
"""Niceness of the forked plants, controllers and references of a lockstep graph (recorders keep the caller's).
Nothing waits for a recorder: a lockstep loop runs as fast as the CPU lets it, and a recorder that falls more than
a writer's history (1000 samples, ≈ 1 s) behind loses samples for good, and the run is repeated. Giving the
recorders the larger CPU share when the graph competes with itself slows the loop instead (measured on the
loaded 2-core box: 5 of 21 four-axis graphs lost samples at niceness 0, 1 of 39 at 5). Lockstep graphs run at
normal scheduling (``thread_priority`` 0, see :func:`ballscrew_ros.loop.realtime.default_priority`): the samples
do not depend on timing. Realtime graphs are never reniced and run at the nodes' default SCHED_FIFO priority."""

NODE_MODULES = {
    "plant": "ballscrew_ros.nodes.plant",
    "controller": "ballscrew_ros.nodes.controller",
    "reference": "ballscrew_ros.nodes.reference",
    "recorder": "ballscrew_ros.nodes.recorder",
}


_preloaded = False


def preload() -> None:
    """Import the graph's node executables and load what they load at start (the numba-compiled plant
    integrator and fuzzy inference, the message type supports), so that ``run_graph(fork=True)`` children start
    warm. Once per process (later calls return at once); rclpy is imported, not initialised."""
    global _preloaded
    if _preloaded:
        return
    for module in NODE_MODULES.values():
        importlib.import_module(module)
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


def _fork_safe() -> bool:
    """A child forked from here can start rclpy: one thread, and no rclpy context of this process is up."""
    if threading.active_count() != 1:
        return False
    rclpy = sys.modules.get("rclpy")
    return rclpy is None or not rclpy.ok()


class _Process(Protocol):
    """What run_graph needs of a node process (subprocess.Popen or :class:`_Forked`)."""

    pid: int
    returncode: int | None

    def poll(self) -> int | None: ...

    def wait(self, timeout: float | None = None) -> int: ...

    def send_signal(self, sig: int) -> None: ...

    def kill(self) -> None: ...


class _Forked:
    """A node executable's ``main()`` in a child forked from this process (after :func:`preload`), in its own
    session, stdout and stderr to ``log``, environment ``env``, working directory :data:`ROOT`; Popen's interface.
    """

    def __init__(self, argv: Sequence[str], log: IO[bytes], env: Mapping[str, str], nice: int = 0) -> None:
        self.args = list(argv)
        self.nice = nice
        self.returncode: int | None = None
        sys.stdout.flush()
        sys.stderr.flush()
        # the child's garbage collector leaves this process's objects alone (frozen): a full collection over
        # them would stall the node (and copy the pages it touches)
        gc.freeze()
        try:
            pid = os.fork()
            if pid == 0:  # pragma: no cover - the child (its coverage is the node's own)
                self._child(log.fileno(), env)
        finally:
            gc.unfreeze()
        self.pid = pid

    def _child(self, log_fd: int, env: Mapping[str, str]) -> NoReturn:
        code = 1
        try:
            os.setsid()
            if self.nice:
                os.nice(self.nice)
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

            code = main(self.args)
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


def run_graph(
    axes: Sequence[Axis],
    logs: Path,
    realtime: bool = False,
    timeout: float | None = None,
    margin: float = PLANT_MARGIN,
    fork: bool = False,
    domain_per_bag: bool = False,
) -> list[Path]:
    """Run ``axes`` as one graph until every plant has finished; returns the bag folders (finalized).

    Each plant runs ``margin`` s beyond its axis's duration (:data:`PLANT_MARGIN`; in lockstep the samples up to
    the duration are unchanged by it). Existing bag folders are replaced. RuntimeError (with the log folder) if a
    plant fails or a node dies; ``timeout`` (s) defaults to 120 s plus 40 s (lockstep) or 5 s (realtime) per
    simulated second. ``fork``: start the nodes as children forked from this process (call :func:`preload`
    first; only from a process without threads and without an rclpy context) instead of new interpreters.
    Once the plants are done the recorders are stopped first (they drain what is in flight while every writer
    is still there to resend), then the controllers and references.
    """
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"margin must be finite and >= 0, got {margin!r}")
    fork = fork and _fork_safe()
    if not axes:
        raise ValueError("run_graph needs at least one axis")
    names = [a.ns for a in axes]
    if len(set(names)) != len(names):
        raise ValueError(f"axis namespaces must be distinct, got {names}")
    bags: dict[Path, list[str]] = {}
    for a in axes:
        bags.setdefault(Path(a.bag), []).append(a.ns)
    logs.mkdir(parents=True, exist_ok=True)
    for bag in bags:
        if bag.exists():
            shutil.rmtree(bag)
        bag.parent.mkdir(parents=True, exist_ok=True)
    base = {
        **os.environ,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    base.pop("ROS_LOCALHOST_ONLY", None)
    if not any(base.get(v) for v in _PROFILE_VARIABLES):
        profile = logs / "fastdds_profile.xml"
        profile.write_text(_FASTDDS_PROFILE, encoding="utf8")
        base["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    locks: list[IO[str]] = []
    envs: dict[Path, dict[str, str]] = {}
    try:
        for bag in bags if domain_per_bag else list(bags)[:1]:
            domain, lock = claim_domain()
            locks.append(lock)
            envs[bag] = {**base, "ROS_DOMAIN_ID": str(domain)}
    except BaseException:
        for lock in locks:
            lock.close()
        raise
    first = next(iter(envs.values()))
    specs: list[tuple[str, str, list[str], dict[str, str]]] = [
        (
            f"recorder_{bag.name}",
            "recorder",
            ["-o", str(bag), "--gate", "--axes", *spaces, *([] if realtime else ["--thread-priority", "0"])],
            envs.get(bag, first),
        )
        for bag, spaces in bags.items()
    ]
    normal = [] if realtime else ["-p", "thread_priority:=0"]  # lockstep: normal scheduling (LOCKSTEP_NICE)
    for a in axes:
        label = a.ns.replace("/", ".")
        env = envs.get(Path(a.bag), first)
        specs += [
            (f"{label}.controller", "controller", [*ros_args(a.controller_params()), *a.remap(), *normal], env),
            (f"{label}.reference", "reference", [*ros_args(a.reference_params()), *a.remap(), *normal], env),
            (f"{label}.plant", "plant", [*ros_args(a.plant_params(realtime, margin)), *a.remap(), *normal], env),
        ]
    if timeout is None:
        timeout = 120.0 + (max(a.duration for a in axes) + margin) * (5.0 if realtime else 40.0)
    procs: dict[str, _Process] = {}
    files: list[IO[bytes]] = []
    try:
        for label, exe, args, env in specs:
            f = open(logs / f"{label}.log", "wb")  # noqa: SIM115 - closed below
            files.append(f)
            if fork:
                nice = LOCKSTEP_NICE if exe != "recorder" and not realtime else 0
                procs[label] = _Forked([exe, *args], f, env, nice)
                continue
            procs[label] = subprocess.Popen(
                [sys.executable, "-m", "ballscrew_ros", exe, *args],
                stdout=f,
                stderr=subprocess.STDOUT,
                env=env,
                cwd=ROOT,
                start_new_session=True,
            )
        plants = {label: p for label, p in procs.items() if label.endswith(".plant")}
        deadline = time.monotonic() + timeout
        while any(p.poll() is None for p in plants.values()):
            dead = [n for n, p in procs.items() if n not in plants and p.poll() is not None]
            if dead:
                raise RuntimeError(f"{', '.join(dead)} exited during the run; logs in {logs}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"the graph did not finish within {timeout:g} s; logs in {logs}")
            time.sleep(0.05)
        failed = {n: p.returncode for n, p in plants.items() if p.returncode != 0}
        if failed:
            raise RuntimeError(f"plants failed {failed}; logs in {logs}")
        # recorders first: they drain what is in flight and finalize their bags while the controllers and
        # references are still there to resend a sample a lagging reader lost; then those two (they hold nothing
        # to save; killed if slow to stop on a loaded machine)
        nodes = [n for n in procs if n not in plants and not n.startswith("recorder_")]
        recorders = [n for n in procs if n.startswith("recorder_")]
        for n in recorders:
            procs[n].send_signal(signal.SIGINT)
        stop_by = time.monotonic() + 60.0
        for n in recorders:
            try:
                code = procs[n].wait(max(stop_by - time.monotonic(), 1.0))
            except subprocess.TimeoutExpired:
                raise RuntimeError(f"{n} did not finalize its bag within 60 s; logs in {logs}") from None
            if code != 0:
                raise RuntimeError(f"{n} exited with {code}; logs in {logs}")
        for n in nodes:
            procs[n].send_signal(signal.SIGINT)
        stop_by = time.monotonic() + 30.0
        for n in nodes:
            try:
                procs[n].wait(max(stop_by - time.monotonic(), 1.0))
            except subprocess.TimeoutExpired:
                procs[n].kill()
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait(5)
        for f in files:
            f.close()
        for lock in locks:
            lock.close()
    return list(bags)


def circle_namespace(direction: str, frequency_hz: float) -> str:
    """Namespace prefix of one circle of a graph: ``ccw_0p5hz`` → axes ``/ccw_0p5hz/x`` and ``/ccw_0p5hz/y``."""
    return f"{direction}_{f'{frequency_hz:g}'.replace('.', 'p').replace('-', 'm')}hz"


def circle_axes(
    controller: str,
    radius_mm: float,
    frequencies_hz: Sequence[float],
    bags: Path,
    settle_turns: float = 1.0,
    directions: Sequence[str] = ("cw", "ccw"),
) -> list[Axis]:
    """The §7 circles of one controller as axis pairs of one graph: per direction and frequency the namespaces
    ``<dir>_<f>hz/x`` and ``/y`` (x = R cos ωt, y = ±R sin ωt,
    :func:`ballscrew_ros.studies.circle.circle_references`),
    ``settle_turns`` + 1 turns long (one extra sample closes the turn, as ``simulate_circle``), one bag per
    circle ``bags/<controller>_<dir>_<f>hz`` with both axes."""
    from ballscrew_ros.studies.circle import circle_references

    if not (math.isfinite(settle_turns) and settle_turns >= 0.0):
        raise ValueError(f"settle_turns must be finite and >= 0, got {settle_turns!r}")
    out = []
    for f in frequencies_hz:
        for d in directions:
            xr, yr = circle_references(radius_mm, frequency_hz=f, direction=d)  # type: ignore[arg-type]
            period = 1.0 / xr.frequency_hz
            duration = settle_turns * period + period + 1.0 / 1000.0  # the float simulate_circle runs
            ns = circle_namespace(d, f)
            bag = bags / f"{controller}_{ns}"
            out += [Axis(f"{ns}/x", controller, xr, duration, bag), Axis(f"{ns}/y", controller, yr, duration, bag)]
    return out
