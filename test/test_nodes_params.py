"""Controller parameters over the real parameter service: rejection with a reason, and a bumpless swap mid-run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import Collector, call_idempotent, ros_args, service_client, stamp_ns, unique_by_stamp, wait_until

from ballscrew_ros.control import ControllerConfig, make_controller, switch_controller
from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop.trajectory import Step
from ballscrew_ros.physics.axis import BallScrewPlant

pytestmark = pytest.mark.ros


def _client(node, name: str, srv_type):
    """The service client of ``node`` for ``name`` (:func:`conftest.service_client`), its service discovered."""
    client = service_client(node, srv_type, name)
    assert client.wait_for_service(timeout_sec=30), f"{name} not available"
    return client


def _call(client, request):
    return call_idempotent(client, request)  # get/set parameters: a repeat changes nothing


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
        "phi": (0.0, "phi must be finite and in (0, 1e+06]"),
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
    """Swap smc → fsmc through the parameter service mid-run (lockstep); the run equals an offline switch.

    The switch sample k_s is taken from the recorded data (the first controller_state stamp naming fsmc), and
    the controller reports the same k_s as ``switch_sample`` in its diagnostics.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    duration, n = 4.0, 4000  # still running when the test (normal priority) asks, at > 3,000 steps/s
    states = Collector(ros_node, JointState, "joint_states")
    diag = Collector(ros_node, JointState, "controller_state")
    status = Collector(ros_node, DiagnosticArray, "/diagnostics")
    # the controller listens only once the plant and this test are matched on its outputs
    nodes = (
        NodeSpec("controller", {"controller": "smc"}),
        NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0}),
        NodeSpec("plant", {"mode": "lockstep", "duration": duration}),
    )
    graph = GraphSpec(nodes, listeners=(("", "joint_states"), ("", "controller_state")))  # states, diag
    *others, plant_spec = graph.gated()
    for node in others:
        start_node(*node.command())
    from rcl_interfaces.srv import SetParameters

    _client(ros_node, "/controller/set_parameters", SetParameters)  # discovered before the run starts
    plant = start_node(*plant_spec.command())
    assert states.wait_for(150, 60), plant.log()
    (result,) = set_params(ros_node, "controller", controller="fsmc")
    assert result.successful, result.reason
    assert plant.wait(60) == 0, plant.log()
    T_NS = 1_000_000
    # the plant's last states and the controller's last answers may still be on their way to this process
    assert states.wait_for_stamp(n * T_NS, 30) and diag.wait_for_stamp(n * T_NS, 30)
    states.messages = unique_by_stamp(states.messages)  # lockstep resends repeat samples verbatim
    diag.messages = unique_by_stamp(diag.messages)
    for msgs in (states.messages, diag.messages):
        assert [stamp_ns(m) for m in msgs[: n + 1]] == list(range(0, (n + 1) * T_NS, T_NS)), "a sample is missing"
    laws = [m.header.frame_id for m in diag.messages[:n]]
    k_s = stamp_ns(next(m for m in diag.messages if m.header.frame_id == "fsmc")) // T_NS
    assert 0 < k_s < n - 50, f"the swap landed at sample {k_s}; the run was too fast to swap mid-run"
    assert set(laws[:k_s]) == {"smc"} and set(laws[k_s:]) == {"fsmc"}

    def controller_status() -> dict[str, str]:
        found = [st for m in status.messages for st in m.status if st.name.endswith("controller")]
        return {kv.key: kv.value for kv in found[-1].values} if found else {}

    assert wait_until(lambda: controller_status().get("switches") == "1", 5), controller_status()
    assert controller_status()["switch_sample"] == str(k_s)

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


def test_yaml_node_parameters_and_cli_options_name_the_same_config_fields() -> None:
    """One list of ControllerConfig fields set from outside (their metadata) behind the controller's declared
    parameters, the ``simulate`` / ``compare`` / ``sweep`` options and config/controller.yaml (which leaves out
    only the per-law gains: unset there means the §6 value of the active law)."""
    import argparse
    import dataclasses
    from pathlib import Path

    import yaml

    from ballscrew_ros.cli.simulate import add_config_arguments
    from ballscrew_ros.control.config import options
    from ballscrew_ros.nodes.controller import PARAMS

    fields = {f.name for f in dataclasses.fields(ControllerConfig)}
    exposed = {o.name for o in options()}
    per_law = {o.name for o in options() if o.unset is None}
    assert per_law == {"lam", "eta", "phi"}
    parser = argparse.ArgumentParser()
    add_config_arguments(parser)
    cli = {a.dest for a in parser._actions} & fields
    node = {p.name for p in PARAMS}
    path = Path(__file__).resolve().parents[1] / "config" / "controller.yaml"
    in_yaml = set(yaml.safe_load(path.read_text())["/**/controller"]["ros__parameters"])
    assert cli == node & fields == exposed
    assert in_yaml & fields == exposed - per_law
    assert in_yaml <= node | {"use_sim_time"}  # the YAML sets nothing the node does not declare
    for opt, param in zip(options(), [p for p in PARAMS if p.name in exposed], strict=True):
        assert (param.name, param.default, param.lo, param.hi, param.choices) == (
            opt.name, opt.outside_default, opt.lo, opt.hi, opt.choices
        )  # fmt: skip
