"""Managed start (:mod:`ballscrew_ros.nodes.lifecycle`, :mod:`ballscrew_ros.nodes.manager`): the lifecycle
transitions over real services, the manager, and subscribers from outside the graph that leave the run as it is."""

from __future__ import annotations

import contextlib
import sys
import textwrap
import threading

import numpy as np
import pytest
from conftest import Collector, observed, wait_until

from ballscrew_ros.graph.spec import MANAGED, GraphSpec, NodeSpec
from ballscrew_ros.loop import sim
from ballscrew_ros.loop.trajectory import Step

MS = 1_000_000


def _graph(ns: str, duration: float, listeners: tuple[str, ...] = ()) -> GraphSpec:
    nodes = (
        NodeSpec("controller", {"controller": "smc"}, ns),
        NodeSpec("reference", {"type": "step", "amplitude_mm": 1.0}, ns),
        NodeSpec("plant", {"mode": "lockstep", "duration": duration}, ns),
    )
    return GraphSpec(nodes, listeners=tuple((ns, t) for t in listeners))


def _offline_equal(states: Collector, duration: float) -> None:
    """Every state ``states`` got (the run's last one included: waited for) equals the offline loop's at its k."""
    steps = round(duration * 1000)
    assert states.wait_for_stamp(steps * MS, 10), len(states)
    k, got = observed(states.messages, steps)
    offline = sim.run("smc", Step(amplitude_mm=1.0), duration)
    inside = k < steps
    np.testing.assert_array_equal(np.array([m.position[0] for m in got])[inside], offline.theta[k[inside]])
    np.testing.assert_array_equal(np.array([m.velocity[0] for m in got])[inside], offline.omega[k[inside]])


class Lifecycle:
    """The lifecycle services of the nodes of one namespace, called from the test's node."""

    def __init__(self, node, ns: str) -> None:
        from lifecycle_msgs.srv import ChangeState, GetState

        self.node, self.ns = node, ns
        self.change = {e: node.create_client(ChangeState, f"/{ns}/{e}/change_state") for e in MANAGED}
        self.get = {e: node.create_client(GetState, f"/{ns}/{e}/get_state") for e in MANAGED}

    def _call(self, client, request):
        assert client.wait_for_service(timeout_sec=30), client.srv_name
        future = client.call_async(request)
        assert wait_until(future.done, 30), client.srv_name
        return future.result()

    def state(self, exe: str) -> str:
        from lifecycle_msgs.srv import GetState

        return self._call(self.get[exe], GetState.Request()).current_state.label

    def transition(self, exe: str, label: str) -> bool:
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        request = ChangeState.Request(transition=Transition(id=getattr(Transition, f"TRANSITION_{label.upper()}")))
        return self._call(self.change[exe], request).success


@pytest.mark.ros
def test_the_run_starts_at_activate_pauses_at_deactivate_and_equals_the_offline_loop(start_node, ros_node) -> None:
    """Every listener is there from the start, yet nothing streams until the plant is activated; cleanup and a
    second configure before the start leave no trace; a deactivated plant pauses, and the run resumed by
    activate equals the offline loop bit for bit."""
    from sensor_msgs.msg import JointState

    duration, ns = 3.0, "lc"
    states = Collector(ros_node, JointState, f"/{ns}/joint_states")
    graph = _graph(ns, duration, ("joint_states",))
    procs = {n.executable: start_node(*n.command()) for n in graph.processes() if n.executable != "manager"}
    life = Lifecycle(ros_node, ns)
    assert [life.state(e) for e in ("controller", "reference", "plant")] == ["unconfigured"] * 3
    for exe in ("controller", "reference", "plant"):
        assert life.transition(exe, "configure"), procs[exe].log()
    assert life.transition("controller", "cleanup") and life.state("controller") == "unconfigured"
    assert life.transition("controller", "configure") and life.state("controller") == "inactive"
    # the plant's publisher exists and is matched: a state it sent would arrive within milliseconds
    assert wait_until(lambda: states.sub.get_publisher_count() >= 1, 30)
    assert states.quiet() == 0, "a configured, inactive graph streamed"
    for exe in ("controller", "reference", "plant"):
        assert life.transition(exe, "activate"), procs[exe].log()
    assert states.wait_for(300, 30), procs["plant"].log()
    assert life.transition("plant", "deactivate") and life.state("plant") == "inactive"
    n = states.quiet()  # what was in flight arrived, then nothing
    assert n is not None and n < duration * 1000, "states while deactivated"
    assert not life.transition("plant", "cleanup"), "a started run was cleaned up"  # refused: ~/reset does that
    assert life.transition("plant", "activate")
    assert procs["plant"].wait(120) == 0, procs["plant"].log()
    _offline_equal(states, duration)


ECHO = textwrap.dedent(
    """
    import sys, rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, DurabilityPolicy, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node("echo_" + sys.argv[2])
    durability = DurabilityPolicy.TRANSIENT_LOCAL if sys.argv[2] == "latched" else DurabilityPolicy.VOLATILE
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE, durability=durability)  # the whole run
    stamps, matched = [], 0
    sub = node.create_subscription(JointState, sys.argv[1], lambda m: stamps.append(m.header.stamp.nanosec +
                                   m.header.stamp.sec * 10**9), qos)
    print("subscribed", flush=True)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.05)
            matched = max(matched, sub.get_publisher_count())
    except (KeyboardInterrupt, ExternalShutdownException, RCLError):  # SIGINT: raised here, as rclpy's shutdown,
        pass  # or as a call on the context its handler has just shut
    print("received", len(set(stamps)), "first", min(stamps) if stamps else -1, "matched", matched, flush=True)
    """
)


@pytest.mark.ros
def test_subscribers_from_outside_the_graph_leave_the_run_unchanged(start_node, start_graph, ros_node,
                                                                     tmp_path) -> None:  # fmt: skip
    """Two ``ros2 topic echo``-style subscribers started first, one of them with a QoS that can never match the
    stream (transient local): the managed graph starts and runs as without them, equal to the offline loop, and
    the compatible one sees the run."""
    import subprocess

    from sensor_msgs.msg import JointState

    duration, ns = 2.0, "ex"
    echoes = {}
    for kind in ("volatile", "latched"):
        log = open(tmp_path / f"echo_{kind}.log", "w")  # noqa: SIM115 - closed below
        echoes[kind] = (subprocess.Popen([sys.executable, "-c", ECHO, f"/{ns}/joint_states", kind], stdout=log,
                                         stderr=subprocess.STDOUT), log)  # fmt: skip
    try:
        assert wait_until(lambda: all("subscribed" in (tmp_path / f"echo_{k}.log").read_text() for k in echoes),
                          60)  # fmt: skip
        # started well before the run: both are on the network (discovered) before the graph's processes start
        assert wait_until(lambda: ros_node.count_subscribers(f"/{ns}/joint_states") >= len(echoes), 30)
        states = Collector(ros_node, JointState, f"/{ns}/joint_states")
        procs = start_graph(_graph(ns, duration, ("joint_states",)))
        assert procs[f"{ns}.plant"].wait(120) == 0, procs[f"{ns}.plant"].log()
        assert states.wait_for(round(duration * 1000) + 1, 10)
        _offline_equal(states, duration)
        for proc, _ in echoes.values():
            proc.send_signal(2)
            proc.wait(20)
    finally:  # a failure above leaves no echo behind
        for proc, log in echoes.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait(5)
            log.close()
    volatile = (tmp_path / "echo_volatile.log").read_text()
    assert "received " in volatile, volatile
    assert int(volatile.split("received ")[1].split()[0]) > 0, volatile  # it saw the run, and changed nothing
    assert "received 0" in (tmp_path / "echo_latched.log").read_text()  # incompatible: never matched


@pytest.mark.ros
def test_the_manager_names_a_node_that_never_appears(start_node) -> None:
    proc = start_node("manager", "--ros-args", "-p", "node_names:=/nowhere/plant", "-p", "timeout:=1.0")
    assert proc.wait(30) == 1
    assert "/nowhere/plant offers no lifecycle services within 1 s" in proc.log()


def test_a_graph_is_managed_by_one_manager_per_domain_with_the_plants_last(tmp_path) -> None:
    from ballscrew_ros.graph.axes import circle_axes, recorded_graph

    axes = circle_axes("fsmc", 1.0, [0.5, 1.0], tmp_path, settle_turns=0.5)
    for domain_per_bag in (False, True):
        nodes = recorded_graph(axes, domain_per_bag=domain_per_bag).processes()
        managers = [n for n in nodes if n.executable == "manager"]
        assert len(managers) == (4 if domain_per_bag else 1)
        for m in managers:
            names = m.params["node_names"].split(",")
            managed = [n for n in nodes if n.group == m.group and n.executable in MANAGED]
            assert sorted(names) == sorted(n.node_name for n in managed)
            assert all(n.params["autostart"] is False for n in managed)
            first_plant = min(i for i, n in enumerate(names) if n.endswith("/plant"))
            assert all(n.endswith("/plant") for n in names[first_plant:])


def test_the_launch_file_gets_the_namespaced_graph_and_its_manager() -> None:
    graph = _graph("x", 1.0)
    args = {n.label: n.launch_arguments(["plant.yaml"]) for n in graph.processes()}
    assert args["manager"]["parameters"][-1]["node_names"] == "/x/controller,/x/reference,/x/plant"
    assert args["manager"]["namespace"] == "" and args["x.plant"]["namespace"] == "/x"
    assert args["x.plant"]["remappings"] == [("/clock", "/x/clock")]
    files, params = args["x.plant"]["parameters"]
    assert files == "plant.yaml" and params["autostart"] is False


class Forgetful:
    """A lifecycle endpoint (``~/change_state``, ``~/get_state``) of the test's node whose first ``configure``
    goes wrong: ``"answer"`` lost after doing it, ``"slow"`` started only 3 s after it came (the node busy; its
    state says unconfigured meanwhile), ``"request"`` never taken. A second configure once configured is refused,
    as rclpy's lifecycle node would (it raises)."""

    def __init__(self, node, name: str, fault: str) -> None:
        from lifecycle_msgs.msg import State, Transition
        from lifecycle_msgs.srv import ChangeState, GetState
        from rclpy.callback_groups import ReentrantCallbackGroup

        self.state, self.requests = State.PRIMARY_STATE_UNCONFIGURED, []
        self.release = threading.Event()  # set at the end: a withheld answer then goes out, too late
        goals = {Transition.TRANSITION_CONFIGURE: State.PRIMARY_STATE_INACTIVE,
                 Transition.TRANSITION_ACTIVATE: State.PRIMARY_STATE_ACTIVE}  # fmt: skip
        starts = {Transition.TRANSITION_CONFIGURE: State.PRIMARY_STATE_UNCONFIGURED,
                  Transition.TRANSITION_ACTIVATE: State.PRIMARY_STATE_INACTIVE}  # fmt: skip

        def change(request, response):
            t = request.transition.id
            self.requests.append(t)
            first = len(self.requests) == 1
            if first and fault == "request":
                self.release.wait()
                return response
            if first and fault == "slow":
                self.release.wait(3.0)
            response.success = self.state == starts[t]
            if response.success:
                self.state = goals[t]
            if first and fault == "answer":
                self.release.wait()
            return response

        def get(_request, response):
            response.current_state.id = self.state
            return response

        group = ReentrantCallbackGroup()  # served by a multi-threaded executor while a withheld answer waits
        self.services = [node.create_service(kind, f"{name}/{srv}", callback, callback_group=group)
                         for kind, srv, callback in ((ChangeState, "change_state", change),
                                                     (GetState, "get_state", get))]  # fmt: skip


@contextlib.contextmanager
def forgetful(domain: int, faults: dict[str, str]):
    """:class:`Forgetful` endpoints by name, served in ``domain`` by a node of their own (a multi-threaded
    executor: a withheld answer blocks one thread)."""
    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("forgetful", context=context)
    executor = MultiThreadedExecutor(num_threads=4, context=context)
    executor.add_node(node)
    endpoints = {name: Forgetful(node, name, fault) for name, fault in faults.items()}
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        yield endpoints
    finally:
        for f in endpoints.values():
            f.release.set()
        executor.shutdown(timeout_sec=1.0)
        spinner.join(5)
        node.destroy_node()
        context.shutdown()


@pytest.mark.ros
def test_the_manager_settles_a_lost_answer_by_the_nodes_state_never_twice(start_node, ros_domain) -> None:
    """A configure whose answer is lost after the node did it is done (its state says so); one the node starts
    late, its state still unconfigured past the manager's first look, is awaited, not sent again (a second copy
    would end an rclpy node); both graphs then activate. A configure never taken ends the manager at its
    timeout, naming the node."""
    from lifecycle_msgs.msg import Transition

    configure, activate = Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE
    with forgetful(ros_domain, {"/lost/a": "answer", "/lost/b": "slow", "/lost/c": "request"}) as lost:
        proc = start_node("manager", "--ros-args", "-p", "node_names:=/lost/a,/lost/b", "-p", "timeout:=30.0")
        assert wait_until(lambda: "2 node(s) active" in proc.log() or proc.poll() is not None, 60)
        assert "2 node(s) active" in proc.log(), proc.log()
        assert lost["/lost/a"].requests == [configure, activate]
        assert lost["/lost/b"].requests == [configure, activate]
        stuck = start_node("manager", "--ros-args", "-p", "node_names:=/lost/c", "-p", "timeout:=3.0")
        assert stuck.wait(30) == 1, stuck.log()
        assert "configure of /lost/c: no answer in time" in stuck.log(), stuck.log()
        assert lost["/lost/c"].requests == [configure]
