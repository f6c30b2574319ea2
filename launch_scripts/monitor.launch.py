"""ROS 2 launch file for the geared_rotor_monitor node.

    ros2 launch launch_scripts/monitor.launch.py namespace:=/rig1 \
        params_file:=config/monitor.params.yaml domain_id:=7

Runs the same command as start_monitor.sh (`geared_rotor_monitor node
--ros-args -r __ns:=NS --params-file FILE`) through ExecuteProcess, since the
binary is a plain executable with a `node` subcommand, not an ament-installed
node. The binary is `binary:=` if given, else $GRM_BIN, else
target/release or target/debug of this checkout, else `geared_rotor_monitor`
on PATH. ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST unless set.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, SetEnvironmentVariable
from launch.substitutions import EnvironmentVariable, LaunchConfiguration

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def default_binary():
    if os.environ.get("GRM_BIN"):
        return os.environ["GRM_BIN"]
    for profile in ("release", "debug"):
        candidate = os.path.join(ROOT, "target", profile, "geared_rotor_monitor")
        if os.access(candidate, os.X_OK):
            return candidate
    return "geared_rotor_monitor"


def generate_launch_description():
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    binary = LaunchConfiguration("binary")
    domain_id = LaunchConfiguration("domain_id")
    discovery = LaunchConfiguration("discovery_range")
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="/", description="node namespace"),
            DeclareLaunchArgument(
                "params_file",
                default_value=os.path.join(ROOT, "config", "monitor.params.yaml"),
                description="ROS 2 params file",
            ),
            DeclareLaunchArgument("binary", default_value=default_binary(), description="geared_rotor_monitor executable"),
            DeclareLaunchArgument(
                "domain_id",
                default_value=EnvironmentVariable("ROS_DOMAIN_ID", default_value="0"),
                description="ROS_DOMAIN_ID",
            ),
            DeclareLaunchArgument(
                "discovery_range",
                default_value=EnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", default_value="LOCALHOST"),
                description="ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on this host)",
            ),
            SetEnvironmentVariable("ROS_DOMAIN_ID", domain_id),
            SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", discovery),
            ExecuteProcess(
                cmd=[binary, "node", "--ros-args", "-r", ["__ns:=", namespace], "--params-file", params_file],
                name="geared_rotor_monitor",
                output="screen",
                sigterm_timeout="2",
            ),
        ]
    )
