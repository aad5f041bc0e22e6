"""Faults injected into running graphs: a controller killed or stalled, malformed commands, invalid parameters,
recorders signalled, a plant restarted, another domain. Each test states what must survive and checks that nothing
is lost; its ``fault`` marker is its row of the README's fault matrix (test/fault_matrix.py).

Real processes over real DDS (conftest fixtures), real bags. Lockstep where determinism lets a case compare bit
for bit against the offline simulator, realtime where the case is about wall-clock behaviour (the watchdog).
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import (
    PYTHON,
    ROOT,
    Collector,
    NodeProcess,
    call_idempotent,
    numeric_values,
    observed,
    ros_args,
    unique_by_stamp,
    wait_until,
)

from ballscrew_ros.control import ControllerConfig, make_controller
from ballscrew_ros.graph.domain import claim_domain
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec, with_params
from ballscrew_ros.loop import realtime, sim
from ballscrew_ros.loop.trajectory import Step
from ballscrew_ros.nodes.common import stream_qos
from ballscrew_ros.physics.axis import BallScrewPlant
from ballscrew_ros.physics.params import MECHANICS

pytestmark = pytest.mark.ros
T = 1e-3
T_NS = 1_000_000


# --------------------------------------------------------------------------------------------- helpers

STEP_REF = {"type": "step", "amplitude_mm": 1.0}  # the reference node's 1 mm step
STATES, COMMANDS = ("", "joint_states"), ("", "torque_command")  # the test's own subscriptions: listeners


def _step_graph(controller: dict, plant: dict, *first: NodeSpec, listeners=(STATES,)) -> GraphSpec:
    """A 1 mm step: the ``first`` nodes (recorders), a controller and a plant with these parameters, the
    reference, and the test's ``listeners``."""
    nodes = (*first, NodeSpec("controller", controller), NodeSpec("reference", STEP_REF), NodeSpec("plant", plant))
    return GraphSpec(nodes, listeners=listeners)


def _start_but_the_plant(start_node, graph: GraphSpec) -> tuple[dict[str, NodeProcess], NodeSpec]:
    """Start every node of ``graph`` but its last, the plant, with the gates the whole graph derives: their
    processes by label, and the plant's gated spec for the test to start when it is ready."""
    *others, plant = graph.gated()
    assert plant.executable == "plant", plant
    return {n.label: start_node(*n.command()) for n in others}, plant


def _stamp_k(msg) -> int:
    return round((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) / T_NS)


def _last_k(collector: Collector) -> int:
    return _stamp_k(collector.messages[-1]) if collector.messages else -1


def _after_restart(messages: list) -> tuple[list, list]:
    """``messages`` split where their stamps first go back (a plant restarted): (before, from then on)."""
    ks = [_stamp_k(m) for m in messages]
    cut = next((i for i in range(1, len(ks)) if ks[i] < ks[i - 1]), len(ks))
    return messages[:cut], messages[cut:]


def _final_stats(diagnostics: Collector, node_name: str = "plant") -> dict[str, float]:
    """The key/values of the newest diagnostics status of ``node_name``."""
    for msg in reversed(diagnostics.messages):
        for status in msg.status:
            if status.name.endswith(node_name):
                return numeric_values(status)
    return {}


def _set_params(node, target: str, **values):
    """SetParametersResult per value, through ``/<target>/set_parameters`` (one request per parameter)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = node.create_client(SetParameters, f"/{target}/set_parameters")
    assert client.wait_for_service(timeout_sec=30), f"{target}/set_parameters not available"
    results = {}
    for name, value in values.items():
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        (results[name],) = call_idempotent(client, request).results
    return results


def _get_params(node, target: str, *names: str) -> list:
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = node.create_client(GetParameters, f"/{target}/get_parameters")
    assert client.wait_for_service(timeout_sec=30)
    response = call_idempotent(client, GetParameters.Request(names=list(names)))
    return [parameter_value_to_python(v) for v in response.values]


# Sampling-aware SMC: sub-µm at 1 kHz with up to 0.8 ms of dead time (doc/measurements.md, dead_time.py).
RT_CONFIG = {"sampling_aware": True}
SETTLE = 0.5  # s after the (re)start of the loop from which the error is in its band
RUN = 1.0  # s of loop before the fault and after the restart


def step_band(delay: float) -> float:
    """Offline 1 kHz max |e| (m) of the sampling-aware SMC 1 mm step response from rest over
    [SETTLE, RUN], each command applied ``delay`` periods late (the realtime plant's hold:=arrival)."""
    law = make_controller("smc", ControllerConfig.for_controller("smc", **RT_CONFIG))
    plant, ref, u_prev, worst = BallScrewPlant(), Step(amplitude_mm=1.0), 0.0, 0.0
    for k in range(round(RUN / T)):
        theta, omega, _ = plant.state
        r = ref.sample(k * T)
        if k * T >= SETTLE:
            worst = max(worst, abs(theta - r.theta))
        u = law.compute(k * T, theta, omega, r).torque
        if delay > 0.0:
            plant.step(u_prev, delay * T)
        if delay < 1.0:
            plant.step(u, (1.0 - delay) * T)
        u_prev = u
    return worst * MECHANICS.l_p


# ------------------------------------------------------------------------------------ controller killed

COMMAND_TIMEOUT = 0.02  # s: 20 samples


@pytest.mark.fault(
    "controller killed",
    happens="SIGKILL to the controller mid-run (realtime): the plant holds the last torque, then applies exactly 0"
    " from command_timeout on until a new controller answers and closes the loop again; the bag holds the whole"
    " episode",
    counted="samples from the last command to zero torque (≤ ⌊command_timeout/T⌋ + 1); the recorder's missing (0)",
)
def test_killed_controller_watchdog_restart_and_the_bag_keeps_the_whole_episode(
    start_node, ros_node, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Must survive: SIGKILL of the controller mid-run (realtime, 1 kHz), then a new controller process.

    * the plant keeps running and applies exactly zero torque at most ⌊command_timeout/T⌋ + 1 samples after
      the last command took effect (each sample lasts ≥ T of wall time), and holds zero until the new controller
      answers;
    * while the controller is dead the reference moves 1 mm further (amplitude 1 → 2 mm over the parameter
      service); the restarted controller closes the loop again: over [SETTLE, RUN] s after its first command
      the error is back within 2 % of the 1 mm it was off at the restart (the realtime relay's limit cycle
      decides the rest, see the assertion);
    * the recorder's bag holds the whole episode: every joint_states sample, stamps 0, T, 2T, ... consecutive,
      no drops in its report.
    """
    from sensor_msgs.msg import JointState

    from ballscrew_ros.bag import load

    # the nodes at the package's default real-time priority: the §6 SMC turns into a µm limit cycle from 0.5 ms of
    # dead time (doc/measurements.md), and at normal priority the transport's tail came near that
    monkeypatch.setenv(realtime.PRIORITY_ENV, str(realtime.DEFAULT_PRIORITY))

    bag = tmp_path / "episode"
    states = Collector(ros_node, JointState, "joint_states")
    commands = Collector(ros_node, JointState, "torque_command")
    recorder_spec = NodeSpec("recorder", args=("-o", str(bag)))
    controller_params, plant_params = {"controller": "smc", **RT_CONFIG}, {"command_timeout": COMMAND_TIMEOUT}
    graph = _step_graph(controller_params, plant_params, recorder_spec, listeners=(STATES, COMMANDS))
    procs, plant_spec = _start_but_the_plant(start_node, graph)
    recorder, controller = procs["recorder"], procs["controller"]
    assert wait_until(lambda: ros_node.count_subscribers("torque_command") >= 2, 30)  # recorder + this test
    plant = start_node(*plant_spec.command())
    assert commands.wait_for(round(RUN / T), 30), plant.log()  # the first controller has settled the 1 mm step
    controller.signal(signal.SIGKILL)
    assert controller.wait(10) == -signal.SIGKILL
    time.sleep(0.1)  # its last commands arrive
    n_old = len(commands)
    (moved,) = _set_params(ros_node, "reference", amplitude_mm=2.0).values()
    assert moved.successful, moved.reason
    k_dead = _last_k(states)
    assert wait_until(lambda: _last_k(states) > k_dead + 300, 10), plant.log()  # ≥ 0.3 s without a controller
    # the split between the two controllers' answers, by stamp: beyond every state the dead one can have answered
    # (it died ≥ 0.3 s of samples ago), before any the new one will; a count of this test's messages is no split,
    # since a loaded test process still takes the dead controller's last commands after n_old
    k_start = _last_k(states)
    # the new controller (the graph's, gates and all) answers only once plant, recorder and this test are matched
    # on torque_command, so the bag holds its first answers (the watchdog check below counts from them)
    restarted = start_node(*next(n for n in graph.gated() if n.label == "controller").command())

    def new_answers() -> list[int]:
        return [k for k in map(_stamp_k, commands.messages[n_old:]) if k > k_start]

    assert wait_until(lambda: len(new_answers()) > 10, 30), f"{restarted.log()}\n{plant.log()[-2000:]}"
    k_new = new_answers()[0]  # an upper bound: this test's reader may match it late
    assert wait_until(lambda: _last_k(states) >= k_new + round(RUN / T), 20), plant.log()
    plant.signal(signal.SIGINT)
    assert plant.wait(20) == 0, plant.log()
    recorder.signal(signal.SIGINT)  # it drains what is in flight before it closes the bag
    assert recorder.wait(20) == 0, recorder.log()

    run = load(bag)
    n = len(run.stamps_ns)
    np.testing.assert_array_equal(run.stamps_ns, np.arange(n) * T_NS)  # every sample from t = 0, no gap
    assert n >= k_new + RUN / T
    stats = run.recorder_stats["topics"]
    assert stats["/joint_states"]["missing"] == 0 and stats["/reference"]["missing"] == 0, recorder.log()
    # the episode as the bag tells it: commands of the first controller, a gap, commands of the second
    # (the test's own subscription may miss the new controller's first commands, the recorder does not)
    answered = np.flatnonzero(np.isfinite(run.u))
    k_last_old = int(answered[answered <= k_start][-1])
    assert (answered > k_start).any(), f"no command of the new controller in the bag\n{restarted.log()}"
    k_new = int(answered[answered > k_start][0])
    assert k_new - k_last_old > 300, "no gap in torque_command: the controller was not dead"
    k_first_new = k_new
    effort = run.effort
    # the watchdog: the last command is held, then exactly zero within command_timeout, until the new controller
    k_zero = k_last_old + 1 + int(np.flatnonzero(effort[k_last_old + 1 : k_first_new + 1] == 0.0)[0])
    held = effort[k_zero - 1]
    assert held != 0.0, "the torque was already zero before the controller died: the case proves nothing"
    k_held = k_zero - 1
    while effort[k_held - 1] == held:
        k_held -= 1
    assert k_held > k_last_old - 5, f"torque {held} held since sample {k_held}, before the kill at {k_last_old}"
    assert k_zero - k_held <= math.floor(COMMAND_TIMEOUT / T) + 1, (k_held, k_zero)
    # until the new controller's first answer (which may take effect within its own period: hold:=arrival)
    assert np.all(effort[k_zero:k_first_new] == 0.0), "the zero torque did not hold until the restart"
    # the loop resumed: the new controller drives the axis to the 2 mm setpoint and holds it in the band the
    # first controller held the 1 mm setpoint in, over a window as long, as long after the (re)start — a band
    # measured in this run, so CPU starvation by other processes affects both alike
    e = np.abs(run.error_m)
    before = np.max(e[round(SETTLE / T) : round(RUN / T)])
    after = np.max(e[k_new + round(SETTLE / T) : k_new + round(RUN / T)])
    print(
        f"\nkilled controller: last command {k_last_old}, zero torque from {k_zero} ({k_zero - k_held} samples "
        f"after it took effect), new controller from {k_new}; |e| at restart {e[k_new] * 1e6:.1f} µm; max |e| "
        f"{SETTLE:g}-{RUN:g} s after the start {before * 1e6:.3f} µm, after the restart {after * 1e6:.3f} µm "
        f"(offline band with one-period delay {step_band(1.0) * 1e6:.3f} µm)"
    )
    assert e[k_new] > 0.5e-3, "the reference did not move while the controller was dead"
    # resumed: from the 1 mm it was off at the restart back to within 2 % of that move. Not "within the band
    # before": at 1 kHz SMC is a relay whose limit cycle is anywhere from the sub-µm hunting to ±9 µm depending on
    # the realtime timing (doc/measurements.md, dead_time.py; here 0.4-9 µm after restarts), so the first band
    # bounds nothing.
    # A restarted controller reads joint_states with queue depth 1, so it answers the newest state, never a backlog
    # of late ones (dead time the §6 SMC does not survive: offline, unstable from 0.5 ms), and it loads the
    # compiled laws before it subscribes.
    assert after < 0.02 * e[k_new], f"restarted controller diverged: max |e| {after * 1e6:.1f} µm"


# ------------------------------------------------------------------------------------ controller stalled

STOPPED_S = 0.3  # how long the controller process is stopped: longer than its max_gap (0.1 s), a stall


def _stalled_answers(start_graph, ros_node, controller: dict) -> tuple[set[int], int, dict[str, float]]:
    """This test plays a realtime plant: state k at t0 + k·T, answered or not, while the controller (with the
    ``controller`` parameters) is SIGSTOPped for :data:`STOPPED_S` and after SIGCONT, until it answers a state
    published after the resume (at most 10 s). Returns the samples answered among those published while it was
    stopped, the first sample published after the resume, and the controller's final counts."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    commands = Collector(ros_node, JointState, "torque_command")
    pub = ros_node.create_publisher(JointState, "joint_states", stream_qos())
    controller_spec = NodeSpec("controller", {"controller": "smc", **controller})
    # this test plays the plant without /clock: the reference follows joint_states
    reference_spec = NodeSpec("reference", {**STEP_REF, "follow": "joint_states"})
    graph = GraphSpec((controller_spec, reference_spec), listeners=(COMMANDS,))
    procs = start_graph(graph)
    controller, reference = procs["controller"], procs["reference"]

    def state(k: int) -> None:
        msg = JointState(name=["screw"], position=[0.0], velocity=[0.0], effort=[0.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * T_NS, 1_000_000_000)
        pub.publish(msg)

    def answered_0() -> bool:  # state 0 resent until answered, as the plant does: the loop is closed
        state(0)
        return wait_until(lambda: len(commands) >= 1, 0.2)

    assert wait_until(answered_0, 30), controller.log()
    t0, k = time.monotonic() - T, 1

    def publish_until(end: float) -> None:  # on the plant's schedule: state k at t0 + k·T
        nonlocal k
        while time.monotonic() < end:
            time.sleep(max(t0 + k * T - time.monotonic(), 0.0))
            state(k)
            k += 1

    controller.signal(signal.SIGSTOP)
    try:
        publish_until(time.monotonic() + STOPPED_S)
    finally:
        controller.signal(signal.SIGCONT)
    resumed = k
    deadline = time.monotonic() + 10.0
    while _last_k(commands) < resumed and time.monotonic() < deadline:
        publish_until(time.monotonic() + 0.05)
    assert _last_k(commands) >= resumed, controller.log()
    for proc in (controller, reference):
        proc.signal(signal.SIGINT)
        assert proc.wait(20) == 0, proc.log()
    assert wait_until(lambda: _final_stats(diagnostics, "controller").get("samples", 0) >= 2, 5)
    ros_node.destroy_publisher(pub)
    for collector in (diagnostics, commands):
        ros_node.destroy_subscription(collector.sub)
    answered = {_stamp_k(m) for m in commands.messages} & set(range(1, resumed))
    return answered, resumed, _final_stats(diagnostics, "controller")


@pytest.mark.fault(
    "controller stalled",
    happens="a controller stopped (SIGSTOP) for longer than max_gap answers none of the states sent meanwhile and"
    " resynchronises bumplessly at the live edge (the axis is not thrown; with the check off it answers the whole"
    " backlog)",
    counted="stalls, resyncs, skipped (controller's /diagnostics)",
)
def test_stalled_controller_skips_its_backlog_and_resynchronises_at_the_live_edge(start_graph, ros_node) -> None:
    """Must survive: the controller process stopped while states keep coming (a stalled CPU, a debugger, a
    swap-out). It finds, on resuming, that it did not run for longer than max_gap: it answers none of the states
    published meanwhile (an answer to an old state is dead time the plant would apply, and integrating them would
    wind up the law) and resynchronises at the first state of the live edge. With the stall check off (max_gap
    1e6) and a 1000-deep queue, the contrast that shows the check can fail, it answers the whole backlog."""
    answered, resumed, counts = _stalled_answers(start_graph, ros_node, {})
    print(f"\nanswered {sorted(answered)} of the {resumed - 1} states sent while stopped; controller {counts}")
    assert not answered, answered
    assert counts["stalls"] == 1 and counts["resyncs"] == 1, counts
    assert counts["skipped"] >= 1, counts
    answered, resumed, counts = _stalled_answers(start_graph, ros_node, {"max_gap": 1e6, "state_depth": 1000})
    print(f"stall check off, depth 1000: answered {len(answered)} of {resumed - 1}; controller {counts}")
    assert answered == set(range(1, resumed)) and counts["stalls"] == 0, counts


# ------------------------------------------------------------------------------------ malformed commands


@pytest.mark.fault(
    "malformed commands",
    happens="commands with no or two efforts, stamped for an older sample, or of NaN, +inf, −1e12 N·m never reach"
    " the physics: θ equals an offline plant given the good answers (NaN/inf as 0, −1e12 saturated)",
    counted="nonfinite, saturated, malformed, stale (plant's /diagnostics), each logged",
)
def test_malformed_commands_never_reach_the_physics(start_graph, ros_node, tmp_path: Path) -> None:
    """Must survive: a controller process that sends, for every sample, an empty effort, a two-element effort
    and a command stamped for the previous sample before its answer, and answers some samples with NaN, +inf
    or −1e12 N·m (test/fault_injector.py; lockstep).

    None of it reaches the physics: the plant's θ sequence equals, bit for bit, an offline plant stepped with
    the good answers, NaN/inf replaced by the safe 0 N·m and −1e12 saturated to −max_torque. Wrong-length and
    out-of-order commands are no answers at all. Each kind is counted exactly in the plant's diagnostics
    (``nonfinite``, ``saturated``, ``malformed``, ``stale``) and logged (a warning naming the kind).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from fault_injector import answer, expected_counts
    from sensor_msgs.msg import JointState

    n, max_torque = 300, 20.0
    states = Collector(ros_node, JointState, "joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    injector = NodeProcess(
        [PYTHON, str(ROOT / "test" / "fault_injector.py"), str(n)],
        tmp_path / "injector.log",
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        plant_spec = NodeSpec("plant", {"mode": "lockstep", "duration": n * T, "max_torque": max_torque})
        plant = start_graph(GraphSpec((plant_spec,), listeners=(STATES, STATES)))["plant"]  # injector, this test
        assert plant.wait(60) == 0, plant.log() + injector.log()
        assert wait_until(lambda: _final_stats(diagnostics).get("samples") == n, 5), _final_stats(diagnostics)
    finally:
        injector.stop()
    applied = []
    for k in range(n):
        u = answer(k)
        applied.append(0.0 if not math.isfinite(u) else min(max(u, -max_torque), max_torque))
    offline, theta = BallScrewPlant(), []
    for u in applied:
        theta.append(offline.state.theta)
        offline.step(u, T)
    theta.append(offline.state.theta)
    got = unique_by_stamp(states.messages)
    assert [_stamp_k(m) for m in got] == list(range(n + 1))
    np.testing.assert_array_equal([m.effort[0] for m in got[1:]], applied)  # the torque the physics got
    np.testing.assert_array_equal([m.position[0] for m in got], theta)
    assert max(abs(t) for t in theta) > 1e-3, "the good commands never moved the axis"
    stats = _final_stats(diagnostics)
    want = expected_counts(n)
    assert {k: stats.get(k) for k in want} == want, stats
    log = plant.log().lower()
    for word in ("non-finite", "saturated", "malformed", "stale"):
        assert word in log, f"no {word!r} warning in the plant log:\n{plant.log()}"


# ------------------------------------------------------------------------------------ invalid parameters

BAD_START = [
    ("controller", "lam", -1.0),
    ("controller", "controller", "pid"),
    ("controller", "eta", math.nan),
    ("plant", "max_torque", math.nan),
    ("plant", "command_timeout", -1.0),
]


@pytest.mark.fault("bad start-up parameters")
def test_invalid_start_up_parameters_refuse_to_start_with_the_reason(start_node, tmp_path: Path) -> None:
    """Must survive: a YAML parameter file (``--params-file``) with λ = −1, an unknown controller, NaN.

    ROS 2 convention (rclcpp throws on an invalid declared parameter): the node refuses to start instead of
    running with values nobody asked for — exit code 2, one ``error:`` line naming the parameter and the reason,
    no traceback.
    """
    procs = []
    for node, name, value in BAD_START:
        path = tmp_path / f"{node}-{name}.yaml"
        path.write_text(yaml.safe_dump({node: {"ros__parameters": {name: value}}}))
        procs.append((name, value, start_node(node, "--ros-args", "--params-file", str(path))))
    failures = []
    for name, value, proc in procs:
        code, log = proc.wait(60), proc.log()
        errors = [line for line in log.splitlines() if line.startswith("error:")]
        clear = len(errors) == 1 and name in errors[0] and re.search(r"must be|out of range|one of", errors[0])
        if code != 2 or "Traceback" in log or not clear:
            failures.append(f"{name}={value!r}: exit code {code}, log ends: {log.strip().splitlines()[-1:]}")
    assert not failures, "\n\n".join(failures)


@pytest.mark.wallclock  # the test acts mid-run of a flat-out lockstep loop: the run must outlast its calls
@pytest.mark.fault(
    "invalid parameters mid-run",
    happens="invalid values set mid-run over the parameter service (λ = −1, controller pid, NaN, mode realtime)"
    " are refused with a reason naming them; the old values stay and the run equals the offline loop bit for bit",
    counted="nothing, each refused",
)
def test_invalid_runtime_parameters_are_rejected_and_the_run_is_untouched(start_node, ros_node) -> None:
    """Must survive: invalid values set over the parameter service mid-run (lockstep) on controller and plant.

    Each is rejected with a reason, the nodes keep their old values, and the run is untouched: it equals the
    offline simulation bit for bit, as if nothing had been asked.
    """
    from sensor_msgs.msg import JointState

    # long enough to be still running when the test (at normal priority) has set the values, even with lockstep
    # at > 5,000 steps/s, parameter services slowed by the rest of the suite and a lost request sent again (5 s)
    duration, n = 30.0, 30000
    states = Collector(ros_node, JointState, "joint_states")
    graph = _step_graph({"controller": "smc"}, {"mode": "lockstep", "duration": duration})
    _, plant_spec = _start_but_the_plant(start_node, graph)
    assert wait_until(lambda: ros_node.count_publishers("torque_command") >= 1, 30)
    plant = start_node(*plant_spec.command())
    assert states.wait_for(100, 30), plant.log()
    bad_controller = _set_params(ros_node, "controller", lam=-1.0, controller="pid", eta=math.nan, phi=0.0)
    bad_plant = _set_params(ros_node, "plant", max_torque=math.nan, command_timeout=-1.0, mode="realtime")
    kept = _get_params(ros_node, "plant", "max_torque", "command_timeout", "mode")
    k_asked = _last_k(states)
    # the run goes on after the requests (500 samples more), then is stopped: what follows changes nothing here
    assert states.wait_for_stamp((k_asked + 500) * T_NS, 30), plant.log()
    plant.signal(signal.SIGINT)
    assert plant.wait(60) == 0, plant.log()
    for name, result in {**bad_controller, **bad_plant}.items():
        assert not result.successful, f"{name} was accepted"
        assert name in result.reason, (name, result.reason)  # the reason names what was refused
    assert _get_params(ros_node, "controller", "controller", "lam", "eta", "phi") == ["smc", None, None, None]
    assert kept == [100.0, 0.005, "lockstep"]
    assert k_asked < n - 600, f"the run was at sample {k_asked} of {n} when the values were set: not mid-run"
    last = _last_k(states)
    k, got = observed(states.messages, last)  # every state this test saw up to the stop, at least half of them
    offline = sim.run("smc", Step(amplitude_mm=1.0), duration)
    inside, applied = k < n, k > 0  # the effort of state k is the torque of step k - 1
    np.testing.assert_array_equal(np.array([m.position[0] for m in got])[inside], offline.theta[k[inside]])
    np.testing.assert_array_equal(np.array([m.effort[0] for m in got])[applied], offline.torque[k[applied] - 1])


# ------------------------------------------------------------------------------------ recorder signals


@pytest.mark.wallclock  # the test signals mid-run of a flat-out lockstep loop, after each recorder's flush
@pytest.mark.fault(
    "recorder signalled mid-run",
    happens="a recorder stopped mid-run by SIGINT or SIGTERM exits 0 with a finalized bag, one SIGKILLed is"
    " recovered by `bag recover`; each bag holds a gap-free prefix from k = 0 equal to the offline run",
    counted="drops = the samples the bag lacks; recover's gaps (0)",
)
def test_recorder_stopped_mid_run_by_sigint_sigterm_sigkill(start_node, ros_node, tmp_path: Path) -> None:
    """Must survive: three recorders of one running lockstep graph, stopped mid-run by SIGINT, SIGTERM and SIGKILL
    (test_recorder covers the same signals on a synthetic publisher and after a run has ended).

    Each signal comes once the test has seen the recorder flush sample K, the newest the test had seen.
    SIGINT/SIGTERM: exit 0, a finalized bag whose drop report counts exactly the samples the bag lacks (0 up to
    the signal; a recorder still draining a graph that runs on flat out may lose some after it). SIGKILL:
    ``bag recover`` reports its counts with 0 gaps. Every bag holds a gap-free prefix 0..K' of the run, K' ≥ K,
    with values bit-equal to the offline simulation.
    """
    from sensor_msgs.msg import JointState

    from ballscrew_ros.bag import load

    # long enough that the run is still going when the last signal is sent (each after a flush), even with
    # lockstep at > 5,000 steps/s, and short enough to end within the stopped recorders' 30 s drain
    duration = 16.0
    bags = {name: tmp_path / name for name in ("SIGINT", "SIGTERM", "SIGKILL")}
    states = Collector(ros_node, JointState, "joint_states")
    # gated recorders: the plant starts once each one's readers are matched on its own side (a volatile reader
    # that matches late misses the first samples)
    recorder_specs = [NodeSpec("recorder", args=("-o", str(path), "--chunk-seconds", "0.2", "--gate"), gate=True,
                               name=name) for name, path in bags.items()]  # fmt: skip
    graph = _step_graph({"controller": "csmc"}, {"mode": "lockstep", "duration": duration}, *recorder_specs)
    procs, plant_spec = _start_but_the_plant(start_node, graph)
    recorders = {name: procs[name] for name in bags}
    assert wait_until(lambda: ros_node.count_subscribers("torque_command") >= 3, 30)
    assert wait_until(lambda: ros_node.count_subscribers("controller_state") >= 3, 30)
    plant = start_node(*plant_spec.command())
    assert states.wait_for(300, 30), plant.log()

    def flushed_k(name: str) -> int:
        """Newest joint_states sample in the complete (flushed) chunks of recorder ``name``'s file."""
        mcap = bags[name] / f"{name}.mcap"
        k = _bag_stamps(mcap)["/joint_states"] if mcap.exists() else []
        return int(k[-1]) if len(k) else -1

    # each signal once the recorder has written sample K (the newest the test had seen): what it holds at the
    # signal is at least that (the test's own reader is no bound on a recorder's lag on a loaded host)
    seen = {}
    for name, signum in (("SIGINT", signal.SIGINT), ("SIGTERM", signal.SIGTERM), ("SIGKILL", signal.SIGKILL)):
        k_mark = _last_k(states)
        assert wait_until(lambda n=name, k=k_mark: flushed_k(n) >= k, 20, interval=0.1), f"{name}: never wrote K"
        seen[name] = k_mark
        recorders[name].signal(signum)
    k_signals = _last_k(states)  # all three signals are out by this sample
    assert recorders["SIGINT"].wait(40) == 0, recorders["SIGINT"].log()
    assert recorders["SIGTERM"].wait(40) == 0, recorders["SIGTERM"].log()
    assert recorders["SIGKILL"].wait(10) == -signal.SIGKILL
    assert k_signals < duration / T - 100, "the run had ended before the recorders were stopped: not mid-run"
    # the rest of the run is not needed (and a writer crawls while its killed reader is still matched): stop it
    plant.signal(signal.SIGINT)
    assert plant.wait(60) == 0, plant.log()

    out = subprocess.run([sys.executable, "-m", "ballscrew_ros", "bag", "recover", str(bags["SIGKILL"])],
                         capture_output=True, text=True, cwd=ROOT, check=False)  # fmt: skip
    assert out.returncode == 0, out.stderr
    match = re.match(r"recovered (\d+) messages .*; (\d+) gaps in k·T stamps\)", out.stdout)
    assert match and int(match[2]) == 0, out.stdout
    offline = sim.run("csmc", Step(amplitude_mm=1.0), duration)
    for name, path in bags.items():
        run = load(path)
        streams = _bag_stamps(bags[name] / f"{name}.mcap")
        whole = offline.theta.size  # the states' gap-free prefix bounds the torques' (run.u is on their stamps)
        for topic, values, truth, lag in (
            ("/joint_states", run.theta, offline.theta, 0),
            # the answer to the newest state the test had seen may still have been on its way at the signal
            ("/torque_command", run.u, offline.torque, 1),
        ):
            # a gap-free prefix 0..K', K' ≥ the newest sample the test had seen at the signal; after it, a
            # recorder still draining a graph that runs on flat out may fall behind and lose samples, which it
            # must report
            k = np.unique(streams[topic])  # a state the lockstep plant republished arrives twice
            k_end = int(np.flatnonzero(np.r_[k, -1] != np.arange(len(k) + 1))[0]) - 1
            assert k_end >= seen[name] - lag, f"{name} {topic}: whole to {k_end}, the test had seen {seen[name]}"
            m = whole = min(k_end + 1, truth.size, whole)  # the plant publishes a state after its last step too
            np.testing.assert_array_equal(values[:m], truth[:m], err_msg=f"{name} {topic}")
            if name == "SIGKILL":
                continue
            # the drop report is the bag's own: as many missing as the bag lacks (0 unless it fell behind after
            # the signal), duplicates counted
            lost_after = int(k[-1] + 1 - len(k)) if len(k) else 0  # missing after the prefix
            st = run.recorder_stats["topics"][topic]
            assert st["missing"] == lost_after and st["distinct_stamps"] == len(k), (name, topic, st)
            assert st["received"] == len(streams[topic]) and st["expected"] == k[-1] + 1, (name, topic, st)
        if name == "SIGKILL":
            assert int(match[1]) == sum(load_counts(path).values()), out.stdout  # the reported count is the bag
            continue
        missing = sum(st["missing"] or 0 for st in run.recorder_stats["topics"].values())  # None: a latched topic
        assert missing or "drops: 0" in recorders[name].log(), recorders[name].log()


def _bag_stamps(mcap: Path) -> dict[str, np.ndarray]:
    """The sample numbers k of each topic's messages in the complete chunks of ``mcap``, in file order."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from ballscrew_ros.bag.recover import read_complete

    _, channels, messages, _, _ = read_complete(mcap)
    out: dict[str, list[int]] = {"/joint_states": [], "/torque_command": []}
    for message in messages:
        topic = channels[message.channel_id].topic
        if topic in out:
            out[topic].append(_stamp_k(deserialize_message(message.data, JointState)))
    return {topic: np.array(k, dtype=int) for topic, k in out.items()}


def load_counts(path: Path) -> dict[str, int]:
    """Messages per topic of a bag (every topic, not only the axis streams ``load`` reads)."""
    from ballscrew_ros.bag.load import bag_topics

    return {topic: count for topic, (_, count) in bag_topics(path).items()}


# ------------------------------------------------------------------------------------ plant restarted


@pytest.mark.fault(
    "plant restarted",
    happens="the plant SIGKILLed mid-run and a new one started while the controller runs (lockstep): the"
    " controller resets as time goes back to 0, and the new run equals a fresh controller's offline run bit for"
    " bit (no wind-up)",
    counted="nothing, the new run is whole from k = 0",
)
def test_plant_restarted_while_the_controller_runs_gets_a_fresh_controller(start_node, ros_node) -> None:
    """Must survive: the plant SIGKILLed mid-transient (lockstep) and a new plant started while the controller
    and reference keep running.

    The controller sees time jump back to t = 0 and resets its integral state: the second run equals, bit for
    bit, the offline run of a fresh controller (no wind-up: every torque after the restart is the one a fresh
    controller commands) — and the controller carried over from the first run would have commanded otherwise.
    """
    from sensor_msgs.msg import JointState

    duration, n, k_kill = 0.3, 300, 150
    states = Collector(ros_node, JointState, "joint_states")
    commands = Collector(ros_node, JointState, "torque_command")
    graph = _step_graph({"controller": "smc"}, {"mode": "lockstep", "duration": 2.0}, listeners=(STATES, COMMANDS))
    _, first_spec = _start_but_the_plant(start_node, graph)
    assert wait_until(lambda: commands.sub.get_publisher_count() >= 1, 30)
    first = start_node(*first_spec.command())
    assert states.wait_for(k_kill, 30), first.log()
    first.signal(signal.SIGKILL)
    assert first.wait(10) == -signal.SIGKILL
    # the collectors may still be draining the killed plant's run (a loaded box lags behind a lockstep loop) and
    # its last state may never reach the controller (lost with its writer): each stream is split where its
    # stamps go back to 0, the restart (a reader keeps each writer's order, and the controller answers in order)
    second = start_node(*with_params((first_spec,), ["plant"], duration=duration)[0].command())  # the same gates
    assert second.wait(60) == 0, second.log()
    assert wait_until(lambda: len({_stamp_k(m) for m in _after_restart(commands.messages)[1]}) >= n, 10)
    first_commands, after = _after_restart(commands.messages)
    run2, cmd2 = unique_by_stamp(_after_restart(states.messages)[1]), unique_by_stamp(after)
    k_first = max(_stamp_k(m) for m in first_commands)
    assert [_stamp_k(m) for m in run2] == list(range(n + 1))
    offline = sim.run("smc", Step(amplitude_mm=1.0), duration)
    np.testing.assert_array_equal([m.position[0] for m in run2[:n]], offline.theta)
    np.testing.assert_array_equal([m.effort[0] for m in cmd2[:n]], offline.torque)
    # the check could fail: the law as the first run left it commands something else at the restart
    law, ref = make_controller("smc", ControllerConfig.for_controller("smc")), Step(amplitude_mm=1.0)
    replay = BallScrewPlant()
    for k in range(k_first + 1):
        theta, omega, _ = replay.state
        replay.step(law.compute(k * T, theta, omega, ref.sample(k * T)).torque, T)
    th0, om0 = run2[0].position[0], run2[0].velocity[0]
    assert law.compute(0.0, th0, om0, ref.sample(0.0)).torque != offline.torque[0]


# ------------------------------------------------------------------------------------ domain isolation


@pytest.mark.fault(
    "graph in another domain",
    happens="a graph on another ROS_DOMAIN_ID of the same machine is not seen: none of its joint_states reach this"
    " domain, while this domain's plant is seen at once",
    counted="its publishers and messages seen here (0)",
)
def test_two_domains_on_one_machine_do_not_see_each_other(start_node, ros_node, ros_domain: int) -> None:
    """Must survive: a graph in another ROS_DOMAIN_ID on the same machine. Its plant publishes joint_states
    for ever (lockstep, unanswered, resending), and this domain must receive none of it, while a plant in this
    domain is seen at once."""
    from sensor_msgs.msg import JointState

    other, lock = claim_domain()
    try:
        assert other != ros_domain
        states = Collector(ros_node, JointState, "joint_states")
        foreign = start_node("plant", *ros_args(mode="lockstep", wait_for_subscribers=0, resend_period=0.05),
                             env={"ROS_DOMAIN_ID": str(other)})  # fmt: skip
        # the foreign plant is up and publishing (its log says it started) ...
        assert wait_until(lambda: "plant: starting" in foreign.log(), 30), foreign.log()
        assert wait_until(lambda: "republishing" in foreign.log(), 10), foreign.log()
        # ... yet nothing of it reaches this domain
        assert not wait_until(lambda: ros_node.count_publishers("/joint_states") > 0 or len(states) > 0, 2.0)
        # while a plant in this domain is seen: the check above could have failed
        local = start_node("plant", *ros_args(mode="lockstep", wait_for_subscribers=0, resend_period=0.05))
        assert wait_until(lambda: len(states) > 0, 30), local.log()
        assert ros_node.count_publishers("/joint_states") == 1
        assert foreign.poll() is None and local.poll() is None
    finally:
        lock.close()
