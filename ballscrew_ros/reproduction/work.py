"""The work of one job in a worker process: offline runs, a controller's §6 ROS graphs, its §7 circles."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ballscrew_ros import reporting as rp
from ballscrew_ros.graph.axes import Axis, circle_axes
from ballscrew_ros.loop.sim import SCENARIO_DURATIONS
from ballscrew_ros.loop.trajectory import SCENARIOS
from ballscrew_ros.reproduction import checks, retry
from ballscrew_ros.reproduction.jobs import CIRCLE_RADIUS_MM, CIRCLE_SETTLE_TURNS, Job

PLOT_POINTS = 20_000
K = TypeVar("K")


def envelope(rec: rp.RunRecord, points: int = PLOT_POINTS) -> rp.RunRecord:
    """Shrink a long run for plotting: per bin the min and max of e and u (figures are already computed)."""
    n = rec.t.size
    if n <= points:
        return rec
    bins = points // 2
    edges = np.linspace(0, n, bins + 1).astype(int)
    idx = np.repeat(edges[:-1], 2)
    t = rec.t[idx]

    def env(a: np.ndarray) -> np.ndarray:
        lo = np.minimum.reduceat(a, edges[:-1])
        hi = np.maximum.reduceat(a, edges[:-1])
        return np.column_stack([lo, hi]).ravel()

    return replace(
        rec,
        t=t,
        error_m=env(rec.error_m),
        torque=env(rec.torque),
        x=np.interp(t, rec.t, rec.x),
        x_r=np.interp(t, rec.t, rec.x_r),
        omega_r=np.interp(t, rec.t, rec.omega_r),
    )


def offline(job: Job) -> rp.RunRecord:
    res = checks.offline_run(job.controller, job.scenario, job.duration, job.rate_hz)
    label = "near-continuous" if job.kind == "near" else "offline"
    return envelope(rp.record_from_sim(res, job.scenario, f"{label} {job.rate_hz / 1000:g} kHz"))


def run_session(runs: Sequence[Sequence[Axis]], logs: Path, realtime: bool) -> None:
    """``runs`` as the report runs them: one session (the same processes for every run, reset between runs:
    :func:`~ballscrew_ros.graph.run.run_session`), nodes forked from this (preloaded) worker, no plant margin,
    one DDS domain per bag."""
    from ballscrew_ros.graph.process import preload
    from ballscrew_ros.graph.run import run_session as run

    preload()
    run(runs, logs, realtime=realtime, margin=0.0, fork=True)


def run_units(
    units: Sequence[K],
    todo: Sequence[K],
    runs: Callable[[Sequence[K]], list[list[Axis]]],
    logs: Path,
    realtime: bool,
) -> None:
    """Run ``todo`` of ``units``: all of them as one session (``runs``), or (a repeat of some) each unit as a
    session of its own, one after the other (the repeated units may share namespaces)."""
    if list(todo) == list(units):
        return run_session(runs(todo), logs, realtime)
    for i, unit in enumerate(todo):
        run_session(runs([unit]), logs / f"unit{i}", realtime)
    return None


def ros(job: Job) -> list[rp.RunRecord]:
    """The §6 runs of every law: the four scenarios as four namespaced axes run together, each in a graph of its
    own (plant, controller, reference, recorder in a DDS domain of their own), one law after the other through
    the same processes (a session); one bag each, each checked against the offline loop
    (:func:`.retry.with_retry` repeats a run whose bag lacks samples)."""
    bags = Path(job.out_dir)
    units = [(c, s) for c in job.controllers for s in SCENARIOS]
    axes = {(c, s): Axis(s.replace(".", "p"), c, SCENARIOS[s], SCENARIO_DURATIONS[s] * job.duration,
                         bags / f"{c}_{s}") for c, s in units}  # fmt: skip
    mode = "realtime" if job.realtime else "lockstep"

    def runs(todo: Sequence[tuple[str, str]]) -> list[list[Axis]]:
        laws = list(dict.fromkeys(c for c, _ in todo))
        return [[axes[u] for u in todo if u[0] == c] for c in laws]

    def record(u: tuple[str, str]) -> rp.RunRecord:
        from ballscrew_ros.bag import load

        c, s = u
        axis = axes[u]
        n = round(axis.duration * 1000.0)
        until = (n - 0.5) / 1000.0  # the samples k < n of an offline run
        run = load(axis.bag)
        rec = rp.record_from_bag(run, f"ROS graph 1 kHz {mode}", s, until)
        checks.require_samples(axis.bag, np.rint(rec.t * 1000.0), n)
        checks.require_commands(axis.bag, [run], n)
        return envelope(replace(rec, checks=checks.cross_check(rec, c, s, axis.duration)))

    out, reruns = retry.with_retry(
        units, lambda todo, logs: run_units(units, todo, runs, logs, job.realtime), record,
        lambda u: axes[u].bag, bags / "logs" / "ros",
    )  # fmt: skip
    return retry.with_reruns(units, out, reruns)


def circle(job: Job) -> list[tuple[str, list[Any] | str, list[dict[str, Any]]]]:
    """CW + CCW circle tests of every law of the job at every feed: through the ROS graph (``job.out_dir``: one
    session of every circle, one bag per circle, each checked against the offline circle) or offline; per law,
    the reason instead of the tests if the ISO 230-4 analysis refuses a path."""
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.studies.circle import bidirectional, simulate_circle

    offline = {
        (c, f, d): simulate_circle(
            c, CIRCLE_RADIUS_MM, f, d, rate_hz=job.rate_hz, settle=CIRCLE_SETTLE_TURNS * (1.0 / f)
        )
        for c in job.controllers
        for f in job.frequencies_hz
        for d in ("cw", "ccw")
    }
    paths, found = offline, []
    if job.out_dir:
        try:
            paths, found = circle_ros(job, offline)
        except BagError as exc:  # a circle twice incomplete: show the offline circles and say why
            found = [{"controller": c, "circle": f"bag incomplete, offline circles shown: {exc}",
                      "frequency_hz": math.nan, "samples": 0, "max_dx_um": math.nan, "max_dy_um": math.nan,
                      "same_figures": False} for c in job.controllers]  # fmt: skip
    out: list[tuple[str, list[Any] | str, list[dict[str, Any]]]] = []
    for c in job.controllers:
        mine = [k for k in found if k["controller"] == c]
        try:
            tests = [bidirectional(paths[c, f, "cw"], paths[c, f, "ccw"]) for f in job.frequencies_hz]
            if paths is not offline:
                same = [checks.same_test(bidirectional(offline[c, f, "cw"], offline[c, f, "ccw"]), t)
                        for f, t in zip(job.frequencies_hz, tests, strict=True)]  # fmt: skip
                for k in mine:
                    k["same_figures"] = same[job.frequencies_hz.index(k["frequency_hz"])]
        except ValueError as exc:
            out.append((c, f"{c}: {exc}", mine))
            continue
        out.append((c, tests, mine))
    return out


def circle_ros(
    job: Job, offline: dict[tuple[str, float, str], Any]
) -> tuple[dict[tuple[str, float, str], Any], list[dict[str, Any]]]:
    """Every circle of ``job`` (each law, CW and CCW at every feed) as runs of one session of an axis pair
    (``/x``, ``/y`` and their recorder in one DDS domain), one bag per circle; paths, checks (a circle repeated
    because its first bag lacked samples says why in ``rerun``)."""
    from ballscrew_ros.bag import load
    from ballscrew_ros.studies.circle import circle_namespace
    from ballscrew_ros.studies.circle_runs import circle_of_axes

    bags = Path(job.out_dir)
    circles = [(c, f, d) for c in job.controllers for f in job.frequencies_hz for d in ("cw", "ccw")]
    axes = {(c, f, d): circle_axes(c, CIRCLE_RADIUS_MM, [f], bags, CIRCLE_SETTLE_TURNS, directions=(d,),
                                   prefixed=False) for c, f, d in circles}  # fmt: skip

    def record(u: tuple[str, float, str]) -> tuple[Any, dict[str, Any]]:
        """The recorded circle and its check against the offline circle; BagError unless the bag holds every
        sample k <= n of both axes (state n answers the offline run's last command)."""
        off, bag = offline[u], axes[u][0].bag
        ax, ay = (load(bag, a.ns) for a in axes[u])
        run = circle_of_axes(ax, ay, settle=off.settle)
        run = run.until(off.t[-1] + 1e-3)
        # the commanded circle (circle_from_axes estimates R and f from the reference path, to the last bit)
        run = replace(run, radius=off.radius, frequency_hz=off.frequency_hz)
        k = np.rint(run.t * 1000.0).astype(int)
        checks.require_samples(bag, k, off.t.size + 1)
        checks.require_commands(bag, [ax, ay], off.t.size)
        ok = k < off.t.size
        return run, {
            "controller": u[0], "circle": circle_namespace(u[2], u[1]), "frequency_hz": u[1],
            "samples": int(ok.sum()), "max_dx_um": checks.max_um(np.abs(run.x[ok] - off.x[k[ok]])),
            "max_dy_um": checks.max_um(np.abs(run.y[ok] - off.y[k[ok]])), "same_figures": False,
        }  # fmt: skip

    out, reruns = retry.with_retry(
        circles, lambda todo, logs: run_units(circles, todo, lambda t: [axes[u] for u in t], logs, job.realtime),
        record, lambda u: axes[u][0].bag, bags / "logs" / "circle",
    )  # fmt: skip
    for u, reason in reruns.items():
        out[u][1]["rerun"] = reason
    return {u: out[u][0] for u in circles}, [out[u][1] for u in circles]


def run_job(job: Job) -> Any:
    """Run one job in a worker process (module-level so it pickles)."""
    if job.kind in ("near", "offline"):
        return offline(job)
    if job.kind == "ros":
        return ros(job)
    if job.kind == "circle":
        return circle(job)
    if job.kind == "backlash":  # one law's runs, or (scenario "circle") the §7 circle with backlash
        from ballscrew_ros.studies import backlash

        if job.scenario == "circle":
            return backlash.circle_runs()
        return backlash.law_runs(job.controller, duration_scale=job.duration)
    raise ValueError(f"unknown job kind {job.kind!r}")


def render_polars(tasks: Sequence[Any]) -> list[bytes]:
    """Every §7 polar plot (:func:`ballscrew_ros.reporting.render_polar`), in a worker."""
    return [rp.render_polar(t) for t in tasks]
