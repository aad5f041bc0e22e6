"""Benchmark of the ROS loop: plant, controller, reference as processes over real DDS (prints figures).

    .venv/bin/python benchmarks/loop.py                     # 60 s realtime (reliable, then best-effort) + lockstep
    .venv/bin/python benchmarks/loop.py --duration 10 --qos reliable --lockstep-duration 2

Realtime: achieved plant rate, period jitter p50/p99/max (µs late against the 1 kHz schedule), state → command
latency p50/p99/max (plant publishes state k → plant receives the command stamped t_k), missed samples (no
answer within the period), late answers, watchdog ticks, CPU per process (% of one core, from /proc).
Lockstep: simulated steps per wall second. Targets (issue 4): ≥ 995 Hz, 0 lost, p99 < 1 ms; ≥ 2,000 steps/s.
The machine is shared: compare figures measured in one run.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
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


def run_graph(mode: str, duration: float, qos: str, controller: str) -> tuple[dict[str, str], dict[str, float]]:
    """One run; the plant's final diagnostics and the CPU % (of one core) of each process."""
    specs = [
        NodeSpec("plant", {"mode": mode, "duration": duration, "qos": qos, "wait_for_subscribers": 3}),
        NodeSpec("controller", {"controller": controller, "qos": qos, "sampling_aware": True}),
        NodeSpec("reference", {"type": "sine", "amplitude_mm": 5.0, "qos": qos}),
    ]
    monitor = Monitor(qos)
    procs = {s.executable: subprocess.Popen(s.argv(), stderr=subprocess.DEVNULL) for s in specs}
    try:
        deadline = time.monotonic() + 30
        while not monitor.samples and time.monotonic() < deadline:  # wait for the start
            time.sleep(0.01)
        t0 = time.monotonic()
        cpu0 = {name: cpu_seconds(p.pid) for name, p in procs.items()}
        cpu0["monitor (this process)"] = time.process_time()
        cpu = {}
        while procs["plant"].poll() is None and time.monotonic() - t0 < duration * 20 + 60:
            time.sleep(0.05)
            for name, p in procs.items():
                if p.poll() is None:
                    cpu[name] = cpu_seconds(p.pid)
        wall = time.monotonic() - t0
        cpu["monitor (this process)"] = time.process_time()
        time.sleep(0.3)
        stats = dict(monitor.plant_stats)
        return stats, {name: 100.0 * (cpu[name] - cpu0[name]) / wall for name in cpu}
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


def f(stats: dict[str, str], key: str) -> float:
    try:
        return float(stats[key])
    except (KeyError, ValueError):
        return float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="realtime run length (s), default 60")
    ap.add_argument("--lockstep-duration", type=float, default=5.0, help="simulated s of the lockstep run")
    ap.add_argument("--qos", nargs="+", default=["reliable", "best_effort"], choices=["reliable", "best_effort"])
    ap.add_argument("--controller", default="smc")
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    print(
        f"ballscrew_ros loop benchmark: {args.controller} (sampling-aware) on sine 5 mm, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}"
    )
    for qos in args.qos:
        stats, cpu = run_graph("realtime", args.duration, qos, args.controller)
        print(f"\nrealtime {args.duration:g} s, qos {qos}")
        print(f"  plant rate        {f(stats, 'rate_hz'):.1f} Hz ({f(stats, 'samples'):.0f} samples)")
        print(
            f"  period jitter µs  p50 {f(stats, 'jitter_us_p50'):.0f}  p99 {f(stats, 'jitter_us_p99'):.0f}  "
            f"max {f(stats, 'jitter_us_max'):.0f}"
        )
        print(
            f"  latency µs        p50 {f(stats, 'latency_us_p50'):.0f}  p99 {f(stats, 'latency_us_p99'):.0f}  "
            f"max {f(stats, 'latency_us_max'):.0f}"
        )
        print(
            f"  samples           missed {f(stats, 'missed'):.0f}  late {f(stats, 'late'):.0f}  "
            f"never answered {f(stats, 'samples') - f(stats, 'answered'):.0f}  watchdog {f(stats, 'timeouts'):.0f}"
        )
        print("  CPU % of a core   " + "  ".join(f"{n} {v:.0f}" for n, v in cpu.items()))
    stats, cpu = run_graph("lockstep", args.lockstep_duration, "reliable", args.controller)
    steps = f(stats, "samples") / f(stats, "wall_time")
    print(
        f"\nlockstep {args.lockstep_duration:g} s simulated: {steps:.0f} steps/s "
        f"({f(stats, 'samples'):.0f} steps in {f(stats, 'wall_time'):.2f} s)"
    )
    print("  CPU % of a core   " + "  ".join(f"{n} {v:.0f}" for n, v in cpu.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
