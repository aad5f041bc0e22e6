"""ros2 launch ballscrew_ros ballscrew.launch.py controller:=fsmc reference:=step [mode:=lockstep] [namespace:=x]
[thread_priority:=50] [lock_memory:=false]

Plant, controller and reference with the YAML defaults of share/ballscrew_ros/config, overridden by the
launch arguments. Controller and reference run on the plant's /clock (sim time, their default); every node runs
SCHED_FIFO at ``thread_priority`` (0 = normal scheduling). (``python -m ballscrew_ros bringup`` does the same
from a venv, where ``launch`` is absent.)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from ballscrew_ros.graph.spec import GraphSpec, NodeSpec
from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    config = os.path.join(get_package_share_directory("ballscrew_ros"), "config")
    mode = LaunchConfiguration("mode")
    args = [
        DeclareLaunchArgument("controller", default_value="smc", description="smc | csmc | fsmc"),
        DeclareLaunchArgument("reference", default_value="step", description="step | sine"),
        DeclareLaunchArgument("amplitude_mm", default_value="1.0", description="reference amplitude (mm)"),
        DeclareLaunchArgument("mode", default_value="realtime", description="realtime | lockstep"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the axis (x, y, ...)"),
        DeclareLaunchArgument(
            "thread_priority", default_value="50", description="SCHED_FIFO priority of the nodes; 0 = normal"
        ),
        DeclareLaunchArgument("lock_memory", default_value="false", description="mlockall in every node"),
    ]
    realtime = {
        "thread_priority": ParameterValue(LaunchConfiguration("thread_priority"), value_type=int),
        "lock_memory": ParameterValue(LaunchConfiguration("lock_memory"), value_type=bool),
    }
    ns = LaunchConfiguration("namespace")
    # the start gates (how many listeners each stream waits for) follow from the graph, as in bringup
    graph = GraphSpec((NodeSpec("plant"), NodeSpec("controller"), NodeSpec("reference")))
    gates = {n.executable: dict(n.params) for n in graph.gated()}

    def node(exe: str, overrides: dict) -> Node:
        return Node(
            package="ballscrew_ros",
            executable=exe,
            name=exe,
            namespace=ns,
            output="screen",
            parameters=[os.path.join(config, f"{exe}.yaml"), {**realtime, **gates[exe], **overrides}],
        )

    return LaunchDescription(
        [
            *args,
            node("plant", {"mode": mode}),
            node("controller", {"controller": LaunchConfiguration("controller")}),
            node(
                "reference",
                {
                    "type": LaunchConfiguration("reference"),
                    "amplitude_mm": LaunchConfiguration("amplitude_mm"),
                },
            ),
        ]
    )
