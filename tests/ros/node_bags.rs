//! The real node (engine port over the paper rig) driven by our DDS player
//! with the committed bags, on loopback only, each test on its own domain
//! (70–74). Asserts what the node publishes.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::ros_common::{drain, status, value, wait_for, Peer};
use geared_rotor_monitor::bag::{Bag, BagWriter, PlayOptions, QosProfile};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions};
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::monitor::EngineConfig;
use geared_rotor_monitor::msgs::*;
use geared_rotor_monitor::params::args::ParamValue;
use geared_rotor_monitor::params::MonitorParams;
use geared_rotor_monitor::ros::player::{PlaySummary, PlayerOptions};
use geared_rotor_monitor::ros::{qos, run_node_until, DdsEnv, NodeError};
use geared_rotor_monitor::session::replay::{replay, transitions_of, ReplayOptions};
use geared_rotor_monitor::session::{EnginePort, MonitorPort};

/// The node's engine sees every sample in order, however far behind it falls, so the
/// assertions hold under load; these tests still run one node at a time so that three
/// engines solving at once on a 2-core machine do not stretch the run times.
static ONE_NODE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    ONE_NODE_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn config() -> String {
    root()
        .join("config/monitor.params.yaml")
        .display()
        .to_string()
}

struct Node {
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<JoinHandle<Result<(), NodeError>>>,
}

/// The node with the real engine; `prewarm` loads are searched before it starts.
fn start_node(domain: u16, extra: &[&str], prewarm: Vec<f64>) -> Node {
    start_node_with(domain, extra, prewarm, |c| c)
}

/// As [`start_node`] with the engine configuration adjusted by `tweak`.
fn start_node_with(
    domain: u16,
    extra: &[&str],
    prewarm: Vec<f64>,
    tweak: fn(EngineConfig) -> EngineConfig,
) -> Node {
    let mut argv: Vec<String> = ["--ros-args", "-r", "__ns:=/rig", "--params-file"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    argv.push(config());
    argv.extend(extra.iter().map(|s| s.to_string()));
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let thread = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(run_node_until(
            &argv,
            DdsEnv::localhost(domain),
            move |p| {
                let mut port = EnginePort::with_config(p, tweak(p.engine_config()))?;
                port.prewarm(&prewarm);
                Ok(Box::new(port) as Box<dyn MonitorPort>)
            },
            async {
                let _ = rx.await;
            },
        ))
    });
    Node {
        stop: Some(tx),
        thread: Some(thread),
    }
}

impl Node {
    fn stop(mut self) -> Result<(), NodeError> {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        let t = self.thread.take().expect("thread");
        let start = Instant::now();
        while !t.is_finished() {
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "node did not stop"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        t.join().expect("node thread")
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}

/// Plays a bag in its own runtime; waits up to 20 s for the node's subscriptions.
fn play(domain: u16, bag: &Path, rate: f64) -> JoinHandle<PlaySummary> {
    let options = PlayerOptions {
        play: PlayOptions {
            rate,
            ..PlayOptions::default()
        },
        wait_for_subscribers: Duration::from_secs(20),
        // The node's readers must have discovered the player's writers
        // too, or their first samples are dropped (volatile readers).
        delay: Duration::from_secs(2),
        linger: Duration::from_millis(1500),
        ..PlayerOptions::default()
    };
    crate::ros_common::play_bag(domain, bag, options)
}

fn join_play(h: JoinHandle<PlaySummary>, timeout: Duration) -> PlaySummary {
    let start = Instant::now();
    while !h.is_finished() {
        assert!(
            start.elapsed() < timeout,
            "playback did not end within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    h.join().expect("player thread")
}

/// Collects everything a subscription receives in a background thread.
fn collect<M: RosMessage>(
    peer: &mut Peer,
    topic: &str,
    qos: ros2_client::QosProfile,
) -> (Arc<Mutex<Vec<M>>>, Arc<std::sync::atomic::AtomicBool>) {
    let sub = peer.subscription::<M>(topic, qos);
    let out = Arc::new(Mutex::new(Vec::new()));
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (o, s) = (out.clone(), stop.clone());
    std::thread::spawn(move || {
        while !s.load(std::sync::atomic::Ordering::Relaxed) {
            let got = drain(&sub);
            if let Ok(mut v) = o.lock() {
                v.extend(got);
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    });
    (out, stop)
}

fn taken<M: Clone>(v: &Arc<Mutex<Vec<M>>>) -> Vec<M> {
    v.lock().map(|g| g.clone()).unwrap_or_default()
}

fn reliable_deep(transient: bool) -> ros2_client::QosProfile {
    use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(if transient {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        })
        .history(History::KeepLast { depth: 2000 })
}

#[test]
fn steady_modal_state_equals_the_offline_solve() {
    let _serial = serial();
    let domain = 70;
    let mut peer = Peer::new(domain, "dashboard");
    let (modal, stop) = collect::<ModalState>(&mut peer, "/rig/modal_state", reliable_deep(false));
    let node = start_node(
        domain,
        &["-p", "modes:=40", "-p", "input_qos:=reliable"],
        vec![400.0],
    );
    let summary = join_play(
        play(domain, &root().join("tests/data/steady.mcap"), 10.0),
        Duration::from_secs(60),
    );
    assert!(summary.unmatched_topics.is_empty(), "{summary:?}");
    assert_eq!(summary.published, 3602);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let states = taken(&modal);
    let last = states.last().expect("a modal state").clone();
    assert!(last.solve_ok);
    assert!((last.speed_rpm - 1200.0).abs() < 10.0, "{}", last.speed_rpm);
    assert!((last.load_nm - 400.0).abs() < 15.0, "{}", last.load_nm);
    let model = Model::from_file(&root().join("config/double_helical_rig.yaml")).expect("model");
    let system = System::new(&model).expect("system");
    let op = system
        .operating_point(last.speed_rpm, last.load_nm)
        .expect("op");
    let offline = modal::solve(
        &system,
        &op,
        &ModalOptions {
            mode_count: Some(40),
        },
    )
    .expect("solve");
    assert_eq!(last.modes.len(), offline.modes.len());
    for (a, b) in last.modes.iter().zip(&offline.modes) {
        let rel = (a.frequency_hz - b.frequency_hz).abs() / b.frequency_hz.abs().max(1e-300);
        assert!(
            rel <= 1e-9 || a.frequency_hz == b.frequency_hz,
            "mode {}: {} vs {}",
            a.index,
            a.frequency_hz,
            b.frequency_hz
        );
        assert_eq!(a.damping_ratio, b.damping_ratio);
    }
    assert_eq!(last.mesh_stiffness_n_per_m, op.mesh_stiffness_n_per_m);
    node.stop().expect("node stops cleanly");
}

#[test]
fn bad_samples_leave_the_node_alive_counted_and_the_gap_goes_stale() {
    let _serial = serial();
    let domain = 71;
    let mut peer = Peer::new(domain, "dashboard");
    let (alerts, stop_a) = collect::<CriticalSpeedAlerts>(
        &mut peer,
        "/rig/critical_speed_alerts",
        reliable_deep(true),
    );
    let (margins, stop_m) = collect::<CriticalSpeedMargins>(
        &mut peer,
        "/rig/critical_speed_margins",
        reliable_deep(false),
    );
    let diags = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let node = start_node(
        domain,
        &[
            "-p",
            "modes:=40",
            "-p",
            "input_qos:=reliable",
            "-p",
            "stale_timeout_s:=1.0",
            "-p",
            "speed_deadband_rpm:=100.0",
            // A margins message per speed sample: the count below is of samples.
            "-p",
            "margins_rate_hz:=0.0",
        ],
        vec![400.0],
    );
    let summary = join_play(
        play(domain, &root().join("tests/data/bad_samples.mcap"), 2.0),
        Duration::from_secs(60),
    );
    assert!(summary.unmatched_topics.is_empty(), "{summary:?}");
    // Node status after playback: counters from the engine and the node.
    let node_status = wait_for(
        "node diagnostics with counters",
        Duration::from_secs(10),
        Duration::from_millis(50),
        || {
            drain(&diags)
                .into_iter()
                .rev()
                .find_map(|a| status(&a, "/rig/geared_rotor_monitor: node").cloned())
                .filter(|s| value(s, "rejected_speed_absurd").is_some())
        },
    );
    let v = |k: &str| value(&node_status, k).unwrap_or("missing").to_string();
    assert_eq!(v("rejected_speed_nan"), "1");
    assert_eq!(v("rejected_speed_infinite"), "1");
    assert_eq!(v("rejected_speed_negative"), "1");
    assert_eq!(v("rejected_speed_absurd"), "1");
    assert_eq!(v("speed_decode_failures"), "1");
    // The 5 s gap, and the end of playback (the player lingers 1.5 s > 1 s).
    assert_eq!(v("stale_events"), "2");
    stop_a.store(true, std::sync::atomic::Ordering::Relaxed);
    stop_m.store(true, std::sync::atomic::Ordering::Relaxed);
    let alerts = taken(&alerts);
    let stale_at = alerts
        .iter()
        .position(|a| {
            a.worst_level == LEVEL_STALE && a.alerts.iter().all(|x| x.level == LEVEL_STALE)
        })
        .expect("a STALE alert state");
    let stale_stamp = alerts[stale_at].header.stamp.to_nanos();
    let back = alerts[stale_at + 1..]
        .iter()
        .find(|a| {
            a.alerts
                .iter()
                .all(|x| x.previous_level == LEVEL_STALE && x.changed)
        })
        .expect("recovery after the gap");
    // Recovery comes with the first speed after the 5 s gap (2.5 s at rate 2).
    let gap_s = (back.header.stamp.to_nanos() - stale_stamp) as f64 * 1e-9;
    assert!(gap_s > 1.0 && gap_s < 2.5, "{gap_s}");
    // Still publishing after every bad sample and the gap.
    let after = taken(&margins)
        .into_iter()
        .filter(|m| m.header.stamp.to_nanos() > back.header.stamp.to_nanos())
        .count();
    assert!(after > 200, "margins after the gap: {after}");
    node.stop().expect("node stops cleanly");
}

/// Load samples are moved this much after the speed samples they shared a log time
/// with: two topics' samples with equal times may reach the live node in either
/// order (two DDS readers), while a bag has one order; half the speed period makes
/// the sequence unambiguous.
const LOAD_OFFSET_NS: i64 = 10_000_000;

/// The run-up as header-stamped JointState (speed) and WrenchStamped (load),
/// log time = stamp (load shifted by [`LOAD_OFFSET_NS`]): the node then stamps
/// samples exactly as the replay does.
fn stamped_runup(dir: &Path) -> PathBuf {
    let src = Bag::open(root().join("tests/data/runup")).expect("runup");
    let (messages, err) = src.read_all();
    assert!(err.is_none());
    let out = dir.join("runup_stamped");
    let mut w = BagWriter::create_dir(&out).expect("writer");
    let qos = [QosProfile::reliable_volatile(10)];
    let speed = w
        .add_topic("/rig/shaft_speed", "sensor_msgs/msg/JointState", &qos)
        .expect("t");
    let load = w
        .add_topic("/rig/mesh_load", "geometry_msgs/msg/WrenchStamped", &qos)
        .expect("t");
    let mut messages = messages;
    for m in &mut messages {
        if &*m.topic != "/rig/shaft_speed" {
            m.log_time_ns += LOAD_OFFSET_NS;
        }
    }
    // The first load also goes out 1 s (200 ms of playback) before the first
    // speed: at the start the node's loop is slow (first samples, first
    // outputs), and when the first speed samples and the first load wait in
    // their readers together it may take them in either order — then the
    // initial state came one speed sample later live than offline.
    if let Some(first_load) = messages
        .iter()
        .find(|m| &*m.topic == "/rig/mesh_load")
        .cloned()
    {
        let mut early = first_load;
        early.log_time_ns = messages[0].log_time_ns - 1_000_000_000;
        messages.push(early);
    }
    messages.sort_by_key(|m| m.log_time_ns);
    for m in &messages {
        let v: Float64 = geared_rotor_monitor::bag::cdr::decode(&m.data).expect("float64");
        let header = Header {
            stamp: Time::from_nanos(m.log_time_ns),
            frame_id: String::new(),
        };
        if &*m.topic == "/rig/shaft_speed" {
            let js = JointState {
                header,
                name: vec!["input_shaft".into()],
                position: vec![0.0],
                velocity: vec![v.data * std::f64::consts::TAU / 60.0],
                effort: vec![0.0],
            };
            w.write(speed, m.log_time_ns, &js).expect("write");
        } else {
            let ws = WrenchStamped {
                header,
                wrench: Wrench {
                    force: Vector3::default(),
                    torque: Vector3 {
                        x: 0.0,
                        y: 0.0,
                        z: v.data,
                    },
                },
            };
            w.write(load, m.log_time_ns, &ws).expect("write");
        }
    }
    w.finish().expect("finish");
    out
}

fn buckets_of_20(c: EngineConfig) -> EngineConfig {
    EngineConfig {
        critical_bucket_nm: Some(20.0),
        ..c
    }
}

#[test]
fn live_node_fed_by_play_and_offline_replay_give_the_same_transitions() {
    let _serial = serial();
    let domain = 72;
    let dir = tempfile::tempdir().expect("tmp");
    let bag = stamped_runup(dir.path());
    // Default deadbands and rate limit: a solve every few samples, so the live engine
    // falls behind the 5× playback while solving and must still see every sample
    // (docs/decisions/monitor-0002-determinism.md).
    let settings: [(&str, &str); 5] = [
        ("modes", "40"),
        ("input_qos", "reliable"),
        ("speed_topic_type", "sensor_msgs/msg/JointState"),
        ("load_topic_type", "geometry_msgs/msg/WrenchStamped"),
        ("stale_timeout_s", "2.0"),
    ];
    let mut extra = Vec::new();
    for (k, v) in settings {
        extra.push("-p".to_string());
        extra.push(format!("{k}:={v}"));
    }
    let extra_ref: Vec<&str> = extra.iter().map(|s| s.as_str()).collect();

    // Offline.
    let overrides: Vec<(String, ParamValue)> = settings
        .iter()
        .map(|(k, v)| {
            (
                k.to_string(),
                geared_rotor_monitor::params::args::param_value_from_text(v).expect("value"),
            )
        })
        .collect();
    let params = MonitorParams::load(
        "/rig/geared_rotor_monitor",
        &[root().join("config/monitor.params.yaml")],
        &overrides,
    )
    .expect("params");
    let offline = replay(
        &bag,
        &params,
        Box::new(
            EnginePort::with_config(&params, buckets_of_20(params.engine_config())).expect("port"),
        ),
        &dir.path().join("out"),
        &ReplayOptions::default(),
        &mut |_, _| {},
    )
    .expect("replay");
    let key = |t: &geared_rotor_monitor::session::replay::Transition| {
        (t.stamp_ns, t.order.clone(), t.mode_index, t.level)
    };
    let expected: Vec<_> = offline.transitions.iter().map(key).collect();
    assert!(expected.len() > 40, "{}", expected.len());

    // Live; the critical speeds of the three load levels searched before the node
    // starts (a cache: the same search the engine would run on the first sample of
    // each load bucket), which only shortens the run.
    let mut peer = Peer::new(domain, "dashboard");
    let (alerts, stop) = collect::<CriticalSpeedAlerts>(
        &mut peer,
        "/rig/critical_speed_alerts",
        reliable_deep(true),
    );
    let diags = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let node = start_node_with(
        domain,
        &extra_ref,
        vec![200.0, 600.0, 1000.0],
        buckets_of_20,
    );
    // The node's very first load sample has been seen to go missing between
    // the player's writer and the node's reader (node counters: 1201 of 1202
    // loads). So the bag's first load (1 s before any speed) is also sent by
    // the peer, until the node has counted one: the same stamp and value
    // twice is a no-op for the engine (no speed yet; equal stamps are not
    // out of order), so the engine's input sequence is the replay's.
    let first_load: WrenchStamped = {
        let b = Bag::open(&bag).expect("stamped bag");
        let (all, _) = b.read_all();
        let m = all
            .iter()
            .find(|m| &*m.topic == "/rig/mesh_load")
            .expect("a load");
        geared_rotor_monitor::bag::cdr::decode(&m.data).expect("wrench")
    };
    let load_pub = peer.publisher::<WrenchStamped>("/rig/mesh_load", qos::reliable());
    wait_for(
        "the node to count the first load",
        Duration::from_secs(30),
        Duration::from_millis(200),
        || {
            let _ = load_pub.publish(first_load.clone());
            drain(&diags).into_iter().rev().find_map(|a| {
                status(&a, "/rig/geared_rotor_monitor: node")
                    .and_then(|s| value(s, "load_samples"))
                    .filter(|v| *v != "0")
                    .map(|v| v.to_string())
            })
        },
    );
    let rate = 5.0;
    let summary = join_play(play(domain, &bag, rate), Duration::from_secs(120));
    assert!(summary.unmatched_topics.is_empty(), "{summary:?}");
    assert_eq!(summary.published, 7203);
    let bag_start = offline.bag_start_ns;
    // Within the bag's time span: once the bag has ended the live node goes
    // STALE after `stale_timeout_s` of silence (the player lingers 1.5 s, the
    // test waits more), which a replay that ends with the bag cannot show.
    let bag_end = offline.bag_end_ns;
    let live_transitions = || -> Vec<_> {
        taken(&alerts)
            .iter()
            .flat_map(|a| transitions_of(a, bag_start))
            .filter(|t| t.stamp_ns <= bag_end)
            .map(|t| key(&t))
            .collect()
    };
    // The engine may still be working through its queue: wait for the last
    // transition the replay found, then a little for any surplus.
    let last = expected.last().cloned();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(120) && live_transitions().last() != last.as_ref() {
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let node_status = wait_for(
        "node diagnostics",
        Duration::from_secs(5),
        Duration::from_millis(50),
        || {
            drain(&diags)
                .into_iter()
                .rev()
                .find_map(|a| status(&a, "/rig/geared_rotor_monitor: node").cloned())
        },
    );
    let counter = |k: &str| value(&node_status, k).unwrap_or("?").to_string();
    let live = live_transitions();
    println!(
        "rate {rate}: {} transitions offline, {} live; engine queue depth max {}, dropped {}; player max lateness {:.1} ms",
        expected.len(),
        live.len(),
        counter("input_queue_depth_max"),
        counter("dropped_speed_samples"),
        summary.max_lateness_ms
    );
    assert_eq!(counter("dropped_speed_samples"), "0");
    assert_eq!(counter("dropped_load_samples"), "0");
    let only_live: Vec<_> = live.iter().filter(|t| !expected.contains(t)).collect();
    let only_offline: Vec<_> = expected.iter().filter(|t| !live.contains(t)).collect();
    assert!(
        only_live.is_empty() && only_offline.is_empty(),
        "live only: {only_live:?}\noffline only: {only_offline:?}\nnode: {:?}",
        node_status.values
    );
    assert_eq!(live, expected);
    node.stop().expect("node stops cleanly");
}

/// On the 42-node model a load's critical-speed search takes ≈ 0.5 s, a hundred speed
/// samples at 200 Hz: the node does not wait for it. Every sample is published at once,
/// marked pending and not covered (WARN, no critical speed) until the search ends, and
/// judged by it from then on (issue 26 item 5; the case where the search ends first is
/// `ros::worker`'s test and the bag test above).
#[test]
fn a_slow_critical_speed_search_never_holds_the_margins_back() {
    let _serial = serial();
    let domain = 73;
    let node = start_node(
        domain,
        &[
            "-p",
            "model_file:=config/double_helical_rig_fine.yaml",
            "-p",
            "margins_rate_hz:=0.0",
            "-p",
            "input_qos:=reliable",
        ],
        Vec::new(),
    );
    let mut peer = Peer::new(domain, "rig");
    let (margins, stop) = collect::<CriticalSpeedMargins>(
        &mut peer,
        "/rig/critical_speed_margins",
        reliable_deep(false),
    );
    let diags = peer.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics());
    let speed = peer.publisher::<Float64>("/rig/shaft_speed", qos::reliable());
    let load = peer.publisher::<Float64>("/rig/mesh_load", qos::reliable());
    wait_for(
        "the node to count a load sample",
        Duration::from_secs(30),
        Duration::from_millis(200),
        || {
            let _ = load.publish(Float64 { data: 500.0 });
            drain(&diags).into_iter().rev().find_map(|a| {
                status(&a, "/rig/geared_rotor_monitor: node")
                    .and_then(|s| value(s, "load_samples"))
                    .filter(|v| *v != "0")
                    .map(|v| v.to_string())
            })
        },
    );
    // Speed at 200 Hz until a sample judged by the search has come back.
    let start = Instant::now();
    let mut k = 0u64;
    loop {
        let _ = speed.publish(Float64 {
            data: 3000.0 + (k % 2) as f64,
        });
        k += 1;
        std::thread::sleep(Duration::from_millis(5));
        if taken(&margins).iter().any(|m| !m.critical_search_pending) {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(90),
            "no sample judged by the search within 90 s ({k} speed samples sent)"
        );
    }
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let got = taken(&margins);
    let first_judged = got
        .iter()
        .position(|m| !m.critical_search_pending)
        .expect("a judged sample");
    // Published while the search ran: each pending and not covered, never OK.
    assert!(
        first_judged >= 5,
        "only {first_judged} margins before the search ended ({} in all)",
        got.len()
    );
    for m in &got[..first_judged] {
        assert!(m.critical_search_pending && m.critical_speeds_load_nm.is_nan());
        assert_eq!(m.worst_level, LEVEL_WARN);
        assert!(
            m.margins
                .iter()
                .all(|p| !p.has_critical_speed && p.level == LEVEL_WARN),
            "{m:?}"
        );
    }
    // Then judged by the search of 500 N·m's bucket (20 N·m wide), and so on.
    for m in &got[first_judged..] {
        assert!(!m.critical_search_pending);
        assert_eq!(m.critical_speeds_load_nm, 500.0);
        assert!(m.margins.iter().any(|p| p.has_critical_speed));
    }
    let diag = wait_for(
        "the node status after the search",
        Duration::from_secs(10),
        Duration::from_millis(200),
        || {
            drain(&diags).into_iter().rev().find_map(|a| {
                // A status from after the search: none running and one done (a status
                // from before the first speed sample also has none running).
                status(&a, "/rig/geared_rotor_monitor: node")
                    .filter(|s| {
                        value(s, "critical_search_running") == Some("0")
                            && value(s, "critical_searches").is_some_and(|n| n != "0")
                    })
                    .map(|s| {
                        (
                            value(s, "last_critical_search_load_nm").map(str::to_string),
                            value(s, "samples_judged_before_their_search").map(str::to_string),
                        )
                    })
            })
        },
    );
    assert_eq!(diag.0.as_deref(), Some("500.0"));
    assert_eq!(diag.1.as_deref(), Some("1"));
    node.stop().expect("node stops cleanly");
}
