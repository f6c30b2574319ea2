#!/usr/bin/env bash
# Start the geared_rotor_monitor node.
#
#   launch_scripts/start_monitor.sh [NAMESPACE] [DOMAIN_ID] [-- extra --ros-args ...]
#
# NAMESPACE defaults to /, DOMAIN_ID to $ROS_DOMAIN_ID or 0. Discovery stays
# on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless the caller
# already set ROS_AUTOMATIC_DISCOVERY_RANGE (e.g. SUBNET on a real rig).
# Params: $GRM_PARAMS, else config/monitor.params.yaml of this checkout.
# Binary: $GRM_BIN, else target/release, else target/debug, else cargo run.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"

ns="${1:-/}"
[ $# -gt 0 ] && shift
domain="${1:-${ROS_DOMAIN_ID:-0}}"
[ $# -gt 0 ] && shift
[ "${1:-}" = "--" ] && shift

case "$ns" in /*) ;; *) ns="/$ns" ;; esac
if ! [[ "$domain" =~ ^[0-9]+$ ]] || [ "$domain" -gt 232 ]; then
  echo "start_monitor.sh: domain id '$domain' is not an integer in 0..232" >&2
  exit 2
fi

export ROS_DOMAIN_ID="$domain"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

params="${GRM_PARAMS:-$root/config/monitor.params.yaml}"
ros_args=(--ros-args -r "__ns:=$ns" --params-file "$params" "$@")

if [ -n "${GRM_BIN:-}" ]; then
  cmd=("$GRM_BIN")
elif [ -x "$root/target/release/geared_rotor_monitor" ]; then
  cmd=("$root/target/release/geared_rotor_monitor")
elif [ -x "$root/target/debug/geared_rotor_monitor" ]; then
  cmd=("$root/target/debug/geared_rotor_monitor")
else
  cmd=(cargo run --quiet --release --manifest-path "$root/Cargo.toml" --bin geared_rotor_monitor --)
fi

echo "geared_rotor_monitor: namespace $ns, domain $ROS_DOMAIN_ID, discovery $ROS_AUTOMATIC_DISCOVERY_RANGE, params $params" >&2
exec "${cmd[@]}" node "${ros_args[@]}"
