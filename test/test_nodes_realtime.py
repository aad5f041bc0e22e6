"""Realtime mode over real DDS: watchdog on a killed controller, NaN/inf/oversized commands, closed-loop step.

Robust on a loaded machine by construction, not by slack: every node subscribes to ``joint_states`` only once its
own outputs are matched, the plant starts only when its ``joint_states`` listeners are there, and the wall-clock
schedule starts at the answer to state 0 (the loop is closed). The settling band is the offline prediction for
the delay and missed-sample figures the plant measured in that same run; rate/latency targets are in
``benchmarks/loop.py``, not here.
"""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest
from conftest import Collector, numeric_values, stamp_ns, wait_until

from ballscrew_ros.control import ControllerConfig
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import hold, sim
from ballscrew_ros.loop.hold import TimingLog
from ballscrew_ros.loop.trajectory import Step
from ballscrew_ros.physics.params import MECHANICS

pytestmark = pytest.mark.ros
STEP_REF = NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0})
STATES = ("", "joint_states")  # the test's own joint_states subscription, a listener of the graph


def _plant_stats(diagnostics: Collector) -> dict[str, float]:
    """The newest plant status on ``diagnostics`` (the controller publishes its own there too); {} if none yet."""
    for msg in reversed(diagnostics.messages):
        for st in msg.status:
            if st.name.endswith("plant"):
                return numeric_values(st)
    return {}


def test_watchdog_zeroes_torque_when_the_controller_is_killed(start_graph, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    states = Collector(ros_node, JointState, "joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    nodes = (NodeSpec("plant", {"command_timeout": 0.02}), NodeSpec("controller", {"controller": "smc"}), STEP_REF)
    procs = start_graph(GraphSpec(nodes, listeners=(STATES,)))
    plant, controller = procs["plant"], procs["controller"]
    assert states.wait_for(300, 60), plant.log()
    # the schedule started with the answer to state 0, so the controller drove the plant from sample 1 on
    assert states.messages[1].effort[0] != 0.0, "the controller never drove the plant"
    assert any(m.effort[0] != 0.0 for m in states.messages[-100:]), "the controller stopped driving the plant"
    controller.signal(signal.SIGKILL)
    controller.wait(10)
    n_kill = len(states)
    assert states.wait_for(n_kill + 300, 10), plant.log()
    # within command_timeout (20 samples) plus transport the held torque drops to exactly zero and stays there
    tail = [m.effort[0] for m in states.messages[n_kill + 50 : n_kill + 300]]
    assert tail == [0.0] * len(tail)
    assert diagnostics.wait_for(1, 5)
    assert wait_until(lambda: _plant_stats(diagnostics).get("timeouts", 0) >= 100, 5), _plant_stats(diagnostics)
    assert plant.poll() is None
    assert "command timeout" in plant.log()


def test_non_finite_commands_never_reach_the_physics(start_graph, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stream_qos

    states = Collector(ros_node, JointState, "joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    pub = ros_node.create_publisher(JointState, "torque_command", stream_qos())
    # no wait_for_answer: this test answers by hand, and its first answer starts the loop
    plant_spec = NodeSpec("plant", {"max_torque": 20.0, "command_timeout": 1.0, "wait_for_answer": False})
    plant = start_graph(GraphSpec((plant_spec,), listeners=(STATES,)))["plant"]
    assert states.wait_for(1, 30), plant.log()

    def command(u: float, count: int = 100) -> list[float]:
        """Publish u as the answer to each new state for ``count`` states; the efforts the plant applied."""
        seen = len(states)
        answered = 0
        while answered < count:
            assert wait_until(lambda seen=seen: len(states) > seen, 5), plant.log()
            seen = len(states)
            msg = JointState(name=["screw"], effort=[u])
            msg.header.stamp = states.messages[-1].header.stamp
            pub.publish(msg)
            answered += 1
        n = len(states)
        assert states.wait_for(n + 5, 5)
        return [m.effort[0] for m in states.messages[n - count // 2 : n]]

    assert set(command(5.0)) == {5.0}
    assert set(command(math.nan)) == {0.0}  # NaN → zero torque, never the physics
    assert set(command(math.inf)) == {0.0}
    assert set(command(-1e9)) == {-20.0}  # saturation at max_torque
    assert all(math.isfinite(m.position[0]) and math.isfinite(m.velocity[0]) for m in states.messages)
    assert wait_until(lambda: _plant_stats(diagnostics).get("nonfinite", 0) >= 150, 5)
    assert _plant_stats(diagnostics)["saturated"] >= 50
    assert plant.poll() is None, plant.log()


# Sampling-aware SMC: sub-µm at 1 kHz with up to 0.8 ms of dead time (doc/measurements.md, dead_time.py).
STEP_CONFIG = {"sampling_aware": True}
STEP_DURATION = 1.5
SETTLED_AFTER = 0.5  # s: the band is taken over [SETTLED_AFTER, STEP_DURATION]


def offline_band(delay: float, missed: float = 0.0, seed: int = 0) -> float:
    """Offline 1 kHz max |e| (m) over the settled window, with every command applied ``delay`` periods late.

    The same Controller.compute / plant.step calls as sim.simulate; the held torque switches from u_{k-1} to
    u_k at t_k + delay·T (0 ≤ delay ≤ 1), the realtime plant's ``hold:=arrival`` with a constant latency. A
    fraction ``missed`` of the samples (drawn with ``seed``) is answered only after its period: u_{k-1} is held
    over the whole period k, as the realtime plant does when an answer is late.
    """
    from ballscrew_ros.control import make_controller
    from ballscrew_ros.physics.axis import BallScrewPlant

    T = 1e-3
    n = round(STEP_DURATION / T)
    late = np.random.default_rng(seed).random(n) < missed
    law = make_controller("smc", ControllerConfig.for_controller("smc", **STEP_CONFIG))
    plant, ref, u_prev, errors = BallScrewPlant(), Step(amplitude_mm=1.0), 0.0, []
    for k in range(n):
        theta, omega, _ = plant.state
        r = ref.sample(k * T)
        errors.append(theta - r.theta if k * T >= SETTLED_AFTER else 0.0)
        u = law.compute(k * T, theta, omega, r).torque
        if late[k]:
            plant.step(u_prev, T)
        else:
            if delay > 0.0:
                plant.step(u_prev, delay * T)
            if delay < 1.0:
                plant.step(u, (1.0 - delay) * T)
        u_prev = u
    return float(np.max(np.abs(errors))) * MECHANICS.l_p


def replay(timing: TimingLog, computed: set[int]) -> tuple[np.ndarray, np.ndarray]:
    """The offline closed loop (sim.simulate's Controller.compute / plant.step calls) with this run's timing.

    ``timing`` is the plant's ``timing_log``: in which period, at which offset, each answer arrived, and which
    periods the watchdog zeroed. The law computes u_k from the replayed state k for each sample the controller
    answered (``computed``, from controller_state); the library's :func:`~ballscrew_ros.loop.hold.replay` holds
    it from its measured arrival on, split exactly as the realtime plant splits a period. Returns θ_k, ω_k.
    """
    from ballscrew_ros.control import make_controller
    from ballscrew_ros.physics.axis import BallScrewPlant

    assert timing.period_ns == 1_000_000 and timing.hold == "arrival"
    T = 1e-3
    law = make_controller("smc", ControllerConfig.for_controller("smc", **STEP_CONFIG))
    ref, last = Step(amplitude_mm=1.0), [-1]

    def answer(j: int, state: tuple[float, float, float]) -> float | None:
        if j not in computed:
            return None
        # a state the controller skipped makes its next sample span the gap, as in the node
        steps = j - last[0] if last[0] >= 0 else 1
        last[0] = j
        return law.compute(j * T, state[0], state[1], ref.sample(j * T), steps).torque

    states = hold.replay(timing, BallScrewPlant(), answer)
    return states[:, 0], states[:, 1]


@pytest.mark.wallclock
def test_realtime_step_is_the_offline_simulation_with_the_measured_timing(start_graph, ros_node, tmp_path) -> None:
    """The realtime loop (transport delay inside the sample) is the offline simulator with this run's timing.

    The plant logs when each answer arrived (``timing_log``); the offline loop replayed with that timing must
    reproduce the realtime trajectory bit for bit, on an idle or a loaded machine alike, so the realtime run
    settles exactly in the band the simulator predicts for its measured delays. The zero-delay and one-period
    delay bands are printed with the loop figures (pytest -s) to show how much the transport delay changes.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    l_p = MECHANICS.l_p
    offline = sim.run(
        "smc", Step(amplitude_mm=1.0), STEP_DURATION, config=ControllerConfig.for_controller("smc", **STEP_CONFIG)
    )
    band = float(np.max(np.abs(offline.error[offline.t >= SETTLED_AFTER]))) * l_p  # m, no delay
    assert offline_band(0.0) == band  # the delayed replay is the simulator's code path

    states = Collector(ros_node, JointState, "joint_states")
    refs = Collector(ros_node, JointTrajectory, "reference")
    diag = Collector(ros_node, JointState, "controller_state")
    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    log = tmp_path / "timing.npz"
    nodes = (
        NodeSpec("plant", {"duration": STEP_DURATION, "timing_log": str(log)}),
        NodeSpec("controller", {"controller": "smc", **STEP_CONFIG}),
        STEP_REF,
    )
    plant = start_graph(GraphSpec(nodes, listeners=(STATES, ("", "reference"), ("", "controller_state"))))["plant"]
    assert plant.wait(60) == 0, plant.log()
    assert wait_until(
        lambda: any(st.message.startswith("finished") for m in diagnostics.messages for st in m.status), 5
    )
    stats = next(
        numeric_values(st)
        for m in reversed(diagnostics.messages)
        for st in m.status
        if st.name.endswith("plant") and st.message.startswith("finished")
    )
    n = round(STEP_DURATION * 1000)
    assert states.wait_for(n + 1, 10), (len(states), stats)
    ref_by_stamp = {  # the reference comes in chunks: point i is for the sample stamp + time_from_start
        stamp_ns(m) + p.time_from_start.sec * 10**9 + p.time_from_start.nanosec: p.positions[0]
        for m in refs.messages
        for p in m.points
    }
    t, e = [], []
    for m in states.messages:
        key = stamp_ns(m)
        if key in ref_by_stamp:
            t.append(key * 1e-9)
            e.append((m.position[0] - ref_by_stamp[key]) * l_p)
    t, e = np.array(t), np.array(e)
    # the gates: every state and every setpoint was received
    assert len(t) == n + 1, (len(t), t[:1], t[-1:], len(states), len(refs), len(ref_by_stamp), stats)
    settled = np.max(np.abs(e[t >= SETTLED_AFTER]))

    timing = TimingLog.load(log)
    # the samples the law computed: every answer the plant logged, and every controller_state this test saw
    computed = {stamp_ns(m) // 1_000_000 for m in diag.messages} | timing.answered()
    theta, omega = replay(timing, computed)
    np.testing.assert_array_equal([m.position[0] for m in states.messages[:n]], theta)
    np.testing.assert_array_equal([m.velocity[0] for m in states.messages[:n]], omega)
    replayed = np.max(np.abs(theta - offline.reference)[offline.t >= SETTLED_AFTER]) * l_p
    assert settled == replayed
    # the delay mattered (the realtime run is no copy of the zero-delay simulation)
    assert not np.array_equal(theta, offline.theta)
    delays = [(j - k) + off * 1e-6 for j, off, k in timing.arrivals]
    print(
        f"\nstep 1 mm, sampling-aware SMC: realtime max |e| after {SETTLED_AFTER} s {settled * 1e6:.3f} µm "
        f"(= offline replay with this run's timing; offline zero-delay band {band * 1e6:.3f} µm, one-period "
        f"delay {offline_band(1.0) * 1e6:.3f} µm); final {e[-1] * 1e6:+.3f} µm; answer delay after the period "
        f"start p50/p99 {np.percentile(delays, 50):.2f}/{np.percentile(delays, 99):.2f} T; rate "
        f"{stats['rate_hz']:.0f} Hz, missed {stats['missed']:.0f}, watchdog {stats['timeouts']:.0f}, "
        f"latency p50/p99 {stats['latency_us_p50']:.0f}/{stats['latency_us_p99']:.0f} µs"
    )
