//! The node binary stopped by SIGINT after a real run (domain 79): an rclpy peer on
//! Fast DDS feeds the real engine on the bundled rig (JointState speed, WrenchStamped
//! load) until the modes are reported at its operating point and uses its parameter services
//! (list, get, set, describe: the services' writers are the ones RustDDS once
//! reported at ERROR when they outlived the participant), then SIGINT. The process
//! exits 0, and from the shutdown line on it prints nothing above INFO — from our
//! code or from RustDDS — since a rig's log watcher flags exactly such lines.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::python;
use crate::ros_common::wait_for;

const DOMAIN: u16 = 79;

/// A line of the tracing format (`<time>  LEVEL target: message`) at WARN or ERROR.
fn above_info(line: &str) -> bool {
    let mut words = line.split_whitespace();
    let _time = words.next();
    matches!(words.next(), Some("WARN" | "ERROR"))
}

#[test]
fn sigint_after_a_run_with_parameter_clients_is_quiet_and_exits_0() {
    let python = python();
    let log_dir = tempfile::tempdir().expect("tempdir");
    let node_log = log_dir.path().join("node.log");
    let mut node = Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .args([
            "node",
            "--ros-args",
            "-r",
            "__ns:=/rigq",
            "-p",
            "speed_topic_type:=sensor_msgs/msg/JointState",
            "-p",
            "load_topic_type:=geometry_msgs/msg/WrenchStamped",
            "-p",
            "diagnostics_period_s:=0.2",
            "-p",
            "hardware_id:=rig2",
            "-p",
            "model_file:=config/double_helical_rig.yaml",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::from(std::fs::File::create(&node_log).expect("log")))
        .spawn()
        .expect("the node binary");

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/rclpy_peer.py");
    let mut peer = Command::new(&python)
        .arg(&script)
        .args(["--namespace", "/rigq", "--timeout", "60", "--any-order"])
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
        Duration::from_secs(90),
        Duration::from_millis(50),
        || peer.try_wait().expect("try_wait"),
    );
    let mut out = String::new();
    peer.stdout.take().map(|mut s| s.read_to_string(&mut out));
    let last = out.lines().last().unwrap_or("");
    let v: serde_json::Value = serde_json::from_str(last).unwrap_or_else(|e| {
        let log = std::fs::read_to_string(&node_log).unwrap_or_default();
        panic!("peer printed no JSON ({e}); stdout:\n{out}\nnode log:\n{log}")
    });
    assert!(status.success(), "peer failed: {v}");
    assert!(
        v["listed"].as_array().is_some_and(|l| !l.is_empty()),
        "the peer used the parameter services: {v}"
    );
    assert_eq!(
        v["ok_phase"]["load_nm"], 250.0,
        "the engine judged the peer's samples: {v}"
    );

    let killed = Command::new("kill")
        .args(["-INT", &node.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let start = Instant::now();
    let exit = loop {
        if let Some(s) = node.try_wait().expect("wait") {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "no exit within 10 s of SIGINT"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let log = std::fs::read_to_string(&node_log).expect("node log");
    assert_eq!(exit.code(), Some(0), "exit after SIGINT:\n{log}");
    let from = log
        .find("SIGINT: shutting down")
        .unwrap_or_else(|| panic!("no shutdown line in the log:\n{log}"));
    let loud: Vec<&str> = log[from..].lines().filter(|l| above_info(l)).collect();
    assert!(
        loud.is_empty(),
        "lines above INFO at shutdown:\n{}\n(whole log:\n{log})",
        loud.join("\n")
    );
    // The filter reads the levels of this log's format (so the check above can fail).
    let first = log.lines().next().unwrap_or_default();
    assert!(
        !above_info(first) && first.split_whitespace().nth(1) == Some("INFO"),
        "{first}"
    );
    assert!(above_info(&first.replacen(" INFO ", " WARN ", 1)));
    assert!(above_info(&first.replacen(" INFO ", " ERROR ", 1)));
}
