"""``python -m ballscrew_ros bag {recover,info} ...``: repair and inspect rosbag2 MCAP bags (no ROS needed)."""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.load import bag_dir, bag_topics, custom_data
from ballscrew_ros.bag.recover import RECOVERED_KEY, recover
from ballscrew_ros.bag.stats import answer_gaps, answers_line, drops_of, gap_rows, recording_time
from ballscrew_ros.bag.writer import RECORDER_STATS_KEY, RUN_DESCRIPTION_KEY
from ballscrew_ros.cli.output import to_json

SIM_TIME_BEFORE_NS = 946_684_800 * 10**9
"""Log times before 2000-01-01 are simulated time (a sample's stamp k·T from t = 0), not a wall clock."""

GAINS = ("lam", "eta", "phi")
FUZZY_GAINS = ("fuzzy_s_scale", "fuzzy_sc_scale", "fuzzy_out_scale")
"""Controller config keys shown as ``gains`` (FSMC's fuzzy scales too)."""

_COMMON = ("node", "namespace", "version", "realtime")


def _recover(args: argparse.Namespace) -> int:
    report = recover(args.bag, args.output, force=args.force)
    print(report.summary())
    return 0


# ----------------------------------------------------------------------------------------------------- info
def _metadata(folder: Path) -> dict[str, Any]:
    meta_path = folder / "metadata.yaml"
    try:
        meta = yaml.load(meta_path.read_text("utf8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        return dict(meta["rosbag2_bagfile_information"])
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise BagError(f"{meta_path}: not rosbag2 metadata ({exc})") from None


def _ns(value: Any, key: str) -> int | None:
    try:
        return int(value[key])
    except (KeyError, TypeError, ValueError):
        return None


def bag_info(path: str) -> dict[str, Any]:
    """What ``bag info`` reports, as one dict: storage, size on disk, start, duration, topics (type, messages,
    mean rate), the run description (the nodes' dicts) and the recorder's drop report (None if absent)."""
    folder = bag_dir(path)
    meta = _metadata(folder)
    topics = bag_topics(folder)
    extra = custom_data(folder)
    duration_ns = _ns(meta.get("duration"), "nanoseconds")
    start_ns = _ns(meta.get("starting_time"), "nanoseconds_since_epoch")
    duration = None if duration_ns is None else duration_ns / 1e9
    files = sorted(p for p in folder.iterdir() if p.is_file())
    info: dict[str, Any] = {
        "bag": str(path),
        "storage": meta.get("storage_identifier") or None,
        "compression": meta.get("compression_format") or None,
        "files": [str(f) for f in meta.get("relative_file_paths") or []],
        "size_bytes": sum(f.stat().st_size for f in files),
        "start_ns": start_ns,
        "start_utc": None if start_ns is None else _utc(start_ns),
        "simulated_time": start_ns is not None and start_ns < SIM_TIME_BEFORE_NS,
        "duration_s": duration,
        "messages": sum(count for _, count in topics.values()),
        "topics": {
            name: {"type": msgtype, "messages": count, "rate_hz": _rate(count, duration)}
            for name, (msgtype, count) in sorted(topics.items())
        },
        "run_description": None,
        "recording": None,
    }
    if RUN_DESCRIPTION_KEY in extra:
        try:
            desc = json.loads(extra[RUN_DESCRIPTION_KEY])
        except json.JSONDecodeError as exc:
            raise BagError(f"{path}: the run description in metadata.yaml is not JSON ({exc})") from None
        info["run_description"] = desc if isinstance(desc, list) else [desc]
    if RECORDER_STATS_KEY in extra:
        try:
            stats = json.loads(extra[RECORDER_STATS_KEY])
            recovered = json.loads(extra[RECOVERED_KEY]) if RECOVERED_KEY in extra else None
            info["recording"] = _recording(stats, recovered, {t: v["type"] for t, v in info["topics"].items()})
        except (json.JSONDecodeError, AttributeError, TypeError, KeyError, ValueError) as exc:
            raise BagError(f"{path}: the recorder report in metadata.yaml is malformed ({exc})") from None
    return info


def _utc(ns: int) -> str:
    t = dt.datetime.fromtimestamp(ns // 10**9, tz=dt.UTC) + dt.timedelta(microseconds=(ns % 10**9) // 1000)
    return t.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def _rate(count: int, duration: float | None) -> float | None:
    """Mean message rate over the bag's span (Hz): (n − 1) intervals in the duration."""
    return (count - 1) / duration if duration and count >= 2 else None


def _recording(stats: Mapping[str, Any], recovered: Mapping[str, Any] | None, types: Mapping[str, str]) -> dict:
    rows = gap_rows(stats, types)
    return {
        "messages": int(stats.get("messages") or 0),
        "bytes": int(stats.get("bytes") or 0),
        "wall_s": None if recovered is not None else stats.get("wall_s"),
        "recovered": recovered,
        "max_backlog": int(stats.get("max_backlog") or 0),
        "error": stats.get("error"),
        "drops": drops_of(stats.get("topics") or {}),
        "answer_gaps": answer_gaps(stats),
        "topics": {r.pop("topic"): r for r in rows},
        "_stats": stats,
    }


def format_info(info: Mapping[str, Any]) -> str:
    """The text of ``bag info``: summary lines, the topic table, the run description, the drop table."""
    size = f"{info['size_bytes'] / 1e6:.2f} MB on disk"
    files = len(info["files"]) or "?"
    storage = f"{info['storage'] or '?'}{', ' + info['compression'] if info['compression'] else ''}"
    start = info["start_utc"] or "?"
    if info["simulated_time"]:
        start += f" (simulated time: t = {info['start_ns'] / 1e9:.3f} s; log times are sample stamps)"
    duration = "?" if info["duration_s"] is None else f"{info['duration_s']:.3f} s"
    lines = _pairs(
        [
            ("bag", info["bag"]),
            ("storage", f"{storage}, {files} file{'s' if files != 1 else ''}, {size}"),
            ("start (UTC)", start),
            ("duration", duration),
            ("messages", str(info["messages"])),
        ]
    )
    lines.append("")
    lines += _table(
        ["topic", "type", "messages", "rate Hz"],
        [
            [name, t["type"], str(t["messages"]), "-" if t["rate_hz"] is None else f"{t['rate_hz']:.1f}"]
            for name, t in info["topics"].items()
        ],
        right={2, 3},
    )
    lines.append("(rate: mean over the bag's duration)")
    if info["run_description"] is not None:
        lines += ["", "run description"]
        lines += ["  " + line for line in format_description(info["run_description"])]
    rec = info["recording"]
    if rec is not None:
        stats = rec["_stats"]
        when = recording_time(stats, rec["recovered"]) + (" of wall time" if rec["wall_s"] is not None else "")
        lines += ["", f"recording: {rec['messages']} messages written {when}"]
        rows = [
            [
                name,
                r["unit"],
                str(r["expected"]),
                str(r["received_stamps"]),
                str(r["missing"]),
                str(r["before_first"] or ""),
                f"{r['last_s']:.3f} s",
                "answer" if r["answer"] else "source",
            ]
            for name, r in rec["topics"].items()
        ]
        if rows:
            header = ["stamped topic", "counted in", "expected", "received", "missing", "before 1st",
                      "t = 0 …", "stream"]  # fmt: skip
            lines += ["  " + line for line in _table(header, rows, right={2, 3, 4, 5, 6})]
        backlog = f"; largest write backlog {rec['max_backlog']} messages" if rec["max_backlog"] else ""
        lines.append(f"drops: {rec['drops']} (missing samples of the source streams, from k = 0{backlog})")
        if any(rec["answer_gaps"].values()):
            lines.append(answers_line(rec["answer_gaps"]))
        if rec["error"]:
            lines.append(f"stopped early: {rec['error']}")
    return "\n".join(lines)


def _pairs(pairs: list[tuple[str, str]], wrap: int = 110) -> list[str]:
    """``key   value`` lines, values wrapped under themselves."""
    width = max((len(k) for k, _ in pairs), default=0) + 2
    out = []
    for key, value in pairs:
        chunks = textwrap.wrap(value, max(wrap - width, 40), break_on_hyphens=False) or [""]
        out.append(f"{key:<{width}}{chunks[0]}")
        out += [" " * width + c for c in chunks[1:]]
    return out


def _table(header: list[str], rows: list[list[str]], right: set[int] = frozenset()) -> list[str]:  # type: ignore[assignment]
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  ".join(
            c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        )

    return [line(header).rstrip()] + [line(r).rstrip() for r in rows]


def _value(v: Any) -> str:
    """A description value in words: numbers with %g, dicts as ``key value, …``, lists in brackets."""
    if isinstance(v, bool) or v is None:
        return {True: "true", False: "false", None: "none"}[v]
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, dict):
        return ", ".join(f"{k} {_value(x)}" for k, x in v.items())
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def format_description(descriptions: list[Any]) -> list[str]:
    """The run description as key/value lines per axis (namespace): controller, gains, reference, mode, then
    the rest of each node's keys (``controller config``, ``plant preset``, …), realtime and version once."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for d in descriptions:
        if isinstance(d, dict):
            groups.setdefault(str(d.get("namespace", "/")), []).append(d)
    out: list[str] = []
    for namespace, nodes in groups.items():
        if len(groups) > 1:
            out.append(f"axis {namespace}")
        lines = _pairs(_description_pairs(nodes))
        out += ["  " + line for line in lines] if len(groups) > 1 else lines
    return out


def _description_pairs(nodes: list[dict[str, Any]]) -> list[tuple[str, str]]:
    head: dict[str, str] = {}  # controller, gains, reference, mode: in this order
    rest: list[tuple[str, str]] = []
    names = [str(d.get("node", i)) for i, d in enumerate(nodes)]
    for name, d in zip(names, nodes, strict=True):
        d = dict(d)
        ctl = d.pop("controller", None)
        if ctl is not None:
            ctl_name = (ctl.get("type") or ctl.get("name")) if isinstance(ctl, dict) else ctl
            head["controller"] = _value(ctl_name)
            config = dict(d.pop("config", None) or {})
            keys = GAINS + (FUZZY_GAINS if ctl_name == "fsmc" else ())
            gains = {k: config.pop(k) for k in keys if k in config}
            if gains:
                head["gains"] = _value(gains)
            rest += [(f"config {k}", _value(v)) for k, v in config.items()]
        ref = d.pop("reference", None)
        if isinstance(ref, dict):
            ref = dict(ref)
            kind = ref.pop("type", "?")
            head["reference"] = f"{kind}: {_value(ref)}" if ref else str(kind)
        elif ref is not None:
            head["reference"] = _value(ref)
        mode = d.pop("mode", None)
        if mode is not None:
            rates = {k: d.pop(k) for k in ("rate_hz", "clock_rate_hz") if k in d}
            head["mode"] = f"{mode} ({_value(rates)})" if rates else str(mode)
        rest += [(f"{name} {k}", _value(v)) for k, v in d.items() if k not in _COMMON]
    order = ("controller", "gains", "reference", "mode")
    pairs = [("nodes", ", ".join(names))] + [(k, head[k]) for k in order if k in head] + rest
    for key in ("realtime", "version"):
        values = {_value(d[key]) for d in nodes if key in d}
        if len(values) == 1:
            pairs.append((key, values.pop() + (" (every node)" if len(nodes) > 1 else "")))
        else:
            pairs += [(f"{n} {key}", _value(d[key])) for n, d in zip(names, nodes, strict=True) if key in d]
    return pairs


def _info(args: argparse.Namespace) -> int:
    info = bag_info(args.bag)
    if args.json:
        rec = info["recording"]
        if rec is not None:
            rec.pop("_stats")
        print(to_json(info, indent=2))
    else:
        print(format_info(info))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ballscrew_ros bag", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("recover", help="rebuild a valid bag from the complete chunks of a killed recording")
    p.add_argument("bag", help="bag folder (or its .mcap) left by a killed recorder")
    p.add_argument("-o", "--output", default=None, help="write the recovered bag here (default: in place)")
    p.add_argument("--force", action="store_true", help="rebuild even if the bag looks intact")
    p.set_defaults(func=_recover)
    p = sub.add_parser(
        "info",
        help="topics (type, messages, rate), duration, start, size, run description and drop report of a bag",
    )
    p.add_argument("bag")
    p.add_argument("--json", action="store_true", help="print one JSON object (null for an unknown figure)")
    p.set_defaults(func=_info)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
