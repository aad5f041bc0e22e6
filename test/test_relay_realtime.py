"""The relay's realtime mode: a seeded delay line on the wall clock between a realtime plant and its controller.

The delay queue itself (due times, losses from the offline link's draws, reordering) is checked without ROS; over
real DDS (conftest fixtures, real processes) a closed loop through the relay shows the delay in the plant's own
latency figure and still settles, and command loss shows in the plant's unanswered samples as the relay counts
it. Each ROS run is short (≤ 2 s simulated); the settling band is the offline sweep's stability threshold.
"""

from __future__ import annotations

import ast
import re

import numpy as np
import pytest
from conftest import Collector, numeric_values, stamp_ns, wait_until

from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop.impairment import LOST, DelayLine, DelayQueue, MessageDraws, PathImpairment
from ballscrew_ros.loop.trajectory import Step
from ballscrew_ros.physics.params import MECHANICS

MS = 1_000_000  # ns

# FSMC with the sampling-aware layer: the §6 FSMC is not stable at 2 ms one-way (`python -m ballscrew_ros sweep
# --delay-ms 2 --controller fsmc --scenario step_1mm`: tail max |e| 155 µm, a limit cycle), sampling-aware FSMC is
# to 4 ms (same command with --sampling-aware --delay-ms 2,2.5,3,4,5: stable up to 4 ms, |e| ≤ 14 µm after 1 s).
CONTROLLER = {"controller": "fsmc", "sampling_aware": True}
STABLE_M = 50e-6  # the sweep's stability threshold on the tail error (m of travel)
IMPAIRED = ("-r", "joint_states:=impaired/joint_states", "-r", "torque_command:=impaired/torque_command")
"""The controller's remaps onto the relay's side of the link."""


# ----------------------------------------------------------------------------------- without ROS


def test_delay_queue_delays_by_the_links_draws() -> None:
    path = PathImpairment(delay=2e-3, jitter=0.5e-3, loss=0.2)
    q, line = DelayQueue(path, seed=4, stream=1), DelayLine(path, seed=4, stream=1)
    dues = [q.offer(k * MS, k, f"m{k}") for k in range(3000)]
    assert dues == [line.arrival_ns(k, k * MS) for k in range(3000)]  # sample n's draw, from the receive time
    assert q.counts["lost"] == dues.count(LOST) and q.counts["sent"] == 3000
    assert q.pop_due(2 * MS - 1) == []  # nothing before the minimum delay
    out = q.pop_due(10**12)
    assert [item for _, item in out] == [f"m{k}" for k, d in enumerate(dues) if d != LOST]  # 0.5 ms < T: in order
    assert q.in_flight == 0 and q.counts["delivered"] == len(out) and q.counts["reordered"] == 0


@pytest.mark.parametrize("reorder", ["drop", "deliver"])
def test_delay_queue_reorders_as_the_draws_say(reorder: str) -> None:
    """3 ms of jitter at 1 kHz: messages overtake each other; an overtaken one is dropped or delivered late."""
    path = PathImpairment(delay=1e-3, jitter=3e-3)
    q, draws = DelayQueue(path, seed=2, stream=0, reorder=reorder), MessageDraws(path, seed=2, stream=0)
    n = 2000
    due = [k * MS + draws.next() for k in range(n)]
    for k in range(n):
        q.offer(k * MS, k, k)
    out = [k for _, k in q.pop_due(10**12)]
    by_due = sorted(range(n), key=lambda k: (due[k], k))
    overtaken = [k for i, k in enumerate(by_due) if k < max(by_due[: i + 1])]
    assert overtaken and q.counts["reordered"] == len(overtaken)
    if reorder == "drop":
        assert out == [k for k in by_due if k not in set(overtaken)] and out == sorted(out)
    else:
        assert out == by_due
    assert q.counts["delivered"] == len(out) and q.counts["lost"] == 0


def test_delay_queue_takes_a_plant_restart_for_no_reorder() -> None:
    q = DelayQueue(PathImpairment(delay=1e-3), seed=0, stream=0)
    for i, k in enumerate([0, 1, 2, 0, 1]):
        q.offer(i * MS, k, k)
    assert [k for _, k in q.pop_due(10**12)] == [0, 1, 2, 0, 1] and q.counts["reordered"] == 0


# ------------------------------------------------------------------------------------- over DDS


def _status(diagnostics: Collector, suffix: str, message: str | None = None) -> dict[str, float]:
    """The newest status named ``*suffix`` (its message starting with ``message``, if given) on ``diagnostics``;
    {} if none yet."""
    for msg in reversed(diagnostics.messages):
        for st in msg.status:
            if st.name.endswith(suffix) and (message is None or st.message.startswith(message)):
                return numeric_values(st)
    return {}


def _relay_counts(relay) -> tuple[int, dict]:
    """Stop the relay (SIGINT) and read its close log: last plant sample and the per-path counts."""
    assert relay.stop() == 0, relay.log()
    found = re.search(r"relay: done at sample (-?\d+): (\{.*?\})", relay.log())
    assert found, relay.log()[-3000:]
    return int(found.group(1)), ast.literal_eval(found.group(2))


def _run(start_graph, start_node, ros_node, ns: str, duration: float, relay: dict | None, **plant) -> tuple:
    """A realtime plant + controller + step reference in namespace ``ns``, through a realtime relay with the
    ``relay`` parameters (None: controller on the plant's topics), and this test listening on ``joint_states``
    and ``diagnostics``. The plant waits for the test's listener too (so the test's node is discovered before
    the plant's diagnostics matter). Waits for the plant to finish; returns the plant's final diagnostics, the
    states received, the relay (or None) and the other nodes."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    states = Collector(ros_node, JointState, f"{ns}/joint_states")
    plant_spec = NodeSpec("plant", {"duration": duration, **plant}, ns)
    controller = NodeSpec("controller", CONTROLLER, ns)
    reference = NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0}, ns)
    listeners = ((ns, "joint_states"),)  # this test
    r = None
    if relay is None:
        procs = start_graph(GraphSpec((plant_spec, controller, reference), listeners=listeners))
    else:
        # the controller talks to the relay on the impaired streams (remapped, which a graph spec does not
        # describe): the relay (no start gate of its own) listens to the plant's joint_states and to the
        # controller's torque_command, the controller to the reference
        relay_spec = NodeSpec("relay", {"mode": "realtime", **relay}, ns)
        around = (*listeners, (ns, "joint_states"), (ns, "reference"))
        procs = start_graph(GraphSpec((plant_spec, relay_spec, reference), listeners=around))
        r = procs[relay_spec.label]
        (behind,) = GraphSpec((controller,), listeners=((ns, "torque_command"),)).gated()
        procs[controller.label] = start_node(*behind.command(), *IMPAIRED)
    p, c, ref = (procs[n.label] for n in (plant_spec, controller, reference))
    assert p.wait(60) == 0, p.log() + (r.log() if r else "") + c.log()
    seen = lambda: [(st.name, st.message) for m in diagnostics.messages for st in m.status]  # noqa: E731
    assert wait_until(lambda: _status(diagnostics, "plant", "finished"), 5), seen()
    if r is not None:  # the relay reports on diagnostics too
        assert wait_until(lambda: _status(diagnostics, "relay").get("states_sent", 0) > 0, 3), seen()
    return _status(diagnostics, "plant", "finished"), states, r, (c, ref)


@pytest.mark.ros
@pytest.mark.wallclock
def test_relay_delay_adds_to_the_plant_latency_and_the_loop_settles(start_graph, start_node, ros_node) -> None:
    """2 ms on both paths: the plant's state → command latency rises by ≈ 4 ms over the same graph without the
    relay (measured here, one run after the other), nothing is lost or reordered, and the step settles."""
    direct, _, _, others = _run(start_graph, start_node, ros_node, "direct", 1.0, None)
    for node in others:
        node.stop()

    duration = 2.0
    relay_params = {"delay_ms": 2.0, "paths": "both"}
    # the plant's watchdog and stale check must allow for the 4 ms round trip (default command_timeout 5 ms)
    relayed, states, relay, _ = _run(
        start_graph, start_node, ros_node, "relayed", duration, relay_params, command_timeout=0.02
    )
    k, counts = _relay_counts(relay)

    extra_us = relayed["latency_us_p50"] - direct["latency_us_p50"]
    n = round(duration * 1000)
    assert states.wait_for(n + 1, 10), len(states)
    ref = Step(amplitude_mm=1.0)
    t = np.array([stamp_ns(m) * 1e-9 for m in states.messages])
    e = np.array([m.position[0] - ref.sample(ti).theta for m, ti in zip(states.messages, t, strict=True)])
    e *= MECHANICS.l_p
    tail = float(np.max(np.abs(e[t >= 1.0])))
    print(
        f"\nrealtime relay 2 ms both paths: plant latency p50 {relayed['latency_us_p50']:.0f} µs vs "
        f"{direct['latency_us_p50']:.0f} µs without relay (+{extra_us:.0f} µs); p99 "
        f"{relayed['latency_us_p99']:.0f} vs {direct['latency_us_p99']:.0f} µs; rate {relayed['rate_hz']:.0f} Hz, "
        f"missed {relayed['missed']:.0f}, stale {relayed['stale']:.0f}, watchdog {relayed['timeouts']:.0f}; "
        f"max |e| after 1 s {tail * 1e6:.2f} µm; relay {counts}"
    )
    # 4 ms of delay, plus what the relay costs besides: two more DDS hops (the direct round trip is two hops and
    # the law: allow two of it) and its publish lateness past the due time on both paths; 1 ms either side
    overhead_us = 2 * direct["latency_us_p50"] + 2 * counts["lateness_us_p50"]
    assert 3000 <= extra_us <= 5000 + overhead_us, (extra_us, overhead_us, relayed, direct)
    assert k == n
    for path in ("states", "commands"):
        assert counts[f"{path}_lost"] == 0 and counts[f"{path}_reordered"] == 0, counts
        assert counts[f"{path}_delivered"] + counts[f"{path}_in_flight"] == counts[f"{path}_sent"], counts
    assert counts["states_sent"] >= n + 1
    assert tail < STABLE_M, tail


@pytest.mark.ros
@pytest.mark.wallclock
def test_relay_command_loss_shows_in_the_plant_counts(start_graph, start_node, ros_node) -> None:
    """20 % loss on the command path (seeded): the relay's lost count is the offline draws' count for the messages
    it forwarded (within the binomial band of 0.2 × forwarded), and the plant misses exactly those answers (and
    those of the states the controller skipped, if any)."""
    seed, loss, duration = 5, 0.2, 2.0
    stats, _, relay, _ = _run(
        start_graph,
        start_node,
        ros_node,
        "lossy",
        duration,
        {"loss": loss, "paths": "command", "seed": seed},
        command_timeout=0.02,
        resend_period=0.05,  # a lost answer to state 0 is asked for again soon
    )
    _, counts = _relay_counts(relay)

    sent, lost = counts["commands_sent"], counts["commands_lost"]
    draws = MessageDraws(PathImpairment(loss=loss), seed, 1)
    expected = sum(draws.next() == LOST for _ in range(sent))
    unanswered = stats["samples"] + 1 - stats["answered"]  # states 0..n were published
    print(
        f"\nrealtime relay, command loss {loss}: relay {counts}; plant samples {stats['samples']:.0f}, answered "
        f"{stats['answered']:.0f} (unanswered {unanswered:.0f}), missed {stats['missed']:.0f}, late "
        f"{stats['late']:.0f}, resends {stats['resends']:.0f}, watchdog {stats['timeouts']:.0f}; states the "
        f"controller did not answer {counts['states_sent'] - counts['commands_sent']}"
    )
    assert lost == expected  # the seeded drop pattern of the message sequence
    assert abs(lost - loss * sent) < 4 * np.sqrt(sent * loss * (1 - loss)), counts
    assert counts["states_sent"] == counts["states_delivered"] and counts["states_lost"] == 0  # unimpaired
    assert counts["commands_delivered"] == sent - lost and counts["commands_in_flight"] == 0
    # the samples the plant never got answered: the lost answers plus the states the controller did not answer
    # (it skips a backlog on a loaded machine), ± the resends of state 0 and the last sample
    not_computed = counts["states_sent"] - sent
    assert abs(unanswered - lost - not_computed) <= 3 + stats["resends"], (stats, counts)
    assert stats["missed"] >= lost - 2, (stats, counts)  # and each of them is a period without its answer
