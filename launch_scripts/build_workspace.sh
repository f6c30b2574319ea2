#!/usr/bin/env bash
# Builds a ROS 2 workspace holding this package (ament_cargo) and its interface
# package geared_rotor_monitor_msgs (ament_cmake + rosidl, from the top-level msg/)
# with `colcon build`, from the package indexes alone (no ROS installation):
#
#   launch_scripts/build_workspace.sh [WORKSPACE] [VENV]
#
# WORKSPACE (default target/ros_ws) receives src/geared_rotor_monitor (a link to this
# checkout), src/geared_rotor_monitor_msgs (the template in msg/interface_package
# plus a copy of msg/*.msg) and colcon's build/, install/ and log/. VENV (default
# .venv) must hold tests/py/requirements-ros.txt and
# tests/py/requirements-ros-build.txt (rosidl, ament_cmake, colcon with
# colcon-ros-cargo and cargo-ament-build); it is the ROS prefix of the build.
#
# colcon-ros-cargo builds the node with `cargo ament-build` (a cargo build, then the
# ament install: lib/geared_rotor_monitor/<executables>, share/geared_rotor_monitor/
# {package.xml,config,launch_scripts}, the ament index marker). Its cargo build
# directory, build/geared_rotor_monitor, is linked to this checkout's target/, so the
# workspace shares the dependency builds with `cargo build` and `cargo test` (same
# dev profile, same features) instead of compiling them a second time; remove the
# link for a workspace of its own. CARGO_NET_OFFLINE=true builds without the network
# once the crates are fetched.
#
# Afterwards: `. WORKSPACE/install/setup.sh` (colcon writes the POSIX sh scripts
# there; the bash ones come with a ROS installation), then
# `ros2 launch geared_rotor_monitor monitor_node.launch.py` where ros2cli exists, or
# run WORKSPACE/install/geared_rotor_monitor/lib/geared_rotor_monitor/geared_rotor_monitor_node.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="$(mkdir -p "${1:-$repo/target/ros_ws}" && cd "${1:-$repo/target/ros_ws}" && pwd)"
venv="$(cd "${2:-$repo/.venv}" && pwd)"
py="$venv/bin/python"

command -v cmake >/dev/null || { echo "build_workspace: cmake is needed (Debian package cmake)" >&2; exit 1; }
"$py" -c "import rosidl_adapter, colcon_core, colcon_ros_cargo" 2>/dev/null || {
    echo "build_workspace: $venv lacks the build wheels: pip install -r tests/py/requirements-ros-build.txt" >&2
    exit 1
}
[ -x "$venv/bin/cargo-ament-build" ] || {
    echo "build_workspace: $venv has no cargo-ament-build: pip install -r tests/py/requirements-ros-build.txt" >&2
    exit 1
}

# The wheels' generated-Python CMake exports name the include directories of the
# machine that built the wheels; point them at this interpreter's and numpy's.
py_include="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
np_include="$("$py" -c 'import numpy; print(numpy.get_include())')"
for f in $(grep -rlE '/opt/python/cp311-cp311/' "$venv/share" --include='*__rosidl_generator_pyExport.cmake' || true); do
    sed -i -E "s|/opt/python/cp311-cp311/include/python3\.11|$py_include|g; s|/opt/python/cp311-cp311/lib/python3\.11/site-packages/numpy/_core/include|$np_include|g" "$f"
done

mkdir -p "$ws/src" "$ws/build"
msgs="$ws/src/geared_rotor_monitor_msgs"
rm -rf "$msgs"
mkdir -p "$msgs/msg"
cp "$repo/msg/interface_package/package.xml" "$repo/msg/interface_package/CMakeLists.txt" "$msgs/"
cp "$repo"/msg/*.msg "$msgs/msg/"
ln -sfn "$repo" "$ws/src/geared_rotor_monitor"
if [ ! -e "$ws/build/geared_rotor_monitor" ] || [ -L "$ws/build/geared_rotor_monitor" ]; then
    mkdir -p "$repo/target"
    ln -sfn "$repo/target" "$ws/build/geared_rotor_monitor"
fi

# colcon runs from the workspace (never from the repository root: colcon-ros-cargo
# writes its .cargo/config.toml into the directory it runs from). The binaries have
# required-features = ["cli"]; cargo-ament-build installs a binary only when its
# features are named on the command line, so `--features cli` is given although it
# is the default (a leading space keeps colcon from reading them as its own options).
cd "$ws"
export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"
"$venv/bin/colcon" build --base-paths src \
    --packages-select geared_rotor_monitor_msgs geared_rotor_monitor \
    --cargo-args " --locked" " --features" cli 1>&2
echo "PYTHONPATH=$ws/install/geared_rotor_monitor_msgs/lib/python3.11/site-packages"
echo "LD_LIBRARY_PATH=$ws/install/geared_rotor_monitor_msgs/lib"
echo "NODE=$ws/install/geared_rotor_monitor/lib/geared_rotor_monitor/geared_rotor_monitor_node"
