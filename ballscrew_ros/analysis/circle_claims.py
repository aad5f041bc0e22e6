"""The chapter's §7 statements on the two-axis circular test as verdicts computed from ISO 230-4 results.

Input: ``tests[controller]`` = one :class:`~ballscrew_ros.analysis.dbb.BidirectionalTest` per feed and the
shrink of the mean radius with feed (:func:`~ballscrew_ros.analysis.dbb.radius_shrink`) per controller and
direction. Output: one :class:`CircleVerdict` per statement. A spike counts when it reaches the double ball bar's
resolution (:data:`ballscrew_ros.analysis.claims.ZERO_ERROR_UM`, §7.1); a peak is at a reversal when it lies
within :data:`REVERSAL_ZONE_DEG` of an axis reversal. A statement without the data to judge it (the radius
shrink of a test at a single feed, a run without a finite path) is ``not evaluated`` with the reason, as in
:mod:`ballscrew_ros.analysis.claims`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballscrew_ros.analysis.claims import CONFIRMED, NOT_EVALUATED, PARTLY, REFUTED, ZERO_ERROR_UM
from ballscrew_ros.analysis.dbb import BidirectionalTest, RadiusShrink
from ballscrew_ros.analysis.metrics import UM

REVERSAL_ZONE_DEG = 10.0
"""Half-width (°) of the zone around an axis reversal (0°, 90°, 180°, 270°) where the largest |ΔR| must lie."""
QUADRANT_DEG = 90.0
MM_PER_MIN = 6e4
"""Feed conversion: m/s → mm/min."""


@dataclass(frozen=True)
class CircleVerdict:
    """One §7 statement per controller: ``verdict`` (one of :data:`ballscrew_ros.analysis.claims.VERDICTS`), the
    figures behind it and, when not evaluated, the ``reason``."""

    key: str
    statement: str
    per_controller: dict[str, str]
    verdict: str
    figures: dict[str, Any]
    reason: str = ""

    @property
    def shown(self) -> str:
        """The verdict as shown: ``not evaluated (<reason>)`` or the verdict itself."""
        return f"{self.verdict} ({self.reason})" if self.reason else self.verdict


def grade(flags: Sequence[bool | None]) -> str:
    """'confirmed' if every flag holds, 'refuted' if none, else 'partly'; 'not evaluated' if there are no flags
    or one is None (no data to judge it)."""
    if not flags or any(f is None for f in flags):
        return NOT_EVALUATED
    held = sum(bool(f) for f in flags)
    if held == 0:
        return REFUTED
    return CONFIRMED if held == len(flags) else PARTLY


def overall(per_controller: Mapping[str, str]) -> str:
    """The statement's verdict from the controllers': 'not evaluated' if any is (or there are none), the common
    verdict if all agree, else 'partly'."""
    grades = set(per_controller.values())
    if not grades or NOT_EVALUATED in grades:
        return NOT_EVALUATED
    return grades.pop() if len(grades) == 1 else PARTLY


def feed_label(feed: float) -> str:
    """A feed (m/s) as ``'<n> mm/min'``."""
    return f"{feed * MM_PER_MIN:.0f} mm/min"


def by_feed(tests: Mapping[str, Sequence[BidirectionalTest]]) -> dict[str, list[BidirectionalTest]]:
    """``tests[controller]`` sorted by feed; ValueError unless every controller has the same number (>= 1)."""
    if not tests:
        raise ValueError("circle_section needs at least one controller")
    counts = {len(ts) for ts in tests.values()}
    if len(counts) != 1 or counts == {0}:
        raise ValueError(f"every controller needs the same number (>= 1) of feeds, got {counts}")
    return {c: sorted(ts, key=lambda t: t.cw.feed) for c, ts in tests.items()}


def _reversal_peaks(tests: Mapping[str, Sequence[BidirectionalTest]]) -> CircleVerdict:
    resolution = ZERO_ERROR_UM / UM
    per: dict[str, str] = {}
    figs: dict[str, Any] = {}
    for c, ts in tests.items():
        flags: list[bool | None] = []
        fc: dict[str, Any] = {}
        for t in ts:
            for run in (t.cw, t.ccw):
                sizes = [max(sp.height, -sp.depth) for sp in run.spikes]
                dev = np.abs(np.asarray(run.deviation, dtype=float))
                if dev.size == 0 or not np.isfinite(dev).all():
                    flags.append(None)  # no path to judge
                    fc[f"{feed_label(run.feed)} {run.direction}"] = {"peak_at_reversal": None}
                    continue
                k = int(np.argmax(dev))
                ang = math.degrees(float(run.angles[k])) % QUADRANT_DEG
                in_zone = min(ang, QUADRANT_DEG - ang) <= REVERSAL_ZONE_DEG
                flags.append(bool(sizes) and min(sizes) >= resolution and in_zone)
                fc[f"{feed_label(run.feed)} {run.direction}"] = {
                    "min_spike_um": min(sizes) * UM if sizes else math.nan,
                    "max_spike_um": max(sizes) * UM if sizes else math.nan,
                    "peak_at_reversal": in_zone,
                }
        per[c] = grade(flags)
        figs[c] = fc
    reversals = ", ".join(f"{a:g}°" for a in np.arange(0.0, 360.0, QUADRANT_DEG))
    statement = f"reversal peaks from stick motion at the axis reversals ({reversals})"
    verdict = overall(per)
    lacking = [c.upper() for c, v in per.items() if v == NOT_EVALUATED]
    reason = "" if verdict != NOT_EVALUATED else f"no finite ΔR path for {', '.join(lacking) or 'any controller'}"
    return CircleVerdict("reversal_peaks", statement, per, verdict, figs, reason)


def _radius_shrink(
    tests: Mapping[str, Sequence[BidirectionalTest]], shrink: Mapping[str, Mapping[str, RadiusShrink]]
) -> CircleVerdict:
    per: dict[str, str] = {}
    figs: dict[str, Any] = {}
    for c in tests:
        by_dir = shrink.get(c, {})
        per[c] = grade([s.shrinks for s in by_dir.values()])
        figs[c] = {
            d: {feed_label(f): dev * UM for f, dev in zip(s.feeds, s.radius_deviations, strict=True)}
            for d, s in by_dir.items()
        }
    verdict = overall(per)
    reason = ""
    if verdict == NOT_EVALUATED:
        feeds = sorted({t.cw.feed for ts in tests.values() for t in ts})
        ran = ", ".join(feed_label(f) for f in feeds) or "none"
        reason = f"a shrink with feed needs circles at two or more feeds, this test ran {len(feeds)} ({ran})"
    statement = "the circle's radius shrinks as the feed rises"
    return CircleVerdict("radius_shrink", statement, per, verdict, figs, reason)


def circle_verdicts(
    tests: Mapping[str, Sequence[BidirectionalTest]], shrink: Mapping[str, Mapping[str, RadiusShrink]]
) -> list[CircleVerdict]:
    """The chapter's §7 statements, judged on the simulated circles.

    *Reversal peaks from stick motion*: at every axis reversal (4 per turn, CW and CCW, every feed) the path shows
    a spike — outward height or inward dip — of at least the DBB resolution, and the largest |ΔR| of the turn lies
    in a reversal zone (within :data:`REVERSAL_ZONE_DEG` of 0/90/180/270°). *Radius shrinks as feed rises*: the
    mean radius deviation falls strictly with feed (Fig 21), both directions; not evaluated for a controller
    without a shrink in ``shrink`` (a test at a single feed).
    """
    return [_reversal_peaks(tests), _radius_shrink(tests, shrink)]
