"""What a recording got: per-topic stamp counts from k = 0 of the run, drops vs unanswered samples, and the
report ``bag info`` and the recorder print.

Stamps are k·T and a run starts at k = 0 (README "Topic contract"), so a stamped topic should hold every k from 0
to its last stamp: ``expected`` counts from k = 0, not from the first stamp received, and the samples before the
first one received are ``missing`` too (``before_first`` of them: a recorder that matched late or started after
the run). The gaps of the source streams (``joint_states``, ``reference``, ``/clock``) are drops; those of the
controller's answers (:data:`ANSWER_TOPICS`) are samples the controller did not answer, not drops.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from ballscrew_ros.wire.cdr import stamp_ns as cdr_stamp_ns
from ballscrew_ros.wire.cdr import trajectory_stamps

ANSWER_TOPICS = ("torque_command", "controller_state")
"""Stamped with the sample they answer: a gap there can be a sample the controller skipped, not a drop."""


def is_answer(topic: str) -> bool:
    return topic.rsplit("/", 1)[-1] in ANSWER_TOPICS


@dataclass(slots=True)
class TopicStats:
    """Per-topic counts: ``received`` messages, distinct stamps, and ``missing`` = the k·T stamps from k = 0 to
    the last one that are absent (``before_first`` of them before the first stamp received)."""

    topic: str
    received: int = 0
    distinct_stamps: int = 0
    duplicates: int = 0
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None
    period_ns: int | None = None
    expected: int | None = None
    missing: int | None = None
    before_first: int | None = None


class StampCounter:
    """Counts the k·T stamps of one topic and finds the gaps (messages published but never received)."""

    def __init__(self, topic: str, period_ns: int | None = None, trajectory: bool = False) -> None:
        self.topic = topic
        self.period_ns = period_ns
        self.trajectory = trajectory
        self.stamps: list[int] = []

    def add(self, stamp_ns: int) -> None:
        self.stamps.append(stamp_ns)

    def add_message(self, data: bytes | memoryview) -> None:
        """The stamp of a message, or of each point of a trajectory (stamp + time_from_start)."""
        if self.trajectory:
            self.stamps += trajectory_stamps(bytes(data))
        else:
            self.stamps.append(cdr_stamp_ns(data))

    def stats(self, received: int) -> TopicStats:
        out = TopicStats(self.topic, received=received)
        if not self.stamps:
            return out
        distinct = sorted(set(self.stamps))
        out.distinct_stamps = len(distinct)
        out.duplicates = len(self.stamps) - len(distinct)
        out.first_stamp_ns, out.last_stamp_ns = distinct[0], distinct[-1]
        period = self.period_ns
        if period is None and len(distinct) >= 2:
            steps = sorted(b - a for a, b in itertools.pairwise(distinct))
            period = steps[len(steps) // 2]  # the median spacing is T even with a few gaps
        out.period_ns = period
        counted = from_zero(asdict(out))
        out.expected, out.missing, out.before_first = (counted[k] for k in ("expected", "missing", "before_first"))
        return out


def from_zero(s: Mapping[str, Any]) -> dict[str, Any]:
    """A topic's stats dict with ``expected``, ``missing``, ``before_first`` counted from k = 0 to its last stamp
    (from its period, last and first stamp and distinct stamps; also fixes a report counted from the first)."""
    period, first, last = s.get("period_ns"), s.get("first_stamp_ns"), s.get("last_stamp_ns")
    if not period or first is None or last is None:
        return {**s, "expected": None, "missing": None, "before_first": None}
    expected = round(max(last, 0) / period) + 1  # k = 0 … last
    missing = max(0, expected - int(s.get("distinct_stamps") or 0))
    return {**s, "expected": expected, "missing": missing, "before_first": max(0, round(first / period))}


@dataclass(slots=True)
class RecordingStats:
    """What a recording got: per-topic stats, totals, wall duration (None: unknown, as for a recovered bag), the
    largest write-queue backlog, and the write ``error`` that ended it early (None: it ran to its stop)."""

    path: str
    topics: dict[str, TopicStats] = field(default_factory=dict)
    messages: int = 0
    bytes: int = 0
    wall_s: float | None = 0.0
    max_backlog: int = 0
    error: str | None = None
    discarded: int = 0

    @property
    def missing(self) -> int:
        return sum(s.missing or 0 for s in self.topics.values())

    @property
    def drops(self) -> int:
        return drops_of(self.as_topics())

    def as_topics(self) -> dict[str, dict[str, Any]]:
        return {t: asdict(s) for t, s in self.topics.items()}

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["missing"] = self.missing
        out["drops"] = self.drops
        return out

    def summary(self) -> str:
        return "\n".join(report(self.as_dict()))


def drops_of(topics: Mapping[str, Mapping[str, Any]]) -> int:
    """Missing samples of the source streams (every stamped topic but the controller's answers)."""
    return sum(from_zero(s)["missing"] or 0 for t, s in topics.items() if not is_answer(t))


def unit_of(s: Mapping[str, Any], msgtype: str = "") -> str:
    """What a topic's stamps count: ``points`` for a trajectory (a message carries many, each stamped
    stamp + time_from_start; known from ``msgtype``, else from more stamps than messages), else ``messages``."""
    if msgtype.endswith("JointTrajectory") or int(s.get("distinct_stamps") or 0) > int(s.get("received") or 0):
        return "points"
    return "messages"


def gap_rows(stats: Mapping[str, Any], msgtypes: Mapping[str, str] | None = None) -> list[dict[str, Any]]:
    """One dict per stamped topic of a recorder-stats dict, counted in the topic's unit (:func:`unit_of`):
    ``messages`` received, ``unit``, ``expected`` / ``received_stamps`` / ``missing`` / ``before_first``
    (k·T stamps from k = 0), ``duplicates``, ``period_s``, ``last_s`` (s), ``answer`` (a controller's answer:
    a gap is an unanswered sample, not a drop)."""
    rows = []
    for name, s in (stats.get("topics") or {}).items():
        s = from_zero(s)
        if s.get("expected") is None:
            continue
        rows.append(
            {
                "topic": name,
                "unit": unit_of(s, (msgtypes or {}).get(name, "")),
                "messages": int(s.get("received") or 0),
                "expected": s["expected"],
                "received_stamps": int(s.get("distinct_stamps") or 0),
                "missing": s["missing"],
                "before_first": s["before_first"],
                "duplicates": int(s.get("duplicates") or 0),
                "period_s": s["period_ns"] / 1e9,
                "last_s": (s["expected"] - 1) * s["period_ns"] / 1e9,
                "answer": is_answer(name),
            }
        )
    return rows


def report(stats: Mapping[str, Any], recovered: Mapping[str, Any] | None = None) -> list[str]:
    """The lines of a recorder-stats dict (``custom_data`` ``ballscrew_ros.recorder_stats``): totals, per topic
    received / expected / missing (in points for a trajectory topic: :func:`unit_of`), drops (source streams)
    apart from unanswered samples (the answers)."""
    topics = {t: from_zero(s) for t, s in (stats.get("topics") or {}).items()}
    lines = [f"recorded {stats.get('messages', 0)} messages{_size(stats)} {recording_time(stats, recovered)}"]
    for name, s in topics.items():
        gap = ""
        points = unit_of(s) == "points"
        if s.get("expected") is not None:
            span = (s["expected"] - 1) * s["period_ns"] / 1e9
            unit = " points" if points else ""
            gap = f", expected {s['expected']}{unit} (t = 0 … {span:.3f} s), missing {s['missing']}{unit}"
            if s.get("before_first"):
                gap += f" ({s['before_first']} before the first received)"
        received = f"{s.get('received', 0)} messages" if points else f"{s.get('received', 0)}"
        lines.append(f"  {name}: received {received}{gap}")
    lines.append(drops_line(stats))
    answers = answer_gaps(stats)
    if any(answers.values()):
        lines.append(answers_line(answers))
    if stats.get("error"):
        lines.append(f"stopped early: {stats['error']}")
    return lines


def _size(stats: Mapping[str, Any]) -> str:
    return f" ({stats['bytes'] / 1e6:.2f} MB)" if stats.get("bytes") else ""


def recording_time(stats: Mapping[str, Any], recovered: Mapping[str, Any] | None = None) -> str:
    """``in 14.5 s``, or why the recording's wall time is unknown (a recovered bag: where it came from)."""
    if recovered is not None:
        return (
            f"recovered from {recovered.get('chunks')} complete chunks of {recovered.get('source')} (torn tail of "
            f"{recovered.get('dropped_bytes')} bytes dropped); the recording's wall time is unknown"
        )
    wall = stats.get("wall_s")
    return "wall time unknown" if wall is None else f"in {wall:.1f} s"


def drops_line(stats: Mapping[str, Any]) -> str:
    """``drops: N`` (source streams, from k = 0) and the largest write backlog."""
    topics = {t: from_zero(s) for t, s in (stats.get("topics") or {}).items()}
    backlog = stats.get("max_backlog")
    return f"drops: {drops_of(topics)}" + (f" (largest write backlog {backlog} messages)" if backlog else "")


def answer_gaps(stats: Mapping[str, Any]) -> dict[str, int]:
    """Unanswered samples of the controller's answers, by topic (``/torque_command``: 3)."""
    topics = {t: from_zero(s) for t, s in (stats.get("topics") or {}).items()}
    return {t: s.get("missing") or 0 for t, s in topics.items() if is_answer(t)}


def answers_line(answers: Mapping[str, int]) -> str:
    """``answer gaps, not drops: torque_command 3, …`` (leaf names, whole topics when several axes share one)."""
    leaves = [t.rsplit("/", 1)[-1] for t in answers]
    names = leaves if len(set(leaves)) == len(leaves) else list(answers)
    per = ", ".join(f"{name} {n}" for name, n in zip(names, answers.values(), strict=True))
    return (f"answer gaps, not drops: {per} (samples the controller skipped, or answered before this recorder "
            "matched)")  # fmt: skip
