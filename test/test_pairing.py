"""The controller's sample pairing without ROS: state k with setpoint k, backlog, resends, skips and resets."""

from __future__ import annotations

from ballscrew_ros.loop.pairing import SamplePairing
from ballscrew_ros.loop.trajectory import ReferenceSample


def _ref(k: int) -> ReferenceSample:
    return ReferenceSample(float(k), 0.0, 0.0)


def _answer_all(pairing: SamplePairing, pairs) -> list[tuple[int, int]]:
    for p in pairs:
        assert p.ref == _ref(p.k)  # always the setpoint of its own sample
        pairing.answered(p.k, ("u", p.k))
    return [(p.k, p.steps) for p in pairs]


def test_states_wait_for_their_setpoints_and_are_answered_in_order() -> None:
    pairing = SamplePairing(max_gap=100)
    assert _answer_all(pairing, pairing.state(0, 0.0, 0.0).pairs) == []  # setpoint 0 not there yet
    assert _answer_all(pairing, pairing.state(1, 0.1, 0.0).pairs) == []
    for k in range(3):
        pairing.reference(k, _ref(k))
    assert _answer_all(pairing, pairing.drain()) == [(0, 1), (1, 1)]
    assert _answer_all(pairing, pairing.state(2, 0.2, 0.0).pairs) == [(2, 1)]  # setpoint ahead: at once
    assert pairing.refs == {} and pairing.pending == {}


def test_a_resend_is_answered_again_and_a_skip_spans_the_gap() -> None:
    pairing = SamplePairing(max_gap=100)
    for k in range(10):
        pairing.reference(k, _ref(k))
    _answer_all(pairing, pairing.state(0, 0.0, 0.0).pairs)
    assert pairing.state(0, 0.0, 0.0).resend == ("u", 0) and pairing.counts["resends"] == 1
    assert _answer_all(pairing, pairing.state(4, 0.0, 0.0).pairs) == [(4, 4)]  # ξ, ẑ integrate over 4 T
    assert pairing.counts["skipped"] == 3


def test_setpoints_that_never_come_and_the_backlog_bound() -> None:
    warnings: list[str] = []
    pairing = SamplePairing(max_gap=100, backlog=3, warn=warnings.append)
    for k in range(5):
        assert pairing.state(k, 0.0, 0.0).pairs == []
    assert sorted(pairing.pending) == [2, 3, 4] and "no reference for sample 1" in warnings[-1]
    pairing.reference(4, _ref(4))  # 2 and 3 were sent before we listened: never answered
    assert _answer_all(pairing, pairing.drain()) == [(4, 1)] and pairing.counts["unanswered"] == 2


def test_a_stamp_going_back_or_jumping_resets() -> None:
    warnings: list[str] = []
    pairing = SamplePairing(max_gap=50, warn=warnings.append)
    for k in range(10):
        pairing.reference(k, _ref(k))
        _answer_all(pairing, pairing.state(k, 0.0, 0.0).pairs)
    for k in range(10, 12):
        pairing.reference(k, _ref(k))  # the old run's lookahead
    pairing.reference(0, _ref(0))  # a restarted reference starts again at 0
    out = pairing.state(0, 0.0, 0.0)
    assert out.reset and _answer_all(pairing, out.pairs) == [(0, 1)] and "went back" in warnings[-1]
    assert 10 not in pairing.refs and pairing.counts["resets"] == 1
    pairing.reference(200, _ref(200))
    out = pairing.state(200, 0.0, 0.0)
    assert out.reset and _answer_all(pairing, out.pairs) == [(200, 1)] and "jumped 200 samples" in warnings[-1]
