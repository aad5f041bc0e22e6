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


def report(stats: Mapping[str, Any], recovered: Mapping[str, Any] | None = None) -> list[str]:
    """The lines of a recorder-stats dict (``custom_data`` ``ballscrew_ros.recorder_stats``): totals, per topic
    received / expected / missing, drops (source streams) apart from unanswered samples (the answers)."""
    topics = {t: from_zero(s) for t, s in (stats.get("topics") or {}).items()}
    wall = stats.get("wall_s")
    if recovered is not None:
        when = (
            f"recovered from {recovered.get('chunks')} complete chunks of {recovered.get('source')} (torn tail of "
            f"{recovered.get('dropped_bytes')} bytes dropped); the recording's wall time is unknown"
        )
    elif wall is None:
        when = "wall time unknown"
    else:
        when = f"in {wall:.1f} s"
    size = f" ({stats['bytes'] / 1e6:.2f} MB)" if stats.get("bytes") else ""
    lines = [f"recorded {stats.get('messages', 0)} messages{size} {when}"]
    for name, s in topics.items():
        gap = ""
        if s.get("expected") is not None:
            span = (s["expected"] - 1) * s["period_ns"] / 1e9
            gap = f", expected {s['expected']} (t = 0 … {span:.3f} s), missing {s['missing']}"
            if s.get("before_first"):
                gap += f" ({s['before_first']} before the first received)"
        lines.append(f"  {name}: received {s.get('received', 0)}{gap}")
    backlog = stats.get("max_backlog")
    backlog_text = f" (largest write backlog {backlog} messages)" if backlog else ""
    lines.append(f"drops: {drops_of(topics)}{backlog_text}")
    answers = {t.rsplit("/", 1)[-1]: s.get("missing") or 0 for t, s in topics.items() if is_answer(t)}
    if any(answers.values()):
        per = ", ".join(f"{t} {n}" for t, n in answers.items())
        lines.append(f"answer gaps, not drops: {per} (samples the controller skipped, or answered before this "
                     "recorder matched)")  # fmt: skip
    if stats.get("error"):
        lines.append(f"stopped early: {stats['error']}")
    return lines
