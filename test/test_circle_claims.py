"""The §7 verdicts: the grading, the feed ordering and both statements on short simulated circles."""

from __future__ import annotations

import pytest

from ballscrew_ros.analysis import circle_claims as cc
from ballscrew_ros.analysis.dbb import radius_shrink
from ballscrew_ros.studies.circle import bidirectional, simulate_circle

pytestmark = pytest.mark.numeric


def test_grade_and_feed_label() -> None:
    assert [cc.grade(f) for f in ([True, True], [True, False], [False], [], [True, None])] == [
        "confirmed",
        "partly",
        "refuted",
        "not evaluated",  # nothing to judge
        "not evaluated",  # one check without data
    ]
    assert cc.overall({"smc": "confirmed", "fsmc": "refuted"}) == "partly"
    assert cc.overall({"smc": "confirmed", "fsmc": "not evaluated"}) == "not evaluated"
    assert cc.overall({}) == "not evaluated"
    assert cc.feed_label(0.1 / 60) == "100 mm/min"


def test_verdicts_on_two_feeds() -> None:
    tests = [
        bidirectional(*(simulate_circle("fsmc", 1.0, f, d, settle=0.125) for d in ("cw", "ccw"))) for f in (2, 1)
    ]
    ordered = cc.by_feed({"fsmc": tests})
    assert [t.cw.feed for t in ordered["fsmc"]] == sorted(t.cw.feed for t in tests)
    shrink = {"fsmc": {d: radius_shrink([getattr(t, d) for t in ordered["fsmc"]]) for d in ("cw", "ccw")}}
    peaks, radius = cc.circle_verdicts(ordered, shrink)
    assert peaks.key == "reversal_peaks" and "(0°, 90°, 180°, 270°)" in peaks.statement
    assert radius.key == "radius_shrink"
    for v in (peaks, radius):
        assert v.verdict in ("confirmed", "partly", "refuted") and set(v.per_controller) == {"fsmc"}
    feeds = [cc.feed_label(t.cw.feed) for t in ordered["fsmc"]]
    assert list(peaks.figures["fsmc"]) == [f"{f} {d}" for f in feeds for d in ("cw", "ccw")]
    assert list(radius.figures["fsmc"]["cw"]) == feeds
    with pytest.raises(ValueError, match="same number"):
        cc.by_feed({"fsmc": tests, "smc": tests[:1]})
    with pytest.raises(ValueError, match="at least one controller"):
        cc.by_feed({})


def test_radius_shrink_at_a_single_feed_is_not_evaluated() -> None:
    """One feed has no shrink with feed to judge: 'not evaluated' with the reason, never 'partly' or 'refuted'."""
    tests = {"fsmc": [bidirectional(*(simulate_circle("fsmc", 1.0, 2.0, d, settle=0.125) for d in ("cw", "ccw")))]}
    peaks, radius = cc.circle_verdicts(cc.by_feed(tests), {})
    assert peaks.verdict in ("confirmed", "partly", "refuted") and peaks.reason == ""
    assert radius.verdict == "not evaluated" and radius.per_controller == {"fsmc": "not evaluated"}
    assert "two or more feeds" in radius.reason and "ran 1 (754 mm/min)" in radius.reason
    assert radius.shown == f"not evaluated ({radius.reason})"
