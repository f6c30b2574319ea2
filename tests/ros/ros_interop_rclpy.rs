//! Interop with real ROS 2 (domain 64): an rclpy node on Fast DDS publishes
//! the speed as `sensor_msgs/JointState` and the load as
//! `geometry_msgs/WrenchStamped` to our node (fake port) in `/rig2`, reads its
//! `/diagnostics` (OK at 1500 rpm, WARN at 3600 rpm) and uses its parameter
//! services (list, get, and a refused set). `tests/py/rclpy_peer.py` prints
//! JSON that this test asserts on.
//!
//! Needs Python with rclpy: `$GRM_PYTHON`, else `./.venv/bin/python`. With
//! neither, the test FAILS and says how to make the venv.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::ros_common::*;

const DOMAIN: u16 = 64;

use crate::common::python;

#[test]
fn rclpy_peer_drives_the_node_and_reads_diagnostics_and_parameters() {
    let python = python();
    let t0 = Instant::now();
    let node = start_node(
        DOMAIN,
        &[
            "--ros-args",
            "-r",
            "__ns:=/rig2",
            "-p",
            "speed_topic_type:=sensor_msgs/msg/JointState",
            "-p",
            "load_topic_type:=geometry_msgs/msg/WrenchStamped",
            "-p",
            "diagnostics_period_s:=0.2",
            "-p",
            "hardware_id:=rig2",
        ],
    );
    let log_dir = tempfile::tempdir().expect("tempdir");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/rclpy_peer.py");
    let mut child = Command::new(&python)
        .arg(&script)
        .args(["--namespace", "/rig2", "--timeout", "40"])
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_LOCALHOST_ONLY")
        .env_remove("ROS_STATIC_PEERS")
        .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        .env("ROS_LOG_DIR", log_dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));

    let status = wait_for(
        "the rclpy peer to finish",
        Duration::from_secs(60),
        Duration::from_millis(50),
        || child.try_wait().expect("try_wait"),
    );
    let mut out = String::new();
    let mut err = String::new();
    child.stdout.take().map(|mut s| s.read_to_string(&mut out));
    child.stderr.take().map(|mut s| s.read_to_string(&mut err));
    let last = out.lines().last().unwrap_or("");
    let v: serde_json::Value = serde_json::from_str(last)
        .unwrap_or_else(|e| panic!("peer printed no JSON ({e}); stdout:\n{out}\nstderr:\n{err}"));
    assert!(status.success(), "peer failed: {v}\nstderr:\n{err}");
    eprintln!("peer: {v}");

    let ok = &v["ok_phase"];
    assert_eq!(ok["order_level"], 0);
    assert_eq!(ok["node_level"], 0);
    assert_eq!(ok["speed_rpm"], 1500.0);
    assert_eq!(ok["load_nm"], 250.0);
    assert_eq!(ok["hardware_id"], "rig2");
    assert_eq!(ok["node_values"]["speed_decode_failures"], "0");
    assert_eq!(ok["node_values"]["speed_missing_joint"], "0");

    let warn = &v["warn_phase"];
    assert_eq!(warn["order_level"], 1);
    assert_eq!(warn["speed_rpm"], 3600.0);
    assert!(
        warn["order_message"]
            .as_str()
            .unwrap_or("")
            .starts_with("WARN"),
        "{warn}"
    );

    let listed: Vec<&str> = v["listed"]
        .as_array()
        .unwrap_or_else(|| panic!("list_parameters got no reply: {v}"))
        .iter()
        .filter_map(|x| x.as_str())
        .collect();
    for name in [
        "speed_deadband_rpm",
        "model_file",
        "orders",
        "hardware_id",
        "use_sim_time",
    ] {
        assert!(listed.contains(&name), "{name} not listed: {listed:?}");
    }
    assert_eq!(v["got"]["speed_deadband_rpm"], 5.0);
    assert_eq!(v["got"]["hardware_id"], "rig2");
    assert_eq!(v["got"]["speed_topic_type"], "sensor_msgs/msg/JointState");
    assert_eq!(
        v["set"]["successful"], false,
        "parameters are read-only: {v}"
    );
    assert!(
        v["set"]["reason"]
            .as_str()
            .unwrap_or("")
            .contains("read-only"),
        "{v}"
    );

    // describe_parameters gives each parameter's meaning, range and read-only, as the
    // declared table has them (ros2-client's own answer was a fixed text, read_only false).
    let described = &v["described"];
    let stale = &described["stale_timeout_s"];
    assert_eq!(stale["type"], 3, "PARAMETER_DOUBLE: {v}");
    assert_eq!(stale["read_only"], true, "{v}");
    let table = |name: &str| {
        geared_rotor_monitor::params::PARAMETERS
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.description)
            .unwrap_or_default()
    };
    assert_eq!(stale["description"], table("stale_timeout_s"), "{v}");
    assert!(
        stale["additional_constraints"]
            .as_str()
            .unwrap_or("")
            .contains("> 0"),
        "{v}"
    );
    assert_eq!(stale["floating_point_range"][0][0], 0.0, "{v}");
    let modes = &described["modes"];
    assert_eq!(modes["type"], 2, "PARAMETER_INTEGER: {v}");
    assert_eq!(modes["integer_range"][0][0], 1, "{v}");
    assert_eq!(modes["integer_range"][0][2], 1, "{v}");
    let unit = &described["speed_unit"];
    assert_eq!(unit["type"], 4, "PARAMETER_STRING: {v}");
    assert!(
        unit["additional_constraints"]
            .as_str()
            .unwrap_or("")
            .contains("rad_per_s"),
        "{v}"
    );
    assert_eq!(described["no_such_parameter"]["type"], 0, "NOT_SET: {v}");
    assert_eq!(v["types"], serde_json::json!([3, 2, 4, 0]), "{v}");

    assert!(node.is_running());
    let (result, took) = node.stop();
    assert!(result.is_ok(), "{result:?}");
    assert!(took < Duration::from_secs(1), "shutdown took {took:?}");
    eprintln!("interop test {:?}", t0.elapsed());
}

/// The shipped params file loads in rclpy with automatic declaration (rcl's YAML
/// parser refuses an empty list, so `orders` is spelled `[""]`), and our parser
/// reads the same values from it.
#[test]
fn shipped_params_file_loads_in_rclpy_with_automatic_declaration() {
    let python = python();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let file = root.join("config/monitor.params.yaml");
    let code = r#"
import json, sys
import rclpy
from rclpy.node import Node
rclpy.init(args=["--ros-args", "--params-file", sys.argv[1]])
node = Node("geared_rotor_monitor", namespace="/rig",
            automatically_declare_parameters_from_overrides=True)
out = {p.name: p.value for p in node._parameters.values()}
print(json.dumps(out, default=list))
node.destroy_node()
rclpy.shutdown()
"#;
    let log_dir = tempfile::tempdir().expect("tempdir");
    let out = Command::new(&python)
        .args(["-c", code])
        .arg(&file)
        .env("ROS_DOMAIN_ID", "78")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_LOCALHOST_ONLY")
        .env_remove("ROS_STATIC_PEERS")
        .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        .env("ROS_LOG_DIR", log_dir.path())
        .output()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "rclpy failed:\n{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("no JSON ({e}): {stdout}\n{stderr}"));
    let ours = geared_rotor_monitor::params::MonitorParams::load(
        "/rig/geared_rotor_monitor",
        std::slice::from_ref(&file),
        &[],
    )
    .expect("our parser");
    assert!(ours.orders.is_empty(), "[\"\"] means all orders");
    assert_eq!(v["orders"], serde_json::json!([""]));
    assert_eq!(v["stale_timeout_s"], ours.stale_timeout_s);
    assert_eq!(v["modes"], ours.modes);
    assert_eq!(v["margins_rate_hz"], ours.margins_rate_hz);
    assert_eq!(v["hardware_id"], ours.hardware_id.as_str());
    // Every parameter of the file is one of ours, and rclpy saw all of ours.
    for name in geared_rotor_monitor::params::PARAMETERS
        .iter()
        .map(|p| p.name)
    {
        assert!(v.get(name).is_some(), "{name} not declared by rclpy: {v}");
    }
}

/// `use_sim_time` with a real `/clock`: an rclpy node (Fast DDS) publishes
/// `rosgraph_msgs/msg/Clock` at 1000 s, as `ros2 bag play --clock` does, and a
/// speed; our node's `/diagnostics` comes back stamped with that sim time.
/// Domain 67.
#[test]
fn rclpy_clock_drives_the_node_time() {
    const SIM_DOMAIN: u16 = 67;
    let python = python();
    let node = start_node(
        SIM_DOMAIN,
        &[
            "--ros-args",
            "-r",
            "__ns:=/simpy",
            "-p",
            "use_sim_time:=true",
            "-p",
            "diagnostics_period_s:=0.2",
        ],
    );
    let code = r#"
import json, time
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64
from diagnostic_msgs.msg import DiagnosticArray
rclpy.init()
node = Node("clock_peer")
clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST))
speed_pub = node.create_publisher(Float64, "/simpy/shaft_speed", 10)
seen = []
node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: seen.append(m.header.stamp.sec), 10)
deadline = time.time() + 30
while time.time() < deadline and 1000 not in seen:
    c = Clock(); c.clock.sec = 1000
    clock_pub.publish(c)
    speed_pub.publish(Float64(data=1500.0))
    rclpy.spin_once(node, timeout_sec=0.05)
print(json.dumps({"stamps": sorted(set(seen))[-5:], "got_sim": 1000 in seen}))
node.destroy_node()
rclpy.shutdown()
"#;
    let log_dir = tempfile::tempdir().expect("tempdir");
    let out = Command::new(&python)
        .args(["-c", code])
        .env("ROS_DOMAIN_ID", SIM_DOMAIN.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_LOCALHOST_ONLY")
        .env_remove("ROS_STATIC_PEERS")
        .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        .env("ROS_LOG_DIR", log_dir.path())
        .output()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", python.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "rclpy failed:\n{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("no JSON ({e}): {stdout}\n{stderr}"));
    assert_eq!(
        v["got_sim"], true,
        "no /diagnostics stamped with the rclpy clock: {v}"
    );
    assert!(node.is_running());
}
