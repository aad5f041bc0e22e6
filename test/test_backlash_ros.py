"""The two-mass axis with backlash (§2.1) through the ROS graph: plant, controller and reference as processes over
real DDS, in lockstep, equal the offline loop ``sim.run(..., coupling=..., feedback=...)`` bit for bit.

One graph, one namespaced axis each: ``/semi`` (SMC fed back from the screw) and ``/full`` (FSMC fed back from
the table's scale) on a 0.1 mm, 5 Hz sine started on the reference, which crosses a 5 µm asymmetric deadband at
every reversal; ``/rigid`` the default plant (its ``joint_states`` stays one joint); ``/nojoint`` a controller
with ``feedback:=table`` behind a rigid plant, which must refuse every state as ``malformed`` and answer none.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import Collector, description_qos, unique_by_stamp, wait_until

from ballscrew_ros.graph.axes import Axis
from ballscrew_ros.graph.spec import GraphSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import Sine, Step
from ballscrew_ros.physics.backlash import TwoMassPlant, make_plant
from ballscrew_ros.physics.params import BacklashParams
from ballscrew_ros.wire import validate
from ballscrew_ros.wire.cdr import JointStateWriter

pytestmark = pytest.mark.numeric

DURATION = 0.3  # s: reversals at 0.05, 0.15 and 0.25 s
SINE = Sine(amplitude_mm=0.1, frequency_hz=5.0)
COUPLING = BacklashParams(backlash=5e-6, asymmetry=0.2)
UNUSED = Path("unused")  # the axes are not recorded: the test subscribes itself

SEMI = Axis("semi", "smc", SINE, DURATION, UNUSED, COUPLING, "motor")
FULL = Axis("full", "fsmc", SINE, DURATION, UNUSED, COUPLING, "table")
RIGID = Axis("rigid", "csmc", Step(amplitude_mm=1.0), 0.05, UNUSED)
NOJOINT = Axis("nojoint", "smc", Step(amplitude_mm=1.0), 0.05, UNUSED, None, "table")
AXES = (SEMI, FULL, RIGID, NOJOINT)
TOPICS = ("joint_states", "torque_command", "controller_state")


def offline(axis: Axis) -> sim.SimResult:
    on_reference = axis.reference.kind == "sine"
    return sim.run(axis.controller, axis.reference, axis.duration, start_on_reference=on_reference,
                   coupling=axis.coupling, feedback=axis.feedback)  # fmt: skip


def test_state_validation_reads_the_named_joint() -> None:
    two = JointStateWriter(["screw", "table"], 2, 2, 2).write(3_000_000, (1.0, 2e-3), (4.0, 5e-3), (0.5, 9.0))
    one = JointStateWriter(["screw"], 1, 1, 1).write(3_000_000, (1.0,), (4.0,), (0.5,))
    assert validate.state(two, 1_000_000) == (3, 1.0, 4.0)
    assert validate.state(two, 1_000_000, "table") == (3, 2e-3, 5e-3)
    assert validate.state(one, 1_000_000) == (3, 1.0, 4.0)
    with pytest.raises(validate.Rejected, match="no joint 'table'") as exc:
        validate.state(one, 1_000_000, "table")
    assert exc.value.kind == "malformed"


@pytest.mark.ros
def test_lockstep_with_backlash_equals_the_offline_loop(start_graph, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    got = {(a.ns, t): Collector(ros_node, JointState, f"/{a.ns}/{t}") for a in AXES for t in TOPICS}
    status = Collector(ros_node, DiagnosticArray, "/diagnostics")
    descriptions: list[dict] = []
    keep = lambda m: descriptions.append(json.loads(m.data))  # noqa: E731
    ros_node.create_subscription(String, "/full/run_description", keep, description_qos())
    nodes = sorted((n for a in AXES for n in a.nodes(realtime=False)), key=lambda n: n.executable == "plant")
    procs = start_graph(GraphSpec(tuple(nodes), listeners=tuple((a.ns, t) for a in AXES for t in TOPICS)))
    for a in (SEMI, FULL, RIGID):
        assert procs[f"{a.ns}.plant"].wait(120) == 0, procs[f"{a.ns}.plant"].log()

    for axis in (SEMI, FULL):
        n = round(axis.duration * 1000)
        for t in TOPICS:
            assert got[(axis.ns, t)].wait_for(n + 1, 30), (axis.ns, t, len(got[(axis.ns, t)]))
        states, commands, diag = (unique_by_stamp(got[(axis.ns, t)].messages) for t in TOPICS)
        assert len(states) == n + 1 and all(list(m.name) == ["screw", "table"] for m in states), axis.ns
        pos, vel, eff = (np.array([getattr(m, f) for m in states[:n]]) for f in ("position", "velocity", "effort"))
        ref = offline(axis)
        assert ref.feedback == axis.feedback and ref.coupling == COUPLING.as_dict()
        np.testing.assert_array_equal(pos[:, 0], ref.theta, err_msg=axis.ns)
        np.testing.assert_array_equal(vel[:, 0], ref.omega, err_msg=axis.ns)
        np.testing.assert_array_equal(pos[:, 1], ref.x, err_msg=axis.ns)  # the table's travel x_t
        np.testing.assert_array_equal(vel[:, 1], ref.v_table, err_msg=axis.ns)
        np.testing.assert_array_equal(np.array([m.effort[0] for m in commands])[:n], ref.torque, err_msg=axis.ns)
        np.testing.assert_array_equal(eff[1:, 0], ref.torque[:-1], err_msg=axis.ns)  # applied torque
        np.testing.assert_array_equal(np.array([m.position[0] for m in diag])[:n], ref.s, err_msg=axis.ns)
        # effort of the table joint: the plant's contact force, replayed offline from the same start and torques
        plant = make_plant(coupling=COUPLING)
        assert isinstance(plant, TwoMassPlant)
        plant.reset((ref.theta[0], ref.omega[0], ref.z[0]))
        force = []
        for u in ref.torque:
            force.append(plant.contact_force())
            plant.step(u, 1e-3)
        np.testing.assert_array_equal(eff[:, 1], force, err_msg=axis.ns)
        # the run crossed the deadband: the contact went through the gap (F_c = 0) and pushed both ways
        assert (eff[:, 1] == 0.0).any() and eff[:, 1].max() > 0.0 > eff[:, 1].min(), axis.ns
        # the law was given what the offline loop gives it: the screw's angle, or the table's as x_t/l_p
        fed = pos[:, 1] / ref.l_p if axis.feedback == "table" else pos[:, 0]
        np.testing.assert_array_equal(fed, ref.theta_measured, err_msg=axis.ns)

    # each node's latched description comes when this test's reader has matched that node's writer: wait for both
    described = lambda: {d.get("node") for d in descriptions} >= {"plant", "controller"}  # noqa: E731
    assert wait_until(described, 10), descriptions
    plant_desc = next(d for d in descriptions if d.get("node") == "plant")
    assert plant_desc["coupling"] == COUPLING.as_dict()
    assert next(d for d in descriptions if d.get("node") == "controller")["feedback"] == "table"

    # the default plant: today's one-joint joint_states
    rigid = unique_by_stamp(got[(RIGID.ns, "joint_states")].messages)
    assert len(rigid) == 51 and all(list(m.name) == ["screw"] and len(m.position) == 1 for m in rigid)
    np.testing.assert_array_equal([m.position[0] for m in rigid[:50]], offline(RIGID).theta)

    # feedback:=table behind a rigid plant: every state refused as malformed, nothing answered
    def malformed() -> float:
        for msg in reversed(status.messages):
            for st in msg.status:
                if st.hardware_id == "/nojoint" and st.name.endswith("controller"):
                    return float({kv.key: kv.value for kv in st.values}.get("malformed", 0))
        return 0.0

    assert wait_until(lambda: malformed() >= 2, 30), malformed()
    assert len(got[("nojoint", "torque_command")]) == 0


@pytest.mark.ros
def test_a_recorded_two_mass_run_loads_the_table_travel(ros_domain, tmp_path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from ballscrew_ros.bag.load import load
    from ballscrew_ros.graph.run import run_graph

    axis = Axis("bl", "smc", SINE, 0.1, tmp_path / "bl", COUPLING, "table")
    (bag,) = run_graph([axis], tmp_path / "logs")
    run, ref = load(bag), offline(axis)
    assert run.x_source == "table" and run.description["coupling"] == COUPLING.as_dict()
    np.testing.assert_array_equal(run.x[:100], ref.x)  # the table's travel, not l_p·θ
    np.testing.assert_array_equal(run.theta[:100], ref.theta)
    np.testing.assert_array_equal(run.v_table[:100], ref.v_table)
    assert not np.array_equal(run.x, run.l_p * run.theta)
    with open(next(bag.glob("*.mcap")), "rb") as f:  # the bag as any MCAP reader sees it
        msgs = [m for *_, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
                if hasattr(m, "name") and len(m.position) == 2]  # fmt: skip
    assert msgs and all(list(m.name) == ["screw", "table"] for m in msgs)
    assert [m.position[1] for m in msgs][:100] == list(ref.x)


def test_a_rigid_axis_fed_back_from_the_table_is_fed_back_from_the_screw() -> None:
    """Offline, the rigid axis' table is its screw (x = l_p·θ): feedback=table runs as motor, bit for bit."""
    step = Step(amplitude_mm=1.0)
    table, motor = (sim.run("smc", step, 0.05, feedback=f, encoder_resolution=1e-4) for f in ("table", "motor"))
    np.testing.assert_array_equal(table.theta, motor.theta)
    np.testing.assert_array_equal(table.theta_measured, motor.theta_measured)
