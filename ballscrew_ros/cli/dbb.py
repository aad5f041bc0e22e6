"""``python -m ballscrew_ros dbb [RUN ...] [--simulate]``: ISO 230-4 circular test (Double Ball Bar, §7).

RUN is a two-axis bag (namespaces ``x/`` and ``y/``) or an ``.npz`` written by ``--save``; the runs are grouped
by controller and feed, CW and CCW paired, and the ISO 230-4 table printed for each pair (µm). ``--simulate``
runs the circles offline instead (two independent 1 kHz loops per circle, CW and CCW, for every controller and
frequency). With several feeds the radius shrink against feed (Fig 21) is printed per controller; ``--plot``
writes the polar ΔR plots (one PNG per feed, one panel per controller).
"""

from __future__ import annotations

import argparse
import sys

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.cli import checks
from ballscrew_ros.loop.sim import SimulationDiverged
from ballscrew_ros.studies.circle import CirclePath, circle_frequency
from ballscrew_ros.studies.circle_runs import analyse_runs, load_runs, plot_runs, report_runs, simulate_runs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ballscrew_ros dbb", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", metavar="RUN", help="two-axis bag folder or circle .npz")
    parser.add_argument("--simulate", action="store_true", help="run the circles offline instead of reading RUNs")
    parser.add_argument("--controllers", nargs="+", default=["smc", "csmc", "fsmc"], metavar="NAME")
    parser.add_argument("--radius-mm", type=checks.travel_mm, default=5.0)
    parser.add_argument("--frequency-hz", type=checks.positive, nargs="+", default=None, metavar="F",
                        help="turns per s")  # fmt: skip
    parser.add_argument("--feed-mm-min", type=checks.positive, nargs="+", default=None, metavar="V",
                        help="path speeds")  # fmt: skip
    parser.add_argument("--rate-hz", type=checks.positive, default=1000.0, help="control rate of --simulate")
    parser.add_argument("--settle", type=checks.non_negative, default=None,
                        help="s before the analysed turns (default 1 turn)")  # fmt: skip
    parser.add_argument("--plot", type=checks.output_file, default=None, metavar="PNG",
                        help="write the polar ΔR plot(s)")  # fmt: skip
    parser.add_argument("--save", type=checks.output_folder, default=None, metavar="DIR",
                        help="save simulated runs as .npz")  # fmt: skip
    args = parser.parse_args(argv)
    try:
        if args.simulate:
            runs = _simulate(args, parser.error)
        elif args.runs:
            runs = [r for p in args.runs for r in load_runs(p, args.settle)]
        else:
            parser.error("give RUN paths or --simulate")
        results = analyse_runs(runs)
    except (ValueError, OSError, BagError, SimulationDiverged) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(report_runs(results))
    if args.plot is not None:
        for path in plot_runs(results, args.plot):
            print(f"wrote {path}")
    return 0


def _simulate(args: argparse.Namespace, error: checks.Error) -> list[CirclePath]:
    if args.frequency_hz and args.feed_mm_min:
        raise ValueError("give --frequency-hz or --feed-mm-min, not both")
    freqs = args.frequency_hz or [circle_frequency(args.radius_mm, v) for v in (args.feed_mm_min or [])] or [0.5]
    for f in freqs:  # a circle: both axes at once, settle (default one turn) + one turn
        checks.check_sine(error, args.radius_mm, f, args.rate_hz)
        duration = (1.0 / f if args.settle is None else args.settle) + 1.0 / f
        checks.check_samples(error, f"a circle at {f:g} Hz", duration, args.rate_hz, at_once=2)
    return simulate_runs(args.controllers, args.radius_mm, freqs, args.rate_hz, args.settle, args.save)
