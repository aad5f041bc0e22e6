"""``python -m ballscrew_ros dbb [RUN ...] [--simulate]``: ISO 230-4 circular test (Double Ball Bar, §7).

RUN is a two-axis bag (namespaces ``x/`` and ``y/``) or an ``.npz`` written by ``--save``; the runs are grouped
by controller and feed, CW and CCW paired, and one summary line printed per test (µm; ``--detail``: the whole
ISO 230-4 table of each, ``--json``: one JSON object). ``--simulate`` runs the circles offline instead (two
independent 1 kHz loops per circle, CW and CCW, for every controller and frequency), one progress line per
circle on stderr. With several feeds the radius shrink against feed (Fig 21) is given per controller;
``--plot`` writes the polar ΔR plot to the file named: one row per feed, one panel per controller.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from typing import Any

from ballscrew_ros.analysis.dbb.bidirectional import radius_shrink
from ballscrew_ros.analysis.dbb.format import (
    format_shrink_line,
    format_summary,
    shrink_record,
    summary_record,
)
from ballscrew_ros.analysis.dbb.types import DIRECTIONS, BidirectionalTest, CircularRun
from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.control.registry import CONTROLLERS
from ballscrew_ros.loop.sim import SimulationDiverged
from ballscrew_ros.studies.circle import CirclePath, circle_frequency, simulate_circle
from ballscrew_ros.studies.circle_runs import Result, RunKey, analyse_runs, load_runs, report_runs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ballscrew_ros dbb", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", metavar="RUN", help="two-axis bag folder or circle .npz")
    parser.add_argument("--simulate", action="store_true", help="run the circles offline instead of reading RUNs")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), metavar="NAME")
    parser.add_argument("--radius-mm", type=checks.travel_mm, default=5.0)
    parser.add_argument("--frequency-hz", type=checks.positive, nargs="+", default=None, metavar="F",
                        help="turns per s (default 0.5)")  # fmt: skip
    parser.add_argument("--feed-mm-min", type=checks.positive, nargs="+", default=None, metavar="V",
                        help="path speeds")  # fmt: skip
    parser.add_argument("--rate-hz", type=checks.positive, default=1000.0, help="control rate of --simulate")
    parser.add_argument("--settle", type=checks.non_negative, default=None,
                        help="s before the analysed turns (default 1 turn)")  # fmt: skip
    parser.add_argument("--plot", type=checks.output_file, default=None, metavar="PNG",
                        help="write the polar ΔR plot to PNG (several feeds: one row each)")  # fmt: skip
    parser.add_argument("--save", type=checks.output_folder, default=None, metavar="DIR",
                        help="save simulated runs as .npz")  # fmt: skip
    parser.add_argument("--detail", action="store_true", help="print each test's whole ISO 230-4 table too")
    parser.add_argument("--json", action="store_true", help="print the results as one JSON object (µm, ms)")
    args = parser.parse_args(argv)
    try:
        if args.simulate:
            runs = _simulate(args, parser.error)
        elif args.runs:
            runs = []
            for path in args.runs:
                runs += load_runs(path, args.settle)
                _progress(f"read {path}: {len(runs)} circle{'s' if len(runs) != 1 else ''} so far")
        else:
            parser.error("give RUN paths or --simulate")
        results = analyse_runs(runs)
        if args.plot is not None:
            plot_results(results, args.plot)
    except (ValueError, OSError, BagError, SimulationDiverged) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    records = [summary_record(ctl, res, freq) for (ctl, _, freq), res in sorted(results.items())]
    shrinks = shrink_records(results)
    if args.json:
        print(to_json({"tests": records, "radius_shrink": shrinks,
                       "plot": None if args.plot is None else str(args.plot)}, indent=2))  # fmt: skip
    else:
        if args.detail:
            print(report_runs(results) + "\n")
        print(format_summary(records))
        if shrinks:
            print("\nradius shrink with feed (Fig 21):")
            print("\n".join("  " + format_shrink_line(s) for s in shrinks))
    if args.plot is not None:
        _progress(f"wrote {args.plot}")
    return 0


def _progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _simulate(args: argparse.Namespace, error: checks.Error) -> list[CirclePath]:
    """The CW and CCW circles of every controller and frequency, one progress line each on stderr; with
    ``--save`` each run is also written to ``DIR/<controller>_R<r>mm_<f>Hz_<dir>.npz``."""
    if args.frequency_hz and args.feed_mm_min:
        raise ValueError("give --frequency-hz or --feed-mm-min, not both")
    freqs = args.frequency_hz or [circle_frequency(args.radius_mm, v) for v in (args.feed_mm_min or [])] or [0.5]
    for f in freqs:  # a circle: both axes at once, settle (default one turn) + one turn
        checks.check_sine(error, args.radius_mm, f, args.rate_hz)
        duration = (1.0 / f if args.settle is None else args.settle) + 1.0 / f
        checks.check_samples(error, f"a circle at {f:g} Hz", duration, args.rate_hz, at_once=2)
    todo = [(ctl, f, d) for ctl in args.controllers for f in freqs for d in DIRECTIONS]
    runs = []
    for i, (ctl, f, direction) in enumerate(todo, 1):
        t0 = time.monotonic()
        run = simulate_circle(ctl, args.radius_mm, f, direction, rate_hz=args.rate_hz, settle=args.settle)
        runs.append(run)
        if args.save is not None:
            args.save.mkdir(parents=True, exist_ok=True)
            run.save(args.save / f"{ctl}_R{args.radius_mm:g}mm_{f:g}Hz_{direction}.npz")
        _progress(f"circle {i}/{len(todo)}: {ctl} R {args.radius_mm:g} mm {f:g} Hz {direction.upper()} "
                  f"({run.t[-1]:.3g} s simulated in {time.monotonic() - t0:.1f} s)")  # fmt: skip
    return runs


def shrink_records(results: dict[RunKey, Result]) -> list[dict[str, Any]]:
    """The radius shrink against feed (Fig 21) of each controller, radius and direction run at ≥ 2 feeds."""
    by_circle: dict[tuple[str, float], list[CircularRun]] = defaultdict(list)
    for (ctl, radius_um, _), res in results.items():
        by_circle[ctl, radius_um] += [res.cw, res.ccw] if isinstance(res, BidirectionalTest) else [res]
    out = []
    for (ctl, radius_um), runs in sorted(by_circle.items()):
        for direction in DIRECTIONS:
            same = [r for r in runs if r.direction == direction]
            if len({round(r.feed, 12) for r in same}) >= 2:
                out.append(shrink_record(ctl, radius_um * 1e-6, direction, radius_shrink(same)))
    return out


def plot_results(results: dict[RunKey, Result], path: Any) -> None:
    """The polar ΔR plot of every test to ``path``: one row per (radius, frequency), one panel per controller."""
    from ballscrew_ros.analysis.dbb.plot import dbb_grid_png

    rows: dict[str, dict[str, Result]] = defaultdict(dict)
    for (ctl, _, freq), res in sorted(results.items(), key=lambda kv: (kv[0][1], kv[0][2], kv[0][0])):
        rows[f"{freq:g} Hz"][ctl] = res
    radii = sorted({f"{k[1] * 1e-3:g}" for k in results})
    dbb_grid_png(rows, path, title=f"ISO 230-4 circular test, R = {', '.join(radii)} mm")
