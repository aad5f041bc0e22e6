"""The impairment delay line: validation, exact dead time, seeded loss and jitter, reorder guard, watchdog, and
the ideal link reproducing ``sim.simulate`` bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from ballscrew_ros.control import ControllerConfig, make_controller
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.impairment import (
    LOST,
    DelayLine,
    ImpairedPlant,
    Impairment,
    Link,
    MessageDraws,
    PathImpairment,
    impair,
)
from ballscrew_ros.loop.trajectory import SCENARIOS, Step

pytestmark = pytest.mark.numeric

T_NS = 1_000_000


def drive(link: Link, torques: np.ndarray) -> tuple[np.ndarray, list[bool]]:
    """Controller answers torques[k] for every state it gets; returns the held torques and which were answered."""
    held, answered = [], []
    for k, u in enumerate(torques):
        ok = link.state_answered(k)
        answered.append(ok)
        if ok:
            link.send_command(k, float(u))
        held.append(link.hold(k))
    return np.array(held), answered


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"delay": -1e-3}, "delay must be finite and >= 0"),
        ({"jitter": float("nan")}, "jitter must be finite"),
        ({"loss": 1.0}, "loss must be < 1"),
        ({"loss": "0.1"}, "loss must be a number"),
        ({"delay": 100.0}, "<= 60 s"),
    ],
)
def test_path_rejects_bad_values(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PathImpairment(**kwargs)


def test_impairment_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="seed must be an integer"):
        Impairment(seed=-1)
    with pytest.raises(ValueError, match="command_timeout must be finite and > 0"):
        Impairment(command_timeout=0.0)
    with pytest.raises(ValueError, match="paths must be"):
        Impairment.symmetric(1e-3, paths="sideways")
    with pytest.raises(ValueError, match="period_ns must be a positive integer"):
        Link(Impairment(), 0)


def test_pure_delay_is_exact_dead_time() -> None:
    """1 ms on the state path + 2 ms on the command path: command k is held from tick k + 3, zero before."""
    imp = Impairment(state=PathImpairment(delay=1e-3), command=PathImpairment(delay=2e-3))
    torques = np.arange(1.0, 51.0)
    held, answered = drive(Link(imp, T_NS), torques)
    assert all(answered)
    np.testing.assert_array_equal(held[:3], 0.0)
    np.testing.assert_array_equal(held[3:], torques[:-3])


def test_sub_sample_delay_holds_from_the_next_tick() -> None:
    """A command that arrives between ticks is held from the next tick (hold:=tick)."""
    held, _ = drive(Link(Impairment.symmetric(0.3e-3, paths="command"), T_NS), np.arange(1.0, 11.0))
    np.testing.assert_array_equal(held, np.r_[0.0, np.arange(1.0, 10.0)])


def test_loss_is_seeded_and_near_its_rate() -> None:
    n, p = 20_000, 0.1
    a = DelayLine(PathImpairment(loss=p), seed=7, stream=0)
    b = DelayLine(PathImpairment(loss=p), seed=7, stream=0)
    c = DelayLine(PathImpairment(loss=p), seed=8, stream=0)
    lost_a = np.array([a.lost(k) for k in range(n)])
    lost_b = np.array([b.lost(k) for k in reversed(range(n))])[::-1]  # queried backwards: same draws
    lost_c = np.array([c.lost(k) for k in range(n)])
    np.testing.assert_array_equal(lost_a, lost_b)
    assert not np.array_equal(lost_a, lost_c)
    sigma = np.sqrt(p * (1 - p) / n)
    assert abs(lost_a.mean() - p) < 5 * sigma, lost_a.mean()
    assert a.arrival_ns(int(np.argmax(lost_a)), 0) == LOST


def test_message_draws_are_the_delay_line_draws_in_order() -> None:
    """The realtime relay's per-message draw: message n gets sample n's latency or loss, across block edges."""
    path = PathImpairment(delay=2e-3, jitter=1e-3, loss=0.2)
    for stream in (0, 1):
        line, draws = DelayLine(path, seed=3, stream=stream), MessageDraws(path, seed=3, stream=stream)
        n = 2500  # more than two blocks
        assert [draws.next() for _ in range(n)] == [line.arrival_ns(k, 0) for k in range(n)]
        assert draws.n == n
    ideal = MessageDraws(PathImpairment(), seed=0, stream=0)
    assert {ideal.next() for _ in range(100)} == {0}


def test_state_and_command_paths_draw_independently() -> None:
    link = Link(Impairment.symmetric(loss=0.3, seed=3), T_NS)
    s = [link.states.lost(k) for k in range(2000)]
    c = [link.commands.lost(k) for k in range(2000)]
    assert s != c


def test_jitter_reorders_but_only_newer_commands_reach_the_plant() -> None:
    imp = Impairment(state=PathImpairment(delay=1e-3, jitter=3e-3), command=PathImpairment(jitter=3e-3), seed=1)
    link = Link(imp, T_NS)
    n = 3000
    held, answered = drive(link, np.arange(1.0, n + 1.0))  # torque k+1 identifies stamp k
    c = link.counts
    assert c["states_stale"] > 0 and c["commands_stale"] > 0, c  # the jitter did reorder both paths
    assert c["states_lost"] == 0 and c["commands_lost"] == 0
    assert c["states_sent"] == n and c["commands_sent"] == sum(answered)
    # the controller saw the states it answered in arrival order == stamp order
    arrivals = [link.state_arrival_ns(k) for k in range(n) if answered[k]]
    assert arrivals == sorted(arrivals)
    # the plant's stamps never go backwards, and it never holds an unanswered state's command
    stamps = held[held > 0] - 1
    assert np.all(np.diff(stamps) >= 0)
    assert all(answered[int(k)] for k in np.unique(stamps))
    # latency bounds: the held command is at most 1 + 3 + 3 ms (rounded up to a tick) old
    ticks = np.nonzero(held > 0)[0]
    age = ticks - stamps
    assert age.min() >= 1 and age.max() <= 7


def test_command_timeout_holds_zero_after_silence() -> None:
    """Every command is lost after the first few: the plant holds the last one for 5 ms, then zero."""
    imp = Impairment(command_timeout=5e-3)
    link = Link(imp, T_NS)
    held = []
    for k in range(20):
        assert link.state_answered(k)
        if k < 3:
            link.send_command(k, 2.0)
        held.append(link.hold(k))
    np.testing.assert_array_equal(held[:8], 2.0)  # last arrival at t = 2 ms, held through t = 7 ms
    np.testing.assert_array_equal(held[8:], 0.0)
    assert link.counts["timeouts"] == 12


@pytest.mark.parametrize("name", ["smc", "fsmc"])
def test_ideal_link_equals_simulate(name: str) -> None:
    ref = SCENARIOS["sine_5mm"]
    base = sim.run(name, ref, 0.3, start_on_reference=True)
    ctrl, plant, link = impair(make_controller(name, ControllerConfig.for_controller(name)), Impairment())
    res = sim.simulate(ctrl, ref, 0.3, plant=plant, start_on_reference=True)
    np.testing.assert_array_equal(res.theta, base.theta)
    np.testing.assert_array_equal(res.torque, base.torque)
    np.testing.assert_array_equal(plant.applied, base.torque)
    assert link.counts["commands_applied"] == 300


def test_impaired_run_is_reproducible_and_differs_from_ideal() -> None:
    def run(seed: int) -> tuple[np.ndarray, dict]:
        imp = Impairment.symmetric(1e-3, 0.5e-3, 0.05, seed=seed)
        ctrl, plant, link = impair(make_controller("csmc", ControllerConfig.for_controller("csmc")), imp)
        return sim.simulate(ctrl, Step(amplitude_mm=1.0), 0.3, plant=plant).theta, dict(link.counts)

    a, ca = run(5)
    b, cb = run(5)
    c, _ = run(6)
    np.testing.assert_array_equal(a, b)
    assert ca == cb and ca["states_lost"] > 0 and ca["commands_lost"] > 0
    assert not np.array_equal(a, c)
    assert not np.array_equal(a, sim.run("csmc", Step(amplitude_mm=1.0), 0.3).theta)


def test_impaired_plant_checks_the_period() -> None:
    plant = ImpairedPlant(Link(Impairment(), T_NS))
    with pytest.raises(ValueError, match="does not match the link period"):
        plant.step(1.0, 2e-3)


@pytest.mark.ros
def test_relay_node_in_lockstep_equals_the_offline_impaired_run(start_node, start_graph, ros_node) -> None:
    """plant ⇄ relay (2 ms each way, 1 ms jitter, 5 % loss, seed 3) ⇄ controller over real DDS: the same states
    and held torques as ``sim.simulate`` through the same link, bit for bit."""
    from conftest import Collector, ros_args
    from sensor_msgs.msg import JointState

    from ballscrew_ros.graph.spec import GraphSpec, NodeSpec

    duration, name = 0.3, "csmc"
    params = {"delay_ms": 2.0, "jitter_ms": 1.0, "loss": 0.05, "seed": 3}
    states = Collector(ros_node, JointState, "joint_states")
    # the relay (no start gate of its own) listens to the plant's joint_states; the controller, remapped onto the
    # relay's impaired streams (which a graph spec does not describe), is started by hand and listens to the
    # reference
    nodes = (
        NodeSpec("plant", {"mode": "lockstep", "duration": duration}),
        NodeSpec("relay", params),
        NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0, "use_sim_time": True}),
    )
    listeners = (("", "joint_states"), ("", "joint_states"), ("", "reference"))  # this test, relay, controller
    procs = start_graph(GraphSpec(nodes, listeners=listeners))
    plant, relay = procs["plant"], procs["relay"]
    start_node("controller", *ros_args(controller=name, use_sim_time=True), "-r",
               "joint_states:=impaired/joint_states", "-r", "torque_command:=impaired/torque_command")  # fmt: skip
    assert plant.wait(60) == 0, plant.log() + relay.log()
    n = round(duration * 1000)
    assert states.wait_for(n + 1, 10), len(states)

    imp = Impairment.symmetric(2e-3, 1e-3, 0.05, seed=3)
    ctrl, offline_plant, link = impair(make_controller(name, ControllerConfig.for_controller(name)), imp)
    offline = sim.simulate(ctrl, Step(amplitude_mm=1.0), duration, plant=offline_plant)
    by_stamp = {}  # a lockstep resend (start-up) repeats a state: keep one per stamp
    for m in states.messages:
        by_stamp.setdefault(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m)
    assert sorted(by_stamp) == [k * 1_000_000 for k in range(n + 1)]
    msgs = [by_stamp[k * 1_000_000] for k in range(n + 1)]
    theta = np.array([m.position[0] for m in msgs])
    applied = np.array([m.effort[0] for m in msgs[1:]])
    np.testing.assert_array_equal(theta[:n], offline.theta)
    np.testing.assert_array_equal(applied, offline_plant.applied)
    assert link.counts["states_lost"] > 0 and link.counts["commands_lost"] > 0  # the impairment did act
    assert relay.stop() == 0
    log = relay.log_path.read_text()
    import ast
    import re

    found = re.search(r"relay: done at sample (\d+): (\{.*?\})", log)
    assert found, log[-3000:]
    counts = ast.literal_eval(found.group(2))  # the relay also handled the final state n, the offline run not
    assert int(found.group(1)) == n and counts["states_sent"] == n + 1
    assert counts["commands_lost"] - link.counts["commands_lost"] in (0, 1)
    assert counts["states_lost"] - link.counts["states_lost"] in (0, 1)
