"""Benchmark of the ROS loop: plant, controller, reference as processes over real DDS (prints figures).

    .venv/bin/python benchmarks/loop.py                     # 60 s realtime (reliable, best-effort; without and
                                                            # with a 1 kHz observer) + lockstep
    .venv/bin/python benchmarks/loop.py --duration 10 --qos reliable --lockstep-duration 2
    .venv/bin/python benchmarks/loop.py --duration 0 --lockstep-runs 3   # lockstep only, with / without sim time

Realtime: achieved plant rate, period jitter p50/p99/max (µs late against the 1 kHz schedule), state → command
latency p50/p99/max (plant publishes state k → plant receives the command stamped t_k), missed samples (no
answer within the period), late answers, watchdog ticks, CPU per process (% of one core, from /proc).
Lockstep: simulated steps per wall second and CPU µs per step of each process, with controller and reference on
sim time (``use_sim_time``, as bringup runs them: each also handles every /clock message) and without.
Targets (issue 4): ≥ 995 Hz, 0 lost, p99 < 1 ms; ≥ 2,000 steps/s. The machine is shared: the load average is
printed before and after each run; compare figures measured in one run.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ballscrew_ros.nodes.bringup import Monitor, NodeSpec

TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def run_graph(
    mode: str,
    duration: float,
    qos: str,
    controller: str,
    sim_time: bool = False,
    observer: bool = False,
    plant_params: dict[str, str] | None = None,
) -> tuple[dict[str, str], dict[str, float]]:
    """One run; the plant's final diagnostics and the CPU seconds of each process over the run.

    ``observer``: this process also subscribes to joint_states and reference at the loop rate (bringup's tracking
    monitor, a load like a recorder's); else it reads only the plant's 1 Hz diagnostics.
    """
    specs = [
        NodeSpec(
            "plant",
            {
                "mode": mode,
                "duration": duration,
                "qos": qos,
                "wait_for_subscribers": 2 + int(observer),
                **(plant_params or {}),
            },
        ),
        NodeSpec(
            "controller",
            {
                "controller": controller,
                "qos": qos,
                "sampling_aware": True,
                "wait_for_subscribers": 1,
                "use_sim_time": sim_time,
            },
        ),
        NodeSpec(
            "reference",
            {
                "type": "sine",
                "amplitude_mm": 5.0,
                "qos": qos,
                "wait_for_subscribers": 1 + int(observer),
                "use_sim_time": sim_time,
            },
        ),
    ]
    monitor = Monitor(qos, track=observer)
    plant_log = tempfile.TemporaryFile()  # noqa: SIM115 - read back after the run, closed in ``finally``
    quiet = subprocess.DEVNULL
    procs = {
        s.executable: subprocess.Popen(
            s.argv(), stderr=plant_log if s.executable == "plant" else quiet, stdout=quiet
        )
        for s in specs
    }
    try:
        deadline = time.monotonic() + 60
        while not (monitor.samples or monitor.started) and time.monotonic() < deadline:  # wait for the start
            if procs["plant"].poll() is not None:
                break
            time.sleep(0.01)
        seen_start = bool(monitor.samples or monitor.started)
        cpu0 = {name: cpu_seconds(p.pid) for name, p in procs.items()}
        cpu0["monitor (this process)"] = time.process_time()
        cpu = dict(cpu0)
        t0 = time.monotonic()
        while procs["plant"].poll() is None and time.monotonic() - t0 < duration * 20 + 60:
            time.sleep(0.05)
            for name, p in procs.items():
                if p.poll() is None:
                    cpu[name] = cpu_seconds(p.pid)
        cpu["monitor (this process)"] = time.process_time()
        time.sleep(0.3)
        stats = dict(monitor.plant_stats)
        if "samples" not in stats:  # diagnostics missed (discovered too late): the plant's last log line has them
            plant_log.seek(0)
            text = plant_log.read().decode(errors="replace")
            stats = stats_from_log(text)
        stats.update({f"controller_{k}": v for k, v in monitor.controller_stats.items()})
        # CPU over the run only if its start was seen (else the baseline was taken after it)
        return stats, {name: cpu[name] - cpu0[name] if seen_start else math.nan for name in cpu}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        monitor.close()
        plant_log.close()


DONE_LINE = re.compile(
    r"plant: done after (?P<samples>\d+) samples .*?: (?P<rate_hz>[\d.]+) Hz, missed (?P<missed>\d+), "
    r"late (?P<late>\d+), watchdog (?P<timeouts>\d+), latency p50/p99 (?P<latency_us_p50>[\w.]+)/"
    r"(?P<latency_us_p99>[\w.]+) µs, jitter p99 (?P<jitter_us_p99>[\w.]+) µs"
)


def stats_from_log(text: str) -> dict[str, str]:
    """The figures of the plant's final log line (what its last diagnostics also carry)."""
    matches = list(DONE_LINE.finditer(text))
    if not matches:
        return {}
    stats = matches[-1].groupdict()
    stats["wall_time"] = str(float(stats["samples"]) / float(stats["rate_hz"]))
    stats["answered"] = stats["samples"]
    return stats


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def f(stats: dict[str, str], key: str) -> float:
    try:
        return float(stats[key])
    except (KeyError, ValueError):
        return float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="realtime run length (s), default 60; 0 = none")
    ap.add_argument("--lockstep-duration", type=float, default=5.0, help="simulated s of each lockstep run")
    ap.add_argument("--lockstep-runs", type=int, default=1, help="lockstep runs of each kind (alternated)")
    ap.add_argument("--qos", nargs="+", default=["reliable", "best_effort"], choices=["reliable", "best_effort"])
    ap.add_argument("--controller", default="smc")
    ap.add_argument(
        "--observer",
        nargs="+",
        default=["none", "tracking"],
        choices=["none", "tracking"],
        help="runs without / with a 1 kHz observer (this process) subscribed to joint_states and reference",
    )
    ap.add_argument(
        "--plant-param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="extra plant parameter of the realtime runs, e.g. scheduler=thread (repeatable)",
    )
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    print(
        f"ballscrew_ros loop benchmark: {args.controller} (sampling-aware) on sine 5 mm, {os.cpu_count()} cores, "
        f"{load()}"
    )
    plant_params = dict(p.split("=", 1) for p in args.plant_param)
    runs = [(qos, obs) for obs in args.observer for qos in args.qos] if args.duration > 0 else []
    for qos, obs in runs:
        before = load()
        stats, cpu = run_graph(
            "realtime", args.duration, qos, args.controller, observer=obs == "tracking", plant_params=plant_params
        )
        wall = f(stats, "wall_time")
        lost = f(stats, "missed") + f(stats, "samples") - f(stats, "answered")
        print(f"\nrealtime {args.duration:g} s, qos {qos}, observer {obs} ({before} before, {load()} after)")
        samples = f(stats, "samples")
        print(f"  plant rate        {f(stats, 'rate_hz'):.1f} Hz ({samples:.0f} samples in {wall:.2f} s)")
        print(
            f"  period jitter µs  p50 {f(stats, 'jitter_us_p50'):.0f}  p99 {f(stats, 'jitter_us_p99'):.0f}  "
            f"max {f(stats, 'jitter_us_max'):.0f}"
        )
        print(
            f"  latency µs        p50 {f(stats, 'latency_us_p50'):.0f}  p99 {f(stats, 'latency_us_p99'):.0f}  "
            f"max {f(stats, 'latency_us_max'):.0f}"
        )
        print(
            f"  samples           lost {lost:.0f} (missed {f(stats, 'missed'):.0f}: no answer within the period; "
            f"never answered {f(stats, 'samples') - f(stats, 'answered'):.0f})  late {f(stats, 'late'):.0f}  "
            f"overruns {f(stats, 'overruns'):.0f}  watchdog {f(stats, 'timeouts'):.0f}  "
            f"skipped by the controller {f(stats, 'controller_skipped'):.0f}"
        )
        print("  CPU % of a core   " + "  ".join(f"{n} {100 * v / wall:.0f}" for n, v in cpu.items()))
    for _ in range(args.lockstep_runs):
        for sim_time, obs in ((s, o) for o in args.observer for s in (True, False)):
            before = load()
            stats, cpu = run_graph(
                "lockstep", args.lockstep_duration, "reliable", args.controller, sim_time, obs == "tracking"
            )
            n, wall = f(stats, "samples"), f(stats, "wall_time")
            print(
                f"\nlockstep {args.lockstep_duration:g} s simulated, use_sim_time {str(sim_time).lower()}, "
                f"observer {obs}: "
                f"{n / wall:.0f} steps/s ({n:.0f} steps in {wall:.2f} s; {before} before, {load()} after)"
            )
            print("  CPU µs per step   " + "  ".join(f"{k} {1e6 * v / n:.0f}" for k, v in cpu.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
