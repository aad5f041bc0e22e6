"""The plant's simulator services (std_srvs/Trigger, as gazebo_ros's reset_simulation / pause_physics /
unpause_physics): ``~/reset``, ``~/pause``, ``~/unpause`` — in the loop without ROS and over real services
mid-run, and the plant's latched ``run_description``."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from conftest import Collector, call_idempotent, service_client, unique_by_stamp, wait_until
from test_plant_loop import MS, Run

from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import Step

# ------------------------------------------------------------------------------------------- the loop


def test_lockstep_pause_holds_answers_and_unpause_resends_the_pending_state() -> None:
    run = Run()
    run.loop.start(1)
    run.loop.command(0, 0, 1.0)
    run.loop.pause(0)
    assert not run.loop.command(0, 1, 1.0) and run.loop.k == 1  # paused: no step
    assert not run.loop.resend(0.0)
    pending = run.loop.unpause(0)
    assert pending is not None and run.loop.status == "running"
    run.loop.command(0, 1, 1.0)
    assert run.loop.k == 2 and run.loop.counts["stale"] == 0


def test_realtime_unpause_moves_the_schedule_on_by_the_pause() -> None:
    run = Run(mode="realtime", wait_for_answer=False, command_timeout=0.002)
    loop = run.loop
    loop.start(0)
    t0 = time.perf_counter_ns()
    loop.begin(t0)
    loop.command(t0 + MS // 2, 0, 2.0)
    loop.tick(t0 + MS)
    loop.command(t0 + MS + 1, 1, 2.0)
    loop.pause(t0 + MS + 2)
    loop.tick(t0 + 2 * MS)  # paused: no step
    assert loop.k == 1 and len(run.states) == 1
    pause = 500 * MS
    loop.unpause(t0 + MS + 2 + pause)
    loop.tick(loop.origin + 2 * MS)  # period 1, its answer counted as arrived at the resume
    assert loop.k == 2 and loop.counts["missed"] == 0 and loop.counts["timeouts"] == 0
    assert loop.origin == t0 + pause


def test_reset_restores_the_initial_state_and_time() -> None:
    run = Run(theta0=0.25)
    run.loop.start(1)
    for k in range(5):
        run.loop.command(0, k, 3.0)
    run.loop.reset(0)
    stamp, theta, omega, effort = run.states[-1]
    assert (stamp, theta, omega, effort) == (0, 0.25, 0.0, 0.0) and run.loop.k == 0
    assert run.loop.counts["stale"] == 0 and not run.loop.command(0, 5, 3.0)  # an answer from before: ignored
    run.loop.command(0, 0, 3.0)
    assert run.states[-1][0] == MS


# -------------------------------------------------------------------------------------- over services


def _call(node, ns: str, name: str):
    """Call the plant's ``~/<name>`` (std_srvs/Trigger) and return its response."""
    from std_srvs.srv import Trigger

    client = service_client(node, Trigger, f"{ns}/plant/{name}")  # made ahead of the call where it can (_prepare)
    assert client.wait_for_service(timeout_sec=10), name
    if name == "reset":  # a repeat would restart the run again: sent once, on a client discovered beforehand
        future = client.call_async(Trigger.Request())
        assert wait_until(future.done, 10), name
        response = future.result()
    else:  # pause and unpause: a repeat changes nothing
        response = call_idempotent(client, Trigger.Request())
    assert response.success, response.message
    return response


def _prepare(node, ns: str) -> None:
    """The plant service clients of ``node``, made now: by their first call the server has matched them."""
    from std_srvs.srv import Trigger

    for name in ("pause", "unpause", "reset"):
        service_client(node, Trigger, f"{ns}/plant/{name}")


def _quiet(states: Collector, seconds: float = 0.2) -> int:
    """The count of states once what was in flight has arrived and none came for ``seconds`` (paused)."""
    n = states.quiet(seconds)
    assert n is not None, "states kept coming while paused"
    return n


@pytest.mark.ros
def test_pause_reset_unpause_in_lockstep_then_equal_the_offline_loop(start_graph, ros_node) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    duration = 3.0  # s simulated after the reset (and at most before it: the pause comes well before)
    topics = ("joint_states", "torque_command")
    states, commands = (Collector(ros_node, JointState, f"/svc/{t}") for t in topics)
    descriptions: list[str] = []  # every node's latched description on one topic: a depth that holds them all
    latched = QoSProfile(
        depth=32, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    ros_node.create_subscription(String, "/svc/run_description", lambda m: descriptions.append(m.data), latched)
    nodes = (
        NodeSpec("controller", {"controller": "smc", "use_sim_time": True}, "svc"),
        NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0, "use_sim_time": True}, "svc"),
        NodeSpec("plant", {"mode": "lockstep", "duration": duration, "theta0": 0.0}, "svc"),
    )
    _prepare(ros_node, "/svc")
    procs = start_graph(GraphSpec(nodes, listeners=tuple(("svc", t) for t in topics)))
    plant = procs["svc.plant"]
    assert states.wait_for(20, 30), plant.log()
    _call(ros_node, "/svc", "pause")
    n = _quiet(states)
    assert n < duration * 1000, "the run ended before the pause"
    _call(ros_node, "/svc", "reset")
    _quiet(states)  # what the reset sent has arrived
    for c in (states, commands):
        c.messages.clear()
    _call(ros_node, "/svc", "unpause")
    assert plant.wait(120) == 0, plant.log()
    steps = round(duration * 1000)
    assert states.wait_for(steps + 1, 30) and commands.wait_for(steps, 30), (len(states), len(commands))
    got, answers = unique_by_stamp(states.messages), unique_by_stamp(commands.messages)
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in got] == [k * MS for k in range(steps + 1)]
    offline = sim.run("smc", Step(amplitude_mm=1.0), duration)
    np.testing.assert_array_equal([m.position[0] for m in got[:steps]], offline.theta)
    np.testing.assert_array_equal([m.velocity[0] for m in got[:steps]], offline.omega)
    np.testing.assert_array_equal([m.effort[0] for m in answers[:steps]], offline.torque)
    plant_desc = [json.loads(d) for d in descriptions if json.loads(d).get("node") == "plant"]
    assert plant_desc and plant_desc[0]["mode"] == "lockstep" and plant_desc[0]["rate_hz"] == 1000.0
    assert plant_desc[0]["initial_state"] == {"theta0": 0.0, "omega0": 0.0, "z0": 0.0}
    assert {"preset", "clock_rate_hz", "realtime", "version"} <= set(plant_desc[0])


@pytest.mark.ros
def test_realtime_pause_unpause_and_reset_mid_run(start_graph, ros_node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    states = Collector(ros_node, JointState, "/rt/joint_states")
    diagnostics = Collector(ros_node, DiagnosticArray, "/diagnostics")
    nodes = (
        NodeSpec("controller", {"controller": "smc"}, "rt"),
        NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0}, "rt"),
        NodeSpec("plant", {"theta0": 0.125, "command_timeout": 0.05}, "rt"),
    )
    _prepare(ros_node, "/rt")
    procs = start_graph(GraphSpec(nodes, listeners=(("rt", "joint_states"),)))
    plant = procs["rt.plant"]
    assert states.wait_for(300, 30), plant.log()

    def plant_stats() -> dict[str, float]:
        """Samples, ticks, overruns (wall-clock ticks skipped), wall time (s) of the newest plant status, and
        when it arrived (``received``, monotonic s)."""
        keys = ("samples", "ticks", "overruns", "wall_time")
        for m, received in reversed(list(zip(diagnostics.messages, diagnostics.times, strict=False))):
            for st in m.status:
                if st.name == "/rt/plant":
                    return {
                        **{kv.key: float(kv.value) for kv in st.values if kv.key in keys},
                        "received": received,
                    }
        return {}

    assert wait_until(lambda: plant_stats().get("samples", 0) >= 300, 5)  # a status of the running loop
    before = plant_stats()
    _call(ros_node, "/rt", "pause")
    n = _quiet(states, 1.0)  # paused for over a second: the span the wall-time check below must leave out
    _call(ros_node, "/rt", "unpause")
    assert states.wait_for(n + 300, 10), plant.log()
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in unique_by_stamp(states.messages)]
    assert stamps == [k * MS for k in range(len(stamps))], "a hole in the stamps"
    # every wall-clock period of the run is a tick or a skipped one, whatever the load; the ≥ 1 s paused (1000
    # periods) are neither, and not in the run's wall time
    assert wait_until(lambda: plant_stats()["samples"] > n + 500, 10)  # a status of 0.5 s after the resume
    after = plant_stats()
    periods = after["ticks"] + after["overruns"] - before["ticks"] - before["overruns"]
    wall = after["wall_time"] - before["wall_time"]
    assert abs(periods - wall * 1000) < 300 and wall < after["received"] - before["received"] - 0.7, (
        before,
        after,
    )

    mark = len(states)
    _call(ros_node, "/rt", "reset")
    assert wait_until(
        lambda: any(m.header.stamp.sec == m.header.stamp.nanosec == 0 for m in states.messages[mark:]), 5
    )
    after = states.messages[mark:]
    first = next(i for i, m in enumerate(after) if m.header.stamp.sec == m.header.stamp.nanosec == 0)
    assert after[first].position[0] == 0.125 and after[first].velocity[0] == 0.0
    assert states.wait_for(mark + first + 200, 10), plant.log()
    restarted = [m.header.stamp.nanosec for m in states.messages[mark + first : mark + first + 200]]
    assert restarted == [k * MS for k in range(200)]
    assert plant.poll() is None, plant.log()
