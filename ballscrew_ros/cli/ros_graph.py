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

The graph gets a ROS_DOMAIN_ID of its own (an flock per id, shared with test/conftest.py) and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. ROS-side tool: processes only, no rclpy import here.
"""

from __future__ import annotations

import fcntl
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ballscrew_ros.reference import Reference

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

    def controller_params(self, realtime: bool) -> dict[str, Any]:
        from ballscrew_ros.physics import lugre
        from ballscrew_ros.physics.params import NOMINAL

        out: dict[str, Any] = {
            "controller": self.controller,
            "use_sim_time": not realtime,
            "wait_for_subscribers": 2,  # plant + recorder on torque_command
            "wait_for_diag_subscribers": 1,  # recorder on controller_state
        }
        if self.start_on_reference:
            out["z_hat0"] = float(lugre.steady_state_z(self.reference.sample(0.0).omega, NOMINAL))
        return out

    def reference_params(self, realtime: bool) -> dict[str, Any]:
        desc = self.reference.describe()
        keep = ("type", "amplitude_mm", "frequency_hz", "phase", "start_time")
        return {
            **{k: v for k, v in desc.items() if k in keep},
            "use_sim_time": not realtime,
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
"""Simulated seconds each plant runs beyond its axis's ``duration``. A plant process exits 0.2 s after its last
sample, and what a lagging recorder (CPU-starved on a loaded machine) has not yet taken from that plant's DDS
writer is lost with it: measured up to 0.44 s of samples. The margin's samples are the ones at risk; readers cut
the bags at ``duration`` (the plant node should rather wait for its samples to be acknowledged)."""


def run_graph(
    axes: Sequence[Axis],
    logs: Path,
    realtime: bool = False,
    timeout: float | None = None,
    margin: float = PLANT_MARGIN,
) -> list[Path]:
    """Run ``axes`` as one graph until every plant has finished; returns the bag folders (finalized).

    Each plant runs ``margin`` s beyond its axis's duration (:data:`PLANT_MARGIN`; in lockstep the samples up to
    the duration are unchanged by it). Existing bag folders are replaced. RuntimeError (with the log folder) if a
    plant fails or a node dies; ``timeout`` (s) defaults to 120 s plus 40 s (lockstep) or 5 s (realtime) per
    simulated second.
    """
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"margin must be finite and >= 0, got {margin!r}")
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
    domain, lock = claim_domain()
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    env.pop("ROS_LOCALHOST_ONLY", None)
    specs: list[tuple[str, str, list[str]]] = [
        (f"recorder_{bag.name}", "recorder", ["-o", str(bag), "--gate", "--axes", *spaces])
        for bag, spaces in bags.items()
    ]
    for a in axes:
        label = a.ns.replace("/", ".")
        specs += [
            (f"{label}.controller", "controller", [*ros_args(a.controller_params(realtime)), *a.remap()]),
            (f"{label}.reference", "reference", [*ros_args(a.reference_params(realtime)), *a.remap()]),
            (f"{label}.plant", "plant", [*ros_args(a.plant_params(realtime, margin)), *a.remap()]),
        ]
    if timeout is None:
        timeout = 120.0 + (max(a.duration for a in axes) + margin) * (5.0 if realtime else 40.0)
    procs: dict[str, subprocess.Popen[bytes]] = {}
    files: list[IO[bytes]] = []
    try:
        for label, exe, args in specs:
            f = open(logs / f"{label}.log", "wb")  # noqa: SIM115 - closed below
            files.append(f)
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
        # references and controllers first (they hold nothing to save; killed if slow to stop on a loaded
        # machine), recorders last: they drain what is in flight and finalize their bags
        nodes = [n for n in procs if n not in plants and not n.startswith("recorder_")]
        recorders = [n for n in procs if n.startswith("recorder_")]
        for n in nodes:
            procs[n].send_signal(signal.SIGINT)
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
    ``<dir>_<f>hz/x`` and ``/y`` (x = R cos ωt, y = ±R sin ωt, :func:`ballscrew_ros.circle.circle_references`),
    ``settle_turns`` + 1 turns long (one extra sample closes the turn, as ``simulate_circle``), one bag per
    circle ``bags/<controller>_<dir>_<f>hz`` with both axes."""
    from ballscrew_ros.circle import circle_references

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
