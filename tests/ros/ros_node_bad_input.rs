//! End to end over loopback DDS (domain 62): JointState speed input. Bytes
//! that are not a JointState and a JointState without the speed joint are
//! counted in /diagnostics and do not stop the node, which then still
//! handles a good sample; a NaN load passes through to the port unjudged.

use std::time::Duration;

use crate::ros_common::*;
use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::ros::qos;

const DOMAIN: u16 = 62;
const NODE: &str = "/geared_rotor_monitor";

fn counter(a: &DiagnosticArray, key: &str) -> u64 {
    status(a, &format!("{NODE}: node"))
        .and_then(|s| value(s, key))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn joints(name: &str, velocity_rad_per_s: f64) -> JointState {
    JointState {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: 5,
            },
            frame_id: String::new(),
        },
        name: vec!["output_shaft".into(), name.into()],
        position: vec![],
        velocity: vec![1.0, velocity_rad_per_s],
        effort: vec![],
    }
}

#[test]
fn garbage_and_missing_joint_are_counted_and_the_node_lives_on() {
    let node = start_node(
        DOMAIN,
        &[
            "--ros-args",
            "-p",
            "speed_topic_type:=sensor_msgs/msg/JointState",
            "-p",
            "diagnostics_period_s:=0.2",
        ],
    );
    let mut peer = Peer::new(DOMAIN, "bad_input_peer");
    let raw = peer.raw_publisher::<JointState>("/shaft_speed", reliable());
    let speed = peer.publisher::<JointState>("/shaft_speed", reliable());
    let load = peer.publisher::<Float64>("/mesh_load", reliable());
    let modal = peer.subscription::<ModalState>("/modal_state", qos::outputs());
    let diag = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());

    // Three bytes cannot be a JointState (its header alone is 12).
    let a = wait_for(
        "a decode failure counted",
        Duration::from_secs(20),
        Duration::from_millis(100),
        || {
            raw.publish(RawCdr(vec![1, 2, 3])).ok();
            drain(&diag)
                .into_iter()
                .find(|a| counter(a, "speed_decode_failures") >= 1)
        },
    );
    assert_eq!(counter(&a, "speed_samples"), 0);

    let a = wait_for(
        "a missing joint counted",
        Duration::from_secs(10),
        Duration::from_millis(100),
        || {
            speed.publish(joints("not_the_input_shaft", 10.0)).ok();
            drain(&diag)
                .into_iter()
                .find(|a| counter(a, "speed_missing_joint") >= 1)
        },
    );
    assert_eq!(counter(&a, "speed_samples"), 0);
    assert!(node.is_running());

    // Still alive: a good sample is converted (rad/s → rpm, header stamp kept).
    let m = wait_for(
        "modal_state after bad input",
        Duration::from_secs(10),
        Duration::from_millis(100),
        || {
            speed.publish(joints("input_shaft", 100.0)).ok();
            drain(&modal).into_iter().find(|m| m.speed_rpm > 0.0)
        },
    );
    assert!(
        (m.speed_rpm - 100.0 * 60.0 / std::f64::consts::TAU).abs() < 1e-9,
        "{}",
        m.speed_rpm
    );
    assert_eq!(
        m.header.stamp,
        Time {
            sec: 1_700_000_000,
            nanosec: 5
        }
    );

    // NaN is the engine's business: the node passes it on.
    let m = wait_for(
        "NaN load passed through",
        Duration::from_secs(10),
        Duration::from_millis(100),
        || {
            load.publish(Float64 { data: f64::NAN }).ok();
            drain(&modal).into_iter().find(|m| m.load_nm.is_nan())
        },
    );
    assert!(m.speed_rpm > 0.0);

    let (result, took) = node.stop();
    assert!(result.is_ok(), "{result:?}");
    assert!(took < Duration::from_secs(1), "shutdown took {took:?}");
}
