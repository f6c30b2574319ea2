//! The colcon workspace the ROS tests use: this package and its interface package
//! installed by `colcon build`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The colcon workspace of this package and `geared_rotor_monitor_msgs`
/// (`GRM_ROS_WS`, default `target/ros_ws`), brought up to date once per test binary
/// by `launch_scripts/build_workspace.sh` — `colcon build`, with colcon-ros-cargo for
/// the node — so the installed executable is never older than this checkout's code.
/// `.ci/run` builds it before the tests, and the cargo build shares this checkout's
/// `target/`, so here it costs the up-to-date check (≈ 2 s); a cargo build inside a
/// running `cargo test` is fine (cargo holds no lock while tests run), and it runs
/// with `CARGO_NET_OFFLINE` as the tests have no network.
pub fn ros_workspace() -> &'static Path {
    static WORKSPACE: OnceLock<PathBuf> = OnceLock::new();
    WORKSPACE.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let ws = std::env::var("GRM_ROS_WS")
            .map(PathBuf::from)
            .unwrap_or_else(|_| root.join("target/ros_ws"));
        let python = crate::common::python();
        let venv = python
            .parent()
            .and_then(Path::parent)
            .expect("python inside a venv's bin/");
        let out = std::process::Command::new("bash")
            .arg(root.join("launch_scripts/build_workspace.sh"))
            .arg(&ws)
            .arg(venv)
            .env("CARGO_NET_OFFLINE", "true")
            .output()
            .expect("run launch_scripts/build_workspace.sh");
        assert!(
            out.status.success(),
            "colcon build of the workspace failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        ws
    })
}
