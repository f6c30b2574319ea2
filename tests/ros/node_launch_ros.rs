//! The node as an installed ament package, started as launch_ros would start it
//! from `launch_scripts/monitor_node.launch.py`: `colcon build` (colcon-ros-cargo,
//! `launch_scripts/build_workspace.sh`) installs it into the workspace's
//! `install/geared_rotor_monitor` (index marker, share/, lib/<package>/<executables>),
//! the real ament_index_python finds the package there, and the launch file's
//! launch_ros `Node` (read with stand-ins for launch and launch_ros, which the package
//! index does not carry; tests/py/launch_ros_command.py) gives the command line —
//! executable, node name, namespace, params file, remaps — that is then run. A
//! loopback RustDDS peer (domain 75) sees the node under its launched name, with the
//! speed input remapped, then SIGTERM stops it.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::ros_common::{drain, wait_for, Peer};
use geared_rotor_monitor::msgs::DiagnosticArray;
use geared_rotor_monitor::ros::qos;

use crate::common::python;

#[test]
fn installed_package_runs_as_launch_ros_starts_it() {
    let domain = 75;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let prefix = crate::workspace::ros_workspace().join("install/geared_rotor_monitor");
    let share = prefix.join("share/geared_rotor_monitor");
    assert!(
        prefix
            .join("share/ament_index/resource_index/packages/geared_rotor_monitor")
            .is_file(),
        "colcon's install registers the package in the ament index"
    );
    assert!(share.join("package.xml").is_file());
    assert!(share.join("config/monitor.params.yaml").is_file());
    assert!(share
        .join("launch_scripts/monitor_node.launch.py")
        .is_file());

    let command = Command::new(python())
        .arg(root.join("tests/py/launch_ros_command.py"))
        .arg(share.join("launch_scripts/monitor_node.launch.py"))
        .args([
            "namespace:=/rig8",
            "node_name:=gearbox_monitor",
            "shaft_speed:=/encoder/speed",
        ])
        .env("AMENT_PREFIX_PATH", &prefix)
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("launch_ros_command.py");
    assert!(
        command.status.success(),
        "{}",
        String::from_utf8_lossy(&command.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&command.stdout).expect("the command as JSON");
    let cmd: Vec<String> = (v["cmd"].as_array().expect("cmd").iter())
        .filter_map(|a| a.as_str().map(String::from))
        .collect();
    assert_eq!(
        Path::new(&cmd[0]),
        prefix.join("lib/geared_rotor_monitor/geared_rotor_monitor_node"),
        "launch_ros runs lib/<package>/<executable> of the ament prefix"
    );
    let params = share.join("config/monitor.params.yaml");
    assert_eq!(
        cmd[1..],
        [
            "--ros-args",
            "-r",
            "__node:=gearbox_monitor",
            "-r",
            "__ns:=/rig8",
            "--params-file",
            params.to_str().expect("utf-8 path"),
            "-r",
            "shaft_speed:=/encoder/speed",
            "-r",
            "mesh_load:=mesh_load",
        ]
    );
    assert_eq!(v["env"]["ROS_AUTOMATIC_DISCOVERY_RANGE"], "LOCALHOST");

    let log_dir = tempfile::tempdir().expect("tmp");
    let log = std::fs::File::create(log_dir.path().join("node.log")).expect("log");
    let mut peer = Peer::new(domain, "checker");
    let diags = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let mut child = Command::new(&cmd[0])
        .args(&cmd[1..])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::from(log))
        .spawn()
        .expect("the installed executable");
    let status_name = "/rig8/gearbox_monitor: node";
    wait_for(
        "the launched node's diagnostics",
        Duration::from_secs(90),
        Duration::from_millis(100),
        || {
            if let Ok(Some(status)) = child.try_wait() {
                let text = std::fs::read_to_string(log_dir.path().join("node.log"));
                panic!("node exited early: {status}\n{text:?}");
            }
            drain(&diags)
                .into_iter()
                .find(|a| a.status.iter().any(|s| s.name == status_name))
        },
    );
    let status = crate::ros_common::stop_with_sigterm(&mut child);
    assert_eq!(status.code(), Some(0), "exit after SIGTERM");
    let text = std::fs::read_to_string(log_dir.path().join("node.log")).expect("node log");
    assert!(
        text.contains("/rig8/gearbox_monitor on domain 75")
            && text.contains("/encoder/speed [std_msgs/msg/Float64]")
            && text.contains("/rig8/mesh_load"),
        "the remapped speed input and the namespaced load:\n{text}"
    );
}
