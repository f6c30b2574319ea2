"""The command line launch_ros would run for our launch_ros launch file.

    python launch_ros_command.py LAUNCH_FILE name:=value ...

launch and launch_ros are not on the Python package index, so this stands in for
them: small stand-ins of the few actions and substitutions the launch file uses
record what it declares, the launch arguments resolve as `ros2 launch` resolves
them (given name:=value, else the declared default), the package is found through
the real ament index (ament_index_python, with AMENT_PREFIX_PATH), and the command
is built as launch_ros's Node builds it: the executable under
lib/<package>/ of the package prefix, then `--ros-args -r __node:=NAME -r
__ns:=NS --params-file FILE -r FROM:=TO ...`. Prints JSON {"cmd": [...], "env": {...}}.
"""

import json
import os
import runpy
import sys
import types

from ament_index_python.packages import get_package_prefix, get_package_share_directory


class Recorded:
    def __init__(self, *args, **kwargs):
        self.args = args
        self.kwargs = kwargs


class LaunchConfiguration(Recorded):
    pass


class EnvironmentVariable(Recorded):
    pass


class PathJoinSubstitution(Recorded):
    pass


class FindPackageShare(Recorded):
    pass


class DeclareLaunchArgument(Recorded):
    pass


class SetEnvironmentVariable(Recorded):
    pass


class Node(Recorded):
    pass


class LaunchDescription(Recorded):
    pass


def module(name, **items):
    m = types.ModuleType(name)
    m.__dict__.update(items)
    sys.modules[name] = m
    return m


module("launch", LaunchDescription=LaunchDescription)
module("launch.actions", DeclareLaunchArgument=DeclareLaunchArgument, SetEnvironmentVariable=SetEnvironmentVariable)
module(
    "launch.substitutions",
    EnvironmentVariable=EnvironmentVariable,
    LaunchConfiguration=LaunchConfiguration,
    PathJoinSubstitution=PathJoinSubstitution,
)
module("launch_ros")
module("launch_ros.actions", Node=Node)
module("launch_ros.substitutions", FindPackageShare=FindPackageShare)


def main():
    launch_file = sys.argv[1]
    given = dict(a.split(":=", 1) for a in sys.argv[2:])
    description = runpy.run_path(launch_file)["generate_launch_description"]()
    actions = description.args[0]
    declared = {a.args[0]: a.kwargs.get("default_value") for a in actions if isinstance(a, DeclareLaunchArgument)}
    unknown = set(given) - set(declared)
    if unknown:
        raise SystemExit(f"not launch arguments of {launch_file}: {sorted(unknown)}")

    def resolve(value):
        if isinstance(value, str):
            return value
        if isinstance(value, LaunchConfiguration):
            name = value.args[0]
            return given[name] if name in given else resolve(declared[name])
        if isinstance(value, EnvironmentVariable):
            return os.environ.get(value.args[0], value.kwargs.get("default_value", ""))
        if isinstance(value, FindPackageShare):
            return get_package_share_directory(value.args[0])
        if isinstance(value, PathJoinSubstitution):
            return os.path.join(*[resolve(v) for v in value.args[0]])
        if isinstance(value, list):
            return "".join(resolve(v) for v in value)
        raise SystemExit(f"cannot resolve {value!r}")

    env = {resolve(a.args[0]): resolve(a.args[1]) for a in actions if isinstance(a, SetEnvironmentVariable)}
    nodes = [a for a in actions if isinstance(a, Node)]
    if len(nodes) != 1:
        raise SystemExit(f"expected one launch_ros Node, found {len(nodes)}")
    k = nodes[0].kwargs
    package = k["package"]
    cmd = [os.path.join(get_package_prefix(package), "lib", package, k["executable"]), "--ros-args"]
    if "name" in k:
        cmd += ["-r", f"__node:={resolve(k['name'])}"]
    if "namespace" in k:
        cmd += ["-r", f"__ns:={resolve(k['namespace'])}"]
    for p in k.get("parameters", []):
        cmd += ["--params-file", resolve(p)]
    for a, b in k.get("remappings", []):
        cmd += ["-r", f"{resolve(a)}:={resolve(b)}"]
    print(json.dumps({"cmd": cmd, "env": env}))


if __name__ == "__main__":
    main()
