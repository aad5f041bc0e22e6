"""``python -m ballscrew_ros bag {recover,info} ...``: repair and inspect rosbag2 MCAP bags (no ROS needed)."""

from __future__ import annotations

import argparse
import json
import sys

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.load import bag_topics, custom_data
from ballscrew_ros.bag.recover import RECOVERED_KEY, recover
from ballscrew_ros.bag.stats import report
from ballscrew_ros.bag.writer import RECORDER_STATS_KEY, RUN_DESCRIPTION_KEY


def _recover(args: argparse.Namespace) -> int:
    report = recover(args.bag, args.output, force=args.force)
    print(report.summary())
    return 0


def _info(args: argparse.Namespace) -> int:
    topics = bag_topics(args.bag)
    extra = custom_data(args.bag)
    width = max(map(len, topics), default=5)
    print(f"bag: {args.bag}")
    for name, (msgtype, count) in sorted(topics.items()):
        print(f"  {name:<{width}}  {count:>8}  {msgtype}")
    if RUN_DESCRIPTION_KEY in extra:
        print(f"run description: {extra[RUN_DESCRIPTION_KEY]}")
    if RECORDER_STATS_KEY in extra:
        try:
            stats = json.loads(extra[RECORDER_STATS_KEY])
            recovered = json.loads(extra[RECOVERED_KEY]) if RECOVERED_KEY in extra else None
            lines = report(stats, recovered)
        except (json.JSONDecodeError, AttributeError, TypeError, KeyError) as exc:
            raise BagError(f"{args.bag}: the recorder report in metadata.yaml is malformed ({exc})") from None
        print("recorder: " + "\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ballscrew_ros bag", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("recover", help="rebuild a valid bag from the complete chunks of a killed recording")
    p.add_argument("bag", help="bag folder (or its .mcap) left by a killed recorder")
    p.add_argument("-o", "--output", default=None, help="write the recovered bag here (default: in place)")
    p.add_argument("--force", action="store_true", help="rebuild even if the bag looks intact")
    p.set_defaults(func=_recover)
    p = sub.add_parser("info", help="topics, message counts, run description and drop report of a bag")
    p.add_argument("bag")
    p.set_defaults(func=_info)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
