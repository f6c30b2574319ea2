//! End to end over loopback DDS (domain 68): who feeds the inputs. Two writers
//! publishing the shaft speed (two participants, as a bag played on the rig's domain
//! while the rig runs) raise WARN in the node status naming both; `keep_first` uses
//! the first one's samples and counts the other's as dropped, `refuse` uses none. A
//! publisher of another type on the speed topic is listed (its samples never match).

use std::time::Duration;

use crate::ros_common::*;
use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::ros::qos;
use ros2_client::{Publisher, Subscription};

const NODE: &str = "/geared_rotor_monitor";

fn node_status(a: &DiagnosticArray) -> Option<&DiagnosticStatus> {
    status(a, &format!("{NODE}: node"))
}

fn counter(s: &DiagnosticStatus, key: &str) -> u64 {
    value(s, key).and_then(|v| v.parse().ok()).unwrap_or(0)
}

/// Publishes from both rigs (interleaved, 20 ms apart) until `done` holds for a node
/// status, which it returns.
fn feed_until(
    a: &Publisher<Float64>,
    b: &Publisher<Float64>,
    diag: &Subscription<DiagnosticArray>,
    what: &str,
    done: impl Fn(&DiagnosticStatus) -> bool,
) -> DiagnosticStatus {
    wait_for(
        what,
        Duration::from_secs(30),
        Duration::from_millis(20),
        || {
            a.publish(Float64 { data: 1200.0 }).ok();
            b.publish(Float64 { data: 3000.0 }).ok();
            drain(diag)
                .iter()
                .filter_map(node_status)
                .find(|s| done(s))
                .cloned()
        },
    )
}

#[test]
fn two_writers_on_the_speed_warn_naming_both_and_the_first_is_kept() {
    let domain = 68;
    let node = start_node(domain, &["--ros-args", "-p", "diagnostics_period_s:=0.2"]);
    let mut rig = Peer::new(domain, "rig");
    let mut player = Peer::new(domain, "bag_player");
    let mut logger = Peer::new(domain, "logger");
    let diag = rig.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let first = rig.publisher::<Float64>("/shaft_speed", reliable());
    // The rig alone first: its writer is the one kept.
    let s = wait_for(
        "the rig's speed accepted",
        Duration::from_secs(30),
        Duration::from_millis(20),
        || {
            first.publish(Float64 { data: 1200.0 }).ok();
            drain(&diag)
                .iter()
                .filter_map(node_status)
                .find(|s| counter(s, "speed_samples") >= 5)
                .cloned()
        },
    );
    assert_eq!(counter(&s, "dropped_speed_other_source"), 0);
    assert_eq!(counter(&s, "speed_writers_feeding"), 1);

    let second = player.publisher::<Float64>("/shaft_speed", reliable());
    let other_type = logger.raw_publisher::<JointState>("/shaft_speed", reliable());
    other_type.publish(RawCdr(vec![0, 1, 0, 0])).ok();
    let s = feed_until(&first, &second, &diag, "WARN naming both writers", |s| {
        s.level == DiagnosticStatus::WARN
            && counter(s, "dropped_speed_other_source") >= 10
            && counter(s, "speed_other_type_publishers") == 1
    });
    println!("{}", s.message);
    assert!(
        s.message.contains("2 writers feed /shaft_speed"),
        "{}",
        s.message
    );
    assert!(s.message.contains("kept"), "{}", s.message);
    assert!(
        s.message.contains("using the first one only"),
        "{}",
        s.message
    );
    assert_eq!(counter(&s, "speed_writers_feeding"), 2);
    assert_eq!(counter(&s, "speed_publishers"), 2);
    // Every value is a number; the message names the other-type publishers.
    for kv in &s.values {
        assert!(kv.value.parse::<f64>().is_ok(), "{} = {}", kv.key, kv.value);
    }
    assert!(
        s.message.contains("sensor_msgs/msg/JointState"),
        "{}",
        s.message
    );
    assert!(
        s.message.contains("publishers of another type, never read"),
        "{}",
        s.message
    );
    // Only the kept writer's samples were used: as many accepted as the rig sent
    // since, and the player's all dropped.
    let accepted = counter(&s, "speed_samples");
    let dropped = counter(&s, "dropped_speed_other_source");
    assert!(
        accepted >= dropped,
        "{accepted} accepted, {dropped} dropped"
    );
    node.stop().0.expect("node stops cleanly");
}

#[test]
fn refuse_uses_no_speed_while_two_writers_feed_it() {
    let domain = 69;
    let node = start_node(
        domain,
        &[
            "--ros-args",
            "-p",
            "diagnostics_period_s:=0.2",
            "-p",
            "multiple_publishers:=refuse",
        ],
    );
    let mut rig = Peer::new(domain, "rig");
    let mut player = Peer::new(domain, "bag_player");
    let diag = rig.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let a = rig.publisher::<Float64>("/shaft_speed", reliable());
    let b = player.publisher::<Float64>("/shaft_speed", reliable());
    let s = feed_until(&a, &b, &diag, "both writers refused", |s| {
        counter(s, "speed_writers_feeding") == 2 && counter(s, "dropped_speed_other_source") >= 20
    });
    assert!(s.message.contains("using none of them"), "{}", s.message);
    // From then on nothing is accepted while both publish.
    let accepted = counter(&s, "speed_samples");
    let later = feed_until(&a, &b, &diag, "more refused", |l| {
        counter(l, "dropped_speed_other_source") >= counter(&s, "dropped_speed_other_source") + 40
    });
    assert_eq!(counter(&later, "speed_samples"), accepted);
    node.stop().0.expect("node stops cleanly");
}
