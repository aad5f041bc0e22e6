"""``experiment friction --out DIR [--axis FILE] [--mode lockstep|realtime] [--json]``: identification runs.

Runs the parts of :mod:`ballscrew_ros.studies.friction_experiment` one after another, each as a graph of its own
(plant, the part's driver — ``reference`` + ``controller`` for the closed-loop plateaus, ``torque_source`` for the
open-loop break-away and presliding tests — and a recorder, in a DDS domain of its own: the building blocks of
bringup and the report's runs, :mod:`ballscrew_ros.graph`), and records each into ``DIR/<part>`` (a rosbag2
MCAP bag, :func:`ballscrew_ros.bag.load.load` reads it). The driver's ``run_description`` holds ``experiment``:
``kind`` (``friction``), ``part``, ``sequence``, ``index`` and the part's plan (doc/identification.md). Sized
from ``--axis`` (speeds from its v_s, torques from its F_C and F_S), else from the chapter's axis. Prints one row
per part (bag, simulated and wall time); ``--json``: one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ballscrew_ros.bag.plan import unwritable
from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json
from ballscrew_ros.cli.simulate import AXIS_HELP
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.studies.friction_experiment import PARTS, PER_DECADE, Part, friction_parts

UNLIMITED_TORQUE = 1e6
"""The plant's ``max_torque`` unless the axis file gives a limit: the commanded torque is the applied one."""


def ros_value(value: Any) -> Any:
    """A parameter value as ``-p NAME:=VALUE`` must spell it for rcl's YAML: floats with a dot (``1.0e-05``,
    not ``1e-05``, a string in YAML 1.1), lists in brackets, a JSON object as a quoted string."""
    if isinstance(value, (bool, int)) or (isinstance(value, str) and not value.startswith("{")):
        return value
    if isinstance(value, float):
        text = repr(value)
        return text.replace("e", ".0e") if "e" in text and "." not in text else text
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(str(ros_value(float(v))) for v in value) + "]"
    if isinstance(value, dict):
        value = json.dumps(value, separators=(",", ":"))
    return "'" + str(value).replace("'", "''") + "'"


def part_graph(part: Part, bag: Path, realtime: bool, axis: Path | None, noise: float = 0.0) -> GraphSpec:
    """The graph of one part: plant, its driver (and controller), a gated recorder into ``bag``."""
    mode = "realtime" if realtime else "lockstep"
    common: dict[str, Any] = {} if realtime else {"thread_priority": 0}
    plant: dict[str, Any] = {"mode": mode, "duration": part.duration, "max_torque": UNLIMITED_TORQUE, **common}
    if axis is not None:
        plant["axis"] = str(axis)  # its torque limit, if any, replaces max_torque
    if noise > 0.0:  # a disturbance the identification does not see: its own draws in each part
        plant.update(torque_noise=noise, noise_seed=part.experiment.get("index", 0))
    lead = {} if axis is None else {"axis": str(axis)}  # the reference's mm and the law's µm on the axis' lead
    driver = {
        **part.params,
        "experiment": part.experiment,
        **common,
        **(lead if part.driver == "reference" else {}),
    }
    nodes = [NodeSpec(part.driver, {k: ros_value(v) for k, v in driver.items()})]
    if part.controller is not None:
        nodes.append(NodeSpec("controller", {**part.controller, **common, **lead}))
    nodes.append(NodeSpec("plant", {k: ros_value(v) for k, v in plant.items()}))
    normal = () if realtime else ("--thread-priority", "0")
    # the recorder's own start gate waits for a writer on every stamped stream of the contract (reference and
    # controller_state too), which an open-loop graph has not: there the plant's gate alone waits for it
    gate = ("--gate",) if part.controller is not None else ()
    nodes.append(NodeSpec("recorder", args=("-o", str(bag), *gate, *normal), gate=bool(gate)))
    return GraphSpec(tuple(nodes))


def run_part(
    part: Part, bag: Path, realtime: bool, axis: Path | None, logs: Path, fork: bool, noise: float = 0.0
) -> float:
    """Run and record one part; its wall time (s). RuntimeError (with the log folder) if it fails."""
    from ballscrew_ros.graph.run import _run

    spec = part_graph(part, bag, realtime, axis, noise)
    t0 = time.monotonic()
    _run(spec.processes(), [bag], logs, realtime, None, part.duration, fork, "plant")
    return time.monotonic() - t0


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="ballscrew_ros experiment", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="experiment", required=True, metavar="EXPERIMENT")
    fr = sub.add_parser("friction", help="the friction identification sequence: plateaus, breakaway, presliding",
                        description=__doc__.split("\n\n", 1)[1])  # fmt: skip
    fr.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder of the bags, one per part")
    fr.add_argument("--axis", type=checks.axis_file, metavar="FILE", help=AXIS_HELP + "; sizes the sequence")
    fr.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"), help="default lockstep")
    fr.add_argument("--parts", default=",".join(PARTS), metavar="P,P",
                    help=f"the parts to run, in order (default {','.join(PARTS)})")  # fmt: skip
    fr.add_argument("--per-decade", type=int, default=PER_DECADE, metavar="N",
                    help=f"plateau speeds per decade (default {PER_DECADE})")  # fmt: skip
    fr.add_argument(
        "--torque-noise",
        type=checks.non_negative,
        default=0.0,
        metavar="NM",
        help="a white-noise torque disturbance of this RMS (N·m) inside the plant (its torque_noise)",
    )
    fr.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = fr.parse_args(argv[1:]) if argv[:1] == ["friction"] else ap.parse_args(argv)
    args.experiment = "friction"
    args.parts = tuple(p.strip() for p in args.parts.split(",") if p.strip())
    unknown = [p for p in args.parts if p not in PARTS]
    if unknown or not args.parts or len(set(args.parts)) != len(args.parts):
        fr.error(f"--parts: distinct parts of {', '.join(PARTS)}, comma-separated; got {','.join(args.parts)}")
    if not 1 <= args.per_decade <= 20:
        fr.error(f"--per-decade must be in 1..20, got {args.per_decade}")
    existing = [p for p in args.parts if (args.out / p).exists()]
    if existing:
        fr.error(f"--out {args.out}: {', '.join(existing)} exist(s) already; a bag is never overwritten")
    if problem := unwritable(args.out / args.parts[0]):
        fr.error(f"--out {args.out}: {problem}")
    return args


def table(rows: Sequence[Mapping[str, Any]], mode: str, total: float) -> str:
    """The printed summary: one row per part."""
    width = max(len(str(r["bag"])) for r in rows)
    lines = [f"ballscrew_ros experiment friction: {len(rows)} parts, {mode}",
             f"  {'part':<11} {'bag':<{width}}  {'simulated (s)':>13}  {'wall (s)':>8}"]  # fmt: skip
    for r in rows:
        lines.append(f"  {r['part']:<11} {r['bag']!s:<{width}}  {r['simulated_s']:>13.3f}  {r['wall_s']:>8.1f}")
    lines.append(f"  {'total':<11} {'':<{width}}  {sum(r['simulated_s'] for r in rows):>13.3f}  {total:>8.1f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(list(sys.argv[1:] if argv is None else argv))
    from ballscrew_ros.physics.axis_file import load_axis

    axis = None if args.axis is None else load_axis(args.axis)
    try:
        parts = friction_parts(axis, args.parts, per_decade=args.per_decade)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    realtime = args.mode == "realtime"
    fork = False
    if not realtime:  # forked from this warm process: no interpreter start per node
        from ballscrew_ros.graph.process import fork_safe, preload
        from ballscrew_ros.nodes import torque_source  # noqa: F401  (warm for the forked children)

        preload()
        fork = fork_safe()
    args.out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="experiment_logs_") as tmp:
        for part in parts:
            bag = args.out / part.name
            logs = Path(tmp) / part.name
            try:
                wall = run_part(part, bag, realtime, args.axis, logs, fork, args.torque_noise)
            except RuntimeError as exc:
                kept = args.out / f"{part.name}.logs"
                import shutil

                shutil.copytree(logs, kept, dirs_exist_ok=True)
                print(f"error: part {part.name} failed: {str(exc).replace(str(logs), str(kept))}", file=sys.stderr)
                return 1
            rows.append({"part": part.name, "bag": str(bag), "simulated_s": part.duration, "wall_s": wall,
                         "driver": part.driver})  # fmt: skip
            if not args.json:
                print(f"  {part.name}: {part.duration:.3f} s simulated in {wall:.1f} s wall -> {bag}", flush=True)
    total = time.monotonic() - t0
    if args.json:
        out = {"experiment": "friction", "out": str(args.out), "mode": args.mode,
               "axis": None if args.axis is None else str(args.axis), "parts": rows, "wall_s": total}  # fmt: skip
        print(to_json(out))
    else:
        print(table(rows, args.mode, total))
    return 0 if all(math.isfinite(r["wall_s"]) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
