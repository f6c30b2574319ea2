//! `play --clock` over loopback DDS (domain 73): the player publishes the bag time on
//! `/clock` (`rosgraph_msgs/msg/Clock`) while it plays, and a node with
//! `use_sim_time` stamps its `/diagnostics` with it — bag time, not wall time.

use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::ros_common::*;
use geared_rotor_monitor::bag::writer::BagWriter;
use geared_rotor_monitor::bag::{PlayOptions, QosProfile};
use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::ros::player::PlayerOptions;
use geared_rotor_monitor::ros::qos;

const DOMAIN: u16 = 73;
const S: i64 = 1_000_000_000;
/// Bag start: 2023-11-14, years before any wall time the test runs at.
const T0: i64 = 1_700_000_000 * S;

/// 4 s of speed at 50 Hz on /shaft_speed.
fn bag(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("speed.mcap");
    let mut w = BagWriter::create_file(&path).expect("bag");
    let speed = w
        .add_topic(
            "/shaft_speed",
            "std_msgs/msg/Float64",
            &[QosProfile::reliable_volatile(10)],
        )
        .expect("topic");
    for k in 0..=200 {
        w.write(speed, T0 + k * S / 50, &Float64 { data: 1200.0 })
            .expect("write");
    }
    w.finish().expect("finish");
    path
}

#[test]
fn play_with_clock_drives_a_sim_time_node_in_bag_time() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = bag(dir.path());
    let node = start_node(
        DOMAIN,
        &[
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "diagnostics_period_s:=0.2",
        ],
    );
    let mut peer = Peer::new(DOMAIN, "clock_watcher");
    let clock_sub = peer.subscription::<Clock>("/clock", qos::sensor_data());
    let diag_sub = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let clocks: Arc<Mutex<Vec<i64>>> = Arc::default();
    let diags: Arc<Mutex<Vec<i64>>> = Arc::default();

    let options = PlayerOptions {
        play: PlayOptions {
            rate: 2.0,
            ..PlayOptions::default()
        },
        wait_for_subscribers: Duration::from_secs(20),
        delay: Duration::from_secs(1),
        clock_hz: Some(50.0),
        ..PlayerOptions::default()
    };
    let player = play_bag(DOMAIN, &bag, options);
    while !player.is_finished() {
        clocks
            .lock()
            .unwrap()
            .extend(drain(&clock_sub).iter().map(|c| c.clock.to_nanos()));
        diags
            .lock()
            .unwrap()
            .extend(drain(&diag_sub).iter().map(|d| d.header.stamp.to_nanos()));
        std::thread::sleep(Duration::from_millis(5));
    }
    let summary = player.join().expect("player thread");
    let clocks = clocks.lock().unwrap().clone();
    let diags = diags.lock().unwrap().clone();
    // 4 s of bag at rate 2 = 2 s of wall time at 50 Hz: about 100 clock messages.
    assert!(
        (80..=110).contains(&summary.clock_published),
        "{} /clock messages",
        summary.clock_published
    );
    assert!(
        clocks.len() >= 50,
        "received {} /clock messages",
        clocks.len()
    );
    assert!(
        clocks.iter().all(|&t| (T0..=T0 + 4 * S).contains(&t)),
        "clock outside the bag: {:?}",
        clocks.iter().find(|&&t| !(T0..=T0 + 4 * S).contains(&t))
    );
    assert!(clocks.windows(2).all(|w| w[0] <= w[1]), "clock went back");
    // At rate 2, 50 Hz of wall time is 40 ms of bag time a tick.
    let span_s = (clocks.last().unwrap() - clocks[0]) as f64 / 1e9;
    assert!(span_s > 3.0, "clock spans {span_s} s of the 4 s bag");
    // The node's clock follows: its diagnostics are stamped in bag time.
    let in_bag_time = diags
        .iter()
        .filter(|&&t| (T0..=T0 + 5 * S).contains(&t))
        .count();
    assert!(
        in_bag_time >= 3,
        "{in_bag_time} of {} diagnostics stamped in bag time: {diags:?}",
        diags.len()
    );
    node.stop().0.expect("node stops cleanly");
}
