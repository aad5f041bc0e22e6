"""Benchmark of the README's own command, ``bringup``, beside its floors in the same run (prints figures).

    .venv/bin/python benchmarks/loop.py                          # 60 s realtime, then 20 s lockstep, one round
    .venv/bin/python benchmarks/loop.py --duration 60 --live     # realtime also with --live and a client
    .venv/bin/python benchmarks/loop.py --duration 0 --rounds 3  # lockstep only, three rounds
    .venv/bin/python benchmarks/loop.py -- --controller fsmc     # arguments after -- go to bringup

Each arm is ``python -m ballscrew_ros bringup … --json`` exactly as a user runs it (its graph, manager and monitor;
realtime at its default SCHED_FIFO 50, lockstep at normal scheduling), then its floor for the same time:
- realtime: ``dds_floor.py``'s bare rclpy ping-pong at 1 kHz (raw CDR JointState, the nodes' QoS and executor,
  same priority): the loop's missed samples against the floor's, jitter p99 ≤ 100 µs, latency p99 < 1 ms,
  ≥ 999 Hz; with ``--live`` the same run again with the live node and a Foxglove client subscribed to everything;
  (and the same figures as ratios to the floor's own wake-up and round trip);
- lockstep: the flat-out ping-pong (one round trip per step, no work) just before and just after the run:
  bringup's steps per second as a ratio of the two floors' mean round trips per second (target ≥ 0.75; with
  ``--rounds`` also the median ratio).
CPU per node is user + system of each of bringup's children over its whole life (start-up included), from
/proc. ``--hogs N`` runs N busy loops at normal priority beside every arm and floor.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _live
import dds_floor

from ballscrew_ros.loop import idle_poll

TICK = os.sysconf("SC_CLK_TCK")
ROOT = Path(__file__).resolve().parents[1]


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (s); NaN once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError):
        return math.nan
    return (int(fields[11]) + int(fields[12])) / TICK


def children(pid: int) -> dict[int, str]:
    """The child processes of ``pid`` by their executable (``plant``, ``controller``, …)."""
    out = {}
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            for child in Path(f"/proc/{pid}/task/{task}/children").read_text().split():
                argv = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
                if b"ballscrew_ros" in argv[:3]:  # a node (before its exec, a child shows bringup's argv)
                    out[int(child)] = argv[argv.index(b"ballscrew_ros") + 1].decode()
    except (FileNotFoundError, ProcessLookupError, ValueError, IndexError):
        pass
    return out


def bringup(args: list[str], live: bool = False) -> dict[str, Any]:
    """One ``bringup … --json`` run: its summary, the CPU seconds of each node and (``live``) the messages a
    WebSocket client received."""
    cmd = [sys.executable, "-m", "ballscrew_ros", "bringup", *args, "--json"]
    if live:
        cmd += ["--live", "-p", "live:port=0"]
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True, cwd=ROOT)
        client = _live.Client(err) if live else None
        cpu: dict[int, tuple[str, float]] = {}
        done = threading.Event()

        def watch() -> None:
            while not done.wait(0.2):
                for pid, name in children(proc.pid).items():
                    c = cpu_seconds(pid)
                    if not math.isnan(c) and name != "bringup":
                        cpu[pid] = (name, c)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        out, _ = proc.communicate()
        done.set()
        watcher.join()
        received = client.close() if client is not None else None
        if proc.returncode != 0:
            err.seek(0)
            raise RuntimeError(f"bringup exited {proc.returncode}: {err.read().decode(errors='replace')[-2000:]}")
    summary = json.loads(out.strip().splitlines()[-1])
    summary["cpu"] = {name: round(c, 2) for name, c in sorted(cpu.values())}
    summary["live_received"] = received
    return summary


def num(d: dict[str, Any], key: str) -> float:
    v = d.get(key)
    return math.nan if v is None else float(v)


def mark(ok: bool) -> str:
    return "met" if ok else "NOT met"


def realtime_arm(extra: list[str], duration: float, live: bool) -> None:
    before = os.getloadavg()[0]
    s = bringup(["--duration", f"{duration:g}", *extra], live)
    p = s["plant"]
    floor = dds_floor.measure(duration, "reliable", 50)
    samples, missed = num(p, "samples"), num(p, "missed")
    lost = missed / samples if samples else math.nan
    fl = floor["lost_fraction"]
    rate, jitter, latency = num(p, "rate_hz"), num(p, "jitter_us_p99"), num(p, "latency_us_p99")
    what = " --live, a client subscribed (" + str(s["live_received"]) + " messages)" if live else ""
    print(f"\nrealtime: bringup --duration {duration:g}{what} {' '.join(extra)}  (load {before:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after)")  # fmt: skip
    print(f"  plant             {samples:.0f} samples at {rate:.1f} Hz; missed {missed:.0f} ({100 * lost:.2f} %), "
          f"late {num(p, 'late'):.0f}, watchdog {num(p, 'timeouts'):.0f}")  # fmt: skip
    print(f"  jitter µs         p50 {num(p, 'jitter_us_p50'):.0f}  p99 {jitter:.0f}  "
          f"max {num(p, 'jitter_us_max'):.0f}")  # fmt: skip
    print(f"  latency µs        p50 {num(p, 'latency_us_p50'):.0f}  p99 {latency:.0f}  "
          f"max {num(p, 'latency_us_max'):.0f}")  # fmt: skip
    print(f"  CPU s per node    {s['cpu']}")
    print("  floor (bare rclpy ping-pong at 1 kHz, SCHED_FIFO 50, same time)\n" + "\n".join(
        dds_floor.report(floor, indent="    ")))  # fmt: skip
    bound = 1.5 * fl + 0.0005
    print(f"  targets           ≥ 999 Hz: {mark(rate >= 999.0)}   missed {100 * lost:.2f} % ≤ 1.5 × floor "
          f"{100 * fl:.2f} % + 0.05 % = {100 * bound:.2f} %: {mark(lost <= bound)}   jitter p99 ≤ 100 µs: "
          f"{mark(jitter <= 100.0)}   latency p99 < 1 ms: {mark(latency < 1000.0)}")  # fmt: skip
    # the same figures against what the box itself does in this run: a loop cannot wake more punctually than a bare
    # thread of the floor, nor answer faster than its bare round trip
    print(f"  against the floor jitter p99 {jitter:.0f} µs vs its wake-up p99 {floor['late_p99']:.0f} µs "
          f"({jitter / floor['late_p99']:.2f}×); latency p99 {latency:.0f} µs vs its round trip p99 "
          f"{floor['rtt_p99']:.0f} µs ({latency / floor['rtt_p99']:.2f}×)")  # fmt: skip


def lockstep_arm(extra: list[str], duration: float) -> float:
    """One lockstep bringup between two floors of as many round trips (this box's speed drifts by tens of % within
    a minute, so the floor brackets the run); bringup's steps per second over the floors' mean, returned."""
    before = os.getloadavg()[0]
    n = round(duration * 1000)
    floors = [dds_floor.with_echo("reliable", 0, False, lambda: dds_floor.flat_out(n, "reliable"))[0]]
    s = bringup(["--mode", "lockstep", "--duration", f"{duration:g}", *extra])
    floors.append(dds_floor.with_echo("reliable", 0, False, lambda: dds_floor.flat_out(n, "reliable"))[0])
    steps = num(s["plant"], "rate_hz")  # samples per second of the run (the plant's ticks over its wall time)
    floor = [f["round_trips_per_s"] for f in floors]
    ratio = steps / statistics.mean(floor)
    print(f"\nlockstep: bringup --mode lockstep --duration {duration:g} {' '.join(extra)}  (load {before:.2f} "
          f"before, {os.getloadavg()[0]:.2f} after)")  # fmt: skip
    print(
        f"  bringup           {steps:.0f} steps/s ({num(s['plant'], 'samples'):.0f} steps); tracking max |e| "
        f"{num(s['controller'], 'error_max_um'):.3f} µm, final {num(s['controller'], 'error_final_um'):+.3f} µm"
    )
    print(f"  CPU s per node    {s['cpu']}")
    print(f"  floor             flat-out ping-pong {floor[0]:.0f} round trips/s before, {floor[1]:.0f} after "
          f"({n} each)")  # fmt: skip
    print(f"  target            {ratio:.2f} × the floor ≥ 0.75: {mark(ratio >= 0.75)}")
    return ratio


def main(argv: list[str] | None = None) -> int:
    raw = list(sys.argv[1:] if argv is None else argv)
    extra = raw[raw.index("--") + 1 :] if "--" in raw else []
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="realtime run length (s), default 60; 0 = none")
    ap.add_argument("--lockstep-duration", type=float, default=20.0, help="simulated s of lockstep (0 = none)")
    ap.add_argument("--rounds", type=int, default=1, help="rounds of every arm (alternated)")
    ap.add_argument("--live", action="store_true", help="the realtime arm again with --live and a client")
    ap.add_argument("--hogs", type=int, default=0, help="busy loops at normal priority beside every arm")
    args = ap.parse_args(raw[: raw.index("--")] if "--" in raw else raw)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    print(f"ballscrew_ros loop benchmark: bringup as the README runs it, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}, hogs {args.hogs}")  # fmt: skip
    ratios = []
    with idle_poll.busy_loops(args.hogs, "OTHER"):
        for _ in range(args.rounds):
            if args.duration > 0:
                for live in (False, True) if args.live else (False,):
                    realtime_arm(extra, args.duration, live)
            if args.lockstep_duration > 0:
                ratios.append(lockstep_arm(extra, args.lockstep_duration))
    if len(ratios) > 1:
        median = statistics.median(ratios)
        each = ", ".join(f"{r:.2f}" for r in ratios)
        print(f"\nlockstep over {len(ratios)} rounds: median {median:.2f} × the floor ({each}) ≥ 0.75: "
              f"{mark(median >= 0.75)}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
