//! `launch_scripts/start_monitor.sh` with the built binary, a namespace and a
//! domain (74): a loopback RustDDS peer sees the node's /diagnostics, then
//! SIGTERM stops it with exit code 0.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::ros_common::{drain, wait_for, Peer};
use geared_rotor_monitor::msgs::DiagnosticArray;
use geared_rotor_monitor::ros::qos;

#[test]
fn start_script_node_answers_and_stops_on_sigterm() {
    let domain = 74;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch_scripts/start_monitor.sh");
    // The node's log goes to a file: an unread pipe would fill and block it.
    let log_dir = tempfile::tempdir().expect("tmp");
    let log = std::fs::File::create(log_dir.path().join("node.log")).expect("log");
    let mut peer = Peer::new(domain, "checker");
    let diags = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let mut child = Command::new("bash")
        .arg(&script)
        .args(["/rig9", &domain.to_string()])
        .env("GRM_BIN", env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("GRM_PARAMS")
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::from(log))
        .spawn()
        .expect("start_monitor.sh");
    let names = wait_for(
        "the node's diagnostics",
        Duration::from_secs(90),
        Duration::from_millis(100),
        || {
            if let Ok(Some(status)) = child.try_wait() {
                panic!("node exited early: {status}");
            }
            drain(&diags)
                .into_iter()
                .map(|a| a.status.iter().map(|s| s.name.clone()).collect::<Vec<_>>())
                .find(|n| n.iter().any(|s| s == "/rig9/geared_rotor_monitor: node"))
        },
    );
    assert!(
        names.contains(&"/rig9/geared_rotor_monitor: node".to_string()),
        "{names:?}"
    );
    let status = crate::ros_common::stop_with_sigterm(&mut child);
    assert_eq!(status.code(), Some(0), "exit after SIGTERM");
    // Quiet by default: stderr is a file here, so no colour; RustDDS only at error
    // level (no WARN flood), no ROS_DISTRO warning, no shutdown multicast ERROR.
    let text = std::fs::read_to_string(log_dir.path().join("node.log")).expect("node log");
    assert!(
        !text.contains('\x1b'),
        "ANSI escapes in a redirected log:\n{text}"
    );
    for noise in ["ROS_DISTRO", "leave_multicast_group"] {
        assert!(!text.contains(noise), "{noise} in the log:\n{text}");
    }
    assert!(
        !text
            .lines()
            .any(|l| l.contains("rustdds") && (l.contains("WARN") || l.contains("INFO"))),
        "RustDDS below error level in the log:\n{text}"
    );
    assert!(
        text.contains("/rig9/geared_rotor_monitor on domain 74"),
        "our own start line stays:\n{text}"
    );
}
