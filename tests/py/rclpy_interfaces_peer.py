"""Real-ROS 2 peer for tests/ros/ros_interfaces_rclpy.rs: our own message types in rclpy.

Imports the generated interface package geared_rotor_monitor_msgs (built by
launch_scripts/build_workspace.sh; the caller puts it on PYTHONPATH and
LD_LIBRARY_PATH), then:

1. publishes the input-shaft speed (std_msgs/Float64, rpm, a ramp) and the load
   (std_msgs/Float64, N.m) to the node in NAMESPACE, and subscribes to its
   modal_state, critical_speed_margins and critical_speed_alerts with the
   generated types, until it has MIN_EACH messages of each (or times out);
2. builds one CriticalSpeedMargins with known values, serializes it with rclpy
   (the rmw's CDR), checks that rosbags deserializes those bytes to the same
   values, and writes them into an MCAP bag at --bag with rosbags.

Writes one JSON object to --out: the first KEEP_EACH received messages of each topic as a
dict of its fields (non-finite floats as the strings "nan", "inf", "-inf"), the
published margins' fields, and what rosbags read back. Exit 0 when all three
topics were decoded, 1 otherwise.

The caller sets ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""

import argparse
import json
import math
import time
from pathlib import Path

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from geared_rotor_monitor_msgs.msg import (
    CriticalSpeedAlerts,
    CriticalSpeedMargin,
    CriticalSpeedMargins,
    ModalState,
)

MSG_DIR = Path(__file__).resolve().parents[2] / "msg"
MARGINS_TYPE = "geared_rotor_monitor_msgs/msg/CriticalSpeedMargins"
# Messages kept per topic (each ModalState holds dozens of modes).
KEEP_EACH = 8


def plain(value):
    """A generated message (or field value) as JSON-able data, field by field."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return value
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return [plain(v) for v in value]
    return value


def plain_rosbags(value):
    """A rosbags dataclass message as JSON-able data (same conventions as plain)."""
    fields = getattr(value, "__dataclass_fields__", None)
    if fields is not None:
        # rosbags lists the .msg constants (LEVEL_OK, ...) among the fields; a
        # message's data fields are the lower-case ones.
        return {
            name: plain_rosbags(getattr(value, name))
            for name in fields
            if name != "__msgtype__" and not name.isupper()
        }
    if isinstance(value, float):
        return plain(value)
    if isinstance(value, (list, tuple)):
        return [plain_rosbags(v) for v in value]
    return value


def known_margins():
    """A CriticalSpeedMargins whose every field has a distinct, checkable value."""
    msg = CriticalSpeedMargins()
    msg.header.stamp.sec = 1_700_000_123
    msg.header.stamp.nanosec = 456_789
    msg.header.frame_id = "rig_frame"
    msg.speed_rpm = 3804.5
    msg.speed_trend_rpm_per_s = -12.125
    msg.load_nm = 612.25
    msg.worst_level = CriticalSpeedMargin.LEVEL_WARN
    for k, order in enumerate(["mesh A 1x", "input 2x"]):
        m = CriticalSpeedMargin()
        m.order = order
        m.excitation_frequency_hz = 1965.4 + k
        m.mode_index = 15 + k
        m.mode_frequency_hz = 1970.25 + k
        m.frequency_separation_percent = 0.25 + k
        m.has_critical_speed = k == 0
        m.critical_speed_rpm = 3813.75 if k == 0 else math.nan
        m.speed_margin_percent = 0.24 if k == 0 else math.inf
        m.required_margin_percent = 26.0 - k
        m.amplification_factor = 29.4 - k
        m.damping_ratio = 0.017 if k == 0 else 0.018
        m.whirl = "forward" if k == 0 else "backward"
        m.kind = "lateral" if k == 0 else "torsional"
        m.time_to_critical_s = 12.5 if k == 0 else -math.inf
        m.level = CriticalSpeedMargin.LEVEL_WARN if k == 0 else CriticalSpeedMargin.LEVEL_OK
        m.excitation = (
            CriticalSpeedMargin.EXCITATION_EXCITED if k == 0 else CriticalSpeedMargin.EXCITATION_UNKNOWN
        )
        m.severity_ratio = 0.125 if k == 0 else math.nan
        m.severity_threshold = 0.05 if k == 0 else math.nan
        m.dynamic_mesh_force_n = 1166.5 if k == 0 else math.nan
        m.dynamic_factor = 1.375 if k == 0 else math.nan
        m.mesh_energy_share = 0.625 if k == 0 else math.nan
        m.unbalance_response_m = math.nan if k == 0 else 2.5e-6
        msg.margins.append(m)
    for name, _ in msg.get_fields_and_field_types().items():
        assert hasattr(msg, name)
    return msg


def rosbags_store():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(MSG_DIR.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"geared_rotor_monitor_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def write_bag(bag_dir: Path, topic: str, stamp_ns: int, payload: bytes, store):
    from rosbags.rosbag2 import StoragePlugin, Writer

    writer = Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        conn = writer.add_connection(topic, MARGINS_TYPE, typestore=store)
        writer.write(conn, stamp_ns, payload)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--namespace", default="/rigi")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--min-each", type=int, default=3)
    ap.add_argument("--bag", required=True, help="directory of the MCAP bag to write")
    ap.add_argument("--out", required=True, help="file for the JSON result")
    args = ap.parse_args()
    ns = args.namespace.rstrip("/")

    rclpy.init()
    node = rclpy.create_node("rclpy_interfaces_peer")
    reliable = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    speed_pub = node.create_publisher(Float64, f"{ns}/shaft_speed", reliable)
    load_pub = node.create_publisher(Float64, f"{ns}/mesh_load", reliable)

    received = {"modal_state": [], "critical_speed_margins": [], "critical_speed_alerts": []}
    for topic, msg_type in [
        ("modal_state", ModalState),
        ("critical_speed_margins", CriticalSpeedMargins),
        ("critical_speed_alerts", CriticalSpeedAlerts),
    ]:
        node.create_subscription(
            msg_type,
            f"{ns}/{topic}",
            lambda msg, topic=topic: len(received[topic]) < KEEP_EACH and received[topic].append(plain(msg)),
            reliable,
        )

    state = {"speed_rpm": 1500.0}

    def publish():
        # A ramp: each step moves past the deadband, so the node re-solves and
        # publishes modes, margins and (at level changes) alerts.
        speed_pub.publish(Float64(data=state["speed_rpm"]))
        load_pub.publish(Float64(data=300.0))
        state["speed_rpm"] = min(state["speed_rpm"] + 40.0, 4400.0)

    node.create_timer(0.1, publish)
    start = time.monotonic()
    while time.monotonic() - start < args.timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
        if all(len(v) >= args.min_each for v in received.values()):
            break
    node.destroy_node()
    rclpy.shutdown()

    sent = known_margins()
    payload = serialize_message(sent)
    store = rosbags_store()
    read_back = store.deserialize_cdr(payload, MARGINS_TYPE)
    stamp_ns = sent.header.stamp.sec * 1_000_000_000 + sent.header.stamp.nanosec
    write_bag(Path(args.bag), f"{ns}/critical_speed_margins", stamp_ns, payload, store)

    result = {
        "received": received,
        "sent_margins": plain(sent),
        "rosbags_read_back": plain_rosbags(read_back),
        "payload_len": len(payload),
    }
    ok = all(len(v) >= 1 for v in received.values())
    if not ok:
        result["error"] = "timed out: " + ", ".join(f"{k}: {len(v)}" for k, v in received.items())
    Path(args.out).write_text(json.dumps(result))
    print(result.get("error", "ok"))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
