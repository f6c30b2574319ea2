//! End to end over loopback DDS (domain 61): the node with a fake port, in a
//! namespace with a remapped input, receives Float64 speed (in Hz) and load
//! from a test peer and publishes modal_state, /diagnostics with the right
//! levels, transient-local alerts a late subscriber still gets, and stops
//! within a second.

use std::time::{Duration, Instant};

use crate::ros_common::*;
use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::ros::qos;

const DOMAIN: u16 = 61;
const NODE: &str = "/rig1/geared_rotor_monitor";

#[test]
fn namespace_remap_outputs_diagnostics_alerts_and_shutdown() {
    let t0 = Instant::now();
    let node = start_node(
        DOMAIN,
        &[
            "--ros-args",
            "-r",
            "__ns:=/rig1",
            "-r",
            "shaft_speed:=speed_rpm",
            "-p",
            "speed_unit:=hz",
            "-p",
            "diagnostics_period_s:=0.2",
            "-p",
            "hardware_id:=test_rig",
        ],
    );
    let mut peer = Peer::new(DOMAIN, "topics_peer");
    let speed = peer.publisher::<Float64>("/rig1/speed_rpm", reliable());
    let unmapped = peer.publisher::<Float64>("/rig1/shaft_speed", reliable());
    let load = peer.publisher::<Float64>("/rig1/mesh_load", reliable());
    let modal = peer.subscription::<ModalState>("/rig1/modal_state", qos::outputs());
    let diag = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());

    // 25 Hz = 1500 rpm arrives through the remapped topic.
    let m = wait_for(
        "modal_state at 1500 rpm",
        Duration::from_secs(20),
        Duration::from_millis(100),
        || {
            speed.publish(Float64 { data: 25.0 }).ok();
            drain(&modal).into_iter().find(|m| m.speed_rpm == 1500.0)
        },
    );
    assert!(m.solve_count >= 1);
    assert!(
        m.header.stamp.sec > 1_600_000_000,
        "stamp = node clock at receipt: {:?}",
        m.header.stamp
    );
    assert_eq!(m.modes.len(), 1);
    assert_eq!(m.modes[0].frequency_hz, 25.0);
    eprintln!("first modal_state after {:?}", t0.elapsed());

    // The un-remapped name is not an input: 10 Hz (600 rpm) never shows up.
    for _ in 0..5 {
        unmapped.publish(Float64 { data: 10.0 }).ok();
        std::thread::sleep(Duration::from_millis(100));
    }

    let m = wait_for(
        "modal_state with load 300",
        Duration::from_secs(10),
        Duration::from_millis(100),
        || {
            load.publish(Float64 { data: 300.0 }).ok();
            drain(&modal).into_iter().find(|m| m.load_nm == 300.0)
        },
    );
    assert_eq!(
        m.speed_rpm, 1500.0,
        "the un-remapped topic must not reach the port"
    );

    // /diagnostics: the order status is OK at 1500 rpm, the node status OK.
    let order_name = format!("{NODE}: input 1x");
    let node_name = format!("{NODE}: node");
    let a = wait_for(
        "OK diagnostics",
        Duration::from_secs(10),
        Duration::from_millis(50),
        || {
            drain(&diag).into_iter().rev().find(|a| {
                status(a, &order_name).is_some_and(|s| s.level == DiagnosticStatus::OK)
                    && status(a, &node_name).is_some_and(|s| s.level == DiagnosticStatus::OK)
            })
        },
    );
    let order = status(&a, &order_name).unwrap();
    assert_eq!(order.hardware_id, "test_rig");
    assert_eq!(value(order, "speed_rpm"), Some("1500"));
    assert_eq!(value(order, "mode_0.frequency_hz"), Some("50"));
    let ns = status(&a, &node_name).unwrap();
    assert!(
        value(ns, "speed_samples")
            .and_then(|v| v.parse::<u64>().ok())
            .unwrap_or(0)
            >= 1
    );
    assert_eq!(value(ns, "speed_decode_failures"), Some("0"));
    assert!(
        value(ns, "fake_calls").is_some(),
        "port diagnostics are included: {ns:?}"
    );
    let modes = status(&a, &format!("{NODE}: modes")).expect("modes status");
    assert_eq!(value(modes, "mode_0.frequency_hz"), Some("25"));

    // 60 Hz = 3600 rpm → WARN, published promptly.
    let a = wait_for(
        "WARN diagnostics",
        Duration::from_secs(10),
        Duration::from_millis(50),
        || {
            speed.publish(Float64 { data: 60.0 }).ok();
            drain(&diag)
                .into_iter()
                .find(|a| status(a, &order_name).is_some_and(|s| s.level == DiagnosticStatus::WARN))
        },
    );
    assert!(status(&a, &order_name).unwrap().message.starts_with("WARN"));

    // A subscriber that joins now still gets the alert state (transient-local).
    let late =
        peer.subscription::<CriticalSpeedAlerts>("/rig1/critical_speed_alerts", qos::alerts());
    let alerts = wait_for(
        "late-joiner alerts",
        Duration::from_secs(10),
        Duration::from_millis(50),
        || drain(&late).into_iter().last(),
    );
    assert_eq!(alerts.worst_level, LEVEL_WARN);
    assert_eq!(alerts.alerts.len(), 1);
    assert_eq!(alerts.alerts[0].previous_level, LEVEL_OK);
    assert_eq!(alerts.alerts[0].speed_rpm, 3600.0);

    assert!(node.is_running());
    let (result, took) = node.stop();
    assert!(result.is_ok(), "{result:?}");
    assert!(took < Duration::from_secs(1), "shutdown took {took:?}");
    eprintln!("whole test {:?}, shutdown {took:?}", t0.elapsed());
}

/// `use_sim_time`: the node follows `rosgraph_msgs/msg/Clock` on `/clock` (what
/// `ros2 bag play --clock` publishes) — `/diagnostics` is stamped with it, and STALE
/// comes from sim time: a frozen clock never goes stale however long the wall
/// waits, an advanced one does at once. Domain 66.
#[test]
fn sim_time_follows_a_rosgraph_clock_for_stamps_and_stale() {
    const SIM_DOMAIN: u16 = 66;
    const SIM_NODE: &str = "/sim/geared_rotor_monitor";
    const T: i64 = 1_000_000_000_000; // 1000 s of sim time
    let node = start_node(
        SIM_DOMAIN,
        &[
            "--ros-args",
            "-r",
            "__ns:=/sim",
            "-p",
            "use_sim_time:=true",
            "-p",
            "stale_timeout_s:=1.0",
            "-p",
            "diagnostics_period_s:=0.2",
        ],
    );
    let mut peer = Peer::new(SIM_DOMAIN, "sim_peer");
    let clock = peer.publisher::<Clock>("/clock", reliable());
    let speed = peer.publisher::<Float64>("/sim/shaft_speed", reliable());
    let diag = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let node_level_at = |arrays: &[DiagnosticArray], stamp_ns: i64, level: u8| {
        arrays.iter().any(|a| {
            a.header.stamp.to_nanos() == stamp_ns
                && status(a, &format!("{SIM_NODE}: node")).is_some_and(|s| s.level == level)
        })
    };
    let tick = |t: i64| {
        clock
            .publish(Clock {
                clock: Time::from_nanos(t),
            })
            .expect("publish clock");
    };

    // Clock at 1000 s and speed flowing: OK, stamped 1000 s.
    wait_for(
        "/diagnostics stamped with the sim clock, node OK",
        Duration::from_secs(20),
        Duration::from_millis(20),
        || {
            tick(T);
            speed.publish(Float64 { data: 1500.0 }).expect("speed");
            node_level_at(&drain(&diag), T, DiagnosticStatus::OK).then_some(())
        },
    );
    // Speed stops, the clock stands still for longer than stale_timeout_s of wall time.
    let start = Instant::now();
    let mut frozen = Vec::new();
    while start.elapsed() < Duration::from_millis(1500) {
        tick(T);
        frozen.extend(drain(&diag));
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(!frozen.is_empty(), "diagnostics keep coming at the period");
    assert!(
        !frozen.iter().any(|a| {
            status(a, &format!("{SIM_NODE}: node"))
                .is_some_and(|s| s.level == DiagnosticStatus::STALE)
        }),
        "sim time did not move: no STALE"
    );
    // Sim time moves 3 s on: STALE, stamped at the new sim time.
    wait_for(
        "STALE once the sim clock passed stale_timeout_s",
        Duration::from_secs(10),
        Duration::from_millis(20),
        || {
            tick(T + 3_000_000_000);
            node_level_at(&drain(&diag), T + 3_000_000_000, DiagnosticStatus::STALE).then_some(())
        },
    );
    let (result, _) = node.stop();
    result.expect("node stops cleanly");
}
