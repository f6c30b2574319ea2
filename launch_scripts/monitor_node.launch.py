"""ROS 2 launch file: the geared_rotor_monitor node as a launch_ros Node.

    ros2 launch geared_rotor_monitor monitor_node.launch.py namespace:=/rig1 \
        params_file:=/path/to/monitor.params.yaml shaft_speed:=/rig1/encoder/speed

For the installed package (`colcon build` of a workspace, for instance
launch_scripts/build_workspace.sh, then `. WORKSPACE/install/setup.sh`): launch_ros finds the executable
`geared_rotor_monitor_node` under lib/geared_rotor_monitor of the ament prefix
and runs it with `--ros-args -r __node:=NAME -r __ns:=NS --params-file FILE -r
shaft_speed:=... -r mesh_load:=...`. Arguments: namespace (default /), node_name,
params_file (default the installed config/monitor.params.yaml), shaft_speed and
mesh_load (the input topics, default their relative names). Discovery stays on
this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless the caller set it.
The plain-process form of the same command is monitor.launch.py beside it.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import EnvironmentVariable, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "geared_rotor_monitor"
EXECUTABLE = "geared_rotor_monitor_node"


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="/", description="node namespace"),
            DeclareLaunchArgument("node_name", default_value=PACKAGE, description="node name"),
            DeclareLaunchArgument(
                "params_file",
                default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), "config", "monitor.params.yaml"]),
                description="ROS 2 params file",
            ),
            DeclareLaunchArgument("shaft_speed", default_value="shaft_speed", description="speed input topic"),
            DeclareLaunchArgument("mesh_load", default_value="mesh_load", description="load input topic"),
            DeclareLaunchArgument(
                "discovery_range",
                default_value=EnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", default_value="LOCALHOST"),
                description="ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on this host)",
            ),
            SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", LaunchConfiguration("discovery_range")),
            Node(
                package=PACKAGE,
                executable=EXECUTABLE,
                name=LaunchConfiguration("node_name"),
                namespace=LaunchConfiguration("namespace"),
                parameters=[LaunchConfiguration("params_file")],
                remappings=[
                    ("shaft_speed", LaunchConfiguration("shaft_speed")),
                    ("mesh_load", LaunchConfiguration("mesh_load")),
                ],
                output="screen",
                sigterm_timeout="2",
            ),
        ]
    )
