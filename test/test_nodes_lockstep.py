"""Lockstep over real DDS (plant, controller, reference as processes) reproduces sim.simulate bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import Collector, ros_args, unique_by_stamp, wait_until

from ballscrew_ros import sim
from ballscrew_ros.reference import Step

pytestmark = pytest.mark.ros

DURATION = 0.4  # s of simulated time per controller (400 samples, about a second of wall time)


@pytest.mark.parametrize("name", ["smc", "csmc", "fsmc"])
def test_lockstep_equals_offline_simulation(name: str, start_node, ros_node) -> None:
    from sensor_msgs.msg import JointState

    states = Collector(ros_node, JointState, "joint_states")
    commands = Collector(ros_node, JointState, "torque_command")
    diag = Collector(ros_node, JointState, "controller_state")
    start_node("controller", *ros_args(controller=name, use_sim_time=True))
    start_node("reference", *ros_args(type="step", amplitude_mm=1.0, use_sim_time=True))
    # the collectors must be matched before the plant starts: the streams are volatile
    assert wait_until(lambda: commands.sub.get_publisher_count() and diag.sub.get_publisher_count(), 30)
    plant = start_node("plant", *ros_args(mode="lockstep", duration=DURATION, wait_for_subscribers=3))
    assert plant.wait(60) == 0, plant.log()
    n = round(DURATION * 1000)
    assert states.wait_for(n + 1, 10) and commands.wait_for(n, 10), (len(states), len(commands))

    offline = sim.run(name, Step(amplitude_mm=1.0), DURATION)
    # a lockstep resend (no answer within resend_period, e.g. on a loaded machine) repeats a sample verbatim
    states.messages = unique_by_stamp(states.messages)
    commands.messages = unique_by_stamp(commands.messages)
    diag.messages = unique_by_stamp(diag.messages)
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in states.messages])
    np.testing.assert_array_equal(stamps, np.arange(n + 1) * 1_000_000)  # every sample once, in order
    theta = np.array([m.position[0] for m in states.messages])
    omega = np.array([m.velocity[0] for m in states.messages])
    torque = np.array([m.effort[0] for m in commands.messages])[:n]  # the final state n is answered too
    applied = np.array([m.effort[0] for m in states.messages[1:]])
    s = np.array([m.position[0] for m in diag.messages])[:n]
    # bit-for-bit: the same Controller.compute and plant.step calls in the same order
    np.testing.assert_array_equal(theta[:n], offline.theta)
    np.testing.assert_array_equal(omega[:n], offline.omega)
    np.testing.assert_array_equal(torque, offline.torque)
    np.testing.assert_array_equal(applied, offline.torque)
    np.testing.assert_array_equal(s, offline.s)
    assert {m.header.frame_id for m in diag.messages} == {name}
    # the run did something: the axis left the origin towards the 1 mm step
    assert theta[-1] > 0.5 * Step(amplitude_mm=1.0).sample(1.0).theta
