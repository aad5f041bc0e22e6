"""Lockstep over real DDS (plant, controller, reference as processes) reproduces sim.simulate bit for bit.

All cases run at once in one domain, one namespaced axis each (``/smc``, ``/csmc``, ``/fsmc``: the 1 mm step from
rest; ``/sine``: FSMC on the 5 mm sine started on the reference, as ``sim.simulate(start_on_reference=True)``),
which also shows that the relative topic names give independent axes. Then the ``/smc`` plant is restarted
under the running controller: the controller must detect the stamp going back, reset its law, and the second
run must equal the offline simulation again (no wind-up carried over).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from conftest import Collector, unique_by_stamp, wait_until

from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import Reference, Sine, Step, reference_params
from ballscrew_ros.physics import lugre
from ballscrew_ros.physics.params import NOMINAL, TRUE

pytestmark = [pytest.mark.ros, pytest.mark.numeric]

DURATION = 0.4  # s of simulated time per axis (400 samples)
STEP = Step(amplitude_mm=1.0)
SINE = Sine(amplitude_mm=5.0, frequency_hz=1.0 / (2.0 * np.pi))


@dataclass
class Axis:
    ns: str
    controller: str
    reference: Reference

    def plant_params(self) -> dict[str, float]:
        if self.reference.kind != "sine":
            return {}
        r0 = self.reference.sample(0.0)
        return {"theta0": r0.theta, "omega0": r0.omega, "z0": float(lugre.steady_state_z(r0.omega, TRUE))}

    def controller_params(self) -> dict[str, float]:
        if self.reference.kind != "sine":
            return {}
        return {"z_hat0": float(lugre.steady_state_z(self.reference.sample(0.0).omega, NOMINAL))}

    def nodes(self) -> list[NodeSpec]:
        """Controller, reference (both on the axis's sim time) and plant in the axis's namespace."""
        ctrl = {"controller": self.controller, "use_sim_time": True, **self.controller_params()}
        return [
            NodeSpec("controller", ctrl, self.ns),
            NodeSpec("reference", {"use_sim_time": True, **reference_params(self.reference)}, self.ns),
            NodeSpec("plant", {"mode": "lockstep", "duration": DURATION, **self.plant_params()}, self.ns),
        ]

    def offline(self) -> sim.SimResult:
        return sim.run(self.controller, self.reference, DURATION, start_on_reference=self.reference.kind == "sine")


AXES = [
    Axis("smc", "smc", STEP),
    Axis("csmc", "csmc", STEP),
    Axis("fsmc", "fsmc", STEP),
    Axis("sine", "fsmc", SINE),
]


class Streams:
    """The test's subscriptions to one axis."""

    GATED = ("joint_states", "torque_command", "controller_state")
    """The streams of :attr:`states`, :attr:`commands`, :attr:`diag`: listeners the axis's start gates wait for."""

    def __init__(self, node, ns: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        self.states = Collector(node, JointState, f"/{ns}/joint_states")
        self.commands = Collector(node, JointState, f"/{ns}/torque_command")
        self.diag = Collector(node, JointState, f"/{ns}/controller_state")
        self.status = Collector(node, DiagnosticArray, "/diagnostics")  # every axis: hardware_id tells them apart
        self.hardware_id = f"/{ns}"

    def clear(self) -> None:
        for c in (self.states, self.commands, self.diag, self.status):
            c.messages.clear()

    def controller_status(self) -> dict[str, str]:
        for msg in reversed(self.status.messages):
            for st in msg.status:
                if st.hardware_id == self.hardware_id and st.name.endswith("controller"):
                    return {kv.key: kv.value for kv in st.values}
        return {}


def check_equal(axis: Axis, streams: Streams) -> None:
    """The recorded run of ``axis`` equals its offline simulation bit for bit."""
    n = round(DURATION * 1000)
    assert streams.states.wait_for(n + 1, 30) and streams.commands.wait_for(n + 1, 30), (
        axis.ns,
        len(streams.states),
        len(streams.commands),
    )
    assert streams.diag.wait_for(n + 1, 30), (axis.ns, len(streams.diag))
    # a lockstep resend (no answer within resend_period, e.g. on a loaded machine) repeats a sample verbatim
    states = unique_by_stamp(streams.states.messages)
    commands = unique_by_stamp(streams.commands.messages)
    diag = unique_by_stamp(streams.diag.messages)
    for what, msgs, count in (("states", states, n + 1), ("commands", commands, n + 1), ("diag", diag, n + 1)):
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
        assert stamps == list(range(0, count * 1_000_000, 1_000_000)), f"{axis.ns} {what}: not every sample once"
    offline = axis.offline()
    theta = np.array([m.position[0] for m in states])
    omega = np.array([m.velocity[0] for m in states])
    torque = np.array([m.effort[0] for m in commands])[:n]  # the final state n is answered too
    applied = np.array([m.effort[0] for m in states[1:]])
    s = np.array([m.position[0] for m in diag])[:n]
    # bit-for-bit: the same Controller.compute and plant.step calls in the same order
    np.testing.assert_array_equal(theta[:n], offline.theta, err_msg=axis.ns)
    np.testing.assert_array_equal(omega[:n], offline.omega, err_msg=axis.ns)
    np.testing.assert_array_equal(torque, offline.torque, err_msg=axis.ns)
    np.testing.assert_array_equal(applied, offline.torque, err_msg=axis.ns)
    np.testing.assert_array_equal(s, offline.s, err_msg=axis.ns)
    assert {m.header.frame_id for m in diag} == {axis.controller}
    # the run did something: the step axes left the origin; the sine axis started on the reference
    if axis.reference.kind == "step":
        assert theta[-1] > 0.5 * STEP.sample(1.0).theta, axis.ns
    else:
        assert theta[0] == SINE.sample(0.0).theta and omega[0] == SINE.sample(0.0).omega


def test_lockstep_equals_offline_simulation_and_survives_a_plant_restart(
    start_node, start_graph, ros_node
) -> None:
    streams = {a.ns: Streams(ros_node, a.ns) for a in AXES}
    # each node subscribes to joint_states only once its outputs are matched (plant and this test): the plant's
    # start gate (its joint_states subscribers) then covers every stream the test records, from the first sample
    # on. Every controller and reference first, then the plants
    nodes = sorted((n for a in AXES for n in a.nodes()), key=lambda n: n.executable == "plant")
    graph = GraphSpec(tuple(nodes), listeners=tuple((a.ns, topic) for a in AXES for topic in Streams.GATED))
    procs = start_graph(graph)
    plants = {a.ns: procs[f"{a.ns}.plant"] for a in AXES}
    for a in AXES:
        assert plants[a.ns].wait(120) == 0, plants[a.ns].log()
    for a in AXES:
        check_equal(a, streams[a.ns])

    # restart the /smc plant under its running controller: stamps go back to 0
    smc = AXES[0]
    s = streams[smc.ns]
    s.clear()
    again = start_node(*next(n for n in graph.gated() if n.label == f"{smc.ns}.plant").command())
    assert again.wait(120) == 0, again.log()
    check_equal(smc, s)
    assert wait_until(lambda: s.controller_status().get("resets") == "1", 30), s.controller_status()
