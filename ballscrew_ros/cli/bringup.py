"""``bringup``: plant, controller and reference as separate processes (like the launch file), plus a summary.

``python -m ballscrew_ros bringup --controller fsmc --duration 5 [--record DIR] [--live]`` starts the graph of
:func:`graph` (start gates derived from it) and watches the run from an in-process monitor of the nodes'
``/diagnostics``: the tracking error is the controller's (:class:`~ballscrew_ros.wire.tracking.TrackingError`),
so no 1 kHz stream leaves the graph for it and this process runs at normal priority. It forwards Ctrl-C / SIGTERM
to the children, stops them when the plant has simulated ``--duration`` seconds (a recorder first, so it drains),
and prints a one-screen summary (``--quiet``, or ``--ros-args --log-level warn``: only the nodes' warnings and
errors before it). Exit code 0 only if every node ran and stopped cleanly; 128 + the signal if one cut the run
short.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from ballscrew_ros.bag.plan import unwritable
from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.cli.simulate import AXIS_HELP
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import idle_poll, realtime
from ballscrew_ros.wire.dds import use_profile

PARAM_HELP = "a ROS parameter of one node, e.g. controller:sampling_aware=true (repeatable)"
IDLE_POLL_HELP = ("keep every CPU from halting (a SCHED_IDLE busy loop per CPU, as idle=poll): on a VM it takes "
                  "the vCPU wake-up off the loop's latency")  # fmt: skip


QUIET_HELP = "only the nodes' warnings and errors, then the summary (as --ros-args --log-level warn)"
ROS_ARGS_HELP = (
    "ROS arguments: --ros-args --log-level LEVEL (or NAME:=LEVEL, repeatable), for every node it starts"
)
LOG_LEVELS = ("debug", "info", "warn", "warning", "error", "fatal", "unset")
"""The severities rcutils takes after ``--log-level`` (any case), alone or as ``NAME:=LEVEL``."""


def split_ros_args(ap: argparse.ArgumentParser, argv: list[str]) -> tuple[list[str], tuple[str, ...]]:
    """bringup's own arguments and the ``--log-level`` values of its ``--ros-args`` sections (each up to ``--``
    or the end), passed to every node it starts; any other ROS argument is refused (``ap.error``): the nodes'
    parameters are ``-p NODE:NAME=VALUE``."""
    own: list[str] = []
    levels: list[str] = []
    ros = False
    it = iter(argv)
    for arg in it:
        if arg == "--ros-args":
            ros = True
        elif ros and arg == "--":
            ros = False
        elif not ros:
            own.append(arg)
        elif arg != "--log-level":
            ap.error(f"after --ros-args bringup takes only --log-level LEVEL, got {arg!r} (a node's parameter: "
                     f"-p NODE:NAME=VALUE)")  # fmt: skip
        else:
            level = next(it, None)
            if level is None:
                ap.error("--log-level needs a LEVEL (or NAME:=LEVEL)")
            if level.rsplit(":=", 1)[-1].lower() not in LOG_LEVELS:
                ap.error(f"--log-level: expected LEVEL or NAME:=LEVEL with LEVEL one of {', '.join(LOG_LEVELS)}, "
                         f"got {level!r}")  # fmt: skip
            levels.append(level)
    return own, tuple(levels)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog="ballscrew_ros bringup",
        description=__doc__.splitlines()[0],
        epilog=ROS_ARGS_HELP,
    )
    ap.add_argument("--controller", default="smc", help="smc | csmc | fsmc (default smc)")
    ap.add_argument("--reference", default="step", help="reference type: step | sine | trapezoid (default step)")
    ap.add_argument("--amplitude-mm", type=checks.travel_mm, default=1.0, help="reference amplitude, mm of travel")
    ap.add_argument("--frequency-hz", type=float, default=1.0 / (2.0 * math.pi), help="sine frequency (Hz)")
    ap.add_argument("--plateaus-mm-s", type=_numbers, default=(1.0, -1.0), metavar="V,V",
                    help="trapezoid: plateau speeds, mm/s of travel, comma-separated (default 1,-1)")  # fmt: skip
    ap.add_argument("--plateau-durations", type=_numbers, default=(1.0,), metavar="S,S",
                    help="trapezoid: each plateau's hold (s; one for all, or one each; default 1)")  # fmt: skip
    ap.add_argument("--ramp-time", type=float, default=0.05, help="trapezoid: S-curve ramp time (s, default 0.05)")
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds (default 5)")
    ap.add_argument("--mode", default="realtime", choices=("realtime", "lockstep"))
    ap.add_argument("--qos", default="reliable", choices=("reliable", "best_effort"))
    ap.add_argument("--hold", default="arrival", choices=("arrival", "tick"), help="realtime command hold")
    ap.add_argument("--record", type=Path, metavar="DIR", help="record the run from its first sample to this bag")
    ap.add_argument("--live", action="store_true", help="serve the run on a Foxglove WebSocket (doc/live.md)")
    ap.add_argument("-p", "--param", action="append", default=[], metavar="NODE:NAME=VALUE", help=PARAM_HELP)
    ap.add_argument("--params-file", action="append", default=[], type=Path, metavar="FILE",
                    help="a ROS 2 params YAML (NODE: {ros__parameters: {...}}, e.g. tune's) for the nodes "
                         "it names; -p has the last word")  # fmt: skip
    ap.add_argument("--axis", type=checks.axis_file, metavar="FILE",
                    help=AXIS_HELP + "; the plant's axis:=FILE, the others' lead l_p")  # fmt: skip
    realtime.Policy.add_arguments(ap, "every node; default 50 in realtime, 0 in lockstep")
    ap.add_argument("--idle-poll", action="store_true", help=IDLE_POLL_HELP)
    ap.add_argument("--json", action="store_true", help="print the summary as one JSON object (null: no figure)")
    ap.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    own, levels = split_ros_args(ap, list(sys.argv[1:] if argv is None else argv))
    args = ap.parse_args(own)
    args.log_levels = ("warn", *levels) if args.quiet else levels  # a --log-level given too has the last word
    args.policy = realtime.Policy.from_arguments(
        ap, args, realtime.default_priority() if args.mode == "realtime" else 0
    )
    if not (math.isfinite(args.duration) and args.duration > 0):
        ap.error(f"--duration must be > 0, got {args.duration}")
    if args.record is not None and args.record.exists():
        ap.error(f"--record {args.record} exists already; a bag is never overwritten")
    if args.record is not None and (problem := unwritable(args.record)):
        ap.error(f"--record {args.record}: {problem}")
    return args


def _numbers(text: str) -> tuple[float, ...]:
    """A comma-separated list of finite numbers (argparse type)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def _ros_list(values: tuple[float, ...]) -> str:
    """``[1.0, 2.5e-05]``: a float list as ``-p NAME:=VALUE`` spells it for rcl (each float with a dot)."""
    return "[" + ", ".join(f"{v:.17g}" if "." in f"{v:.17g}" else f"{v:.1f}" for v in values) + "]"


def graph(args: argparse.Namespace) -> GraphSpec:
    """The processes of the run (this process's monitor reads only ``/diagnostics``; no start gate waits on it)."""
    common = {"qos": args.qos, **args.policy.parameters()}
    sine = {"frequency_hz": args.frequency_hz} if args.reference == "sine" else {}
    ref = {"type": args.reference, "amplitude_mm": args.amplitude_mm, **sine}
    if args.reference == "trapezoid":  # -p lists as rcl reads them: floats with a dot
        ref.update(plateau_speeds_mm_s=_ros_list(args.plateaus_mm_s), ramp_time=args.ramp_time,
                   plateau_durations=_ros_list(args.plateau_durations))  # fmt: skip
    # the axis file (checked at parsing): the plant's axis, and its lead for the reference's mm and the law's µm
    axis = {} if args.axis is None else {"axis": str(args.axis)}
    nodes = [
        NodeSpec("plant", {"mode": args.mode, "duration": args.duration, "hold": args.hold, **common, **axis}),
        NodeSpec("controller", {"controller": args.controller, **common, **axis}),
        NodeSpec("reference", {**ref, **common, **axis}),
    ]
    if args.live:  # a viewer: it never gates the start (-p live:port=... to move it)
        nodes.append(NodeSpec("live"))
    if args.record is not None:
        priority = ("--thread-priority", str(args.thread_priority))
        nodes.append(NodeSpec("recorder", args=("-o", str(args.record), "--gate", *priority), gate=True))
    return GraphSpec(tuple(nodes))


def file_params(spec: GraphSpec, files: list[Path]) -> GraphSpec:
    """``spec`` with the parameters of params ``files`` applied to the nodes whose name their node keys give
    (``controller``, ``/controller``, ``/**``); ValueError (one line) for a file that cannot be read."""
    import yaml

    from ballscrew_ros.nodes.params_file import read_params_file

    nodes = list(spec.nodes)
    for path in files:
        read_params_file(path)  # its one-line refusals
        for key, value in yaml.safe_load(path.read_text(encoding="utf-8")).items():
            values = value.get("ros__parameters") if isinstance(value, dict) else None
            if not isinstance(values, dict):
                continue
            name = str(key).strip("/")
            nodes = [replace(n, params={**n.params, **values}) if name in (n.executable, "**") else n
                     for n in nodes]  # fmt: skip
    return replace(spec, nodes=tuple(nodes))


def overrides(spec: GraphSpec, items: list[str]) -> tuple[NodeSpec, ...]:
    """The gated nodes of ``spec`` with the ``-p NODE:NAME=VALUE`` parameters applied last."""
    nodes = {n.label: n for n in spec.processes()}
    for item in items:
        try:
            exe, rest = item.split(":", 1)
            name, value = rest.split("=", 1)
            node = nodes[exe]
        except (ValueError, KeyError):
            raise SystemExit(
                f"bad --param {item!r}: expected NODE:NAME=VALUE with NODE in {sorted(nodes)}"
            ) from None
        nodes[exe] = replace(node, params={**node.params, name: value})
    return tuple(nodes.values())


def run(args: argparse.Namespace) -> int:
    """Start the processes, supervise until the plant is done, a node dies or a signal comes; stop all; report."""
    from ballscrew_ros.graph.domain import hold_graph
    from ballscrew_ros.graph.monitor import Monitor, summary, summary_data
    from ballscrew_ros.graph.supervisor import STOP_TIMEOUT, Supervisor
    from ballscrew_ros.nodes.parameters import check_graph
    from ballscrew_ros.nodes.spin import StopFlag

    try:
        spec = file_params(graph(args), args.params_file)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    nodes = tuple(replace(n, log_levels=args.log_levels) for n in overrides(spec, args.param))
    why = check_graph(nodes)  # before any process starts: one line, nothing half started
    if why is not None:
        print(f"error: {why}", file=sys.stderr)
        return 2
    stop = StopFlag()  # lock-free: set from the signal handler (a threading.Event there can deadlock)

    def on_signal(signum: int, _frame: Any) -> None:
        stop.set(signum)

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    # the DDS profile of this process (its monitor) and of the nodes: a lockstep run's writers heartbeat fast, so
    # its last samples are acknowledged at once; a realtime run keeps the default (wire.dds.HEARTBEAT_PERIOD)
    use_profile(os.environ, heartbeat=args.mode == "lockstep")
    # the summary's figures come from the nodes' /diagnostics (the controller keeps the tracking error), so this
    # process follows no 1 kHz stream and stays at normal priority, off the loop's real-time CPUs
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    held = hold_graph(domain)  # this host's other bringups, even one started at the same moment
    monitor = Monitor(args.qos, track=False)
    t0 = time.monotonic()
    try:
        # and any plant already in the domain and namespace (another host's too): two graphs wreck each other
        other = held if isinstance(held, str) else monitor.another_plant()
        if other is not None:
            print(f"error: another graph runs here: {other} has a plant on ROS_DOMAIN_ID {domain}, namespace "
                  f"/; stop it or set another ROS_DOMAIN_ID", file=sys.stderr)  # fmt: skip
            return 2
        t0 = time.monotonic()
        with Supervisor() as sup:
            for n in nodes:
                sup.start(n, os.environ)
            died = sup.watch(["plant"], stop=stop)
            wall = time.monotonic() - t0
            finished = sup.procs["plant"].poll() == 0  # the plant ended its run by itself
            if sup.procs["plant"].poll() not in (None, 0):
                died.append("plant")
            monitor.settle()  # the plant's final diagnostics
            first = sup.labels("recorder")  # a recorder drains while the others can still resend
            others = [n for n in reversed(sup.procs) if n not in first]
            codes = {**sup.stop(first, 60.0), **sup.stop(others, STOP_TIMEOUT)}
            exits = {n: codes[n] for n in sup.procs}
            died += [f"{n} (killed)" for n in sup.killed]
            died += [n for n, code in exits.items() if code != 0 and n not in died]
        settled = monitor.settle(samples=True)  # the stopped nodes' final statuses
        if args.json:
            print(to_json(summary_data(args, settled, exits, wall)))  # a non-finite figure is null
        else:
            print(summary(args, settled, exits, wall))
        if died:
            print(f"  FAILED: {', '.join(dict.fromkeys(died))}", file=sys.stderr)
            return 1
        if stop.signal is not None and not finished:  # a run cut short must not look like a whole one
            print(
                f"  STOPPED by signal {stop.signal} before the end of the run ({args.duration:g} s)",
                file=sys.stderr,
            )
            return 128 + stop.signal
        return 0
    finally:
        monitor.close()
        if not isinstance(held, str):
            held.close()
        for s, h in previous.items():
            signal.signal(s, h)


def main(args: list[str] | None = None) -> int:
    ns = parse_args(sys.argv[1:] if args is None else args)
    with idle_poll.busy_loops((os.cpu_count() or 1) if ns.idle_poll else 0):
        return run(ns)


if __name__ == "__main__":
    raise SystemExit(main())
