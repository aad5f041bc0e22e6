"""Realtime mode over real DDS: watchdog on a killed controller, NaN/inf/oversized commands, closed-loop step."""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest
from conftest import Collector, ros_args, wait_until

from ballscrew_ros import sim
from ballscrew_ros.control import ControllerConfig
from ballscrew_ros.physics.params import MECHANICS
from ballscrew_ros.reference import Step

pytestmark = pytest.mark.ros


def _plant_stats(diagnostics: Collector) -> dict[str, float]:
    status = diagnostics.messages[-1].status[0]
    return {kv.key: float(kv.value) for kv in status.values}


def test_watchdog_zeroes_torque_when_the_controller_is_killed(start_node, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    states = Collector(ros_node, JointState, "joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "diagnostics")
    plant = start_node("plant", *ros_args(wait_for_subscribers=3, command_timeout=0.02))
    controller = start_node("controller", *ros_args(controller="smc"))
    start_node("reference", *ros_args(type="step", amplitude_mm=1.0))
    assert states.wait_for(300, 30), plant.log()
    assert any(m.effort[0] != 0.0 for m in states.messages[-100:]), "the controller never drove the plant"
    controller.signal(signal.SIGKILL)
    controller.wait(10)
    n_kill = len(states)
    assert states.wait_for(n_kill + 300, 10), plant.log()
    # within command_timeout (20 samples) plus transport the held torque drops to exactly zero and stays there
    tail = [m.effort[0] for m in states.messages[n_kill + 50 : n_kill + 300]]
    assert tail == [0.0] * len(tail)
    assert diagnostics.wait_for(1, 5)
    assert wait_until(lambda: _plant_stats(diagnostics)["timeouts"] >= 100, 5), _plant_stats(diagnostics)
    assert plant.poll() is None
    assert "command timeout" in plant.log()


def test_non_finite_commands_never_reach_the_physics(start_node, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    from ballscrew_ros.nodes.common import stream_qos

    states = Collector(ros_node, JointState, "joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "diagnostics")
    pub = ros_node.create_publisher(JointState, "torque_command", stream_qos())
    plant = start_node("plant", *ros_args(wait_for_subscribers=1, max_torque=20.0, command_timeout=1.0))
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
    assert wait_until(lambda: diagnostics.messages and _plant_stats(diagnostics)["nonfinite"] >= 150, 5)
    assert _plant_stats(diagnostics)["saturated"] >= 50
    assert plant.poll() is None, plant.log()


# Sampling-aware SMC: the law that is stable at 1 kHz (numerics.md: step steady state 0.29 µm offline).
STEP_CONFIG = {"sampling_aware": True}
STEP_DURATION = 1.5
SETTLED_AFTER = 0.5  # s: the band is taken over [SETTLED_AFTER, STEP_DURATION]


def offline_band(delay: float) -> float:
    """Offline 1 kHz max |e| (m) over the settled window, with every command applied ``delay`` periods late.

    The same Controller.compute / plant.step calls as sim.simulate; the held torque switches from u_{k-1} to
    u_k at t_k + delay·T (0 ≤ delay ≤ 1), the realtime plant's ``hold:=arrival`` with a constant latency.
    """
    from ballscrew_ros.control import make_controller
    from ballscrew_ros.physics.plant import BallScrewPlant

    T = 1e-3
    law = make_controller("smc", ControllerConfig.for_controller("smc", **STEP_CONFIG))
    plant, ref, u_prev, errors = BallScrewPlant(), Step(amplitude_mm=1.0), 0.0, []
    for k in range(round(STEP_DURATION / T)):
        theta, omega, _ = plant.state
        r = ref.sample(k * T)
        errors.append(theta - r.theta if k * T >= SETTLED_AFTER else 0.0)
        u = law.compute(k * T, theta, omega, r).torque
        if delay > 0.0:
            plant.step(u_prev, delay * T)
        if delay < 1.0:
            plant.step(u, (1.0 - delay) * T)
        u_prev = u
    return float(np.max(np.abs(errors))) * MECHANICS.l_p


def test_realtime_step_settles_in_the_band_the_offline_simulator_predicts(start_node, ros_node) -> None:
    """The realtime loop (transport delay inside the sample) settles in the band the offline simulator predicts.

    Prediction: offline max |e| after SETTLED_AFTER with a latency of up to one period (the realtime plant
    applies a command when it arrives); the loop is chaotic (numerics.md: metrics move 10-20 % with details), so
    the realtime run must stay within 1.5× the one-period-delay band. Figures are printed (pytest -s).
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
    band_delayed = offline_band(1.0)

    states = Collector(ros_node, JointState, "joint_states")
    refs = Collector(ros_node, JointTrajectory, "reference")
    diagnostics = Collector(ros_node, DiagnosticArray, "diagnostics")
    plant = start_node("plant", *ros_args(wait_for_subscribers=3, duration=STEP_DURATION))
    start_node("controller", *ros_args(controller="smc", **STEP_CONFIG))
    start_node("reference", *ros_args(type="step", amplitude_mm=1.0))
    assert plant.wait(60) == 0, plant.log()
    assert wait_until(lambda: diagnostics.messages and diagnostics.messages[-1].status[0].message == "finished", 5)
    stats = _plant_stats(diagnostics)
    ref_by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): m.points[0].positions[0] for m in refs.messages}
    t, e = [], []
    for m in states.messages:
        key = (m.header.stamp.sec, m.header.stamp.nanosec)
        if key in ref_by_stamp:
            t.append(key[0] + key[1] * 1e-9)
            e.append((m.position[0] - ref_by_stamp[key]) * l_p)
    t, e = np.array(t), np.array(e)
    assert len(t) > 0.9 * STEP_DURATION * 1000, (len(t), stats)
    settled = np.max(np.abs(e[t >= SETTLED_AFTER]))
    print(
        f"\nstep 1 mm, sampling-aware SMC: offline band {band * 1e6:.3f} µm (one-period delay "
        f"{band_delayed * 1e6:.3f} µm), realtime max |e| after "
        f"{SETTLED_AFTER} s {settled * 1e6:.3f} µm, final {e[-1] * 1e6:+.3f} µm; "
        f"rate {stats['rate_hz']:.0f} Hz, missed {stats['missed']:.0f}, latency p50/p99 "
        f"{stats['latency_us_p50']:.0f}/{stats['latency_us_p99']:.0f} µs"
    )
    assert settled <= 1.5 * band_delayed, (
        f"realtime max |e| {settled * 1e6:.3f} µm outside 1.5 x the predicted {band_delayed * 1e6:.3f} µm; "
        f"loop: {stats}"
    )
