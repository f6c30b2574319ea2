//! `launch_scripts/start_monitor.sh` runs `<bin> node --ros-args -r __ns:=NS
//! --params-file config/monitor.params.yaml [extra]` with ROS_DOMAIN_ID set
//! and LOCALHOST discovery unless the caller chose a range; it refuses a bad
//! domain id. A stand-in binary (`GRM_BIN`) records what it was given.

use std::path::Path;
use std::process::Command;

fn run(args: &[&str], range: Option<&str>) -> (i32, String, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let bin = dir.path().join("fake_monitor.sh");
    std::fs::write(
        &bin,
        "#!/bin/sh\necho \"ARGS=$*\"\necho \"DOMAIN=$ROS_DOMAIN_ID\"\necho \"RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE\"\n",
    )
    .expect("write fake bin");
    Command::new("chmod")
        .arg("+x")
        .arg(&bin)
        .status()
        .expect("chmod");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch_scripts/start_monitor.sh");
    let mut cmd = Command::new("bash");
    cmd.arg(&script)
        .args(args)
        .env("GRM_BIN", &bin)
        .env_remove("GRM_PARAMS");
    match range {
        Some(r) => cmd.env("ROS_AUTOMATIC_DISCOVERY_RANGE", r),
        None => cmd.env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE"),
    };
    let out = cmd.output().expect("run start_monitor.sh");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn passes_namespace_params_and_environment() {
    let (code, out, err) = run(&["rig1", "17", "--", "-p", "modes:=3"], None);
    assert_eq!(code, 0, "{err}");
    let root = env!("CARGO_MANIFEST_DIR");
    assert!(
        out.contains(&format!(
            "ARGS=node --ros-args -r __ns:=/rig1 --params-file {root}/config/monitor.params.yaml -p modes:=3"
        )),
        "{out}"
    );
    assert!(out.contains("DOMAIN=17"), "{out}");
    assert!(out.contains("RANGE=LOCALHOST"), "{out}");

    let (code, out, _) = run(&["/rig2", "5"], Some("SUBNET"));
    assert_eq!(code, 0);
    assert!(
        out.contains("RANGE=SUBNET"),
        "a caller's choice is kept: {out}"
    );
}

#[test]
fn refuses_a_bad_domain_id() {
    let (code, out, err) = run(&["/rig1", "300"], None);
    assert_eq!(code, 2);
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("'300'"), "{err}");
}
