//! Writing MCAP bags: our writer read back by our reader (values, QoS,
//! metadata), the rosbag2 layout checked record by record with the mcap
//! crate, the schema text format, and a read-back by the Python `rosbags`
//! library (tests/py/read_our_bag.py).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use geared_rotor_monitor::bag::metadata::read_metadata;
use geared_rotor_monitor::bag::qos::parse_offered_qos_str;
use geared_rotor_monitor::bag::schema::{full_schema_text, DEFINITION_SEPARATOR};
use geared_rotor_monitor::bag::{cdr, Bag, BagWriter, QosProfile};
use geared_rotor_monitor::yaml::{self, Value};
use serde::{Deserialize, Serialize};

const T0_NS: i64 = 1_750_000_000_123_456_789;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Float64 {
    data: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Mode {
    index: u32,
    frequency_hz: f64,
    damped_frequency_hz: f64,
    damping_ratio: f64,
    log_dec: f64,
    overdamped: bool,
    whirl: String,
    forward_fraction: f64,
    kind: String,
    lateral_energy: f64,
    axial_energy: f64,
    torsional_energy: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct ModalState {
    header: Header,
    speed_rpm: f64,
    load_nm: f64,
    mesh_stiffness_n_per_m: Vec<f64>,
    solve_ok: bool,
    solve_count: u32,
    modes: Vec<Mode>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct KeyValue {
    key: String,
    value: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct DiagnosticStatus {
    level: u8,
    name: String,
    message: String,
    hardware_id: String,
    values: Vec<KeyValue>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct DiagnosticArray {
    header: Header,
    status: Vec<DiagnosticStatus>,
}

fn stamp(t_ns: i64) -> Header {
    Header {
        stamp: Time {
            sec: (t_ns / 1_000_000_000) as i32,
            nanosec: (t_ns % 1_000_000_000) as u32,
        },
        frame_id: "rig".into(),
    }
}

fn modal_state(k: u32) -> ModalState {
    let t = T0_NS + i64::from(k) * 500_000_000;
    ModalState {
        header: stamp(t),
        speed_rpm: 2000.0 + 10.0 * f64::from(k),
        load_nm: 600.0,
        mesh_stiffness_n_per_m: vec![4.5e8, 4.6e8],
        solve_ok: k != 3,
        solve_count: k + 1,
        modes: (0..3)
            .map(|i| Mode {
                index: i,
                frequency_hz: 100.0 * f64::from(i + 1) + f64::from(k),
                damped_frequency_hz: 99.0 * f64::from(i + 1),
                damping_ratio: 0.02,
                log_dec: 0.125_7,
                overdamped: false,
                whirl: if i == 1 { "backward" } else { "forward" }.into(),
                forward_fraction: 0.9,
                kind: "lateral".into(),
                lateral_energy: 0.8,
                axial_energy: 0.05,
                torsional_energy: 0.15,
            })
            .collect(),
    }
}

fn diagnostics(k: u32) -> DiagnosticArray {
    DiagnosticArray {
        header: stamp(T0_NS + i64::from(k) * 1_000_000_000),
        status: vec![DiagnosticStatus {
            level: (k % 3) as u8,
            name: "geared_rotor_monitor: margins".into(),
            message: format!("margin {k}"),
            hardware_id: "rig_1".into(),
            values: vec![KeyValue {
                key: "speed_margin_percent".into(),
                value: format!("{:.1}", 12.5 - f64::from(k)),
            }],
        }],
    }
}

const SPEEDS_RPM: [f64; 6] = [2000.0, 2010.5, f64::NAN, f64::INFINITY, -1.0, 4600.0];

/// Writes the round-trip bag directory `<parent>/roundtrip`.
fn write_bag(parent: &Path) -> PathBuf {
    let dir = parent.join("roundtrip");
    let mut w = BagWriter::create_dir(&dir).expect("create bag dir");
    let speed = w
        .add_topic(
            "/rig/shaft_speed",
            "std_msgs/msg/Float64",
            &[QosProfile::best_effort(5)],
        )
        .expect("speed topic");
    let modal = w
        .add_topic(
            "/geared_rotor_monitor/modal_state",
            "geared_rotor_monitor_msgs/msg/ModalState",
            &[QosProfile::reliable_transient_local(1)],
        )
        .expect("modal topic");
    let diag = w
        .add_topic(
            "/diagnostics",
            "diagnostic_msgs/DiagnosticArray",
            &[QosProfile::reliable_volatile(10)],
        )
        .expect("diagnostics topic");
    for (k, rpm) in SPEEDS_RPM.iter().enumerate() {
        w.write(
            speed,
            T0_NS + k as i64 * 20_000_000,
            &Float64 { data: *rpm },
        )
        .expect("speed");
    }
    for k in 0..4 {
        w.write(modal, T0_NS + i64::from(k) * 500_000_000, &modal_state(k))
            .expect("modal");
    }
    for k in 0..2 {
        w.write(diag, T0_NS + i64::from(k) * 1_000_000_000, &diagnostics(k))
            .expect("diag");
    }
    let summary = w.finish().expect("finish");
    assert_eq!(summary.message_count, 12);
    assert_eq!(summary.starting_time_ns, T0_NS);
    assert_eq!(summary.duration_ns, 1_500_000_000);
    assert_eq!(summary.mcap_path, dir.join("roundtrip_0.mcap"));
    assert_eq!(summary.metadata_path, Some(dir.join("metadata.yaml")));
    dir
}

#[test]
fn our_bag_reads_back_with_our_reader() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = write_bag(tmp.path());
    let bag = Bag::open(&dir).expect("open");
    assert_eq!(bag.topics().len(), 3);
    let modal_topic = bag
        .topic("/geared_rotor_monitor/modal_state")
        .expect("modal");
    assert_eq!(
        modal_topic.type_name,
        "geared_rotor_monitor_msgs/msg/ModalState"
    );
    assert_eq!(modal_topic.message_count, 4);
    assert_eq!(
        modal_topic.offered_qos,
        [QosProfile::reliable_transient_local(1)]
    );
    assert_eq!(
        bag.topic("/diagnostics").map(|t| t.type_name.as_str()),
        Some("diagnostic_msgs/msg/DiagnosticArray")
    );

    let (messages, error) = bag.read_all();
    assert!(error.is_none(), "{error:?}");
    assert_eq!(messages.len(), 12);
    assert!(messages
        .windows(2)
        .all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    let speeds: Vec<f64> = messages
        .iter()
        .filter(|m| &*m.topic == "/rig/shaft_speed")
        .map(|m| cdr::decode::<Float64>(&m.data).expect("Float64").data)
        .collect();
    assert_eq!(speeds.len(), SPEEDS_RPM.len());
    for (got, want) in speeds.iter().zip(SPEEDS_RPM) {
        assert_eq!(got.to_bits(), want.to_bits());
    }
    let modal: Vec<ModalState> = messages
        .iter()
        .filter(|m| &*m.topic == "/geared_rotor_monitor/modal_state")
        .map(|m| cdr::decode(&m.data).expect("ModalState"))
        .collect();
    assert_eq!(modal, (0..4).map(modal_state).collect::<Vec<_>>());
    let diag: Vec<DiagnosticArray> = messages
        .iter()
        .filter(|m| &*m.topic == "/diagnostics")
        .map(|m| cdr::decode(&m.data).expect("DiagnosticArray"))
        .collect();
    assert_eq!(diag, vec![diagnostics(0), diagnostics(1)]);

    // metadata.yaml v9 with the same QoS as the channels.
    let meta = read_metadata(&dir).expect("metadata.yaml");
    assert_eq!(meta.version, 9);
    assert_eq!(meta.storage_identifier, "mcap");
    assert_eq!(meta.relative_file_paths, ["roundtrip_0.mcap"]);
    assert_eq!(meta.message_count, 12);
    assert_eq!(meta.starting_time_ns, T0_NS);
    assert_eq!(meta.duration_ns, 1_500_000_000);
    assert_eq!(meta.files.len(), 1);
    assert_eq!(meta.files[0].message_count, 12);
    for t in &meta.topics {
        let topic = bag.topic(&t.name).expect("topic in bag");
        assert_eq!(t.offered_qos, topic.offered_qos, "{}", t.name);
        assert_eq!(t.message_count, topic.message_count);
    }
}

#[test]
fn written_mcap_has_the_rosbag2_layout() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = write_bag(tmp.path());
    let bytes = std::fs::read(dir.join("roundtrip_0.mcap")).expect("mcap");
    let mut profile = None;
    let mut library = None;
    let mut schemas = BTreeMap::new();
    let mut channels = Vec::new();
    let mut rosbag2_metadata = None;
    for record in mcap::read::LinearReader::new(&bytes).expect("linear reader") {
        match record.expect("record") {
            mcap::records::Record::Header(h) => {
                profile = Some(h.profile);
                library = Some(h.library);
            }
            mcap::records::Record::Schema { header, data } => {
                schemas.insert(header.id, (header.name, header.encoding, data.into_owned()));
            }
            mcap::records::Record::Channel(c) => channels.push(c),
            mcap::records::Record::Metadata(m) if m.name == "rosbag2" => {
                rosbag2_metadata = m.metadata.get("serialized_metadata").cloned();
            }
            _ => {}
        }
    }
    assert_eq!(profile.as_deref(), Some("ros2"));
    assert!(library
        .unwrap_or_default()
        .starts_with("geared_rotor_monitor-"));
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has summary");
    assert_eq!(summary.stats.as_ref().map(|s| s.message_count), Some(12));
    assert!(!summary.chunk_indexes.is_empty());
    assert_eq!(summary.metadata_indexes.len(), 1);

    let (name, encoding, data) = schemas
        .values()
        .find(|s| s.0.ends_with("ModalState"))
        .expect("schema");
    assert_eq!(name, "geared_rotor_monitor_msgs/msg/ModalState");
    assert_eq!(encoding, "ros2msg");
    assert_eq!(
        std::str::from_utf8(data).expect("utf8"),
        full_schema_text("geared_rotor_monitor_msgs/msg/ModalState").expect("schema text")
    );
    let meta = read_metadata(&dir).expect("metadata.yaml");
    for c in channels.iter().filter(|c| c.topic.starts_with('/')) {
        assert_eq!(c.message_encoding, "cdr");
        let qos_text = c
            .metadata
            .get("offered_qos_profiles")
            .expect("QoS metadata");
        let channel_qos = parse_offered_qos_str(qos_text).expect("QoS YAML");
        let meta_topic = meta
            .topics
            .iter()
            .find(|t| t.name == c.topic)
            .expect("topic");
        assert_eq!(channel_qos, meta_topic.offered_qos, "{}", c.topic);
        assert!(qos_text.contains("history: keep_last"), "{qos_text}");
    }
    // serialized_metadata is metadata.yaml without its top key.
    let serialized = rosbag2_metadata.expect("rosbag2 metadata record");
    let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).expect("yaml");
    let inner: Value = yaml::from_str(&serialized).expect("yaml");
    let outer: Value = yaml::from_str(&yaml).expect("yaml");
    assert_eq!(outer.get("rosbag2_bagfile_information"), Some(&inner));
}

#[test]
fn diagnostic_array_schema_text() {
    let text = full_schema_text("diagnostic_msgs/msg/DiagnosticArray").expect("schema");
    let sections: Vec<&str> = text.split(&format!("{DEFINITION_SEPARATOR}\n")).collect();
    assert_eq!(sections.len(), 5, "{text}");
    assert!(sections[0].contains("std_msgs/Header header"));
    assert!(sections[0].contains("DiagnosticStatus[] status"));
    let headers: Vec<&str> = sections[1..]
        .iter()
        .map(|s| s.lines().next().unwrap_or(""))
        .collect();
    assert_eq!(
        headers,
        [
            "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time",
            "MSG: diagnostic_msgs/DiagnosticStatus",
            "MSG: diagnostic_msgs/KeyValue",
        ]
    );
    assert!(sections[3].contains("byte WARN=1"));
    assert!(sections[3].contains("KeyValue[] values"));
    assert!(sections[4].contains("string key"));
    // The separator is exactly 80 '=' on its own line.
    assert_eq!(DEFINITION_SEPARATOR.len(), 80);
    assert!(DEFINITION_SEPARATOR.chars().all(|c| c == '='));
    assert_eq!(text.matches(DEFINITION_SEPARATOR).count(), 4);
}

use crate::common::python;

#[test]
fn rosbags_reads_our_bag() {
    let python = python();
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = write_bag(tmp.path());
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/py/read_our_bag.py");
    let output = Command::new(&python)
        .arg(&script)
        .arg(&dir)
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", python.display()));
    assert!(
        output.status.success(),
        "rosbags read-back failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let seen: serde_json::Value =
        serde_json::from_slice(&output.stdout).expect("JSON from the script");

    // Every topic kept (QoS in metadata.yaml matches the channels), with counts and QoS.
    let topics = &seen["topics"];
    assert_eq!(topics.as_object().map(|o| o.len()), Some(3), "{topics}");
    assert_eq!(topics["/rig/shaft_speed"]["count"], 6);
    assert_eq!(
        topics["/rig/shaft_speed"]["qos"][0]["reliability"],
        "BEST_EFFORT"
    );
    assert_eq!(topics["/rig/shaft_speed"]["qos"][0]["depth"], 5);
    let modal = &topics["/geared_rotor_monitor/modal_state"];
    assert_eq!(modal["type"], "geared_rotor_monitor_msgs/msg/ModalState");
    assert_eq!(modal["encoding"], "MSG");
    assert_eq!(modal["count"], 4);
    assert_eq!(modal["qos"][0]["durability"], "TRANSIENT_LOCAL");
    assert_eq!(seen["start_time_ns"], T0_NS);
    // The RIHS01 type hash we record is the one rosbags computes from the
    // definitions in the bag.
    for (topic, t) in topics.as_object().into_iter().flatten() {
        let ours = t["hash_in_bag"].as_str().unwrap_or("");
        assert!(
            ours.starts_with("RIHS01_") && ours.len() == 71,
            "{topic}: {ours}"
        );
        assert_eq!(t["hash_in_bag"], t["hash_by_rosbags"], "{topic}");
    }

    // rosbags parsed our schema text into the same fields as msg/*.msg.
    assert_eq!(
        seen["fields"]["geared_rotor_monitor_msgs/msg/ModalState"],
        serde_json::json!([
            "header",
            "speed_rpm",
            "load_nm",
            "mesh_stiffness_n_per_m",
            "solve_ok",
            "solve_count",
            "modes"
        ])
    );
    assert_eq!(
        seen["fields"]["geared_rotor_monitor_msgs/msg/Mode"]
            .as_array()
            .map(Vec::len),
        Some(12)
    );

    // Values decoded by rosbags equal what we wrote.
    let speeds = &seen["messages"]["/rig/shaft_speed"];
    assert_eq!(speeds[0]["log_time_ns"], T0_NS);
    assert_eq!(speeds[1]["msg"]["data"], 2010.5);
    assert_eq!(speeds[2]["msg"]["data"], "nan");
    assert_eq!(speeds[3]["msg"]["data"], "inf");
    assert_eq!(speeds[5]["msg"]["data"], 4600.0);
    let m3 = &seen["messages"]["/geared_rotor_monitor/modal_state"][3]["msg"];
    let want = modal_state(3);
    assert_eq!(m3["speed_rpm"], want.speed_rpm);
    assert_eq!(m3["solve_ok"], false);
    assert_eq!(m3["solve_count"], 4);
    assert_eq!(
        m3["mesh_stiffness_n_per_m"],
        serde_json::json!([4.5e8, 4.6e8])
    );
    assert_eq!(m3["header"]["stamp"]["nanosec"], want.header.stamp.nanosec);
    assert_eq!(m3["modes"][1]["whirl"], "backward");
    assert_eq!(m3["modes"][2]["frequency_hz"], want.modes[2].frequency_hz);
    let d1 = &seen["messages"]["/diagnostics"][1]["msg"];
    assert_eq!(d1["status"][0]["level"], 1);
    assert_eq!(d1["status"][0]["values"][0]["key"], "speed_margin_percent");
    assert_eq!(d1["status"][0]["values"][0]["value"], "11.5");
}
