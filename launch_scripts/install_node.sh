#!/usr/bin/env bash
# Installs the node into an ament prefix, the layout colcon gives an ament_cargo
# package, so launch_ros `Node(package="geared_rotor_monitor",
# executable="geared_rotor_monitor_node")` and `ros2 run` find it:
#
#   launch_scripts/install_node.sh [PREFIX] [BINARY]
#
# PREFIX (default target/ament_install) receives
#   share/ament_index/resource_index/packages/geared_rotor_monitor   (the index marker)
#   share/geared_rotor_monitor/{package.xml,launch/,config/}
#   lib/geared_rotor_monitor/geared_rotor_monitor_node                (runs `BINARY node "$@"`)
#   local_setup.bash                                                 (AMENT_PREFIX_PATH)
# BINARY defaults to target/release, else target/debug, of this checkout. Beside a
# colcon workspace (`colcon build` with colcon-ros-cargo) this is what its install
# step produces; here it needs neither colcon nor a ROS installation.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
prefix="$(mkdir -p "${1:-$repo/target/ament_install}" && cd "${1:-$repo/target/ament_install}" && pwd)"
bin="${2:-}"
if [ -z "$bin" ]; then
  for profile in release debug; do
    if [ -x "$repo/target/$profile/geared_rotor_monitor" ]; then bin="$repo/target/$profile/geared_rotor_monitor"; break; fi
  done
fi
[ -n "$bin" ] && [ -x "$bin" ] || { echo "install_node: no geared_rotor_monitor binary (build it, or pass it as the second argument)" >&2; exit 1; }
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"

pkg=geared_rotor_monitor
mkdir -p "$prefix/share/ament_index/resource_index/packages" "$prefix/share/$pkg/launch" \
         "$prefix/share/$pkg/config" "$prefix/lib/$pkg" "$prefix/bin"
: > "$prefix/share/ament_index/resource_index/packages/$pkg"
cp "$repo/package.xml" "$prefix/share/$pkg/"
cp "$repo/launch_scripts/monitor_node.launch.py" "$repo/launch_scripts/monitor.launch.py" "$prefix/share/$pkg/launch/"
cp "$repo"/config/*.yaml "$prefix/share/$pkg/config/"
install -m 0755 "$bin" "$prefix/bin/geared_rotor_monitor"
# ament_cargo installs the cargo binaries under lib/<package>; ours needs its `node`
# subcommand, so the executable launch_ros runs is a one-line wrapper.
cat > "$prefix/lib/$pkg/geared_rotor_monitor_node" <<WRAP
#!/bin/sh
exec "$prefix/bin/geared_rotor_monitor" node "\$@"
WRAP
chmod 0755 "$prefix/lib/$pkg/geared_rotor_monitor_node"
cat > "$prefix/local_setup.bash" <<SETUP
export AMENT_PREFIX_PATH="$prefix\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}"
export PATH="$prefix/bin:\$PATH"
SETUP
echo "$prefix"
