"""``python -m ballscrew_ros play BAG [--rate R] [--topics ...] [--loop]``: republish a bag with its timing.

The stand-in for ``ros2 bag play`` in a venv: each message's serialized bytes are published unchanged at its
recorded log time (scaled by ``--rate``), on a publisher with the QoS the bag says was offered (so the latched
``run_description`` is transient-local again). ``--namespace NS`` moves the axis topics into NS, e.g. to drive
another controller with a recorded reference. ``--live`` also starts the ``live`` node on the played axes, so the
bag shows in Foxglove as a live run would (``ws://127.0.0.1:8765``, doc/live.md); the view stays up after the
bag until Ctrl-C. Ctrl-C stops. The node is :mod:`ballscrew_ros.nodes.player`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.cli import checks


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="ballscrew_ros play", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument(
        "--rate", type=checks.positive, default=1.0, help="playback speed factor (1 = recorded timing)"
    )
    parser.add_argument("--topics", nargs="+", default=None, help="only these topics (full or contract name)")
    parser.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    parser.add_argument("--namespace", default=None, help="republish the axis topics under this namespace")
    parser.add_argument(
        "--wait-for-subscribers",
        type=checks.non_negative,
        default=0.0,
        metavar="S",
        help="wait up to S seconds until every topic has a subscriber before playing (said on stderr)",
    )
    parser.add_argument(
        "--delay", type=checks.non_negative, default=0.0, metavar="S", help="sleep S seconds before playing"
    )
    parser.add_argument("--live", action="store_true", help="serve the played axes on a Foxglove WebSocket too")
    parser.add_argument("--live-host", default="127.0.0.1", help="address of --live's server (default loopback)")
    parser.add_argument("--live-port", type=int, default=8765, help="port of --live's server (0 = a free one)")
    args = parser.parse_args(argv)
    if not 0 <= args.live_port <= 65535:
        parser.error(f"--live-port must be 0-65535, got {args.live_port}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = _parse(list(sys.argv[1:] if argv is None else argv))
    from ballscrew_ros.nodes.player import play

    try:
        return play(args)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
