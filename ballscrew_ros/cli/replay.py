"""``python -m ballscrew_ros replay BAG --axis FILE [--closed-loop] [--topic T] [--joint J] [--lead M]
[--controller NAME] [--reference step|sine ...] [--json] [--plot FILE]``: how well an axis model explains a
recorded run.

Open loop (default): the bag's applied torque (the ``effort`` of its JointState stream) drives the model from the
bag's first state; prints the RMS and max of the position (nm of travel) and speed residuals. ``--closed-loop``:
the bag's law and reference (its run description; ``--controller`` for another law) run on the model through the
offline loop; prints the tracking error's residual against the recorded one. Any rosbag2 bag (MCAP or sqlite3)
with a ``sensor_msgs/JointState`` stream: ``--topic``, ``--joint``, ``--lead`` for a linear joint (m, N). A bad
input is one ``error:`` line, exit 2 (doc/axis.md "Replay a bag against a model"). No ROS needed.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ballscrew_ros.cli import checks
from ballscrew_ros.cli.output import to_json

CONTROLLERS = ("smc", "csmc", "fsmc")


def length(metres: float) -> str:
    """A length with the unit that keeps it readable: nm below 1 µm, µm below 1 mm, else mm."""
    if not math.isfinite(metres):
        return "nan"
    a = abs(metres)
    if a < 1e-6:
        return f"{metres * 1e9:.3f} nm"
    if a < 1e-3:
        return f"{metres * 1e6:.3f} µm"
    return f"{metres * 1e3:.4g} mm"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog="ballscrew_ros replay",
        description="How well an axis model explains a recorded run: the bag's torques drive it (open loop), or "
        "the bag's law and reference run on it (--closed-loop); residuals against the recording (doc/axis.md).",
    )
    ap.add_argument("bag", metavar="BAG", help="a rosbag2 bag folder (MCAP or sqlite3), or its .mcap / .db3")
    ap.add_argument("--axis", required=True, type=checks.axis_file, metavar="FILE",
                    help="the model: an axis description file (doc/axis.md) or a shipped axis's name")  # fmt: skip
    ap.add_argument("--closed-loop", action="store_true", help="run the bag's law and reference on the model")
    ap.add_argument("--topic", help="the JointState topic (default: the bag's only one, or its joint_states)")
    ap.add_argument("--joint", help="the joint (default: the only one, or screw)")
    ap.add_argument("--lead", type=checks.positive, metavar="M",
                    help="lead l_p (m/rad) of a linear joint (m, m/s, N): θ = x/l_p, τ = F·l_p")  # fmt: skip
    ap.add_argument("--controller", choices=CONTROLLERS,
                    help="closed loop: this law (§6 gains) instead of the bag's")  # fmt: skip
    ap.add_argument("--reference", choices=("step", "sine"),
                    help="closed loop: this reference instead of the bag's (a bag with none)")  # fmt: skip
    ap.add_argument("--amplitude-mm", type=checks.travel_mm, default=1.0, help="--reference amplitude (mm)")
    ap.add_argument("--frequency-hz", type=checks.positive, default=1.0 / (2.0 * math.pi),
                    help="--reference sine frequency (Hz)")  # fmt: skip
    ap.add_argument("--effort", choices=("preceding", "following"), default="preceding",
                    help="open loop: a stamp's effort is the torque over the period before it (this package's "
                         "plant, default) or after it")  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object (SI units)")
    ap.add_argument("--plot", type=lambda s: checks.output_file(s, ".png"), metavar="FILE",
                    help="recorded against simulated, residual below (PNG)")  # fmt: skip
    args = ap.parse_args(argv)
    for given in ("controller", "reference"):
        if getattr(args, given) and not args.closed_loop:
            ap.error(f"--{given} needs --closed-loop")
    return args


def replay(args: argparse.Namespace) -> tuple[dict[str, Any], Any]:
    """The figures (with what was replayed) and the replay result; BagError / ValueError for bad input."""
    from ballscrew_ros.analysis import replay as rp
    from ballscrew_ros.bag.foreign import read_joint_states
    from ballscrew_ros.physics.axis_file import load_axis

    axis = load_axis(args.axis)
    series = read_joint_states(args.bag, args.topic, args.joint, args.lead)
    if args.closed_loop:
        reference = None
        if args.reference is not None:
            from ballscrew_ros.loop.trajectory import make_reference

            sine = {"frequency_hz": args.frequency_hz} if args.reference == "sine" else {}
            reference = make_reference(
                args.reference, amplitude_mm=args.amplitude_mm, l_p=axis.mechanics.l_p, **sine
            )  # mm of travel on the axis' lead
        result: Any = rp.closed_loop(series, axis, controller=args.controller, reference=reference)
    else:
        result = rp.open_loop(series, axis, effort_held=args.effort)
    info = {"bag": str(series.path), "axis": str(args.axis), "topic": series.topic, "joint": series.joint,
            "lead": series.lead, **result.figures()}  # fmt: skip
    return info, result


def table(info: dict[str, Any]) -> str:
    """The text summary of :func:`replay`'s figures."""
    head = (f"replay {info['bag']} on {Path(info['axis']).name}, {info['mode']}: joint {info['joint']!r} of "
            f"{info['topic']}, {info['samples']} samples over {info['duration_s']:g} s")  # fmt: skip
    if info["mode"] == "open loop":
        gaps = info["gaps"]
        lines = [
            f"{head} (initial state: {info['initial_state']}; effort held over the {info['effort_held']} period"
            f"{f'; {gaps} gaps' if gaps else ''})",
            f"  {'residual':<20}{'RMS':>14}{'max':>14}",
            f"  {'position (travel)':<20}{length(info['travel_rms_m']):>14}{length(info['travel_max_m']):>14}",
            f"  {'speed (rad/s)':<20}{info['speed_rms_rad_s']:>14.4g}{info['speed_max_rad_s']:>14.4g}",
        ]
    else:
        ratio = info["residual_ratio"]
        lines = [
            f"{head} ({info['controller']} on {info['reference'].get('type', '?')})",
            f"  {'tracking error':<20}{'RMS':>14}{'max':>14}",
            f"  {'recorded':<20}{length(info['error_rms_m']):>14}{length(info['error_max_m']):>14}",
            f"  {'simulated':<20}{length(info['error_sim_rms_m']):>14}{length(info['error_sim_max_m']):>14}",
            f"  {'sim − recorded':<20}{length(info['residual_rms_m']):>14}{length(info['residual_max_m']):>14}"
            + (f"   ({100 * ratio:.3g} % of the recorded RMS)" if math.isfinite(ratio) else ""),
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from ballscrew_ros.bag.errors import BagError

    args = parse_args(argv)
    try:
        info, result = replay(args)
    except (BagError, ValueError) as exc:
        print(f"ballscrew_ros replay: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    if args.plot is not None:
        from ballscrew_ros.analysis.replay import plot

        plot(result, args.plot, f"{Path(info['bag']).name} on {Path(info['axis']).name}, {info['mode']}")
        info["plot"] = str(args.plot)
    print(to_json(info, indent=2) if args.json else table(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
