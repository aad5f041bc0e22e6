"""``python -m ballscrew_ros report``: the reproduction report of the chapter (issue 6).

Runs the 3 controllers × 4 scenarios of §6 twice — near-continuous (the offline loop at ``--near-rate-hz``,
default 100 kHz, standing in for the chapter's Simulink runs) and networked at 1 kHz through the real ROS graph
(plant, controller, reference and recorder as processes, lockstep by default, ``--realtime`` for the wall clock;
one bag per run under ``OUT/bags``) — plus the §7 two-axis circular test, and writes ``OUT/report.html``
(self-contained) and ``OUT/report.md`` with ``OUT/figures``. ``--no-ros`` runs the 1 kHz column offline instead
(same code path as the lockstep graph). Runs are spread over ``--jobs`` worker processes (default 2); each ROS
run (a §6 run, or a circle's two axes) is its own graph with its own ROS_DOMAIN_ID, a controller's runs start
together, and their nodes are forked from the worker (``ros_graph.run_graph(fork=True)``: the same executables,
without an interpreter start each). Figures are rendered in the workers as soon as their runs are in. A progress
bar goes to stderr.

Usage: ``python -m ballscrew_ros report [--out report/] [--realtime] [--duration-scale X] [--no-ros]``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import math
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.analysis import report as rp
from ballscrew_ros.loop.sim import SCENARIO_DURATIONS
from ballscrew_ros.loop.trajectory import SCENARIOS

ROOT = Path(__file__).resolve().parents[2]
LOCK_DIR = Path(tempfile.gettempdir()) / "ballscrew_ros_domains"  # shared with test/conftest.py
PLOT_POINTS = 20_000
CIRCLE_RADIUS_MM = 1.0
CIRCLE_FREQUENCIES_HZ = (0.5, 1.0, 2.0)
CIRCLE_SETTLE_TURNS = 0.5
"""Run-in before the analysed turn: the circles start on the reference, so half a turn settles them."""


WORK_KINDS = {"near": "near-continuous runs", "offline": "offline 1 kHz runs", "ros": "ROS graphs (§6)",
              "circle": "§7 circles"}  # fmt: skip


@dataclass(frozen=True)
class Job:
    """One unit of work for a worker: ``kind`` near | offline | ros | circle."""

    kind: str
    controller: str
    scenario: str = ""
    duration: float = 0.0
    rate_hz: float = 1000.0
    realtime: bool = False
    out_dir: str = ""
    frequencies_hz: tuple[float, ...] = CIRCLE_FREQUENCIES_HZ

    @property
    def cost(self) -> float:
        """Rough wall time alone in ms (for the progress bar and to start the longest jobs first): a lockstep
        graph takes about 0.7 ms per axis-sample (its axes share the CPU), a realtime one its longest axis, plus
        about 1.5 s to start and stop; a circle job also analyses its six bags."""
        if self.kind == "ros":  # every scenario of the controller as its own axis, all at once
            durations = [d * self.duration for d in SCENARIO_DURATIONS.values()]
            return (max(durations) * 1000.0 if self.realtime else sum(durations) * 700.0) + 1500.0
        if self.kind == "circle":
            turns = [(1.0 + CIRCLE_SETTLE_TURNS) / f for f in self.frequencies_hz]
            if not self.out_dir:
                return 4 * sum(turns) * 50.0
            return (max(turns) * 1000.0 if self.realtime else 4 * sum(turns) * 700.0) + 1500.0 + 4000.0
        per_step = 1.0 if self.kind == "near" else 0.05
        return self.duration * self.rate_hz * per_step * 0.01 + 50.0


# ----------------------------------------------------------------------------------------------- workers
def _envelope(rec: rp.RunRecord, points: int = PLOT_POINTS) -> rp.RunRecord:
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

    sub = rec.t[idx]
    return replace(
        rec,
        t=t,
        error_m=env(rec.error_m),
        torque=env(rec.torque),
        x=np.interp(sub, rec.t, rec.x),
        x_r=np.interp(sub, rec.t, rec.x_r),
        omega_r=np.interp(sub, rec.t, rec.omega_r),
    )


def _offline(job: Job) -> rp.RunRecord:
    from ballscrew_ros.loop import sim

    ref = SCENARIOS[job.scenario]
    res = sim.run(job.controller, ref, job.duration, job.rate_hz, start_on_reference=ref.kind == "sine")
    label = "near-continuous" if job.kind == "near" else "offline"
    return _envelope(rp.record_from_sim(res, job.scenario, f"{label} {job.rate_hz / 1000:g} kHz"))


def _axis_ns(controller: str, scenario: str) -> str:
    """Namespace of a §6 run in its controller's graph: ``smc_sine_0p01mm``."""
    return f"{controller}_{scenario}".replace(".", "p")


def _ros(job: Job) -> list[rp.RunRecord]:
    """The four §6 runs of one controller as four namespaced axes run together, each its own graph (plant,
    controller, reference, recorder in a DDS domain of their own), one bag each. A run whose bag lacks samples
    (BagError) is run once more on its own (``checks["rerun"]`` says why); twice incomplete raises BagError."""
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.cli.ros_graph import Axis

    bags = Path(job.out_dir)
    axes = {
        s: Axis(_axis_ns(job.controller, s), job.controller, ref, SCENARIO_DURATIONS[s] * job.duration,
                bags / f"{job.controller}_{s}")
        for s, ref in SCENARIOS.items()
    }  # fmt: skip
    out: dict[str, rp.RunRecord] = {}
    reruns: dict[str, str] = {}
    pending = list(axes)
    for attempt in range(2):
        _run_graph([axes[s] for s in pending], bags / "logs" / (job.controller + ".rerun" * attempt), job.realtime)
        failed = []
        for s in pending:
            try:
                out[s] = _ros_record(job, s, axes[s])
            except BagError as exc:
                if attempt:
                    raise
                failed.append(s)
                reruns[s] = str(exc).rsplit(": ", 1)[-1]
                _keep(axes[s].bag, bags / "logs" / job.controller)
        pending = failed
        if not pending:
            break
    return [replace(out[s], checks={**out[s].checks, "rerun": reruns[s]}) if s in reruns else out[s] for s in axes]


def _keep(bag: Path, logs: Path) -> None:
    """Move an incomplete bag next to the logs of the graph that recorded it (its run is repeated)."""
    import shutil

    target = logs / f"{bag.name}.incomplete"
    if target.exists():
        shutil.rmtree(target)
    if bag.exists():
        shutil.move(str(bag), str(target))


def _run_graph(axes: Sequence[Any], logs: Path, realtime: bool) -> None:
    """``axes`` through :func:`ballscrew_ros.cli.ros_graph.run_graph` as the report runs them: nodes forked from
    this (preloaded) worker, no plant margin, one DDS domain per bag."""
    from ballscrew_ros.cli.ros_graph import preload, run_graph

    preload()
    run_graph(axes, logs, realtime=realtime, margin=0.0, fork=True, domain_per_bag=True)


def _ros_record(job: Job, scenario: str, axis: Any) -> rp.RunRecord:
    """The recorded §6 run of ``axis``: its figures, checked against the offline loop; BagError unless the bag
    holds every sample k < n (error and torque) of the offline run."""
    from ballscrew_ros.bag import BagError, load

    mode = "realtime" if job.realtime else "lockstep"
    n = round(axis.duration * 1000.0)
    until = (n - 0.5) / 1000.0  # the samples k < n of an offline run
    rec = rp.record_from_bag(load(axis.bag), f"ROS graph 1 kHz {mode}", scenario, until)
    k = np.rint(rec.t * 1000.0)
    if k.size != n or not np.array_equal(k, np.arange(n)):  # a recorder lost samples (it fell behind)
        raise BagError(f"{axis.bag}: {_missing(k, n)}")
    return _envelope(
        replace(rec, checks=_cross_check(rec, replace(job, scenario=scenario, duration=axis.duration)))
    )


def _missing(k: np.ndarray, n: int) -> str:
    """What a bag with samples ``k`` lacks of the samples 0..n−1: ``2722 of 3002 samples recorded, k = 1200–1479
    missing``."""
    gone = np.setdiff1d(np.arange(n), k)
    runs = np.split(gone, np.nonzero(np.diff(gone) != 1)[0] + 1) if gone.size else []
    spans = ", ".join(f"{r[0]}" if r.size == 1 else f"{r[0]}–{r[-1]}" for r in runs[:4]) + (
        ", …" if len(runs) > 4 else ""
    )
    return f"{n - gone.size} of {n} samples recorded" + (f", k = {spans} missing" if gone.size else "")


def _cross_check(rec: rp.RunRecord, job: Job) -> dict[str, Any]:
    """The recorded run against the offline 1 kHz loop of the same law and scenario: max |Δx| (µm), max |Δu|,
    |Δu| of the first sample, sample counts, and the offline run's own figures."""
    from ballscrew_ros.loop import sim

    ref = SCENARIOS[job.scenario]
    off = sim.run(job.controller, ref, job.duration, 1000.0, start_on_reference=ref.kind == "sine")
    k = np.rint(rec.t * 1000.0).astype(int)
    ok = (k >= 0) & (k < off.t.size)
    dx = np.abs(rec.x[ok] - off.x[k[ok]])
    du = np.abs(rec.torque[ok] - off.torque[k[ok]])
    first = np.nonzero(k[ok] == 0)[0]
    return {
        "offline_figures": sim.scenario_figures(off),
        "samples": int(ok.sum()),
        "expected": int(off.t.size),
        "max_dx_um": float(dx.max() * rp.UM) if dx.size else math.nan,
        "max_du": float(du.max()) if du.size else math.nan,
        "first_du": float(du[first[0]]) if first.size else math.nan,
    }


def _circle(job: Job) -> tuple[str, list[Any] | str, list[dict[str, Any]]]:
    """CW + CCW circle tests of one controller at every feed: through the ROS graph (``job.out_dir``: one graph
    and one bag per circle, all run together, each checked against the offline circle) or offline; the reason
    instead of the tests if the ISO 230-4 analysis refuses a path."""
    from ballscrew_ros.studies.circle import bidirectional, simulate_circle

    period = {f: 1.0 / f for f in job.frequencies_hz}
    offline = {
        (f, d): simulate_circle(
            job.controller, CIRCLE_RADIUS_MM, f, d, rate_hz=job.rate_hz, settle=CIRCLE_SETTLE_TURNS * period[f]
        )
        for f in job.frequencies_hz
        for d in ("cw", "ccw")
    }
    paths, checks = offline, []
    if job.out_dir:
        from ballscrew_ros.bag import BagError

        try:
            paths, checks = _circle_ros(job, offline)
        except BagError as exc:  # a circle twice incomplete: show the offline circles and say why
            checks = [{"controller": job.controller, "circle": f"bag incomplete, offline circles shown: {exc}",
                       "frequency_hz": math.nan, "samples": 0, "max_dx_um": math.nan, "max_dy_um": math.nan,
                       "same_figures": False}]  # fmt: skip
    recorded = paths is not offline
    try:
        tests = [bidirectional(paths[f, "cw"], paths[f, "ccw"]) for f in job.frequencies_hz]
        if recorded:
            same = [_same_test(bidirectional(offline[f, "cw"], offline[f, "ccw"]), t)
                    for f, t in zip(job.frequencies_hz, tests, strict=True)]  # fmt: skip
            for k in checks:
                k["same_figures"] = same[job.frequencies_hz.index(k["frequency_hz"])]
    except ValueError as exc:
        return job.controller, f"{job.controller}: {exc}", checks
    return job.controller, tests, checks


def _same_test(a: Any, b: Any) -> bool:
    """Two BidirectionalTests with the same figures (G, G(b), H, lag, mean radius, spikes) to 1e-12: the paths
    are equal bit for bit, but a bag's times are stamps / 1e9, the offline loop's k·T (the lag moves 1e-22 s)."""

    def figs(t: Any) -> list[float]:
        out = [t.bidirectional_deviation, t.hysteresis, t.lag]
        for r in (t.cw, t.ccw):
            out += [r.circular_deviation, r.mean_radius_deviation, *(sp.height for sp in r.spikes)]
        return out

    return all(math.isclose(u, v, rel_tol=1e-12, abs_tol=1e-18) for u, v in zip(figs(a), figs(b), strict=True))


def _circle_ros(
    job: Job, offline: dict[tuple[float, str], Any]
) -> tuple[dict[tuple[float, str], Any], list[dict[str, Any]]]:
    """Every circle of ``job`` (CW and CCW at every feed) as axis pairs run together, each circle its own graph
    (x and y axes and their recorder in one DDS domain), one bag per circle; paths, checks. A circle whose bag
    lacks samples is run once more on its own (``rerun`` in its check); twice incomplete raises BagError."""
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.cli.ros_graph import circle_axes, circle_namespace

    bags = Path(job.out_dir)
    circles = [(f, d) for f in job.frequencies_hz for d in ("cw", "ccw")]
    axes = {(f, d): circle_axes(job.controller, CIRCLE_RADIUS_MM, [f], bags, CIRCLE_SETTLE_TURNS, directions=(d,))
            for f, d in circles}  # fmt: skip
    paths, checks = {}, {}
    reruns: dict[tuple[float, str], str] = {}
    pending = circles
    for attempt in range(2):
        logs = bags / "logs" / (f"{job.controller}_circle" + ".rerun" * attempt)
        _run_graph([a for c in pending for a in axes[c]], logs, job.realtime)
        failed = []
        for f, d in pending:
            try:
                ns = circle_namespace(d, f)
                paths[f, d], checks[f, d] = _circle_record(
                    job, bags / f"{job.controller}_{ns}", ns, f, offline[f, d]
                )
            except BagError as exc:
                if attempt:
                    raise
                failed.append((f, d))
                reruns[f, d] = str(exc).rsplit(": ", 1)[-1]
                _keep(bags / f"{job.controller}_{circle_namespace(d, f)}", logs)
        pending = failed
        if not pending:
            break
    for c, reason in reruns.items():
        checks[c]["rerun"] = reason
    return paths, [checks[c] for c in circles]


def _circle_record(job: Job, bag: Path, ns: str, f: float, off: Any) -> tuple[Any, dict[str, Any]]:
    """The recorded circle of ``bag`` and its check against the offline circle ``off``; BagError unless the bag
    holds every sample k <= n of both axes (state n answers the offline run's last command)."""
    from ballscrew_ros.bag import BagError
    from ballscrew_ros.cli.dbb import load_runs

    (run,) = load_runs(str(bag), settle=off.settle)
    run = run.until(off.t[-1] + 1e-3)
    # the commanded circle (circle_from_axes estimates R and f from the reference path, to the last bit)
    run = replace(run, radius=off.radius, frequency_hz=off.frequency_hz)
    k = np.rint(run.t * 1000.0).astype(int)
    if k.size != off.t.size + 1 or not np.array_equal(k, np.arange(off.t.size + 1)):
        raise BagError(f"{bag}: {_missing(k, off.t.size + 1)}")
    ok = k < off.t.size
    dx = np.abs(run.x[ok] - off.x[k[ok]])
    dy = np.abs(run.y[ok] - off.y[k[ok]])
    return run, {
        "controller": job.controller, "circle": ns, "frequency_hz": f, "samples": int(ok.sum()),
        "max_dx_um": float(dx.max() * rp.UM) if dx.size else math.nan,
        "max_dy_um": float(dy.max() * rp.UM) if dy.size else math.nan, "same_figures": False,
    }  # fmt: skip


def run_job(job: Job) -> Any:
    """Run one job in a worker process (module-level so it pickles)."""
    if job.kind in ("near", "offline"):
        return _offline(job)
    if job.kind == "ros":
        return _ros(job)
    if job.kind == "circle":
        return _circle(job)
    raise ValueError(f"unknown job kind {job.kind!r}")


# ------------------------------------------------------------------------------------------------- driver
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


def _frequencies(text: str) -> tuple[float, ...]:
    try:
        out = tuple(sorted(float(v) for v in text.split(",")))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated frequencies in Hz, got {text!r}") from None
    if not out or not all(math.isfinite(f) and 0.0 < f <= 50.0 for f in out) or len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"frequencies must be distinct, in (0, 50] Hz, got {text!r}")
    return out


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m ballscrew_ros report", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("report"), help="output folder (default report/)")
    p.add_argument("--realtime", action="store_true", help="run the ROS graph on the wall clock (not lockstep)")
    p.add_argument("--duration-scale", type=float, default=1.0, help="shorten every run by this factor (tests)")
    p.add_argument("--no-ros", action="store_true", help="1 kHz column from the offline loop, no ROS processes")
    p.add_argument("--near-rate-hz", type=float, default=100_000.0, help="near-continuous control rate (Hz)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--no-circle", action="store_true", help="leave out the §7 circular test")
    p.add_argument(
        "--circle-hz",
        type=_frequencies,
        default=CIRCLE_FREQUENCIES_HZ,
        help="§7 circle frequencies, comma-separated (Hz; R = 1 mm, so 1 Hz = 377 mm/min; default 0.25,0.5,1)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    if not (math.isfinite(args.duration_scale) and 0.0 < args.duration_scale <= 10.0):
        p.error(f"--duration-scale must be in (0, 10], got {args.duration_scale}")
    if not (math.isfinite(args.near_rate_hz) and args.near_rate_hz >= 100_000.0):
        p.error(f"--near-rate-hz must be >= 100000 (near-continuous), got {args.near_rate_hz}")
    if args.jobs < 1:
        p.error(f"--jobs must be >= 1, got {args.jobs}")
    return args


def jobs_for(args: argparse.Namespace) -> list[Job]:
    """Every job of the report, in the order they are started."""
    bags = str((args.out / "bags").resolve())
    jobs = []
    for c in rp.CONTROLLERS:
        for s in SCENARIOS:
            d = SCENARIO_DURATIONS[s] * args.duration_scale
            jobs.append(Job("near", c, s, d, args.near_rate_hz))
            if args.no_ros:
                jobs.append(Job("offline", c, s, d, 1000.0))
        if not args.no_ros:  # one graph per controller; duration = the scale of the scenario durations
            jobs.append(Job("ros", c, "", args.duration_scale, 1000.0, args.realtime, bags))
        if not args.no_circle:
            circle_bags = "" if args.no_ros else bags
            jobs.append(Job("circle", c, rate_hz=1000.0, frequencies_hz=args.circle_hz, out_dir=circle_bags,
                            realtime=args.realtime))  # fmt: skip

    # longest first, alternating latency-bound ROS runs with CPU-bound offline ones so they overlap
    def graph(j: Job) -> bool:
        return j.kind == "ros" or (j.kind == "circle" and bool(j.out_dir))

    ros = sorted((j for j in jobs if graph(j)), key=lambda j: -j.cost)
    cpu = sorted((j for j in jobs if not graph(j)), key=lambda j: -j.cost)
    out = []
    for i in range(max(len(ros), len(cpu))):
        out += ros[i : i + 1] + cpu[i : i + 1]
    return out


def _labels(args: argparse.Namespace) -> tuple[str, str]:
    """The near-continuous and networked column labels."""
    net = "offline 1 kHz" if args.no_ros else f"ROS 1 kHz {'realtime' if args.realtime else 'lockstep'}"
    return f"{args.near_rate_hz / 1000:g} kHz offline", net


def _circle_source(args: argparse.Namespace) -> str:
    """Where the §7 circles come from (the circle section's text and its polar plots' titles)."""
    if args.no_ros:
        source = "offline 1 kHz, two independent loops (ballscrew_ros.studies.circle)"
    else:
        mode = "realtime" if args.realtime else "lockstep"
        source = f"ROS graph 1 kHz {mode}, namespaced axis pairs <dir>_<f>hz/x, /y, one bag per circle"
    return source + f", run-in {CIRCLE_SETTLE_TURNS:g} turn"


def _report(
    args: argparse.Namespace,
    near: list[rp.RunRecord],
    net: list[rp.RunRecord],
    circles: dict[str, list[Any] | str],
    circle_checks: Sequence[dict[str, Any]] = (),
    polar_png: Sequence[bytes] | None = None,
) -> rp.Report:
    near_label, net_label = _labels(args)
    settings = {
        "near-continuous rate (Hz)": args.near_rate_hz,
        "networked": net_label,
        "duration scale": args.duration_scale,
        "workers": args.jobs,
        "sines": "start on the reference (plant state and friction estimate)",
        "step": "raw 1 mm step from rest",
    }
    report = rp.Report(near=near, networked=net, near_label=near_label, networked_label=net_label,
                       settings=settings)  # fmt: skip
    reruns = [f"{r.controller} {r.scenario} ({r.checks['rerun']})" for r in net if "rerun" in r.checks]
    reruns += [f"{k['controller']} {k['circle']} ({k['rerun']})" for k in circle_checks if "rerun" in k]
    if reruns:
        report.notes.append(
            "run twice, the first bag being incomplete (a recorder fell behind the lockstep loop): "
            + "; ".join(reruns)
        )
    failed = [v for v in circles.values() if isinstance(v, str)]
    if failed:
        report.notes.append("§7 circular test left out: " + "; ".join(failed))
    elif circles:
        ordered: dict[str, Any] = {c: circles[c] for c in rp.CONTROLLERS if c in circles}
        order = {c: i for i, c in enumerate(rp.CONTROLLERS)}
        checks = sorted(circle_checks, key=lambda k: (order.get(k["controller"], 9), k["circle"]))
        report.circle = rp.circle_section(
            ordered, 1000.0, _circle_source(args), checks=checks, polar_png=polar_png
        )
    return report


def _ready_figures(
    args: argparse.Namespace, near: list[rp.RunRecord], net: list[rp.RunRecord], done: set[str]
) -> list[tuple[str, list[rp.RunRecord], str]]:
    """The Figs 11–14 tasks (:func:`ballscrew_ros.analysis.report.figure_tasks`) whose runs are all in (every
    controller's) and that are not in ``done``: they can be rendered while other runs go on."""
    near_label, net_label = _labels(args)
    partial = rp.Report(near=near, networked=net, near_label=near_label, networked_label=net_label)
    return [
        task
        for task in rp.figure_tasks(partial)
        if task[0] not in done and {r.controller for r in task[1]} >= set(rp.CONTROLLERS)
    ]


def _render_polars(tasks: Sequence[Any]) -> list[bytes]:
    """Every §7 polar plot (:func:`ballscrew_ros.analysis.report.render_polar`), in a worker."""
    return [rp.render_polar(t) for t in tasks]


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    t_start = time.monotonic()
    jobs = jobs_for(args)
    progress = Progress(sum(j.cost for j in jobs), enabled=not args.quiet)
    near: list[rp.RunRecord] = []
    net: list[rp.RunRecord] = []
    circles: dict[str, list[Any] | str] = {}
    circle_checks: list[dict[str, Any]] = []
    timings: dict[str, float] = {}
    worker_s: dict[str, float] = {}  # worker seconds per kind of task (submit to result: one task per worker)
    ctx = __import__("multiprocessing").get_context("fork")
    # at most one task per worker in flight, so that a figure whose runs are all in is rendered next while the
    # remaining runs go on (and the polar plots once the circles are in), not after the last run
    queue = list(jobs)
    pngs: dict[str, bytes] = {}
    polar: list[bytes] | None = None
    polar_due = not args.no_circle
    t_runs = t_start
    try:
        with cf.ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx) as pool:
            running: dict[cf.Future[Any], tuple[str, Any]] = {}
            submitted: dict[cf.Future[Any], float] = {}
            while True:
                while len(running) < args.jobs:
                    busy = {name for kind, name in running.values() if kind == "figure"}
                    figures = _ready_figures(args, near, net, set(pngs) | busy)
                    if polar_due and len(circles) == len(rp.CONTROLLERS):
                        polar_due = False
                        if not any(isinstance(v, str) for v in circles.values()):
                            tests: dict[str, Any] = {c: circles[c] for c in rp.CONTROLLERS}
                            tasks = rp.polar_tasks(tests, _circle_source(args))
                            running[pool.submit(_render_polars, tasks)] = ("polar", None)
                    elif figures:
                        running[pool.submit(rp.render_task, figures[0])] = ("figure", figures[0][0])
                    elif queue:
                        job = queue.pop(0)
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
                        if job.kind == "near":
                            near.append(result)
                        elif job.kind == "circle":
                            circles[result[0]] = result[1]
                            circle_checks += result[2]
                        elif job.kind == "ros":
                            net += result
                        else:
                            net.append(result)
                        progress.advance(job.cost, f"{job.kind} {job.controller} {job.scenario}")
                        t_runs = time.monotonic()
            timings["runs (parallel, figures as their runs are in)"] = t_runs - t_start
            timings["figures after the last run"] = time.monotonic() - t_runs
            timings.update({f"worker time: {part}": v for part, v in worker_s.items()})
            report = _report(args, near, net, circles, circle_checks, polar)
            report.png_cache.update(pngs)
    except (RuntimeError, ValueError, subprocess.TimeoutExpired) as exc:
        progress.close()
        print(f"error: {exc}", file=sys.stderr)
        return 1
    progress.close()
    report.timings = timings
    paths = rp.write_report(report, args.out)
    for row in report.claim_rows():
        print(f"{row.near.verdict:9s} | {row.networked.verdict:9s} {row.claim}")
    if report.circle:
        for v in report.circle.verdicts:
            print(f"{v.verdict:9s} (§7)      {v.statement}")
    print(f"wrote {paths['html']} and {paths['markdown']} in {time.monotonic() - t_start:.1f} s")
    print(f"time: {'; '.join(f'{k} {v:.1f} s' for k, v in timings.items())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
