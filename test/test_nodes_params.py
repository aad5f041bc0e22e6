"""Controller parameters over the real parameter service: rejection with a reason, and a bumpless swap mid-run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import Collector, ros_args, unique_by_stamp, wait_until

from ballscrew_ros.control import ControllerConfig, make_controller, switch_controller
from ballscrew_ros.physics.plant import BallScrewPlant
from ballscrew_ros.reference import Step

pytestmark = pytest.mark.ros


def _client(node, name: str, srv_type):
    client = node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=30), f"{name} not available"
    return client


def _call(client, request, timeout: float = 10.0):
    future = client.call_async(request)
    assert wait_until(future.done, timeout), "service call timed out"
    return future.result()


def set_params(node, target: str, **values):
    """Set parameters of node ``target`` through its set_parameters service; the list of SetParametersResult."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = _client(node, f"/{target}/set_parameters", SetParameters)
    request = SetParameters.Request(
        parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    )
    return _call(client, request).results


def get_params(node, target: str, *names: str) -> list:
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = _client(node, f"/{target}/get_parameters", GetParameters)
    return [parameter_value_to_python(v) for v in _call(client, GetParameters.Request(names=list(names))).values]


def test_invalid_values_are_rejected_with_a_reason(start_node, ros_node) -> None:
    proc = start_node("controller", *ros_args(controller="smc", phi=0.2))
    assert get_params(ros_node, "controller", "controller", "phi") == ["smc", 0.2]
    bad = {
        "lam": (-1.0, "lam out of range"),  # rclpy checks the descriptor range first
        "phi": (0.0, "phi must be > 0"),
        "controller": ("pid", "controller must be one of"),
        "eta": (math.nan, "eta out of range"),
        "sampling_c": (math.inf, "sampling_c out of range"),
        "fuzzy_out_scale": (math.nan, "fuzzy_out_scale out of range"),
        "fuzzy_s_scale": ("big", "must be a number"),
    }
    for name, (value, reason) in bad.items():
        (result,) = set_params(ros_node, "controller", **{name: value})
        assert not result.successful, name
        assert reason in result.reason, (name, result.reason)
    # the node kept its old values and still takes valid ones
    (result,) = set_params(ros_node, "controller", reading="literal")
    assert result.successful, result.reason
    assert get_params(ros_node, "controller", "controller", "phi", "lam", "reading") == [
        "smc",
        0.2,
        None,
        "literal",
    ]
    (ok,) = set_params(ros_node, "controller", lam=100)  # an integer is accepted for a float parameter
    assert ok.successful, ok.reason
    assert get_params(ros_node, "controller", "lam") == [100]
    assert proc.poll() is None, proc.log()


def test_start_up_with_an_invalid_value_fails_with_the_reason(start_node) -> None:
    proc = start_node("controller", *ros_args(lam=-5.0))
    assert proc.wait(30) != 0
    assert "lam" in proc.log()


def test_runtime_swap_is_bumpless_and_matches_offline_switch(start_node, ros_node) -> None:
    """Swap smc → fsmc through the parameter service mid-run (lockstep); the run equals an offline switch."""
    from sensor_msgs.msg import JointState

    duration, n = 1.0, 1000
    states = Collector(ros_node, JointState, "joint_states")
    diag = Collector(ros_node, JointState, "controller_state")
    start_node("controller", *ros_args(controller="smc"))
    start_node("reference", *ros_args(type="step", amplitude_mm=1.0))
    assert wait_until(lambda: diag.sub.get_publisher_count() > 0, 30)
    # slow the lockstep loop down only by the test's own pace: resend guards against nothing being lost
    plant = start_node("plant", *ros_args(mode="lockstep", duration=duration, wait_for_subscribers=3))
    assert states.wait_for(150, 30), plant.log()
    (result,) = set_params(ros_node, "controller", controller="fsmc")
    assert result.successful, result.reason
    assert plant.wait(60) == 0, plant.log()
    assert diag.wait_for(n, 10)
    states.messages = unique_by_stamp(states.messages)  # lockstep resends repeat samples verbatim
    diag.messages = unique_by_stamp(diag.messages)
    laws = [m.header.frame_id for m in diag.messages[:n]]
    k_s = laws.index("fsmc")
    assert 0 < k_s < n - 50, f"the swap landed at sample {k_s}; the run was too fast to swap mid-run"
    assert set(laws[:k_s]) == {"smc"} and set(laws[k_s:]) == {"fsmc"}

    # the same run offline: smc for k < k_s, then switch_controller (ξ, e_{k-1}, ẑ carried over)
    ref, plant_offline = Step(amplitude_mm=1.0), BallScrewPlant()
    law = make_controller("smc", ControllerConfig.for_controller("smc"))
    theta, torque = [], []
    for k in range(n):
        if k == k_s:
            law = switch_controller(law, "fsmc", ControllerConfig.for_controller("fsmc"))
        th, om, _ = plant_offline.state
        out = law.compute(k * 1e-3, th, om, ref.sample(k * 1e-3))
        plant_offline.step(out.torque, 1e-3)
        theta.append(th)
        torque.append(out.torque)
    np.testing.assert_array_equal([m.position[0] for m in states.messages[:n]], theta)
    np.testing.assert_array_equal([m.position[4] for m in diag.messages[:n]], torque)
    # bumpless: the new law starts from the carried state, not from ξ = 0 (which would be a different torque)
    fresh = make_controller("fsmc", ControllerConfig.for_controller("fsmc"))
    th, om = states.messages[k_s].position[0], states.messages[k_s].velocity[0]
    u_fresh = fresh.compute(k_s * 1e-3, th, om, ref.sample(k_s * 1e-3)).torque
    assert u_fresh != torque[k_s]
