"""The tracking pairs of bringup's monitor and the live view: state k with setpoint k, whichever comes first."""

from __future__ import annotations

import pytest

from ballscrew_ros.wire.tracking import TrackingPairs


def test_either_half_first_pairs_once() -> None:
    pairs = TrackingPairs()
    assert pairs.state(0, 1.0) is None and pairs.reference(0, 0.5) == (1.0, 0.5)
    assert pairs.reference(1, 0.25) is None and pairs.state(1, 2.0) == (2.0, 0.25)
    assert pairs.states == {} and pairs.refs == {}


def test_a_stream_far_behind_the_other_loses_no_pair() -> None:
    """A starved reader takes 5000 states before the 5000 setpoints of the same samples: all 5000 pair."""
    pairs = TrackingPairs()
    assert all(pairs.state(k, float(k)) is None for k in range(5000))
    got = [pairs.reference(k, 0.5 * k) for k in range(5000)]
    assert got == [(float(k), 0.5 * k) for k in range(5000)] and pairs.states == {}


def test_a_half_whose_partner_stream_went_past_it_is_dropped() -> None:
    pairs = TrackingPairs()
    for k in range(5):
        pairs.reference(k, 0.0)
    assert pairs.state(3, 1.0) == (1.0, 0.0)  # states 0-2 were lost: their setpoints can never pair
    assert sorted(pairs.refs) == [4]
    pairs.state(7, 1.0)  # state 4 lost too
    assert pairs.refs == {} and sorted(pairs.states) == [7]


def test_a_stream_whose_partner_stopped_keeps_at_most_the_limit() -> None:
    pairs = TrackingPairs(limit=10)
    for k in range(100):
        pairs.state(k, 0.0)
    assert sorted(pairs.states) == list(range(90, 100))
    with pytest.raises(ValueError, match="limit must be >= 1"):
        TrackingPairs(limit=0)
