"""``python -m ballscrew_ros analyze BAG [BAG ...] [--json|--csv]``: one row of figures per recorded bag.

Columns: bag, controller, scenario, then :func:`ballscrew_ros.analysis.metrics.summarize` of the run (max |e|, RMS
e, steady-state error in µm; max |u|, chatter; reversal-peak error and decay time for a sine). No ROS needed.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from typing import Any

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.cli.output import to_json

COLUMNS = (
    ("max_error_um", "max|e| µm"),
    ("rms_error_um", "RMS e µm"),
    ("steady_state_error_um", "e_ss µm"),
    ("max_torque", "max|u| N·m"),
    ("chatter", "chatter N·m/s"),
    ("reversal_peak_um", "rev.peak µm"),
    ("reversal_decay_s", "rev.decay s"),
)
"""The figures of the text table (all of them go to --json and --csv)."""


def analyze(paths: list[str], namespace: str | None = None) -> list[dict[str, Any]]:
    """One row per bag: ``bag``, ``controller``, ``scenario`` and the figures. Raises BagError on a bad bag."""
    from ballscrew_ros.analysis.bag_figures import run_figures, scenario_name
    from ballscrew_ros.bag.load import load

    rows = []
    for path in paths:
        run = load(path, namespace)
        rows.append(
            {"bag": str(path), "controller": run.controller, "scenario": scenario_name(run), **run_figures(run)}
        )
    return rows


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ballscrew_ros analyze", description=__doc__.split("\n\n")[0])
    parser.add_argument("bags", nargs="+", metavar="BAG")
    fmt = parser.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="a JSON list of rows")
    fmt.add_argument("--csv", action="store_true", help="CSV with a header row")
    parser.add_argument("--namespace", default=None, help="the axis to analyze when a bag holds several")
    args = parser.parse_args(argv)
    try:
        rows = analyze(args.bags, args.namespace)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(to_json(rows, indent=2))
    elif args.csv:
        keys = list(dict.fromkeys(k for row in rows for k in row))
        writer = csv.DictWriter(sys.stdout, fieldnames=keys, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    else:
        head = ["bag", "controller", "scenario", *(label for _, label in COLUMNS)]
        table = [[row["bag"], row["controller"], row["scenario"], *(_fmt(row.get(k)) for k, _ in COLUMNS)]
                 for row in rows]  # fmt: skip
        widths = [max(len(str(r[i])) for r in [head, *table]) for i in range(len(head))]
        for r in [head, *table]:
            print("  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
