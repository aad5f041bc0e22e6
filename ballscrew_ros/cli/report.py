"""``python -m ballscrew_ros report``: the reproduction report of the chapter (issue 6).

Runs the 3 controllers × 4 scenarios of §6 twice — near-continuous (the offline loop at ``--near-rate-hz``,
default 100 kHz, standing in for the chapter's Simulink runs) and networked at 1 kHz through the real ROS graph
(plant, controller, reference and recorder as processes, lockstep by default, ``--realtime`` for the wall clock;
one bag per run under ``OUT/bags``) — plus the §7 two-axis circular test, and writes ``OUT/report.html``
(self-contained) and ``OUT/report.md`` with ``OUT/figures``. ``--no-ros`` runs the 1 kHz column offline instead
(same code path as the lockstep graph). Runs are spread over ``--jobs`` worker processes (default 2); each ROS
run has its own ROS_DOMAIN_ID. A progress bar goes to stderr.

Usage: ``python -m ballscrew_ros report [--out report/] [--realtime] [--duration-scale X] [--no-ros]``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import fcntl
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.analysis import report as rp
from ballscrew_ros.reference import SCENARIOS

ROOT = Path(__file__).resolve().parents[2]
LOCK_DIR = Path(tempfile.gettempdir()) / "ballscrew_ros_domains"  # shared with test/conftest.py
PLOT_POINTS = 20_000
CIRCLE_RADIUS_MM = 1.0
CIRCLE_FREQUENCIES_HZ = (0.25, 0.5, 1.0)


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
        """Rough relative cost (for the progress bar and to start the longest jobs first)."""
        if self.kind == "ros":
            return self.duration * 1000.0 * (1.0 if self.realtime else 2.0) + 6000.0
        if self.kind == "circle":
            return 4 * sum(2.0 / f for f in self.frequencies_hz) * 1000.0 * 0.05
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
    from ballscrew_ros import sim

    ref = SCENARIOS[job.scenario]
    res = sim.run(job.controller, ref, job.duration, job.rate_hz, start_on_reference=ref.kind == "sine")
    label = "near-continuous" if job.kind == "near" else "offline"
    return _envelope(rp.record_from_sim(res, job.scenario, f"{label} {job.rate_hz / 1000:g} kHz"))


def _claim_domain() -> tuple[int, Any]:
    """A ROS_DOMAIN_ID in 1..200 no other run or test holds (flock per id, as test/conftest.py does)."""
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


def _ros_args(**params: Any) -> list[str]:
    out = ["--ros-args"]
    for k, v in params.items():
        out += ["-p", f"{k}:={str(v).lower() if isinstance(v, bool) else v}"]
    return out


# subscribers / publishers each topic must have before the plant starts (controller, reference, recorder)
READY_SUBSCRIBERS = {"joint_states": 3, "reference": 2, "torque_command": 1, "controller_state": 1}
READY_PUBLISHERS = {"reference": 1, "torque_command": 1, "controller_state": 1}


def _wait_graph(domain: int, procs: dict[str, subprocess.Popen[bytes]], timeout: float = 60.0) -> None:
    """Block until reference, controller and recorder have discovered each other (rclpy graph counts), so the
    recorder holds every stream from the plant's first sample; RuntimeError if a node dies or time runs out."""
    import rclpy

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node("report_probe", context=ctx, start_parameter_services=False)
        deadline = time.monotonic() + timeout
        while True:
            dead = [n for n, p in procs.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(f"{', '.join(dead)} exited before the run started")
            subs = all(node.count_subscribers(t) >= n for t, n in READY_SUBSCRIBERS.items())
            pubs = all(node.count_publishers(t) >= n for t, n in READY_PUBLISHERS.items())
            if subs and pubs:
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"the ROS graph did not come up within {timeout:g} s")
            time.sleep(0.05)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    time.sleep(0.3)  # the nodes' own matching follows the probe's discovery within milliseconds


def _ros(job: Job) -> rp.RunRecord:
    """One run through the ROS graph, retried once if its bag lacks a stream (BagError)."""
    from ballscrew_ros.bag import BagError

    try:
        return _ros_once(job)
    except BagError:
        return _ros_once(job)


def _ros_once(job: Job) -> rp.RunRecord:
    """One run through the ROS graph: reference, controller, recorder, then the plant; the bag is loaded back."""
    from ballscrew_ros.bag import load
    from ballscrew_ros.physics import lugre
    from ballscrew_ros.physics.params import NOMINAL, TRUE

    ref = SCENARIOS[job.scenario]
    bag = Path(job.out_dir) / f"{job.controller}_{job.scenario}"
    if bag.exists():
        shutil.rmtree(bag)
    logs = Path(job.out_dir) / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    domain, lock = _claim_domain()
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    env.pop("ROS_LOCALHOST_ONLY", None)
    sim_time = not job.realtime
    desc = ref.describe()
    ref_params = {k: v for k, v in desc.items() if k != "type"}
    z_hat: dict[str, float] = {}
    plant: dict[str, Any] = {
        "mode": "realtime" if job.realtime else "lockstep",
        "duration": job.duration,
        "wait_for_subscribers": 3,
    }
    if ref.kind == "sine":  # start on the reference, as the offline runs do
        r0 = ref.sample(0.0)
        plant.update(theta0=r0.theta, omega0=r0.omega, z0=float(lugre.steady_state_z(r0.omega, TRUE)))
        # the friction estimate's start on the reference (as sim.simulate does); ignored by a controller node
        # that does not declare it
        z_hat = {"z_hat0": float(lugre.steady_state_z(r0.omega, NOMINAL))}
    specs = [
        ("recorder", ["-o", str(bag)]),
        ("controller", _ros_args(controller=job.controller, use_sim_time=sim_time, **z_hat)),
        ("reference", _ros_args(type=desc["type"], use_sim_time=sim_time, **ref_params)),
        ("plant", _ros_args(**plant)),
    ]
    procs: dict[str, subprocess.Popen[bytes]] = {}
    files = []
    try:
        for name, args in specs:
            if name == "plant":
                _wait_graph(domain, procs)
            f = open(logs / f"{bag.name}.{name}.log", "wb")  # noqa: SIM115 - closed below
            files.append(f)
            procs[name] = subprocess.Popen(
                [sys.executable, "-m", "ballscrew_ros", name, *args],
                stdout=f,
                stderr=subprocess.STDOUT,
                env=env,
                cwd=ROOT,
                start_new_session=True,
            )
        limit = 120.0 + job.duration * (5.0 if job.realtime else 40.0)
        code = procs["plant"].wait(limit)
        if code != 0:
            raise RuntimeError(f"plant of {bag.name} exited with {code}; log in {logs}")
        for name in ("reference", "controller", "recorder"):
            procs[name].send_signal(signal.SIGINT)
        for name in ("reference", "controller", "recorder"):
            procs[name].wait(30)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait(5)
        for f in files:
            f.close()
        lock.close()
    mode = "realtime" if job.realtime else "lockstep"
    until = (round(job.duration * 1000.0) - 0.5) / 1000.0  # the samples k < n of an offline run
    rec = rp.record_from_bag(load(bag), f"ROS graph 1 kHz {mode}", job.scenario, until)
    return _envelope(replace(rec, checks=_cross_check(rec, job)))


def _cross_check(rec: rp.RunRecord, job: Job) -> dict[str, Any]:
    """The recorded run against the offline 1 kHz loop of the same law and scenario: max |Δx| (µm), max |Δu|,
    |Δu| of the first sample, sample counts, and the offline run's own figures."""
    from ballscrew_ros import sim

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


def _circle(job: Job) -> tuple[str, list[Any] | str]:
    """CW + CCW circle tests of one controller at every feed; the reason instead if the analysis refuses one."""
    from ballscrew_ros.circle import circular_test

    try:
        tests = [
            circular_test(job.controller, CIRCLE_RADIUS_MM, f, rate_hz=job.rate_hz)[0] for f in job.frequencies_hz
        ]
    except ValueError as exc:
        return job.controller, f"{job.controller}: {exc}"
    return job.controller, tests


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
    from ballscrew_ros.sim import SCENARIO_DURATIONS

    bags = str((args.out / "bags").resolve())
    jobs = []
    for c in rp.CONTROLLERS:
        for s in SCENARIOS:
            d = SCENARIO_DURATIONS[s] * args.duration_scale
            jobs.append(Job("near", c, s, d, args.near_rate_hz))
            if args.no_ros:
                jobs.append(Job("offline", c, s, d, 1000.0))
            else:
                jobs.append(Job("ros", c, s, d, 1000.0, args.realtime, bags))
        if not args.no_circle:
            jobs.append(Job("circle", c, rate_hz=1000.0, frequencies_hz=args.circle_hz))
    # longest first, alternating latency-bound ROS runs with CPU-bound offline ones so they overlap
    ros = sorted((j for j in jobs if j.kind == "ros"), key=lambda j: -j.cost)
    cpu = sorted((j for j in jobs if j.kind != "ros"), key=lambda j: -j.cost)
    out = []
    for i in range(max(len(ros), len(cpu))):
        out += ros[i : i + 1] + cpu[i : i + 1]
    return out


def _report(args: argparse.Namespace, near: list[rp.RunRecord], net: list[rp.RunRecord],
            circles: dict[str, list[Any] | str]) -> rp.Report:  # fmt: skip
    net_label = "offline 1 kHz" if args.no_ros else f"ROS 1 kHz {'realtime' if args.realtime else 'lockstep'}"
    settings = {
        "near-continuous rate (Hz)": args.near_rate_hz,
        "networked": net_label,
        "duration scale": args.duration_scale,
        "workers": args.jobs,
        "sines": "start on the reference (plant state and friction estimate)",
        "step": "raw 1 mm step from rest",
    }
    report = rp.Report(near=near, networked=net, near_label=f"{args.near_rate_hz / 1000:g} kHz offline",
                       networked_label=net_label, settings=settings)  # fmt: skip
    failed = [v for v in circles.values() if isinstance(v, str)]
    if failed:
        report.notes.append("§7 circular test left out: " + "; ".join(failed))
    elif circles:
        ordered = {c: circles[c] for c in rp.CONTROLLERS if c in circles}
        source = "offline 1 kHz, two independent loops (ballscrew_ros.circle)"
        report.circle = rp.circle_section(ordered, 1000.0, source)  # type: ignore[arg-type]
    return report


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    t_start = time.monotonic()
    jobs = jobs_for(args)
    progress = Progress(sum(j.cost for j in jobs), enabled=not args.quiet)
    near: list[rp.RunRecord] = []
    net: list[rp.RunRecord] = []
    circles: dict[str, list[Any] | str] = {}
    timings: dict[str, float] = {}
    ctx = __import__("multiprocessing").get_context("fork")
    try:
        with cf.ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx) as pool:
            futures = {pool.submit(run_job, j): (j, time.monotonic()) for j in jobs}
            for fut in cf.as_completed(futures):
                job, _ = futures[fut]
                result = fut.result()
                if job.kind == "near":
                    near.append(result)
                elif job.kind == "circle":
                    circles[result[0]] = result[1]
                else:
                    net.append(result)
                progress.advance(job.cost, f"{job.kind} {job.controller} {job.scenario}")
            report = _report(args, near, net, circles)
            t_plot = time.monotonic()
            report.png_cache.update(pool.map(rp.render_task, rp.figure_tasks(report)))
            timings["runs (parallel)"] = t_plot - t_start
            timings["figures (parallel)"] = time.monotonic() - t_plot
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
