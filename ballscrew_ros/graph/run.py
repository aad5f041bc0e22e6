"""Run recorded axes as one graph until every plant has finished (the report's and the §7 circle's runs)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from ballscrew_ros.graph.axes import Axis, recorded_graph, session_graph
from ballscrew_ros.graph.domain import ROOT, domains, graph_environment
from ballscrew_ros.graph.process import fork_safe
from ballscrew_ros.graph.spec import NodeSpec
from ballscrew_ros.graph.supervisor import STOP_TIMEOUT, Supervisor

PLANT_MARGIN = 0.5
"""Default simulated seconds each plant runs beyond its axis's ``duration`` (readers cut the bags at
``duration``), for plants whose recorder may lag. The plant's close() waits until its last state and /clock are
acknowledged by every reliable reader (every writer heartbeats at
:data:`~ballscrew_ros.wire.dds.HEARTBEAT_PERIOD`, so that wait ends in milliseconds) and :func:`run_graph`
stops the recorders first, while every other writer is still alive to resend: the report runs with
``margin=0``."""

LOCKSTEP_NICE = 5
"""Niceness of the forked plants, controllers and references of a lockstep graph (recorders keep the caller's).
Nothing waits for a recorder: a lockstep loop runs as fast as the CPU lets it, and a recorder that falls more than
a writer's history (1000 samples, ≈ 1 s) behind loses samples for good, and the run is repeated. Giving the
recorders the larger CPU share keeps them up with the loop (on the loaded 2-core box: 5 of 21 four-axis graphs
lost samples at niceness 0, 1 of 39 at 5). Realtime graphs are never reniced and run at the nodes' default
SCHED_FIFO priority."""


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

    Each plant runs ``margin`` s beyond its axis's duration (in lockstep the samples up to the duration are
    unchanged by it). Existing bag folders are replaced. RuntimeError (with the log folder) if a plant fails or
    a node dies; ``timeout`` (s) defaults to 120 s plus 40 s (lockstep) or 5 s (realtime) per simulated second.
    ``fork``: fork the nodes from this process (call :func:`~ballscrew_ros.graph.process.preload` first; only
    from a process without threads and without an rclpy context) instead of new interpreters. Once the plants
    are done the recorders are stopped first (they drain what is in flight while every writer is still there to
    resend), then the controllers and references.
    """
    spec = recorded_graph(axes, realtime, margin, domain_per_bag)
    bags = list(dict.fromkeys(Path(a.bag) for a in axes))
    duration = max(a.duration for a in axes) + margin
    _run(spec.processes(), bags, logs, realtime, timeout, duration, fork, "plant")
    return bags


def run_session(
    runs: Sequence[Sequence[Axis]],
    logs: Path,
    realtime: bool = False,
    timeout: float | None = None,
    margin: float = PLANT_MARGIN,
    fork: bool = False,
) -> list[list[Path]]:
    """Run the runs ``runs`` (each a list of axes) through one graph (:func:`~.axes.session_graph`: the same
    processes, reset between runs); returns each run's bag folders. As :func:`run_graph` otherwise; ``timeout``
    defaults to 120 s plus 40 s (lockstep) or 5 s (realtime) per simulated second of all runs."""
    spec, plans = session_graph(runs, realtime, margin)
    logs.mkdir(parents=True, exist_ok=True)
    nodes = []
    for n in spec.processes():
        if n.executable == "manager":
            path = logs / f"runs_{n.group or 'graph'}.json"
            path.write_text(json.dumps(plans[n.group], indent=1), encoding="utf-8")
            n = replace(n, params={**n.params, "runs": str(path), "recorders": "/recorder"})
        nodes.append(n)
    bags = [list(dict.fromkeys(Path(a.bag) for a in run)) for run in runs]
    duration = sum(max(a.duration for a in run) + margin for run in runs)
    _run(tuple(nodes), [b for run in bags for b in run], logs, realtime, timeout, duration, fork, "manager")
    return bags


def _run(
    nodes: Sequence[NodeSpec],
    bags: Sequence[Path],
    logs: Path,
    realtime: bool,
    timeout: float | None,
    duration: float,
    fork: bool,
    until: str,
) -> None:
    """Start ``nodes``, wait for the processes of ``until`` to end, stop the recorders, then the rest."""
    fork = fork and fork_safe()
    logs.mkdir(parents=True, exist_ok=True)
    for bag in bags:
        if bag.exists():
            shutil.rmtree(bag)
        bag.parent.mkdir(parents=True, exist_ok=True)
    if timeout is None:
        timeout = 120.0 + duration * (5.0 if realtime else 40.0)
    with domains((n.group for n in nodes), graph_environment()) as envs, Supervisor(logs, fork, ROOT) as sup:
        for n in nodes:
            nice = LOCKSTEP_NICE if fork and not realtime and n.executable != "recorder" else 0
            sup.start(n, envs[n.group], nice)
        ends = sup.labels(until)
        try:
            dead = sup.watch(ends, timeout)
        except TimeoutError as exc:
            raise RuntimeError(f"{exc}; logs in {logs}") from None
        if dead:
            raise RuntimeError(f"{', '.join(dead)} exited during the run; logs in {logs}")
        failed = {n: sup.procs[n].returncode for n in ends if sup.procs[n].returncode != 0}
        if failed:
            raise RuntimeError(f"{until}s failed {failed}; logs in {logs}")
        # recorders first: they drain what is in flight and finalize their bags while the controllers and
        # references are still there to resend a sample a lagging reader lost; then those two (they hold nothing
        # to save; killed if slow to stop on a loaded machine)
        recorders = sup.labels("recorder")
        for n, code in sup.stop(recorders, 60.0, kill=False).items():
            if code is None:
                raise RuntimeError(f"{n} did not finalize its bag within 60 s; logs in {logs}")
            if code != 0:
                raise RuntimeError(f"{n} exited with {code}; logs in {logs}")
        sup.stop([n for n in sup.procs if n not in ends and n not in recorders], STOP_TIMEOUT)
