"""Real-ROS 2 peer for tests/ros/ros_interop_rclpy.rs (rclpy on Fast DDS).

Publishes the input-shaft speed as sensor_msgs/JointState (velocity, rad/s)
and the load as geometry_msgs/WrenchStamped (torque.z, N.m) to the node in
NAMESPACE, reads its /diagnostics, and uses its parameter services. Prints
one JSON object on the last line of stdout; exit code 0 when every phase
completed, 1 on timeout (the JSON then says where it stopped).

Phases: 1500 rpm / 250 N.m until the order status is OK and the modes
status reports them; 3600 rpm until the order status is WARN (with --any-order,
for the real engine: any order status at any level, and no WARN phase); then
list/get/set/describe parameters (set must be refused: parameters are read-only).

The caller sets ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""

import argparse
import json
import math
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    GetParameterTypes,
    ListParameters,
    SetParameters,
)
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def level_of(status):
    lvl = status.level
    return lvl[0] if isinstance(lvl, (bytes, bytearray)) else int(lvl)


def values_of(status):
    return {kv.key: kv.value for kv in status.values}


def call(node, client, request, timeout_s, attempts=6):
    """Service call with retries: a reply right after discovery can be lost."""
    for _ in range(attempts):
        if not client.wait_for_service(timeout_sec=timeout_s):
            continue
        time.sleep(0.5)
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
        if future.done() and future.result() is not None:
            return future.result()
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--namespace", default="/rig2")
    ap.add_argument("--node-name", default="geared_rotor_monitor")
    ap.add_argument("--timeout", type=float, default=40.0)
    ap.add_argument("--any-order", action="store_true",
                    help="a node on the real engine: the ok phase needs some order status at any "
                         "level and the modes at 1500 rpm / 250 N.m; no warn phase")
    args = ap.parse_args()
    ns = args.namespace.rstrip("/")
    fqn = f"{ns}/{args.node_name}"
    order_name = f"{fqn}: input 1x"
    modes_name = f"{fqn}: modes"
    node_name = f"{fqn}: node"

    rclpy.init()
    node = rclpy.create_node("rclpy_peer")
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    speed_pub = node.create_publisher(JointState, f"{ns}/shaft_speed", reliable)
    load_pub = node.create_publisher(WrenchStamped, f"{ns}/mesh_load", reliable)

    state = {"phase": "ok", "speed_rpm": 1500.0}
    result = {"fqn": fqn}

    def on_diag(msg):
        by_name = {s.name: s for s in msg.status}
        order = by_name.get(order_name)
        if args.any_order:
            order = next((s for n, s in by_name.items()
                          if n.startswith(f"{fqn}: ") and n not in (modes_name, node_name)), None)
        modes = by_name.get(modes_name)
        nodes = by_name.get(node_name)
        if order is None or modes is None or nodes is None:
            return
        mv = values_of(modes)
        if state["phase"] == "ok" and (args.any_order or level_of(order) == 0):
            try:
                speed = float(mv.get("speed_rpm", "nan"))
                load = float(mv.get("load_nm", "nan"))
            except ValueError:
                return
            if abs(speed - 1500.0) < 1e-6 and abs(load - 250.0) < 1e-9:
                result["ok_phase"] = {
                    "order_level": level_of(order),
                    "node_level": level_of(nodes),
                    "speed_rpm": speed,
                    "load_nm": load,
                    "hardware_id": order.hardware_id,
                    "order_message": order.message,
                    "node_values": values_of(nodes),
                }
                state["phase"] = "params" if args.any_order else "warn"
                state["speed_rpm"] = 3600.0
        elif state["phase"] == "warn" and level_of(order) == 1:
            result["warn_phase"] = {
                "order_level": level_of(order),
                "order_message": order.message,
                "speed_rpm": float(values_of(order).get("speed_rpm", "nan")),
            }
            state["phase"] = "params"

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, reliable)

    def publish():
        stamp = node.get_clock().now().to_msg()
        js = JointState()
        js.header.stamp = stamp
        js.name = ["output_shaft", "input_shaft"]
        js.velocity = [0.0, state["speed_rpm"] * 2.0 * math.pi / 60.0]
        speed_pub.publish(js)
        w = WrenchStamped()
        w.header.stamp = stamp
        w.wrench.torque.z = 250.0
        load_pub.publish(w)

    node.create_timer(0.1, publish)

    start = time.monotonic()
    while state["phase"] != "params" and time.monotonic() - start < args.timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
    if state["phase"] != "params":
        result["error"] = f"timed out in phase {state['phase']}"
        print(json.dumps(result))
        return 1

    listed = call(node, node.create_client(ListParameters, f"{fqn}/list_parameters"), ListParameters.Request(), 3.0)
    result["listed"] = sorted(listed.result.names) if listed else None

    get_req = GetParameters.Request()
    get_req.names = ["speed_deadband_rpm", "hardware_id", "speed_topic_type"]
    got = call(node, node.create_client(GetParameters, f"{fqn}/get_parameters"), get_req, 3.0)
    if got:
        v = got.values
        result["got"] = {
            "speed_deadband_rpm": v[0].double_value if v[0].type == ParameterType.PARAMETER_DOUBLE else None,
            "hardware_id": v[1].string_value if v[1].type == ParameterType.PARAMETER_STRING else None,
            "speed_topic_type": v[2].string_value if v[2].type == ParameterType.PARAMETER_STRING else None,
        }
    else:
        result["got"] = None

    set_req = SetParameters.Request()
    set_req.parameters = [
        Parameter(
            name="speed_deadband_rpm",
            value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.0),
        )
    ]
    setr = call(node, node.create_client(SetParameters, f"{fqn}/set_parameters"), set_req, 3.0)
    result["set"] = (
        {"successful": setr.results[0].successful, "reason": setr.results[0].reason} if setr else None
    )
    described = ["stale_timeout_s", "modes", "speed_unit", "no_such_parameter"]
    desc_req = DescribeParameters.Request()
    desc_req.names = described
    desc = call(node, node.create_client(DescribeParameters, f"{fqn}/describe_parameters"), desc_req, 3.0)
    result["described"] = (
        {
            name: {
                "type": d.type,
                "description": d.description,
                "additional_constraints": d.additional_constraints,
                "read_only": d.read_only,
                "floating_point_range": [[r.from_value, r.to_value] for r in d.floating_point_range],
                "integer_range": [[r.from_value, r.to_value, r.step] for r in d.integer_range],
            }
            for name, d in zip(described, desc.descriptors)
        }
        if desc
        else None
    )
    types_req = GetParameterTypes.Request()
    types_req.names = described
    types = call(node, node.create_client(GetParameterTypes, f"{fqn}/get_parameter_types"), types_req, 3.0)
    result["types"] = list(types.types) if types else None
    result["elapsed_s"] = time.monotonic() - start
    print(json.dumps(result))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
