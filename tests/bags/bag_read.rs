//! Reading the test bags written by the Python `rosbags` library
//! (tests/data/generate_bags.py): counts, times, values, QoS, both sqlite3
//! schemas, unknown-type filtering.

use std::path::PathBuf;

use geared_rotor_monitor::bag::{
    cdr, playback_qos, read_all, Bag, Durability, QosProfile, RawMessage, Reliability, StorageKind,
    TypeFilter,
};
use serde::Deserialize;

const START_NS: i64 = 1_700_000_000_000_000_000;
const SPEED_PERIOD_NS: i64 = 20_000_000;
const LOAD_PERIOD_NS: i64 = 100_000_000;

#[derive(Debug, Deserialize)]
struct Float64 {
    data: f64,
}

#[derive(Debug, Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Debug, Deserialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

#[derive(Debug, Deserialize)]
struct JointState {
    header: Header,
    name: Vec<String>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

#[derive(Debug, Deserialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Debug, Deserialize)]
struct Wrench {
    force: Vector3,
    torque: Vector3,
}

#[derive(Debug, Deserialize)]
struct WrenchStamped {
    header: Header,
    wrench: Wrench,
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn read_clean(name: &str) -> (Bag, Vec<RawMessage>) {
    let bag = Bag::open(data(name)).unwrap_or_else(|e| panic!("opening {name}: {e}"));
    let (messages, error) = bag.read_all();
    assert!(error.is_none(), "{name}: {error:?}");
    (bag, messages)
}

fn values(messages: &[RawMessage], topic: &str) -> Vec<(i64, f64)> {
    messages
        .iter()
        .filter(|m| &*m.topic == topic)
        .map(|m| {
            let v: Float64 = cdr::decode(&m.data).unwrap_or_else(|e| panic!("{topic}: {e}"));
            (m.log_time_ns, v.data)
        })
        .collect()
}

fn assert_log_time_order(messages: &[RawMessage]) {
    assert!(messages
        .windows(2)
        .all(|w| w[0].log_time_ns <= w[1].log_time_ns));
}

#[test]
fn runup_directory_bag() {
    let (bag, messages) = read_clean("runup");
    let meta = bag.metadata().expect("metadata.yaml");
    assert_eq!(meta.version, 9);
    assert_eq!(meta.storage_identifier, "mcap");
    assert_eq!(meta.message_count, 6001 + 1201);
    assert_eq!(
        bag.storage_files().map(|(_, k)| k).collect::<Vec<_>>(),
        [StorageKind::Mcap]
    );

    let speed_topic = bag.topic("/rig/shaft_speed").expect("speed topic");
    assert_eq!(speed_topic.type_name, "std_msgs/msg/Float64");
    assert_eq!(speed_topic.serialization_format, "cdr");
    assert_eq!(speed_topic.message_count, 6001);
    assert_eq!(speed_topic.offered_qos, [QosProfile::reliable_volatile(10)]);
    assert_eq!(
        bag.topic("/rig/mesh_load").map(|t| t.message_count),
        Some(1201)
    );

    assert_eq!(messages.len(), 7202);
    assert_log_time_order(&messages);
    assert_eq!(messages[0].log_time_ns, START_NS);
    assert_eq!(
        messages.last().map(|m| m.log_time_ns),
        Some(START_NS + 120_000_000_000)
    );

    let speed = values(&messages, "/rig/shaft_speed");
    assert_eq!(speed.len(), 6001);
    assert_eq!(speed[1].0 - speed[0].0, SPEED_PERIOD_NS);
    // 2 rpm noise: within 10 rpm of the ramp everywhere.
    for (t, rpm) in &speed {
        let s = (t - START_NS) as f64 / 1e9;
        let ramp = 2000.0 + 2600.0 * s / 120.0;
        assert!((rpm - ramp).abs() < 10.0, "at {s} s: {rpm} rpm vs {ramp}");
    }
    assert!((speed[0].1 - 2000.0).abs() < 10.0);
    assert!((speed[6000].1 - 4600.0).abs() < 10.0);

    let load = values(&messages, "/rig/mesh_load");
    assert_eq!(load[1].0 - load[0].0, LOAD_PERIOD_NS);
    let mean = |from_s: i64, to_s: i64| {
        let sel: Vec<f64> = load
            .iter()
            .filter(|(t, _)| {
                (START_NS + from_s * 1_000_000_000..START_NS + to_s * 1_000_000_000).contains(t)
            })
            .map(|(_, v)| *v)
            .collect();
        sel.iter().sum::<f64>() / sel.len() as f64
    };
    assert!((mean(0, 40) - 200.0).abs() < 2.0);
    assert!((mean(40, 80) - 600.0).abs() < 2.0);
    assert!((mean(80, 121) - 1000.0).abs() < 2.0);
}

#[test]
fn steady_and_coastdown_files() {
    let (bag, messages) = read_clean("steady.mcap");
    assert!(bag.metadata().is_none());
    assert_eq!(messages.len(), 3001 + 601);
    assert_log_time_order(&messages);
    let speed = values(&messages, "/rig/shaft_speed");
    let mean = speed.iter().map(|(_, v)| v).sum::<f64>() / speed.len() as f64;
    assert!((mean - 1200.0).abs() < 0.5, "{mean}");
    let load = values(&messages, "/rig/mesh_load");
    assert_eq!(load.last().map(|l| l.0), Some(START_NS + 60_000_000_000));
    assert!(load.iter().all(|(_, v)| (v - 400.0).abs() < 12.0));

    let (_, messages) = read_clean("coastdown.mcap");
    let speed = values(&messages, "/rig/shaft_speed");
    assert_eq!(speed.len(), 4501);
    assert!((speed[0].1 - 4600.0).abs() < 10.0);
    assert!((speed[4500].1 - 2000.0).abs() < 10.0);
    assert_eq!(speed[4500].0, START_NS + 90_000_000_000);
    // Monotone on average: each 1 s mean below the previous.
    let means: Vec<f64> = speed
        .chunks(50)
        .map(|c| c.iter().map(|(_, v)| v).sum::<f64>() / c.len() as f64)
        .collect();
    assert!(means.windows(2).all(|w| w[1] < w[0]));
}

#[test]
fn sqlite3_schema_4_and_schema_3_read_the_same() {
    let (mcap_bag, mcap_messages) = read_clean("steady.mcap");
    for name in ["steady_sqlite3", "steady_humble"] {
        let (bag, messages) = read_clean(name);
        let meta = bag.metadata().expect("metadata.yaml");
        assert_eq!(meta.storage_identifier, "sqlite3");
        assert_eq!(meta.version, if name == "steady_humble" { 5 } else { 9 });
        assert_eq!(
            bag.storage_files().map(|(_, k)| k).collect::<Vec<_>>(),
            [StorageKind::Sqlite3]
        );
        let speed = bag.topic("/rig/shaft_speed").expect("speed");
        assert_eq!(speed.message_count, 3001);
        assert_eq!(speed.offered_qos, [QosProfile::reliable_volatile(10)]);
        assert_eq!(messages.len(), mcap_messages.len(), "{name}");
        // Same values and times as the MCAP copy of the same run (same seed).
        assert_eq!(
            values(&messages, "/rig/shaft_speed"),
            values(&mcap_messages, "/rig/shaft_speed"),
            "{name}"
        );
        assert_eq!(
            values(&messages, "/rig/mesh_load"),
            values(&mcap_messages, "/rig/mesh_load")
        );
        assert_eq!(bag.topics().len(), mcap_bag.topics().len());
    }
    // A single .db3 file opens without its metadata.yaml.
    let (messages, error) = read_all(data("steady_humble/steady_humble.db3"));
    assert!(error.is_none());
    assert_eq!(messages.len(), 3602);
}

#[test]
fn joint_states_and_wrench() {
    let (bag, messages) = read_clean("joint_states.mcap");
    assert_eq!(bag.topics().len(), 4);
    let js_topic = bag.topic("/rig/joint_states").expect("joint states");
    assert_eq!(js_topic.type_name, "sensor_msgs/msg/JointState");
    assert_eq!(js_topic.message_count, 1001);
    assert_eq!(js_topic.offered_qos[0].reliability, Reliability::BestEffort);
    assert_eq!(js_topic.offered_qos[0].depth, 5);

    let joint: Vec<(i64, JointState)> = messages
        .iter()
        .filter(|m| &*m.topic == "/rig/joint_states")
        .map(|m| (m.log_time_ns, cdr::decode(&m.data).expect("JointState")))
        .collect();
    assert_eq!(joint.len(), 1001);
    let (t0, first) = &joint[0];
    assert_eq!(first.name, ["input_shaft"]);
    assert_eq!(first.position.len(), 1);
    assert_eq!(
        first.header.stamp.sec as i64 * 1_000_000_000 + first.header.stamp.nanosec as i64,
        *t0
    );
    assert_eq!(first.header.frame_id, "");
    // 1000 rpm = 104.72 rad/s at the start, 3000 rpm = 314.16 rad/s at the end (2 rpm noise).
    let rad_s_per_rpm = 2.0 * std::f64::consts::PI / 60.0;
    assert!((first.velocity[0] - 1000.0 * rad_s_per_rpm).abs() < 10.0 * rad_s_per_rpm);
    let last = &joint[1000].1;
    assert!((last.velocity[0] - 3000.0 * rad_s_per_rpm).abs() < 10.0 * rad_s_per_rpm);
    assert!((last.effort[0] - 300.0).abs() < 10.0);

    let torque: Vec<WrenchStamped> = messages
        .iter()
        .filter(|m| &*m.topic == "/rig/torque")
        .map(|m| cdr::decode(&m.data).expect("WrenchStamped"))
        .collect();
    assert_eq!(torque.len(), 1001);
    assert_eq!(torque[0].header.frame_id, "torque_sensor");
    assert_eq!(torque[0].wrench.force.x, 0.0);
    assert_eq!(torque[0].wrench.force.y, 0.0);
    assert_eq!(torque[0].wrench.torque.x, 0.0);
    assert_eq!(torque[0].wrench.torque.y, 0.0);
    // torque.z is the joint effort of the same instant.
    assert_eq!(torque[7].wrench.torque.z, joint[7].1.effort[0]);
    assert_eq!(torque[0].wrench.force.z, 0.0);
}

#[test]
fn bad_samples_are_delivered_as_recorded() {
    let (bag, messages) = read_clean("bad_samples.mcap");
    let speed_topic = bag.topic("/rig/shaft_speed").expect("speed");
    // 20 s at 50 Hz = 1001 samples, minus the 250 of the 5 s gap.
    assert_eq!(speed_topic.message_count, 1001 - 250);
    // Two publishers with different QoS: playback falls back to the default.
    assert_eq!(speed_topic.offered_qos.len(), 2);
    assert_eq!(
        playback_qos(&speed_topic.offered_qos),
        QosProfile::reliable_volatile(10)
    );
    let load_topic = bag.topic("/rig/mesh_load").expect("load");
    assert_eq!(
        playback_qos(&load_topic.offered_qos).durability,
        Durability::Volatile
    );

    let speed: Vec<&RawMessage> = messages
        .iter()
        .filter(|m| &*m.topic == "/rig/shaft_speed")
        .collect();
    let at = |k: i64| {
        speed
            .iter()
            .find(|m| m.log_time_ns == START_NS + k * SPEED_PERIOD_NS)
            .unwrap_or_else(|| panic!("sample {k}"))
    };
    let value = |k: i64| cdr::decode::<Float64>(&at(k).data).map(|f| f.data);
    assert!(value(100).expect("NaN sample").is_nan());
    assert_eq!(value(200).expect("Inf sample"), f64::INFINITY);
    assert_eq!(value(300).expect("negative sample"), -50.0);
    assert_eq!(value(400).expect("absurd sample"), 1e7);
    assert!(value(451).expect("spike") > 5000.0);
    // The truncated payload is delivered; decoding it fails with a clear error.
    let garbage = value(480).expect_err("garbage payload");
    assert!(garbage.to_string().contains("Float64"), "{garbage}");
    assert_eq!(at(480).data.len(), 7);
    // The gap: nothing from 10 s to 15 s.
    let gap_start = START_NS + 500 * SPEED_PERIOD_NS;
    let gap_end = START_NS + 750 * SPEED_PERIOD_NS;
    assert!(!speed
        .iter()
        .any(|m| (gap_start..gap_end).contains(&m.log_time_ns)));
    // Stalled: bit-identical values from sample 850 on.
    let stalled = value(850).expect("stall start");
    for k in 851..=1000 {
        assert_eq!(value(k).expect("stalled").to_bits(), stalled.to_bits());
    }
}

#[test]
fn unknown_types_are_listed_and_skipped() {
    let bag = Bag::open(data("joint_states.mcap")).expect("open");
    let filter = TypeFilter::new(
        bag.topics(),
        ["std_msgs/Float64", "geometry_msgs/msg/WrenchStamped"],
    );
    assert_eq!(
        filter.kept_topics(),
        ["/rig/mesh_load", "/rig/shaft_speed", "/rig/torque"]
    );
    assert_eq!(filter.skipped().len(), 1);
    assert_eq!(filter.skipped()[0].name, "/rig/joint_states");
    assert_eq!(filter.skipped()[0].type_name, "sensor_msgs/msg/JointState");
    assert_eq!(filter.skipped()[0].message_count, 1001);
    let kept: Vec<RawMessage> = bag
        .filtered_messages(&filter)
        .collect::<Result<_, _>>()
        .expect("clean bag");
    assert_eq!(kept.len(), 1001 + 1001 + 201);
    assert!(kept.iter().all(|m| filter.accepts(m)));
    assert!(kept.iter().all(|m| &*m.topic != "/rig/joint_states"));
}

#[test]
fn not_a_bag_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let err = Bag::open(dir.path()).expect_err("empty dir");
    assert!(err.to_string().contains("not a bag"), "{err}");
    let file = dir.path().join("notes.txt");
    std::fs::write(&file, "hello").expect("write");
    let err = Bag::open(&file).expect_err("text file");
    assert!(err.to_string().contains("notes.txt"), "{err}");
    let err = Bag::open(dir.path().join("missing.mcap")).expect_err("missing");
    assert!(err.to_string().contains("missing.mcap"), "{err}");
}

#[test]
fn file_and_message_compressed_bags_read_like_the_plain_one() {
    let (_, plain) = read_clean("steady.mcap");
    // File mode: the whole .mcap.zstd decompressed (to a scratch directory).
    let (bag, messages) = read_clean("steady_zstd_file");
    let meta = bag.metadata().expect("metadata.yaml");
    assert_eq!(meta.compression_mode, "file");
    assert_eq!(
        messages, plain,
        "file-compressed bag differs from steady.mcap"
    );
    assert_eq!(
        bag.topic("/rig/shaft_speed").map(|t| t.message_count),
        Some(3001)
    );
    // Message mode (sqlite3): each payload decompressed; the first 20 s of the
    // same run (same seed).
    let (bag, messages) = read_clean("steady_zstd_message");
    assert_eq!(
        bag.metadata().expect("metadata").compression_mode,
        "message"
    );
    assert_eq!(messages.len(), 1001 + 201);
    let first_20_s: Vec<(i64, f64)> = values(&plain, "/rig/shaft_speed")
        .into_iter()
        .take(1001)
        .collect();
    let speed = values(&messages, "/rig/shaft_speed");
    assert_eq!(speed.len(), 1001);
    // Same times; values from the same seeded noise sequence.
    assert_eq!(
        speed.iter().map(|v| v.0).collect::<Vec<_>>(),
        first_20_s.iter().map(|v| v.0).collect::<Vec<_>>()
    );
    assert_eq!(speed, first_20_s);
}

#[test]
fn truncated_compressed_file_keeps_what_decompressed_and_names_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bag_dir = dir.path().join("cut");
    std::fs::create_dir(&bag_dir).expect("dir");
    let src = data("steady_zstd_file");
    std::fs::copy(src.join("metadata.yaml"), bag_dir.join("metadata.yaml")).expect("copy");
    let bytes = std::fs::read(src.join("steady_zstd_file.mcap.zstd")).expect("read");
    std::fs::write(
        bag_dir.join("steady_zstd_file.mcap.zstd"),
        &bytes[..bytes.len() * 4 / 5],
    )
    .expect("write");
    let (_, plain) = read_clean("steady.mcap");
    let bag = Bag::open(&bag_dir).expect("a damaged file still opens");
    let (messages, error) = bag.read_all();
    let error = error.expect("an error for the cut file");
    let text = error.to_string();
    assert!(text.contains("steady_zstd_file.mcap.zstd"), "{text}");
    assert!(text.contains("zstd"), "{text}");
    // 80 % of the compressed bytes hold the first 128 KiB block of the
    // 216 KB MCAP: some messages, all of them the first ones.
    assert!(
        !messages.is_empty() && messages.len() < plain.len(),
        "{}",
        messages.len()
    );
    assert_eq!(messages, plain[..messages.len()].to_vec());
}
