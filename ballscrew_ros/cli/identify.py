"""``python -m ballscrew_ros identify BAG... [-o axis.yaml] [--topic T --joint J --lead M] [--part NAME=BAG]
[--mass KG --l-p M] [--json] [--plot FILE]``: J and the LuGre friction (eqs 1-5) of an axis from the bags of
``experiment friction`` (:mod:`ballscrew_ros.analysis.identify`).

Each bag's part comes from its run description (``experiment.part``); a foreign bag is named with ``--part
NAME=BAG``. Prints, per parameter, the estimate, its standard error and 95 % interval (or "not determined by the
data"), the true value and error when the bag's plant description records the axis; ``-o`` writes an axis file
with the estimates (J_rot = J − m·l_p², m and l_p from the bag's plant or ``--mass``/``--l-p``: only J is
identifiable). A bad input is one ``error:`` line, exit 2. No ROS needed.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json


def _part(text: str) -> tuple[str, str]:
    from ballscrew_ros.analysis.identify import PARTS

    name, sep, bag = text.partition("=")
    if not sep or name not in PARTS or not bag:
        raise argparse.ArgumentTypeError(f"expected NAME=BAG with NAME one of {', '.join(PARTS)}, got {text!r}")
    return name, bag


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog="ballscrew_ros identify",
        description="Inertia and LuGre friction of an axis from the bags of `experiment friction` (static map, "
        "ramps, presliding, simulation-error fit); estimates with standard errors and 95 %% intervals "
        "(doc/axis.md).",
    )
    ap.add_argument("bags", nargs="*", metavar="BAG", help="bags of `experiment friction` (parts from their runs)")
    ap.add_argument("--part", action="append", type=_part, default=[], metavar="NAME=BAG",
                    help="a bag of part NAME (plateaus, breakaway, presliding), no run description")  # fmt: skip
    ap.add_argument("-o", "--output", type=lambda s: checks.output_file(s, ".yaml"), metavar="FILE",
                    help="write an axis file (doc/axis.md) with the estimates")  # fmt: skip
    ap.add_argument("--topic", help="the JointState topic (default: the bag's only one, or its joint_states)")
    ap.add_argument("--joint", help="the joint (default: the only one, or screw)")
    ap.add_argument("--lead", type=checks.positive, metavar="M",
                    help="lead l_p (m/rad) of a linear joint (m, m/s, N): θ = x/l_p, τ = F·l_p")  # fmt: skip
    ap.add_argument("--mass", type=checks.positive, metavar="KG", help="-o: table mass m (default: the bag's)")
    ap.add_argument("--l-p", type=checks.positive, metavar="M", help="-o: lead l_p m/rad (default: the bag's)")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object (SI units)")
    ap.add_argument("--plot", type=lambda s: checks.output_file(s, ".png"), metavar="FILE",
                    help="static map and the open-loop replays (PNG)")  # fmt: skip
    args = ap.parse_args(argv)
    if not args.bags and not args.part:
        ap.error("give at least one BAG (or --part NAME=BAG)")
    return args


def run(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """The identification and its figures; BagError / ValueError for bad input."""
    from ballscrew_ros.analysis import identify as idf
    from ballscrew_ros.bag.foreign import read_joint_states

    def read(path: str) -> Any:
        return read_joint_states(path, args.topic, args.joint, args.lead)

    given = {name: read(bag) for name, bag in args.part}
    parts = idf.sort_parts([read(b) for b in args.bags], given)
    result = idf.identify(parts)
    info: dict[str, Any] = {"bags": {k: str(s.path) for k, s in parts.items()}, **result.as_dict()}
    if args.output is not None:
        base = next((a for s in parts.values() if (a := idf.recorded_axis(s)) is not None), None)
        m = args.mass if args.mass is not None else (base.mechanics.m if base else None)
        l_p = args.l_p if args.l_p is not None else (base.mechanics.l_p if base else None)
        if m is None or l_p is None:
            raise ValueError("-o needs the table mass and lead: the bags record no axis; give --mass and --l-p")
        axis = result.axis(m, l_p, base)
        from ballscrew_ros.physics.axis_file import dump_axis

        undetermined = [k for k, e in result.estimates.items() if not e.determined]
        comment = (f"Identified by `ballscrew_ros identify` from {', '.join(info['bags'].values())}.\n"
                   f"Only J is identified: J_rot = J - m*l_p^2, m = {m:g} kg, l_p = {l_p:g} m/rad")  # fmt: skip
        if undetermined:
            comment += (
                f"\nNot determined by the data (the fit's values, not to be trusted): {', '.join(undetermined)}"
            )
        dump_axis(axis, args.output, comment)
        info["output"] = str(args.output)
    return result, info


def _num(x: float) -> str:
    return f"{x:.6g}" if math.isfinite(x) else "inf"


def _se(x: float) -> str:
    return f"{x:.3g}" if math.isfinite(x) else "inf"


def table(info: dict[str, Any]) -> str:
    """The text report of :func:`run`'s figures."""
    lines = ["identify: " + ", ".join(f"{k} {v}" for k, v in info["bags"].items())]
    lines.append(f"  {'parameter':<10}{'unit':<11}{'estimate':>13}{'stderr':>12}  {'95 % interval':<27}"
                 f"{'true':>12}{'error':>9}")  # fmt: skip
    for name, e in info["estimates"].items():
        true = "" if e["true"] is None else _num(e["true"])
        err = "" if e["error"] is None else f"{100 * e['error']:+.2f}%"
        if e["determined"]:
            ci = f"[{_num(e['ci95'][0])}, {_num(e['ci95'][1])}]"
            lines.append(f"  {name:<10}{e['unit']:<11}{_num(e['value']):>13}{_se(e['stderr']):>12}  {ci:<27}"
                         f"{true:>12}{err:>9}")  # fmt: skip
        else:
            lines.append(f"  {name:<10}{e['unit']:<11}{'—':>13}{'':>12}  {'not determined by the data':<27}"
                         f"{true:>12}{'':>9}   ({e['note']}; fit: {_num(e['value'])})")  # fmt: skip
    for k, v in info["residuals"].items():
        figures = (f"{a} {_num(b) if isinstance(b, float) else b}" for a, b in v.items() if a != "plateaus")
        lines.append(f"  residuals, {k}: " + ", ".join(figures))
    lines += [f"  note: {n}" for n in info["notes"]]
    if "output" in info:
        lines.append(f"  axis file: {info['output']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from ballscrew_ros.bag.errors import BagError

    args = parse_args(argv)
    try:
        result, info = run(args)
    except (BagError, ValueError) as exc:
        print(f"ballscrew_ros identify: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    if args.plot is not None:
        from ballscrew_ros.analysis.identify import plot

        plot(result, args.plot, "identify: " + ", ".join(Path(p).name for p in info["bags"].values()))
        info["plot"] = str(args.plot)
    print(to_json(info, indent=2) if args.json else table(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
