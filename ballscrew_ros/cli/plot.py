"""``python -m ballscrew_ros plot BAG [BAG ...] -o FILE.png``: the chapter's Figs 11-14 layout from bags.

One row per bag (controller): error (µm of travel) and control input (N·m) against time. Headless (Agg).
"""

from __future__ import annotations

import argparse
import sys

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.cli import checks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ballscrew_ros plot", description=__doc__.split("\n\n")[0])
    parser.add_argument("bags", nargs="+", metavar="BAG")
    parser.add_argument("-o", "--output", type=checks.output_file, required=True, help="PNG file to write")
    parser.add_argument("--width", type=checks.positive_int, default=1200, help="image width (px)")
    parser.add_argument(
        "--height", type=checks.positive_int, default=None, help="image height (px); default 300 per bag"
    )
    parser.add_argument("--dpi", type=checks.positive_int, default=100)
    parser.add_argument("--title", default=None, help="figure title (default: the scenarios)")
    parser.add_argument("--namespace", default=None, help="the axis to plot when a bag holds several")
    args = parser.parse_args(argv)
    from ballscrew_ros.analysis.bag_figures import scenario_name
    from ballscrew_ros.analysis.plots import plot_runs
    from ballscrew_ros.bag.load import load

    try:
        runs = [load(path, args.namespace) for path in args.bags]
        title = args.title or ", ".join(sorted({scenario_name(r) for r in runs}))
        out = plot_runs(runs, args.output, width_px=args.width, height_px=args.height, dpi=args.dpi, title=title)
    except (BagError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
