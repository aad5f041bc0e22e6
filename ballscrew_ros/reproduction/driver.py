"""The report's driver: jobs over worker processes, figures drawn as soon as their runs are in, one Report."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import shutil
import sys
import time
from collections.abc import Sequence
from typing import Any

from ballscrew_ros import reporting as rp
from ballscrew_ros.control.registry import CONTROLLERS
from ballscrew_ros.reproduction.jobs import WORK_KINDS, Job, Settings, jobs_for
from ballscrew_ros.reproduction.work import render_polars, run_job


class Progress:
    """A one-line stderr progress bar weighted by job cost."""

    def __init__(self, total: float, enabled: bool = True, width: int = 32) -> None:
        self.total, self.done, self.enabled, self.width = total, 0.0, enabled, width
        self.t0 = time.monotonic()

    def advance(self, cost: float, label: str) -> None:
        self.done += cost
        if not self.enabled:
            return
        frac = min(self.done / self.total, 1.0) if self.total else 1.0
        bar = "#" * round(frac * self.width)
        el = time.monotonic() - self.t0
        sys.stderr.write(f"\r[{bar:<{self.width}}] {frac:4.0%} {el:5.0f} s  {label[:40]:<40}")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


class Results:
    """What the jobs returned so far, by kind."""

    def __init__(self) -> None:
        self.near: list[rp.RunRecord] = []
        self.net: list[rp.RunRecord] = []
        self.circles: dict[str, list[Any] | str] = {}
        self.circle_checks: list[dict[str, Any]] = []
        self.backlash: list[Any] = []
        self.backlash_circle: dict[str, Any] = {}

    def add(self, kind: str, result: Any) -> None:
        if kind == "near":
            self.near.append(result)
        elif kind == "circle":  # per law: the tests (or why not) and the checks of its recorded circles
            for law, tests, found in result:
                self.circles[law] = tests
                self.circle_checks += found
        elif kind == "backlash":
            if isinstance(result, dict):
                self.backlash_circle = result
            else:
                self.backlash += result
        elif kind == "ros":
            self.net += result
        else:
            self.net.append(result)


def ready_figures(settings: Settings, res: Results, done: set[str]) -> list[tuple[str, list[rp.RunRecord], str]]:
    """The Figs 11–14 tasks (:func:`ballscrew_ros.reporting.figure_tasks`) whose runs are all in (every
    controller's) and that are not in ``done``: they can be rendered while other runs go on."""
    near_label, net_label = settings.labels()
    partial = rp.Report(near=res.near, networked=res.net, near_label=near_label, networked_label=net_label)
    return [
        task
        for task in rp.figure_tasks(partial)
        if task[0] not in done and {r.controller for r in task[1]} >= set(CONTROLLERS)
    ]


def build_report(settings: Settings, res: Results, polar_png: Sequence[bytes] | None = None) -> rp.Report:
    """The :class:`~ballscrew_ros.reporting.Report` of the results, with the notes on repeated runs."""
    near_label, net_label = settings.labels()
    report = rp.Report(near=res.near, networked=res.net, near_label=near_label, networked_label=net_label,
                       settings={
                           "near-continuous rate (Hz)": settings.near_rate_hz, "networked": net_label,
                           "duration scale": settings.duration_scale, "workers": settings.jobs,
                           "sines": "start on the reference (plant state and friction estimate)",
                           "step": "raw 1 mm step from rest",
                       })  # fmt: skip
    reruns = [f"{r.controller} {r.scenario} ({r.checks['rerun']})" for r in res.net if "rerun" in r.checks]
    reruns += [f"{k['controller']} {k['circle']} ({k['rerun']})" for k in res.circle_checks if "rerun" in k]
    if reruns:
        report.notes.append(
            "run twice, the first bag being incomplete (a recorder fell behind the lockstep loop): "
            + "; ".join(reruns)
        )
    failed = [v for v in res.circles.values() if isinstance(v, str)]
    if failed:
        report.notes.append("§7 circular test left out: " + "; ".join(failed))
    elif res.circles:
        ordered: dict[str, Any] = {c: res.circles[c] for c in CONTROLLERS if c in res.circles}
        order = {c: i for i, c in enumerate(CONTROLLERS)}
        found = sorted(res.circle_checks, key=lambda k: (order.get(k["controller"], 9), k["circle"]))
        report.circle = rp.circle_section(
            ordered, 1000.0, settings.circle_source(), checks=found, polar_png=polar_png
        )
    if res.backlash:
        order = {c: i for i, c in enumerate(CONTROLLERS)}
        runs = sorted(res.backlash, key=lambda r: order.get(r.controller, 9))  # law order, then as run
        report.backlash = rp.BacklashSection(runs, res.backlash_circle)
    return report


def next_job(queue: Sequence[Job], running: Sequence[Job]) -> int:
    """The index in ``queue`` of the job to start next: the first, unless a ROS graph runs already and an offline
    job waits (two lockstep graphs side by side on two cores each wait on the other's round trips; a graph
    beside a CPU-bound run does not)."""
    if any(j.graph for j in running):
        return next((i for i, j in enumerate(queue) if not j.graph), 0)
    return 0


def run(settings: Settings) -> rp.Report:
    """Every job of ``settings`` over ``settings.jobs`` forked workers, at most one task per worker in flight,
    so that a figure whose runs are all in is rendered next while the remaining runs go on (and the polar plots
    once the circles are in), not after the last run. The report, with where the time went in ``timings``."""
    t_start = time.monotonic()
    node_logs = settings.out / "bags" / "logs"  # one log per node process the graphs start
    shutil.rmtree(node_logs, ignore_errors=True)
    jobs = jobs_for(settings)
    progress = Progress(sum(j.cost for j in jobs), enabled=not settings.quiet)
    res = Results()
    worker_s: dict[str, float] = {}  # worker seconds per kind of task (submit to result: one task per worker)
    queue = list(jobs)
    pngs: dict[str, bytes] = {}
    polar: list[bytes] | None = None
    polar_due = settings.circle
    t_runs = t_start
    ctx = multiprocessing.get_context("fork")
    try:
        with cf.ProcessPoolExecutor(max_workers=settings.jobs, mp_context=ctx) as pool:
            running: dict[cf.Future[Any], tuple[str, Any]] = {}
            submitted: dict[cf.Future[Any], float] = {}
            while True:
                while len(running) < settings.jobs:
                    busy = {name for kind, name in running.values() if kind == "figure"}
                    figures = ready_figures(settings, res, set(pngs) | busy)
                    if polar_due and len(res.circles) == len(CONTROLLERS):
                        polar_due = False
                        if not any(isinstance(v, str) for v in res.circles.values()):
                            tests: dict[str, Any] = {c: res.circles[c] for c in CONTROLLERS}
                            tasks = rp.polar_tasks(tests, settings.circle_source())
                            running[pool.submit(render_polars, tasks)] = ("polar", None)
                    elif figures:
                        running[pool.submit(rp.render_task, figures[0])] = ("figure", figures[0][0])
                    elif queue:
                        job = queue.pop(next_job(queue, [j for kind, j in running.values() if kind == "job"]))
                        running[pool.submit(run_job, job)] = ("job", job)
                    else:
                        break
                    submitted.update({f: time.monotonic() for f in running if f not in submitted})
                if not running:
                    break
                finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
                for fut in finished:
                    kind, job = running.pop(fut)
                    part = WORK_KINDS[job.kind] if kind == "job" else "figures"
                    worker_s[part] = worker_s.get(part, 0.0) + time.monotonic() - submitted.pop(fut)
                    result = fut.result()
                    if kind == "figure":
                        pngs[result[0]] = result[1]
                    elif kind == "polar":
                        polar = result
                    else:
                        res.add(job.kind, result)
                        progress.advance(job.cost, f"{job.kind} {job.controller or 'all laws'} {job.scenario}")
                        t_runs = time.monotonic()
    finally:
        progress.close()
    timings = {
        "runs (parallel, figures as their runs are in)": t_runs - t_start,
        "figures after the last run": time.monotonic() - t_runs,
        **{f"worker time: {part}": v for part, v in worker_s.items()},
    }
    report = build_report(settings, res, polar)
    report.png_cache.update(pngs)
    report.timings = timings
    report.processes = sum(1 for _ in node_logs.rglob("*.log"))
    return report
