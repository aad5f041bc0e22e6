"""The relay node's modes without ROS: the lockstep relay answers from the seeded link (resends repeated, a plant
restart a new run), the realtime delay line publishes from its thread after the drawn delays."""

from __future__ import annotations

import time

import pytest
from conftest import wait_until

from ballscrew_ros.loop.impairment import Impairment, Link
from ballscrew_ros.loop.relay_link import DelayLineRelay, LockstepRelay, impairment_from_params

pytestmark = pytest.mark.numeric

MS = 1_000_000
PARAMS = {"delay_ms": 2.0, "jitter_ms": 0.5, "loss": 0.1, "seed": 3, "command_timeout": 0.0, "paths": "both"}


class Wire:
    """Where a :class:`LockstepRelay` sends: to the controller, to the plant, its warnings and infos."""

    def __init__(self) -> None:
        self.controller: list[object] = []
        self.plant: list[tuple[int, float]] = []
        self.log: list[tuple[str, str]] = []

    def relay(self, impairment: Impairment) -> LockstepRelay:
        def warn(kind: str, message: str) -> None:
            self.log.append((kind, message))

        return LockstepRelay(impairment, MS, self.controller.append, lambda k, u: self.plant.append((k, u)), warn,
                             lambda message: warn("info", message))  # fmt: skip


def test_impairment_from_params() -> None:
    imp = impairment_from_params(PARAMS)
    assert imp == Impairment.symmetric(2e-3, 0.5e-3, 0.1, 3, None, paths="both")
    assert impairment_from_params({**PARAMS, "command_timeout": 0.01, "paths": "state"}).command.ideal


def test_lockstep_relay_is_the_offline_link() -> None:
    imp = impairment_from_params(PARAMS)
    wire, link = Wire(), Link(imp, MS)
    relay = wire.relay(imp)
    expected = []
    for k in range(300):
        relay.state(k, f"state {k}")
        if link.state_answered(k):
            assert wire.controller[-1] == f"state {k}"
            relay.state(k, f"state {k}")  # a resend while the answer is pending: forwarded again
            assert wire.controller[-1] == f"state {k}"
            relay.command(k, 0.1 * k)
            relay.command(k, 9.0)  # a duplicate answer: ignored
            link.send_command(k, 0.1 * k)
        expected.append((k, link.hold(k)))
        assert wire.plant[-1] == expected[-1]
    assert relay.counts() == link.counts and link.counts["states_lost"] > 0
    n = len(wire.plant)
    relay.state(299, "again")  # a resend after the answer: the answer again
    assert wire.plant[n:] == [expected[-1]]


def test_lockstep_relay_ignores_gaps_and_restarts_with_the_plant() -> None:
    wire = Wire()
    relay = wire.relay(Impairment())
    relay.state(0, "s0")
    relay.command(0, 1.0)
    relay.state(5, "s5")
    assert wire.log[-1][0] == "order" and relay.k == 0
    relay.state(1, "s1")
    relay.state(2, "s2")  # state 1 not answered yet: a realtime plant?
    assert wire.log[-1][0] == "mode"
    relay.command(1, 2.0)
    relay.state(0, "restart")
    assert wire.log[-1] == ("info", "relay: plant restarted at t = 0, new link run") and relay.k == 0
    assert wire.controller[-1] == "restart" and relay.counts()["states_sent"] == 1


def test_delay_line_relay_forwards_and_delays() -> None:
    out: dict[str, list[object]] = {"states": [], "commands": []}
    imp = impairment_from_params({**PARAMS, "loss": 0.0, "jitter_ms": 0.0, "paths": "command"})
    relay = DelayLineRelay(imp, "command", "drop", {p: out[p].append for p in out})
    relay.start(lambda exc: out["states"].append(exc))
    try:
        t0 = time.perf_counter_ns()
        relay.offer("states", t0, 0, "s0")  # unimpaired: at once
        assert out["states"] == ["s0"]
        for k in range(3):
            relay.offer("commands", t0 + k * MS, k, f"c{k}")
        assert out["commands"] == []
        assert wait_until(lambda: len(out["commands"]) == 3, 5)
        assert time.perf_counter_ns() - t0 >= 2 * MS and out["commands"] == ["c0", "c1", "c2"]
    finally:
        relay.close()
    counts = relay.counts()
    assert counts["states_sent"] == counts["states_delivered"] == 1 and counts["commands_delivered"] == 3
    assert counts["commands_in_flight"] == 0 and "lateness_us_p50" in counts and not relay.thread.is_alive()
