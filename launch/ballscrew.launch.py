"""ros2 launch ballscrew_ros ballscrew.launch.py controller:=fsmc reference:=step [mode:=lockstep] [namespace:=x]
[axis:=FILE] [thread_priority:=50] [lock_memory:=false] [live:=true]

Plant, controller and reference with the YAML defaults of share/ballscrew_ros/config, overridden by the
launch arguments, and the ``manager`` that configures and then activates them (lifecycle nodes; the plant last),
as bringup starts them: the processes, their start gates and the manager's node list come from the same
:class:`~ballscrew_ros.graph.spec.GraphSpec`. Controller and reference run on the plant's /clock (sim time, their
default); every node runs SCHED_FIFO at ``thread_priority`` (0 = normal scheduling). (``python -m ballscrew_ros
bringup`` does the same from a venv, where ``launch`` is absent.)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.launch_context import LaunchContext
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from launch import LaunchDescription

ARGUMENTS = (
    ("controller", "smc", "smc | csmc | fsmc"),
    ("reference", "step", "step | sine"),
    ("amplitude_mm", "1.0", "reference amplitude (mm)"),
    ("mode", "realtime", "realtime | lockstep"),
    ("namespace", "", "namespace of the axis (x, y, ...)"),
    (
        "axis",
        "",
        "axis description file or shipped axis name (doc/axis.md): the plant's axis, and its lead for "
        "the reference's mm and the law's µm; empty = the preset",
    ),
    ("thread_priority", "50", "SCHED_FIFO priority of the nodes; 0 = normal"),
    ("lock_memory", "false", "mlockall in every node"),
    ("live", "false", "also serve the axis on a Foxglove WebSocket, ws://127.0.0.1:8765 (doc/live.md)"),
)


def nodes(context: LaunchContext) -> list[Node]:
    """The graph's processes as launch_ros Nodes, once the launch arguments are known."""
    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    ns = arg["namespace"].strip("/")
    realtime = {"thread_priority": int(arg["thread_priority"]), "lock_memory": arg["lock_memory"] == "true"}
    reference = {"type": arg["reference"], "amplitude_mm": float(arg["amplitude_mm"])}
    axis = {"axis": arg["axis"]} if arg["axis"] else {}  # as bringup --axis: all three read the file
    live = (NodeSpec("live", namespace=ns),) if arg["live"] == "true" else ()  # a viewer: it gates nothing
    graph = GraphSpec((
        NodeSpec("plant", {"mode": arg["mode"], **realtime, **axis}, namespace=ns),
        NodeSpec("controller", {"controller": arg["controller"], **realtime, **axis}, namespace=ns),
        NodeSpec("reference", {**reference, **realtime, **axis}, namespace=ns),
        *live,
    ))  # fmt: skip
    config = os.path.join(get_package_share_directory("ballscrew_ros"), "config")
    out = []
    for n in graph.processes():
        files = [f for f in (os.path.join(config, f"{n.executable}.yaml"),) if os.path.isfile(f)]
        out.append(Node(output="screen", **n.launch_arguments(files)))
    return out


def generate_launch_description() -> LaunchDescription:
    declared = [DeclareLaunchArgument(name, default_value=d, description=text) for name, d, text in ARGUMENTS]
    return LaunchDescription([*declared, OpaqueFunction(function=nodes)])
