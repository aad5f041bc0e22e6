"""Benchmark of the ROS loop: plant, controller, reference as processes over real DDS (prints figures).

    .venv/bin/python benchmarks/loop.py                     # 60 s realtime (reliable, best-effort; without and
                                                            # with a 1 kHz observer), each + its floor; lockstep
    .venv/bin/python benchmarks/loop.py --duration 60 --qos reliable --observer none --priority 0 50  # A/B
    .venv/bin/python benchmarks/loop.py --duration 60 --qos reliable --observer none --hogs 2        # loaded
    .venv/bin/python benchmarks/loop.py --duration 0 --lockstep-runs 3   # lockstep only, with / without sim time
    .venv/bin/python benchmarks/loop.py --duration 60 --qos reliable --observer none --live   # live view cost

Every run is done once per ``--priority`` value (default 50), passed as ``thread_priority`` to plant, controller
and reference: SCHED_FIFO at that priority for every thread of each process, 0 = normal scheduling (refused
without CAP_SYS_NICE; the scheduling each node got is printed from its diagnostics).

Realtime: achieved plant rate, period jitter p50/p99/max (µs late against the 1 kHz schedule), state → command
latency p50/p99/max (plant publishes state k → plant receives the command stamped t_k), lost samples (the
plant's ``missed``: no answer within the period, never answered included), late answers, watchdog ticks, CPU
per process (% of one core, from /proc), GC (count and longest cyclic-GC pause of plant and controller).
``--live`` runs each case twice: without, then with the ``live`` node (doc/live.md) and a WebSocket client
subscribed to every channel it serves (this process; the messages it received are printed).
``--hogs N`` runs N busy-looping processes at normal priority during each realtime run and its floor run.
Floor (``--no-floor`` to skip): right after each realtime run, ``dds_floor.py``'s bare rclpy ping-pong for the
same duration, at the same priority and hogs; the loop's lost fraction is compared with the floor's missed one.
Lockstep: simulated steps per wall second and CPU µs per step of each process, with controller and reference on
sim time (``use_sim_time`` true, their default: the plant publishes /clock at ``clock_rate_hz``, default 100 Hz,
not every sample) and without (``use_sim_time`` false); the value is passed explicitly either way.
Targets (issue 11): realtime 60 s idle ≥ 999 Hz, latency p99 < 1 ms, lost ≤ 1.5× the floor's; with 2 hogs
≥ 995 Hz, lost ≤ 1 %; lockstep ≥ 4,000 steps/s with sim time on. The machine is shared: the load average is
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

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _live
import dds_floor

from ballscrew_ros.graph.monitor import Monitor
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import realtime

TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s); NaN once it is gone (reaped by a ``poll()``)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return math.nan
    return (int(fields[11]) + int(fields[12])) / TICK


def run_graph(
    mode: str,
    duration: float,
    qos: str,
    controller: str,
    sim_time: bool = False,
    observer: bool = False,
    plant_params: dict[str, str] | None = None,
    priority: int = 50,
    live: bool = False,
) -> tuple[dict[str, str], dict[str, float]]:
    """One run; the plant's final diagnostics and the CPU seconds of each process over the run.

    ``priority``: ``thread_priority`` of plant, controller and reference (SCHED_FIFO priority, 0 = normal).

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
                "thread_priority": priority,
                **(plant_params or {}),
            },
        ),
        NodeSpec(
            "controller",
            {
                "controller": controller,
                "qos": qos,
                "sampling_aware": True,
                "use_sim_time": sim_time,
                "thread_priority": priority,
            },
        ),
        NodeSpec(
            "reference",
            {
                "type": "sine",
                "amplitude_mm": 5.0,
                "qos": qos,
                "use_sim_time": sim_time,
                "thread_priority": priority,
            },
        ),
    ]
    specs += [_live.NODE] if live else []
    listeners = _live.LISTENS if live else ()
    specs = GraphSpec(tuple(specs), monitored=("",) if observer else (), listeners=listeners).gated()  # gates
    monitor = Monitor(qos, track=observer)
    plant_log = tempfile.TemporaryFile()  # noqa: SIM115 - read back after the run, closed in ``finally``
    quiet = subprocess.DEVNULL
    live_log = tempfile.TemporaryFile()  # noqa: SIM115 - the live node's URL; closed in ``finally``
    logs = {"plant": plant_log, "live": live_log}
    procs = {
        s.executable: subprocess.Popen(s.argv(), stderr=logs.get(s.executable, quiet), stdout=quiet) for s in specs
    }
    client = _live.Client(live_log) if live else None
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
                c = cpu_seconds(p.pid) if p.poll() is None else math.nan
                if not math.isnan(c):
                    cpu[name] = c
        cpu["monitor (this process)"] = time.process_time()
        time.sleep(0.3)
        stats = dict(monitor.plant_stats)
        if "samples" not in stats:  # diagnostics missed (discovered too late): the plant's last log line has them
            plant_log.seek(0)
            text = plant_log.read().decode(errors="replace")
            stats = stats_from_log(text)
        stats.update({f"controller_{k}": v for k, v in monitor.controller_stats.items()})
        stats["per_second"] = per_second(monitor.plant_history)
        stats["live_received"] = str(client.close()) if client is not None else "n/a"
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
        live_log.close()


def per_second(history: list[dict[str, str]]) -> str:
    """How the run's losses and overruns spread over its seconds (from the plant's 1 Hz diagnostics): a steady
    loss shows in most seconds, a stall of the host in one or two."""
    rows = [(f(h, "samples"), f(h, "missed"), f(h, "overruns")) for h in history if f(h, "samples") > 0]
    if len(rows) < 3:
        return "n/a"
    d = np.diff(np.array(rows), axis=0)
    d = d[d[:, 0] > 0]
    lost = d[:, 1] / d[:, 0]
    worst = int(np.argmax(d[:, 1]))
    return (
        f"{len(d)} s: lost per second p50 {100 * np.median(lost):.2f} %, worst {100 * lost[worst]:.2f} % "
        f"({d[worst, 1]:.0f}); seconds with an overrun {int((d[:, 2] > 0).sum())}, most in one {d[:, 2].max():.0f}"
    )


DONE_LINE = re.compile(
    r"plant: done after (?P<samples>\d+) samples .*?: (?P<rate_hz>[\d.]+) Hz, missed (?P<missed>\d+), "
    r"late (?P<late>\d+), watchdog (?P<timeouts>\d+), latency p50/p99 (?P<latency_us_p50>[\w.]+)/"
    r"(?P<latency_us_p99>[\w.]+) µs, jitter p99 (?P<jitter_us_p99>[\w.]+) µs"
    r"(?:; GC (?P<gc_collections>\d+) collections, longest (?P<gc_longest_us>[\w.]+) µs)?"
)


def stats_from_log(text: str) -> dict[str, str]:
    """The figures of the plant's final log line (what its last diagnostics also carry)."""
    matches = list(DONE_LINE.finditer(text))
    if not matches:
        return {}
    stats = {k: v for k, v in matches[-1].groupdict().items() if v is not None}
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


def sval(stats: dict[str, str], key: str) -> str:
    """A string value of the diagnostics (the plant sends repr()s, the controller str()s)."""
    return stats.get(key, "n/a").strip("'\"")


def mark(ok: bool | None) -> str:
    return "n/a" if ok is None else ("met" if ok else "NOT met")


def realtime_extras(stats: dict[str, str]) -> list[str]:
    """The scheduling each node got and its GC figures, from the diagnostics (n/a when they were missed)."""
    return [
        f"  scheduling        plant {sval(stats, 'scheduling')} priority {sval(stats, 'priority')}  "
        f"controller {sval(stats, 'controller_scheduling')} priority {sval(stats, 'controller_priority')}",
        f"  GC                plant {f(stats, 'gc_collections'):.0f} collections, longest "
        f"{f(stats, 'gc_longest_us'):.0f} µs  controller {f(stats, 'controller_gc_collections'):.0f} collections, "
        f"longest {f(stats, 'controller_gc_longest_us'):.0f} µs",
    ]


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
    ap.add_argument(
        "--priority",
        type=int,
        nargs="+",
        default=[50],
        metavar="P",
        help="thread_priority of plant, controller, reference: each run once per value (0 = normal; default 50)",
    )
    ap.add_argument("--live", action="store_true", help="each run without, then with the live node and a client")
    ap.add_argument("--hogs", type=int, default=0, help="CPU-hog processes during each run (and floor run)")
    ap.add_argument(
        "--idle-pollers",
        type=int,
        default=0,
        help="SCHED_IDLE busy loops during each run (and floor run): the CPUs never halt (idle=poll from "
        "user space), which takes the VM's wake-up from halt off the loop",
    )
    ap.add_argument(
        "--floor",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="after each realtime run, dds_floor.py's ping-pong for the same time, priority and hogs",
    )
    args = ap.parse_args(argv)
    for p in args.priority:
        if not 0 <= p <= 99:
            ap.error(f"--priority must be 0-99, got {p}")
    if args.hogs < 0 or args.idle_pollers < 0:
        ap.error("--hogs and --idle-pollers must be >= 0")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    print(
        f"ballscrew_ros loop benchmark: {args.controller} (sampling-aware) on sine 5 mm, {os.cpu_count()} cores, "
        f"{load()}"
    )
    plant_params = dict(p.split("=", 1) for p in args.plant_param)
    lives = (False, True) if args.live else (False,)
    runs = [(q, o, p, lv) for o in args.observer for q in args.qos for p in args.priority for lv in lives]
    for qos, obs, prio, live in runs if args.duration > 0 else []:
        with realtime.busy_loops(args.hogs, "OTHER"), realtime.busy_loops(args.idle_pollers):
            before = load()
            stats, cpu = run_graph(
                "realtime",
                args.duration,
                qos,
                args.controller,
                observer=obs == "tracking",
                plant_params=plant_params,
                priority=prio,
                live=live,
            )
            after = load()
            wall = f(stats, "wall_time")
            samples = f(stats, "samples")
            lost = f(stats, "missed")  # every period without an on-time answer, never answered included
            never = samples - f(stats, "answered")
            lost_frac = lost / samples if samples > 0 else math.nan
            print(
                f"\nrealtime {args.duration:g} s, qos {qos}, observer {obs}, priority {prio}, hogs {args.hogs}, "
                f"live {'node + client (' + stats['live_received'] + ' messages received)' if live else 'none'}, "
                f"idle pollers {args.idle_pollers} "
                f"({before} before, {after} after)"
            )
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
                f"  samples           lost {lost:.0f} ({100 * lost_frac:.2f} %: no answer within the period, "
                f"never answered {never:.0f} included)  late {f(stats, 'late'):.0f}  "
                f"overruns {f(stats, 'overruns'):.0f}  watchdog {f(stats, 'timeouts'):.0f}  "
                f"skipped by the controller {f(stats, 'controller_skipped'):.0f}"
            )
            print(f"  spread            {stats.get('per_second', 'n/a')}")
            print("  CPU % of a core   " + "  ".join(f"{n} {100 * v / wall:.0f}" for n, v in cpu.items()))
            print("\n".join(realtime_extras(stats)))
            floor = None
            if args.floor:
                before = load()
                floor = dds_floor.measure(args.duration, qos, prio)
                print(
                    f"  floor (bare rclpy ping-pong, same priority and hogs; {before} before, {load()} after)\n"
                    + "\n".join(dds_floor.report(floor, indent="    "))
                )
        rate, p99 = f(stats, "rate_hz"), f(stats, "latency_us_p99")
        ratio = math.nan
        if floor is not None:
            fl = floor["lost_fraction"]
            ratio = lost_frac / fl if fl > 0 else (0.0 if lost_frac == 0 else math.inf)
            print(
                f"  loop vs floor     loop lost {lost:.0f} ({100 * lost_frac:.2f} %)  floor missed "
                f"{floor['missed']} ({100 * fl:.2f} %)  ratio {ratio:.2f}"
            )
        within_floor = None if math.isnan(ratio) or math.isnan(lost_frac) else ratio <= 1.5
        ok_rate = None if math.isnan(rate) else rate >= (995.0 if args.hogs else 999.0)
        if args.hogs:
            ok_lost = None if math.isnan(lost_frac) else lost_frac <= 0.01
            print(f"  targets (hogs)    ≥ 995 Hz: {mark(ok_rate)}  lost ≤ 1 %: {mark(ok_lost)}")
        else:
            ok_p99 = None if math.isnan(p99) else p99 < 1000.0
            print(
                f"  targets (60 s idle)  ≥ 999 Hz: {mark(ok_rate)}  latency p99 < 1 ms: {mark(ok_p99)}  "
                f"lost ≤ 1.5× floor: {mark(within_floor)}"
            )
    lockstep = [(s, o, p, lv) for o in args.observer for s in (True, False) for p in args.priority for lv in lives]
    for _ in range(args.lockstep_runs):
        for sim_time, obs, prio, live in lockstep:
            before = load()
            with realtime.busy_loops(args.hogs, "OTHER"), realtime.busy_loops(args.idle_pollers):
                stats, cpu = run_graph(
                    "lockstep",
                    args.lockstep_duration,
                    "reliable",
                    args.controller,
                    sim_time,
                    obs == "tracking",
                    priority=prio,
                    live=live,
                )
            n, wall = f(stats, "samples"), f(stats, "wall_time")
            target = f"  (target ≥ 4,000: {mark(n / wall >= 4000 if wall > 0 else None)})" if sim_time else ""
            print(
                f"\nlockstep {args.lockstep_duration:g} s simulated, use_sim_time {str(sim_time).lower()}, "
                f"observer {obs}, priority {prio}, hogs {args.hogs}, idle pollers {args.idle_pollers}, "
                f"live {'node + client (' + stats['live_received'] + ' messages received)' if live else 'none'}: "
                f"{n / wall:.0f} steps/s ({n:.0f} steps in {wall:.2f} s; {before} before, {load()} after){target}"
            )
            print("  CPU µs per step   " + "  ".join(f"{k} {1e6 * v / n:.0f}" for k, v in cpu.items()))
            print("\n".join(realtime_extras(stats)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
