//! `run_node` as the binary runs it (domain 63): DDS settings from the
//! environment (a bad `ROS_DOMAIN_ID` is refused with a clear error), and
//! SIGTERM stops it cleanly within a second with `Ok(())`.
//!
//! The only test in this binary: it sets environment variables and sends
//! SIGTERM to its own process (handled by the node's tokio signal handler).

mod ros_common;

use std::time::{Duration, Instant};

use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::ros::{qos, run_node};
use geared_rotor_monitor::session::MonitorPort;
use ros_common::*;

const DOMAIN: u16 = 63;

fn make_port(
    _: &geared_rotor_monitor::params::MonitorParams,
) -> anyhow::Result<Box<dyn MonitorPort>> {
    Ok(Box::new(FakePort::new()))
}

#[test]
fn env_is_read_and_sigterm_stops_the_node_cleanly() {
    std::env::set_var("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
    std::env::set_var("ROS_DOMAIN_ID", "300");
    let err = run_node(&[], make_port).expect_err("domain 300 must be refused");
    assert!(err.to_string().contains("ROS_DOMAIN_ID='300'"), "{err}");

    std::env::set_var("ROS_DOMAIN_ID", DOMAIN.to_string());
    let argv: Vec<String> = [
        "--ros-args",
        "-r",
        "__ns:=/sig",
        "-p",
        "diagnostics_period_s:=0.2",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let thread = std::thread::spawn(move || run_node(&argv, make_port));

    let mut peer = Peer::new(DOMAIN, "signal_peer");
    let diag = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    wait_for(
        "diagnostics from the node",
        Duration::from_secs(20),
        Duration::from_millis(50),
        || {
            drain(&diag)
                .into_iter()
                .find(|a| status(a, "/sig/geared_rotor_monitor: node").is_some())
        },
    );

    let start = Instant::now();
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &std::process::id().to_string()])
        .status()
        .expect("run kill");
    assert!(kill.success());
    while !thread.is_finished() {
        assert!(
            start.elapsed() < Duration::from_secs(3),
            "node still running 3 s after SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let took = start.elapsed();
    let result = thread.join().expect("node thread panicked");
    assert!(result.is_ok(), "{result:?}");
    assert!(
        took < Duration::from_secs(1),
        "SIGTERM → exit took {took:?}"
    );
    eprintln!("SIGTERM → run_node returned Ok in {took:?}");
}
