"""``python -m ballscrew_ros play BAG [--rate R] [--topics ...] [--loop]``: republish a bag with its timing.

The stand-in for ``ros2 bag play`` in a venv: each message's serialized bytes are published unchanged at its
recorded log time (scaled by ``--rate``), on a publisher with the QoS the bag says was offered (so the latched
``run_description`` is transient-local again). ``--namespace NS`` moves the axis topics into NS, e.g. to drive
another controller with a recorded reference. Ctrl-C stops.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path
from typing import Any

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.load import bag_dir
from ballscrew_ros.wire.topics import relative, resolve


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="ballscrew_ros play", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (1 = recorded timing)")
    parser.add_argument("--topics", nargs="+", default=None, help="only these topics (full or contract name)")
    parser.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    parser.add_argument("--namespace", default=None, help="republish the axis topics under this namespace")
    parser.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds until every topic has a subscriber before playing",
    )
    parser.add_argument("--delay", type=float, default=0.0, metavar="S", help="sleep S seconds before playing")
    args = parser.parse_args(argv)
    if args.delay < 0:
        parser.error("--delay must be >= 0")
    if not (args.rate > 0 and args.rate < float("inf")):
        parser.error(f"--rate must be a finite number > 0, got {args.rate}")
    if args.wait_for_subscribers < 0:
        parser.error("--wait-for-subscribers must be >= 0")
    return args


def _message_class(msgtype: str) -> Any:
    pkg, kind, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        raise BagError(f"message type {msgtype!r} of the bag is not importable here") from None


def _qos(offered: list[Any]) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    if offered:
        first = offered[0]
        if first.reliability.name == "BEST_EFFORT":
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if first.durability.name == "TRANSIENT_LOCAL":
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
            qos.depth = max(1, first.depth)
    return qos


def _selected(topic: str, wanted: list[str] | None) -> bool:
    return wanted is None or topic in wanted or relative(topic) in wanted


def play(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.node import Node
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import ReaderError

    folder = bag_dir(args.bag)
    rclpy.init()
    node = Node("bag_player")
    try:
        try:
            reader = AnyReader([folder])
            reader.open()
        except (AnyReaderError, ReaderError, OSError) as exc:
            raise BagError(f"{folder}: cannot read bag ({exc})") from None
        conns = [c for c in reader.connections if _selected(c.topic, args.topics)]
        if not conns:
            have = sorted({c.topic for c in reader.connections})
            raise BagError(f"{folder}: none of the topics {args.topics} in the bag (it has {have})")
        pubs = {}
        for c in conns:
            name = c.topic if args.namespace is None else resolve(relative(c.topic), args.namespace)
            offered = getattr(c.ext, "offered_qos_profiles", [])
            pubs[c.id] = node.create_publisher(_message_class(c.msgtype), name, _qos(offered))
        deadline = time.monotonic() + args.wait_for_subscribers
        while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in pubs.values()):
            time.sleep(0.01)
        time.sleep(args.delay)  # e.g. let a just-matched reliable reader finish its handshake
        total = 0
        while True:
            start_wall = time.monotonic()
            start_log: int | None = None
            for conn, log_time, raw in reader.messages(connections=conns):
                if start_log is None:
                    start_log = log_time
                due = start_wall + (log_time - start_log) * 1e-9 / args.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pubs[conn.id].publish(bytes(raw))
                total += 1
            if not args.loop:
                break
        reader.close()
        time.sleep(0.2)  # let reliable writers deliver the tail before the node goes away
        print(f"played {total} messages from {folder}", file=sys.stderr)
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def main(argv: list[str] | None = None) -> int:
    args = _parse(list(sys.argv[1:] if argv is None else argv))
    try:
        return play(args)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
