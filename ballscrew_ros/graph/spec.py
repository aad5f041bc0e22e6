"""A graph of node processes as data: which executables, under which namespaces, with which parameters.

A :class:`NodeSpec` is one process (``python -m ballscrew_ros <executable> [args] --ros-args ...``). A
:class:`GraphSpec` is the whole graph plus the in-process listeners of its caller (bringup's monitor, a test's
subscriptions). Every node that publishes a stream waits to start until that stream has its listeners (the
start gates: ``wait_for_subscribers`` of plant, controller and reference, ``wait_for_diag_subscribers`` of the
controller); :meth:`GraphSpec.gated` derives those counts from who listens to what (:data:`LISTENS`), so no
count is ever typed. Pure Python: no rclpy.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from ballscrew_ros.wire.topics import CONTRACT

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")

LISTENS: Mapping[str, tuple[str, ...]] = {
    "plant": ("torque_command",),
    "controller": ("joint_states", "reference"),
    "reference": (),  # it follows the latched /clock (follow:=joint_states: joint_states, FOLLOWS)
    "torque_source": ("joint_states",),
    "recorder": tuple(t.name for t in CONTRACT),
    "monitor": ("joint_states", "reference"),
}
"""The topics of its own axis each executable subscribes to (``monitor``: bringup's in-process tracker)."""

FOLLOWS = {"joint_states": ("joint_states",)}
"""The reference's subscriptions by its ``follow`` parameter, beyond ``/clock`` (latched: no gate waits on it)."""

GATES: Mapping[str, Mapping[str, tuple[str, str]]] = {
    "plant": {"wait_for_subscribers": ("joint_states", "wait_for_nodes")},
    "controller": {"wait_for_subscribers": ("torque_command", "wait_for_nodes"),
                   "wait_for_diag_subscribers": ("controller_state", "wait_for_diag_nodes")},
    "reference": {"wait_for_subscribers": ("reference", "wait_for_nodes")},
    "torque_source": {"wait_for_subscribers": ("torque_command", "wait_for_nodes")},
}  # fmt: skip
"""Per executable, each start-gate parameter (how many subscribers), the topic it publishes whose subscribers
it counts, and the parameter naming the nodes among them that must be there (a subscriber from outside the graph,
``ros2 topic echo`` or a second recorder, then never opens the gate in their place)."""

MANAGED = ("relay", "controller", "reference", "torque_source", "plant")
"""The lifecycle executables (:mod:`ballscrew_ros.nodes.lifecycle`), in the order a manager activates them: the
plant, which starts the run, last."""

MONITOR = "bringup_monitor"
"""The node name of the in-process monitor of a :class:`GraphSpec`'s ``monitored`` namespaces."""


def check_namespace(ns: str) -> str:
    """``ns`` if it is a ROS namespace (names of a letter, then letters/digits/_, joined by '/') or '' (root)."""
    if ns and not _NAME.match(ns):
        raise ValueError(
            f"axis namespace must be ROS names (letter, then letters/digits/_) joined by '/', got {ns!r}"
        )
    return ns


def ros_args(params: Mapping[str, Any]) -> list[str]:
    """``--ros-args -p name:=value ...`` (booleans lower-case)."""
    out = ["--ros-args"]
    for name, value in params.items():
        out += ["-p", f"{name}:={str(value).lower() if isinstance(value, bool) else value}"]
    return out


@dataclass(frozen=True)
class NodeSpec:
    """One process of a graph: ``executable`` under ``namespace`` ('' = root) with ROS ``params``.

    ``args`` come before ``--ros-args`` (the recorder's options). ``axes``: the namespaces a recorder records
    (it listens to every contract topic of each, and ``gate`` adds one more ``joint_states`` subscriber per axis
    once its readers are matched). A namespaced node gets the axis's own clock (``/clock`` → ``/<ns>/clock``).
    ``required``: its death ends the run. ``group``: nodes of one group share a DDS domain (:mod:`.domain`);
    ``name``: the process's label (default ``<namespace>.<executable>``); ``log_levels``: one ``--log-level`` each
    (``warn``, ``NAME:=LEVEL``), after ``--ros-args``.
    """

    executable: str
    params: Mapping[str, Any] = field(default_factory=dict)
    namespace: str = ""
    args: tuple[str, ...] = ()
    axes: tuple[str, ...] = ()
    gate: bool = False
    required: bool = True
    group: str = ""
    name: str = ""
    log_levels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_namespace(self.namespace)

    @property
    def label(self) -> str:
        """Unique name of the process in its graph (its log file): ``name`` if given, else ``x.plant``."""
        if self.name:
            return self.name
        return ".".join([*self.namespace.split("/"), self.executable]) if self.namespace else self.executable

    def remaps(self) -> list[str]:
        if not self.namespace:
            return []
        return ["-r", f"__ns:=/{self.namespace}", "-r", f"/clock:=/{self.namespace}/clock"]

    def command(self) -> list[str]:
        """The arguments after ``python -m ballscrew_ros``."""
        ros = [*ros_args(self.params), *self.remaps()] if self.params or self.namespace else []
        if self.log_levels:
            ros = [*(ros or ["--ros-args"]), *(a for level in self.log_levels for a in ("--log-level", level))]
        return [self.executable, *self.args, *ros]

    def argv(self) -> list[str]:
        """The whole command line of the process."""
        return [sys.executable, "-m", "ballscrew_ros", *self.command()]

    def launch_arguments(self, files: Sequence[str] = ()) -> dict[str, Any]:
        """The arguments of a launch_ros ``Node`` action for this process (the launch file's nodes): parameters
        from the YAML ``files`` first, then ``params``."""
        remaps = [("/clock", f"/{self.namespace}/clock")] if self.namespace else []
        return {"package": "ballscrew_ros", "executable": self.executable, "name": self.executable,
                "namespace": f"/{self.namespace}" if self.namespace else "", "arguments": list(self.args),
                "parameters": [*files, dict(self.params)], "remappings": remaps}  # fmt: skip

    @property
    def node_name(self) -> str:
        """The fully qualified ROS name of the node (``/x/plant``)."""
        return f"/{self.namespace}/{self.executable}" if self.namespace else f"/{self.executable}"

    def listens(self) -> list[tuple[str, str, str]]:
        """``(namespace, topic, node name)`` of every subscription this node makes to the graph's streams."""
        spaces = self.axes if self.executable == "recorder" and self.axes else (self.namespace,)
        topics = LISTENS.get(self.executable, ())
        if self.executable == "reference":
            topics = FOLLOWS.get(str(self.params.get("follow", "clock")), topics)
        out = [(ns, t, self.node_name) for ns in spaces for t in topics]
        if self.gate:
            out += [(ns, "joint_states", self.node_name) for ns in spaces]
        return out


@dataclass(frozen=True)
class GraphSpec:
    """The processes of one graph and the namespaces the caller itself listens on like :data:`LISTENS`'s
    ``monitor`` (``monitored``) or on extra ``(namespace, topic)`` pairs (``listeners``: a test's collectors)."""

    nodes: tuple[NodeSpec, ...]
    monitored: tuple[str, ...] = ()
    listeners: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        labels = [n.label for n in self.nodes]
        if len(set(labels)) != len(labels):
            raise ValueError(f"node names of a graph must be distinct, got {labels}")

    def subscriptions(self) -> list[tuple[str, str, str]]:
        """Every ``(namespace, topic, node name)`` subscription of the graph, one entry per subscription (a
        caller's ``listeners`` have no name: they are counted only)."""
        out = [s for n in self.nodes for s in n.listens()]
        out += [(ns, t, f"/{MONITOR}") for ns in self.monitored for t in LISTENS["monitor"]]
        return out + [(ns, t, "") for ns, t in self.listeners]

    def gated(self) -> tuple[NodeSpec, ...]:
        """The nodes with their start gates set: per gated stream, the number of its subscriptions and the
        names of the graph's nodes that make them."""
        subs = self.subscriptions()
        out = []
        for n in self.nodes:
            gates: dict[str, Any] = {}
            for count, (topic, names) in GATES.get(n.executable, {}).items():
                mine = [name for ns, t, name in subs if (ns, t) == (n.namespace, topic)]
                gates[count] = len(mine)
                named = ",".join(dict.fromkeys(name for name in mine if name))
                if named:
                    gates[names] = named
            out.append(replace(n, params={**n.params, **gates}))
        return tuple(out)

    def processes(self) -> tuple[NodeSpec, ...]:
        """What to start: the :meth:`gated` nodes, the lifecycle ones with ``autostart:=false``, and one
        ``manager`` per DDS group that configures them all and activates them in :data:`MANAGED` order."""
        nodes = [replace(n, params={**n.params, "autostart": False}) if n.executable in MANAGED else n
                 for n in self.gated()]  # fmt: skip
        managers = []
        for group in dict.fromkeys(n.group for n in nodes):
            managed = sorted((n for n in nodes if n.group == group and n.executable in MANAGED),
                             key=lambda n: MANAGED.index(n.executable))  # fmt: skip
            if managed:
                names = ",".join(n.node_name for n in managed)
                label = f"manager.{group}" if group else "manager"
                managers.append(NodeSpec("manager", {"node_names": names}, group=group, name=label))
        return (*nodes, *managers)


def with_params(nodes: Iterable[NodeSpec], executables: Iterable[str], **params: Any) -> tuple[NodeSpec, ...]:
    """``nodes`` with ``params`` added to those of the given executables."""
    chosen = set(executables)
    return tuple(replace(n, params={**n.params, **params}) if n.executable in chosen else n for n in nodes)
