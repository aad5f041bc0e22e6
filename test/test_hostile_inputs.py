"""Malformed or implausible messages on every stream a node takes in (the validation layer,
:mod:`ballscrew_ros.wire.validate`) and the supervisor's processes under signals — over real nodes and DDS. Each
test's ``fault`` marker is its row of the README's fault matrix (test/fault_matrix.py)."""

from __future__ import annotations

import math
import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import (
    PYTHON,
    Collector,
    NodeProcess,
    alive,
    domain_environment,
    numeric_values,
    observed,
    spun_node,
    stamp_ns,
    wait_until,
)

from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import Step

MS = 1_000_000


def _joint_state(k: int, position=(), velocity=(), effort=(), stamp: int | None = None):
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stamp_from_ns

    msg = JointState(name=["screw"], position=list(position), velocity=list(velocity), effort=list(effort))
    msg.header.stamp = stamp_from_ns(k * MS if stamp is None else stamp)
    return msg


def _status(diagnostics: Collector, name: str) -> dict[str, float]:
    """The numeric values of the newest ``/diagnostics`` status of node ``name``."""
    for m in reversed(diagnostics.messages):
        for st in m.status:
            if st.name == name:
                return numeric_values(st)
    return {}


def _inject(node, msg_type, topic: str, messages: list, reached, tries: int = 5) -> int:
    """Publish ``messages`` on ``topic`` until ``reached()`` (the target node reports them); the number of times
    sent. A volatile reader drops what comes from a writer it has not matched yet, and a node busy with a lockstep
    run may match the test's new writer late, so a send that no node took in is repeated (at most ``tries``)."""
    from ballscrew_ros.nodes.common import stream_qos

    pub = node.create_publisher(msg_type, topic, stream_qos())
    # every subscriber this process has discovered on the topic matched
    assert wait_until(lambda: pub.get_subscription_count() >= max(1, node.count_subscribers(topic)), 20), topic
    for sent in range(1, tries + 1):
        for msg in messages:  # one at a time: the controller reads joint_states with a queue of 1
            pub.publish(msg)
            time.sleep(0.05)
        if wait_until(reached, 2.0):  # the nodes report their counts once a second
            return sent
    raise AssertionError(f"{tries} sends on {topic} never reached the node")


def _rejected(log: str, who: str) -> tuple[int, int, int]:
    """(malformed, non-finite, out of window) of ``who`` in bringup's summary."""
    match = re.search(rf"{who} (\d+) / (\d+) / (\d+)", log)
    assert match, log
    return tuple(int(g) for g in match.groups())


@pytest.mark.ros
@pytest.mark.fault(
    "malformed states",
    happens="joint_states with no position, a NaN position or a stamp before t = 0 never reach the law; the run"
    " equals the offline loop",
    counted="malformed, non_finite_input, out_of_window (controller's /diagnostics)",
)
def test_bad_states_are_rejected_by_kind_and_never_reach_the_law(start_graph, ros_node) -> None:
    """Three bad states injected mid-run (lockstep): each counted by its kind, and θ bit-equal to the offline
    loop."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    ns, duration = "c5", 20.0
    states = Collector(ros_node, JointState, f"/{ns}/joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    nodes = (
        # a deep state queue: with the default of 1 the plant's next state may overwrite an injected one first
        NodeSpec("controller", {"controller": "smc", "state_depth": 100}, ns),
        NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0}, ns),
        NodeSpec("plant", {"mode": "lockstep", "duration": duration}, ns),
    )
    procs = start_graph(GraphSpec(nodes, listeners=((ns, "joint_states"),)))
    assert states.wait_for(200, 60), procs[f"{ns}.plant"].log()
    far = 10**6  # stamps no sample of the run has
    bad = [_joint_state(far), _joint_state(far, [math.nan], [0.0]), _joint_state(0, [0.0], [0.0], stamp=-5 * MS)]

    def counts() -> tuple[int, ...]:
        status = _status(diagnostics, f"/{ns}/controller")
        return tuple(int(status.get(kind, 0)) for kind in ("malformed", "non_finite_input", "out_of_window"))

    sent = _inject(ros_node, JointState, f"/{ns}/joint_states", bad, lambda: min(counts()) >= 1)
    plant = procs[f"{ns}.plant"]
    assert plant.poll() is None, "the run ended before the bad states came"
    # the run goes on after them (500 samples more), then is stopped: what follows changes nothing here
    assert states.wait_for_stamp(stamp_ns(states.messages[-1]) + 500 * MS, 30), plant.log()
    plant.signal(signal.SIGINT)
    assert plant.wait(60) == 0, plant.log()
    for label in (f"{ns}.controller", f"{ns}.reference"):
        assert procs[label].poll() is None, procs[label].log()
    steps = round(stamp_ns(states.messages[-1]) / MS)  # the last state published
    assert steps < duration * 1000, "not stopped mid-run"
    assert wait_until(lambda: _status(diagnostics, f"/{ns}/controller").get("samples", 0) >= steps, 10)
    assert all(1 <= n <= sent for n in counts()), (counts(), sent)  # each kind counted, once per copy at most
    k, got = observed(states.messages, steps)  # every state this test saw, at least half of them
    offline = sim.run("smc", Step(amplitude_mm=1.0), duration)
    theta = np.array([m.position[0] for m in got])
    np.testing.assert_array_equal(theta[k < steps], offline.theta[k[k < steps]])


@pytest.fixture(scope="module")
def malformed_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, int]]:
    """(log, copies sent per counting node) of one 30 s lockstep bringup run (≈ 7 s of wall time) into which a
    malformed reference point and torque_command are injected mid-run, each until the node that must count it
    does: the summary is not out yet by then."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    empty = JointTrajectory(joint_names=["screw"], points=[JointTrajectoryPoint(), JointTrajectoryPoint()])
    empty.header.stamp.sec = 1
    cases = (
        ("/controller", JointTrajectory, "/reference", empty),  # a reference point without positions
        ("/plant", JointState, "/torque_command", _joint_state(0, effort=[1.0, 2.0, 3.0])),  # 3 efforts
    )
    log_path = tmp_path_factory.mktemp("malformed") / "bringup.log"
    with domain_environment() as domain, spun_node(domain) as node:
        diagnostics = Collector(node, DiagnosticArray, "/diagnostics")
        proc = NodeProcess([PYTHON, "-m", "ballscrew_ros", "bringup", "--mode", "lockstep", "--duration", "30"],
                           log_path, env=dict(os.environ))  # fmt: skip
        try:
            assert wait_until(lambda: "plant: starting" in proc.log(), 60), proc.log()
            sent = {
                who: _inject(
                    node, kind, topic, [msg], lambda w=who: _status(diagnostics, w).get("malformed", 0) >= 1
                )
                for who, kind, topic, msg in cases
            }
            assert "tracking error" not in proc.log(), "the run ended before the messages were sent"
            assert proc.wait(120) == 0, proc.log()
        finally:
            proc.stop()
    return proc.log(), sent


@pytest.mark.ros
@pytest.mark.fault(
    "reference without positions",
    happens="a reference point without positions leaves the loop running (all 30,001 samples)",
    counted="malformed, by the controller, in bringup's summary (its monitor follows no stream: no `monitor`"
    " counts)",
)
def test_a_reference_point_without_positions_is_counted_in_the_summary(malformed_run) -> None:
    """The controller's malformed count in bringup's summary: at least 1, at most the copies sent."""
    log, sent = malformed_run
    assert not re.search(r"monitor \d+ / \d+ / \d+", log), log
    for who in ("controller",):
        malformed, *others = _rejected(log, who)
        assert 1 <= malformed <= sent["/controller"] and others == [0, 0], (who, sent, log)


@pytest.mark.ros
@pytest.mark.fault(
    "command of 3 efforts",
    happens="a torque_command of 3 efforts is ignored and the run goes on (all 30,001 samples)",
    counted="malformed, by the plant, in bringup's summary",
)
def test_a_command_of_three_efforts_is_counted_in_the_summary(malformed_run) -> None:
    """The plant's malformed count in bringup's summary: at least 1, at most the copies sent."""
    log, sent = malformed_run
    malformed, *others = _rejected(log, "plant")
    assert 1 <= malformed <= sent["/plant"] and others == [0, 0], (sent, log)


@pytest.mark.ros
@pytest.mark.fault("reference without positions")
@pytest.mark.fault("command of 3 efforts")
def test_malformed_messages_leave_the_whole_run_each_sample_seen_or_said(malformed_run) -> None:
    """The run the malformed reference point and command were injected into went on to its end, each k (30,000
    steps, none missed or late), and the summary counts every sample: answered by the controller, or said not
    seen."""
    log, _ = malformed_run
    assert re.search(r"plant +30000 samples", log) and "missed 0  late 0" in log, log
    seen = re.search(r"\((\d+) samples(?:, (\d+) not seen)?\)", log)
    assert seen and int(seen[1]) + int(seen[2] or 0) == 30001, log


@pytest.mark.ros
@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
@pytest.mark.fault(
    "command from the future",
    happens="a torque_command stamped 10⁶ s ahead is never applied, in realtime or lockstep (the axis stays at"
    " rest)",
    counted="out_of_window (plant's /diagnostics)",
)
def test_a_command_for_a_sample_not_yet_published_is_never_applied(start_node, ros_node, mode) -> None:
    """Ten commands for a sample 10⁶ s ahead: each counted out of window by the plant, and θ stays 0."""
    from conftest import ros_args
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    states = Collector(ros_node, JointState, "/joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    plant = start_node("plant", *ros_args(mode=mode, wait_for_subscribers=0, command_timeout=1.0, duration=0.0))
    assert states.wait_for(1, 30), plant.log()
    future = [_joint_state(10**9, effort=[50.0]) for _ in range(10)]

    def counted() -> int:
        return int(_status(diagnostics, "/plant").get("out_of_window", 0))

    sent = _inject(ros_node, JointState, "/torque_command", future, lambda: counted() >= len(future))
    statuses = len(diagnostics.messages)
    assert wait_until(lambda: len(diagnostics.messages) > statuses and _status(diagnostics, "/plant"), 5)
    # the next status: a later copy sent by then is in its count
    assert len(future) <= counted() <= sent * len(future), (counted(), sent, plant.log())
    assert all(m.position[0] == 0.0 for m in states.messages), "the axis moved"
    assert plant.poll() is None


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid``."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


@pytest.mark.ros
@pytest.mark.fault(
    "SIGKILL to bringup",
    happens="SIGKILL to bringup mid-run: its plant, controller, reference and manager exit within seconds (they"
    " die with their parent)",
    counted="no process is left running",
)
def test_sigkill_to_bringup_leaves_no_orphans(start_node) -> None:
    """Bringup's four children are gone within 20 s of its SIGKILL."""
    proc = start_node("bringup", "--duration", "60", "--thread-priority", "0")
    assert wait_until(lambda: "plant: starting" in proc.log(), 60), proc.log()
    children = _children(proc.pid)
    assert len(children) == 4, children  # plant, controller, reference, manager
    os.kill(proc.pid, signal.SIGKILL)
    assert wait_until(lambda: not any(alive(c) for c in children), 20), [c for c in children if alive(c)]


@pytest.mark.ros
@pytest.mark.fault(
    "SIGINT to bringup",
    happens="SIGINT to bringup before the run's end: every node stops cleanly and bringup says the run was cut"
    " short",
    counted="exit code 128 + 2, not 0",
)
def test_a_run_cut_short_by_a_signal_exits_non_zero(start_node) -> None:
    """SIGINT mid-run: bringup exits 130 and says STOPPED, its nodes exit 0."""
    proc = start_node("bringup", "--duration", "60", "--thread-priority", "0")
    assert wait_until(lambda: "plant: starting" in proc.log(), 60), proc.log()
    time.sleep(0.2)  # mid-run
    proc.signal(signal.SIGINT)
    assert proc.wait(60) == 128 + signal.SIGINT, proc.log()
    assert "STOPPED by signal 2 before the end of the run" in proc.log()
    assert re.search(r"plant: exit 0\s+controller: exit 0\s+reference: exit 0", proc.log()), proc.log()
