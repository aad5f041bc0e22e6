"""``python -m ballscrew_ros dbb [RUN ...] [--simulate]``: ISO 230-4 circular test (Double Ball Bar, §7).

RUN is a two-axis bag (namespaces ``x/`` and ``y/``) or an ``.npz`` written by ``--save``; the runs are grouped
by controller and feed, CW and CCW paired, and the ISO 230-4 table printed for each pair (µm). ``--simulate``
runs the circles offline instead (two independent 1 kHz loops per circle, CW and CCW, for every controller and
frequency). With several feeds the radius shrink against feed (Fig 21) is printed per controller; ``--plot``
writes the polar ΔR plots (one PNG per feed, one panel per controller).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections import defaultdict
from pathlib import Path

from ballscrew_ros.analysis.iso230_4 import (
    BidirectionalTest,
    CircularRun,
    format_report,
    format_shrink,
    radius_shrink,
)
from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.loop.sim import SimulationDiverged
from ballscrew_ros.studies.circle import CirclePath, analyse_circle, bidirectional, circle_from_axes, load_circle


def circle_namespaces(spaces: list[str]) -> list[str]:
    """Prefixes P of the circles among a bag's axes: every P with both ``P/x`` and ``P/y`` (``''``: /x, /y)."""
    found = {s.rsplit("/", 1)[0] for s in spaces if s.endswith(("/x", "/y"))}
    return sorted(p for p in found if f"{p}/x" in spaces and f"{p}/y" in spaces)


def load_runs(path: str, settle: float | None = None) -> list[CirclePath]:
    """The circle runs of an ``.npz`` (:meth:`CirclePath.save`) or a bag: one per axis pair ``P/x``, ``P/y``
    (``/x`` and ``/y``, or ``/ccw_1hz/x`` and ``/ccw_1hz/y`` … of a graph that ran several circles)."""
    if path.endswith(".npz"):
        run = load_circle(path)
        if settle is not None:
            run = dataclasses.replace(run, settle=float(settle))
        return [run]
    from ballscrew_ros.bag.load import load, namespaces

    spaces = namespaces(path)
    prefixes = circle_namespaces(spaces)
    if not prefixes:
        raise ValueError(f"{path}: a circular test needs an x and a y axis (/x and /y), the bag has {spaces}")
    runs = []
    for prefix in prefixes:
        ax, ay = load(path, f"{prefix}/x"), load(path, f"{prefix}/y")
        runs.append(
            circle_from_axes(
                ax.t,
                ax.x,
                ax.x_r,
                ay.t,
                ay.x,
                ay.x_r,
                ax.controller,
                settle,
                torque_x=ax.torque,
                torque_y=ay.torque,
            )
        )
    return runs


def load_run(path: str, settle: float | None = None) -> CirclePath:
    """The one circle run of ``path`` (ValueError if it holds several: use :func:`load_runs`)."""
    runs = load_runs(path, settle)
    if len(runs) != 1:
        raise ValueError(f"{path} holds {len(runs)} circles; use load_runs")
    return runs[0]


def _key(run: CirclePath) -> tuple[str, float, float]:
    return run.controller, round(run.radius * 1e6, 3), round(run.frequency_hz, 6)


def analyse(runs: list[CirclePath]) -> dict[tuple[str, float, float], BidirectionalTest | CircularRun]:
    """Pair CW/CCW runs of the same controller, radius and frequency; a lone direction is analysed alone."""
    groups: dict[tuple[str, float, float], dict[str, CirclePath]] = defaultdict(dict)
    for run in runs:
        groups[_key(run)][run.direction] = run
    out: dict[tuple[str, float, float], BidirectionalTest | CircularRun] = {}
    for key, pair in groups.items():
        if len(pair) == 2:
            out[key] = bidirectional(pair["cw"], pair["ccw"])
        else:
            (only,) = pair.values()
            out[key] = analyse_circle(only)
    return out


def _single(run: CircularRun) -> str:
    um = 1e6
    spikes = ", ".join(
        f"{sp.axis}{math.degrees(sp.reversal_angle):.0f}° {sp.height * um:.2f}/{math.degrees(sp.width):.1f}°"
        for sp in run.spikes
    )
    return (
        f"R = {run.nominal_radius * 1e3:g} mm, feed = {run.feed * 6e4:.1f} mm/min, {run.direction.upper()} only\n"
        f"G = {run.circular_deviation * um:.3f} µm, mean radius dev. = {run.mean_radius_deviation * um:.3f} µm, "
        f"F max/min = {run.radial_deviation_max * um:+.2f}/{run.radial_deviation_min * um:+.2f} µm\n"
        f"spikes h[µm]/w: {spikes}"
    )


def report(results: dict[tuple[str, float, float], BidirectionalTest | CircularRun]) -> str:
    """The ISO 230-4 tables, then the radius shrink against feed per controller and radius."""
    blocks = []
    for (ctl, _, _), res in sorted(results.items()):
        title = f"== {ctl}"
        blocks.append(
            format_report(res, title) if isinstance(res, BidirectionalTest) else f"{title}\n{_single(res)}"
        )
    by_circle: dict[tuple[str, float], list[CircularRun]] = defaultdict(list)
    for (ctl, radius, _), res in results.items():
        by_circle[ctl, radius] += [res.cw, res.ccw] if isinstance(res, BidirectionalTest) else [res]
    for (ctl, radius), runs in sorted(by_circle.items()):
        for direction in ("cw", "ccw"):
            same = [r for r in runs if r.direction == direction]
            if len({round(r.feed, 12) for r in same}) >= 2:
                blocks.append(
                    f"== {ctl}: radius shrink with feed, R = {radius * 1e-3:g} mm, {direction.upper()} (Fig 21)\n"
                    + format_shrink(radius_shrink(same))
                )
    return "\n\n".join(blocks)


def plot(results: dict[tuple[str, float, float], BidirectionalTest | CircularRun], out: Path) -> list[Path]:
    """One PNG per (radius, frequency), one panel per controller; returns the written paths."""
    from ballscrew_ros.analysis.dbb_plot import dbb_png

    by_feed: dict[tuple[float, float], dict[str, BidirectionalTest | CircularRun]] = defaultdict(dict)
    for (ctl, radius, freq), res in sorted(results.items()):
        by_feed[radius, freq][ctl] = res
    written = []
    out.parent.mkdir(parents=True, exist_ok=True)
    multiple = len(by_feed) > 1
    for (radius, freq), panels in by_feed.items():
        target = out.with_name(f"{out.stem}_R{radius * 1e-3:g}mm_{freq:g}Hz{out.suffix}") if multiple else out
        dbb_png(panels, target, title=f"ISO 230-4 circular test, R = {radius * 1e-3:g} mm, {freq:g} Hz")
        written.append(target)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ballscrew_ros dbb", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", metavar="RUN", help="two-axis bag folder or circle .npz")
    parser.add_argument("--simulate", action="store_true", help="run the circles offline instead of reading RUNs")
    parser.add_argument("--controllers", nargs="+", default=["smc", "csmc", "fsmc"], metavar="NAME")
    parser.add_argument("--radius-mm", type=float, default=5.0)
    parser.add_argument("--frequency-hz", type=float, nargs="+", default=None, metavar="F", help="turns per s")
    parser.add_argument("--feed-mm-min", type=float, nargs="+", default=None, metavar="V", help="path speeds")
    parser.add_argument("--rate-hz", type=float, default=1000.0, help="control rate of --simulate")
    parser.add_argument("--settle", type=float, default=None, help="s before the analysed turns (default 1 turn)")
    parser.add_argument("--plot", type=Path, default=None, metavar="PNG", help="write the polar ΔR plot(s)")
    parser.add_argument("--save", type=Path, default=None, metavar="DIR", help="save simulated runs as .npz")
    args = parser.parse_args(argv)
    try:
        if args.simulate:
            runs = _simulate(args)
        elif args.runs:
            runs = [r for p in args.runs for r in load_runs(p, args.settle)]
        else:
            parser.error("give RUN paths or --simulate")
        results = analyse(runs)
    except (ValueError, OSError, BagError, SimulationDiverged) as exc:
        print(f"dbb: {exc}", file=sys.stderr)
        return 1
    print(report(results))
    if args.plot is not None:
        for path in plot(results, args.plot):
            print(f"wrote {path}")
    return 0


def _simulate(args: argparse.Namespace) -> list[CirclePath]:
    from ballscrew_ros.studies.circle import circle_frequency, simulate_circle

    if args.frequency_hz and args.feed_mm_min:
        raise ValueError("give --frequency-hz or --feed-mm-min, not both")
    freqs = args.frequency_hz or [circle_frequency(args.radius_mm, v) for v in (args.feed_mm_min or [])] or [0.5]
    runs = []
    for ctl in args.controllers:
        for f in freqs:
            for direction in ("cw", "ccw"):
                run = simulate_circle(ctl, args.radius_mm, f, direction, rate_hz=args.rate_hz, settle=args.settle)
                runs.append(run)
                if args.save is not None:
                    args.save.mkdir(parents=True, exist_ok=True)
                    run.save(args.save / f"{ctl}_R{args.radius_mm:g}mm_{f:g}Hz_{direction}.npz")
    return runs
