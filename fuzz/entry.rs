//! The entry functions of the fuzz targets, one per parser of outside input: each
//! takes the raw bytes of one input and feeds them to the library exactly as the
//! node, `replay` and the CLI would, then checks what must hold whatever the bytes
//! (no panic; CDR that decodes encodes back to itself; a bag's errors come after its
//! messages).
//!
//! One file, included with `#[path]` into every target under `fuzz/fuzz_targets/`
//! (cargo-fuzz, libFuzzer) and into the corpus test `tests/bags/fuzz_corpus.rs`
//! (stable `cargo test`), so the committed corpora run through the same code the
//! fuzzer ran. It uses the library's public API only. [`TARGETS`] names every
//! target and its function; the target name is the directory of its corpus
//! (`fuzz/corpus/<name>/`) and of its findings (`fuzz/artifacts/<name>/`).
//! Decision record: `docs/decisions/test-0001-fuzzing.md`.

#![allow(dead_code)] // each fuzz target uses one function of this file

use std::path::Path;
use std::sync::{Mutex, OnceLock};

use geared_rotor_monitor::analysis::calibrate::{
    calibration_from_yaml, get_value, parameter_from_arg, set_value, targets_from_csv,
};
use geared_rotor_monitor::bag::{cdr, metadata, Bag, TypeFilter};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::monitor::Engine;
use geared_rotor_monitor::msgs::{
    Clock, Float32, Float64, Header, JointState, RosMessage, Time, WrenchStamped,
};
use geared_rotor_monitor::params::args::{expand_name, RosArgs};
use geared_rotor_monitor::params::{
    parse_params_text, LoadTopicType, MonitorParams, Origin, SpeedTopicType, SpeedUnit,
};
use geared_rotor_monitor::session::{input, EnginePort, InputKind, InputMsg, MonitorPort};

/// An entry function: one input's bytes.
pub type Entry = fn(&[u8]);

/// Every target: its name (the corpus directory) and its entry function.
pub const TARGETS: &[(&str, Entry)] = &[
    ("cdr_float64", cdr_float64),
    ("cdr_joint_state", cdr_joint_state),
    ("cdr_wrench_stamped", cdr_wrench_stamped),
    ("cdr_header", cdr_header),
    ("bag_mcap", bag_mcap),
    ("bag_sqlite", bag_sqlite),
    ("bag_metadata", bag_metadata),
    ("model_file", model_file),
    ("params_file", params_file),
    ("ros_args", ros_args),
    ("calibration_yaml", calibration_yaml),
    ("calibration_csv", calibration_csv),
    ("engine", engine),
];

/// The bundled machine model: the engine target's machine and the calibration
/// target's parameter paths.
const RIG_YAML: &str = include_str!("../config/double_helical_rig.yaml");
/// The shipped parameters: the engine target's settings.
const PARAMS_YAML: &str = include_str!("../config/monitor.params.yaml");
/// The node name the params targets select blocks for.
const NODE_FQN: &str = "/geared_rotor_monitor";
/// Receipt time given to messages without a header stamp.
const RECEIPT_NS: i64 = 1_700_000_000_000_000_000;

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

// ---------------------------------------------------------------------------
// CDR payloads (what a DDS participant sends, what a bag records)
// ---------------------------------------------------------------------------

/// Decodes `data` as `T`; when it decodes, the value must encode, decode back and
/// encode to the same bytes (compared as bytes: NaN != NaN).
fn cdr_round_trip<T: RosMessage>(data: &[u8]) -> Option<T> {
    let value: T = cdr::decode(data).ok()?;
    let once = cdr::encode(&value).expect("a decoded value encodes");
    let again: T = cdr::decode(&once).expect("an encoded value decodes");
    let twice = cdr::encode(&again).expect("a decoded value encodes");
    assert_eq!(
        once,
        twice,
        "{}: encode(decode(encode(v))) differs",
        T::ros_type()
    );
    Some(value)
}

/// The node's params with both inputs of the given types.
fn params_with(speed: SpeedTopicType, load: LoadTopicType) -> MonitorParams {
    MonitorParams {
        speed_topic_type: speed,
        load_topic_type: load,
        ..MonitorParams::default()
    }
}

/// A payload as the session decodes a recorded input of `kind`, and the sample it
/// gives.
fn session_decode(kind: InputKind, params: &MonitorParams, data: &[u8]) {
    if let Ok(msg) = InputMsg::decode_cdr(kind, params, data) {
        let _ = msg.stamp_ns(RECEIPT_NS);
        assert_eq!(msg.kind(), kind);
    }
}

/// `std_msgs/msg/Float64` (speed or load) and `std_msgs/msg/Float32` (a bag's
/// vibration topic).
pub fn cdr_float64(data: &[u8]) {
    if let Some(m) = cdr_round_trip::<Float64>(data) {
        for unit in [SpeedUnit::Rpm, SpeedUnit::RadPerS, SpeedUnit::Hz] {
            let _ = input::speed_from_float64(&m, unit, RECEIPT_NS);
        }
        let _ = input::load_from_float64(&m, RECEIPT_NS);
    }
    let _ = cdr_round_trip::<Float32>(data);
    let p = params_with(SpeedTopicType::Float64, LoadTopicType::Float64);
    session_decode(InputKind::Speed, &p, data);
    session_decode(InputKind::Load, &p, data);
}

/// `sensor_msgs/msg/JointState` as speed (velocity) and load (effort) of a joint:
/// the default `input_shaft` and the first name in the message.
pub fn cdr_joint_state(data: &[u8]) {
    if let Some(m) = cdr_round_trip::<JointState>(data) {
        let first = m.name.first().cloned().unwrap_or_default();
        for joint in ["input_shaft", first.as_str()] {
            let _ = input::speed_from_joint_state(&m, joint, RECEIPT_NS);
            let _ = input::load_from_joint_state(&m, joint, RECEIPT_NS);
        }
    }
    let p = params_with(SpeedTopicType::JointState, LoadTopicType::JointState);
    session_decode(InputKind::Speed, &p, data);
    session_decode(InputKind::Load, &p, data);
}

/// `geometry_msgs/msg/WrenchStamped` as load (`wrench.torque.z`).
pub fn cdr_wrench_stamped(data: &[u8]) {
    if let Some(m) = cdr_round_trip::<WrenchStamped>(data) {
        let _ = input::load_from_wrench(&m, RECEIPT_NS);
    }
    let p = params_with(SpeedTopicType::Float64, LoadTopicType::WrenchStamped);
    session_decode(InputKind::Load, &p, data);
}

/// The headers: `std_msgs/msg/Header`, `builtin_interfaces/msg/Time` and
/// `rosgraph_msgs/msg/Clock` (the node's `/clock` with `use_sim_time`).
pub fn cdr_header(data: &[u8]) {
    if let Some(h) = cdr_round_trip::<Header>(data) {
        let _ = input::stamp_or(&h, RECEIPT_NS);
    }
    if let Some(t) = cdr_round_trip::<Time>(data) {
        let ns = t.to_nanos();
        if t.nanosec < 1_000_000_000 {
            assert_eq!(Time::from_nanos(ns), t, "Time round trip through ns");
        }
    }
    if let Some(c) = cdr_round_trip::<Clock>(data) {
        let _ = c.clock.to_nanos();
    }
}

// ---------------------------------------------------------------------------
// Bags
// ---------------------------------------------------------------------------

/// The message types the session reads from a bag.
const KNOWN_TYPES: [&str; 5] = [
    "std_msgs/msg/Float64",
    "std_msgs/msg/Float32",
    "sensor_msgs/msg/JointState",
    "geometry_msgs/msg/WrenchStamped",
    "rosgraph_msgs/msg/Clock",
];

/// Opens a bag, lists it and reads every message, decoding each payload as its
/// type says; a bag's errors must come after all its messages.
fn read_bag(path: &Path) {
    let Ok(bag) = Bag::open(path) else {
        return;
    };
    let filter = TypeFilter::new(bag.topics(), KNOWN_TYPES);
    let _ = filter.kept_topics();
    let joints = params_with(SpeedTopicType::JointState, LoadTopicType::WrenchStamped);
    let floats = params_with(SpeedTopicType::Float64, LoadTopicType::Float64);
    let mut failed = false;
    for item in bag.messages() {
        match item {
            Ok(m) => {
                assert!(!failed, "a message after an error");
                match &*m.type_name {
                    "sensor_msgs/msg/JointState" => {
                        session_decode(InputKind::Speed, &joints, &m.data)
                    }
                    "geometry_msgs/msg/WrenchStamped" => {
                        session_decode(InputKind::Load, &joints, &m.data)
                    }
                    _ => session_decode(InputKind::Speed, &floats, &m.data),
                }
            }
            Err(e) => {
                failed = true;
                let _ = e.to_string();
            }
        }
    }
}

/// A fresh directory for one input's files (the temporary directory of the
/// environment: `TMPDIR=/dev/shm` keeps the fuzzer off the disk).
fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("grm-fuzz")
        .tempdir()
        .expect("a temporary directory")
}

/// One MCAP file (`.mcap`): summary, streaming and whole-file reading.
pub fn bag_mcap(data: &[u8]) {
    let dir = scratch();
    let path = dir.path().join("fuzz.mcap");
    std::fs::write(&path, data).expect("write the input");
    read_bag(&path);
}

/// One sqlite3 file (`.db3`).
pub fn bag_sqlite(data: &[u8]) {
    let dir = scratch();
    let path = dir.path().join("fuzz.db3");
    std::fs::write(&path, data).expect("write the input");
    read_bag(&path);
}

/// Small valid storage files a fuzzed `metadata.yaml` may list.
const BAG_FILES: [(&str, &[u8]); 3] = [
    ("small_0.mcap", include_bytes!("data/small_0.mcap")),
    ("small_0.db3", include_bytes!("data/small_0.db3")),
    (
        "small_0.mcap.zstd",
        include_bytes!("data/small_0.mcap.zstd"),
    ),
];

/// `metadata.yaml`: parsed alone, then as the metadata of a bag directory that
/// holds the small storage files of [`BAG_FILES`].
pub fn bag_metadata(data: &[u8]) {
    let Some(yaml) = text(data) else {
        return;
    };
    if metadata::parse_metadata(Path::new("metadata.yaml"), yaml).is_err() {
        return;
    }
    let dir = scratch();
    std::fs::write(dir.path().join("metadata.yaml"), yaml).expect("write the input");
    for (name, bytes) in BAG_FILES {
        std::fs::write(dir.path().join(name), bytes).expect("write a storage file");
    }
    read_bag(dir.path());
}

// ---------------------------------------------------------------------------
// Machine files, params files, command lines, calibration targets
// ---------------------------------------------------------------------------

/// A machine file: YAML → validated [`Model`] → assembled [`System`].
pub fn model_file(data: &[u8]) {
    let Some(yaml) = text(data) else {
        return;
    };
    let Ok(model) = Model::from_yaml_str(yaml, Path::new("fuzz.yaml")) else {
        return;
    };
    let _ = model.dof_count();
    let _ = System::new(&model);
}

/// A ROS 2 params file as `--params-file` reads it, applied to the monitor's
/// parameters and validated, for the default node name and a namespaced one.
pub fn params_file(data: &[u8]) {
    let Some(yaml) = text(data) else {
        return;
    };
    let file = Path::new("fuzz.params.yaml");
    for fqn in [NODE_FQN, "/rig/left/geared_rotor_monitor"] {
        let Ok(values) = parse_params_text(file, yaml, fqn) else {
            return;
        };
        let mut params = MonitorParams::default();
        let origin = Origin::File(file.to_path_buf());
        for (key, value) in &values {
            let _ = value.as_text();
            let _ = params.set(&origin, key, value);
        }
        if params.validate().is_ok() {
            let _ = params.engine_config().validate();
        }
    }
}

/// A command line (arguments separated by NUL bytes) through `--ros-args` parsing,
/// node identity, topic remapping and the `-p` overrides.
pub fn ros_args(data: &[u8]) {
    let argv: Vec<String> = data
        .split(|b| *b == 0)
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect();
    let Ok(args) = RosArgs::parse(&argv) else {
        return;
    };
    let (name, namespace) = args.node_identity("geared_rotor_monitor");
    for topic in [
        "rig/shaft_speed",
        "/rig/mesh_load",
        "~/critical_speed_margins",
    ] {
        let _ = args.resolve_topic(topic, &name, &namespace);
        let _ = expand_name(topic, &name, &namespace);
    }
    let mut params = MonitorParams::default();
    for (key, value) in &args.params {
        let _ = params.set(&Origin::CommandLine, key, value);
    }
    let _ = params.validate();
}

/// The bundled machine file as a value tree (parameter paths are looked up in it).
fn rig_tree() -> &'static geared_rotor_monitor::yaml::Value {
    static TREE: OnceLock<geared_rotor_monitor::yaml::Value> = OnceLock::new();
    TREE.get_or_init(|| geared_rotor_monitor::yaml::from_str(RIG_YAML).expect("the rig parses"))
}

/// A calibration targets file (YAML), and its parameter paths looked up and
/// written in the bundled machine file.
pub fn calibration_yaml(data: &[u8]) {
    let Some(yaml) = text(data) else {
        return;
    };
    let file = Path::new("fuzz.targets.yaml");
    let Ok(cal) = calibration_from_yaml(yaml, file, Some((3000.0, 600.0))) else {
        return;
    };
    for p in &cal.parameters {
        for path in std::iter::once(&p.path).chain(&p.also) {
            if let Ok(v) = get_value(rig_tree(), path) {
                let mut tree = rig_tree().clone();
                set_value(&mut tree, path, v * 1.01).expect("a path that reads also writes");
            }
        }
    }
}

/// A calibration targets CSV (tap-test frequencies, resonances), and each line as
/// a `--param PATH=LO..HI` argument.
pub fn calibration_csv(data: &[u8]) {
    let Some(csv) = text(data) else {
        return;
    };
    let _ = targets_from_csv(csv, Path::new("fuzz.csv"), (0.0, 0.0));
    for line in csv.lines().take(64) {
        let _ = parameter_from_arg(line);
    }
}

// ---------------------------------------------------------------------------
// The monitor engine
// ---------------------------------------------------------------------------

/// Most events one engine input decodes to.
pub const ENGINE_MAX_EVENTS: usize = 256;
/// An engine input ends after the event that ran this many critical-speed
/// searches. The engine bounds searches by stamp time (one per
/// `min_search_interval_s`), and an input spans as much stamp time as it likes:
/// without this, the time per input would be the number of searches it asks for
/// (≈ 0.1 s each in a release build), not a property of any one call.
pub const ENGINE_MAX_SEARCHES: u64 = 1;
/// An engine input ends after the event that ran this many modal solves, for the
/// same reason: the engine bounds solves by stamp time (one per
/// `min_solve_interval_s`), and 256 events a second apart are 256 solves.
pub const ENGINE_MAX_SOLVES: u64 = 32;

/// The engine of the bundled rig with the shipped parameters, built once per
/// process (as the node's lives for hours) and prewarmed at the rated load; every
/// input continues it.
fn engine_port() -> &'static Mutex<EnginePort> {
    static PORT: OnceLock<Mutex<EnginePort>> = OnceLock::new();
    PORT.get_or_init(|| {
        let model =
            Model::from_yaml_str(RIG_YAML, Path::new("double_helical_rig.yaml")).expect("rig");
        let system = System::new(&model).expect("the rig assembles");
        let mut params = MonitorParams::default();
        let file = Path::new("monitor.params.yaml");
        let origin = Origin::File(file.to_path_buf());
        for (key, value) in parse_params_text(file, PARAMS_YAML, NODE_FQN).expect("params") {
            params
                .set(&origin, &key, &value)
                .expect("a shipped parameter");
        }
        params.validate().expect("the shipped parameters are valid");
        let engine = Engine::new(system, params.engine_config()).expect("the engine");
        let mut port = EnginePort::new(engine);
        port.set_margins_rate_hz(params.margins_rate_hz);
        port.prewarm(&[600.0]);
        Mutex::new(port)
    })
}

/// Builds the engine now (the corpus test keeps it out of the timed calls).
pub fn engine_warm_up() {
    let _ = engine_port();
}

/// Reads bytes off the front of an input; zeros once it is used up.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        let n = N.min(self.0.len());
        out[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        out
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
}

/// Values that are not numbers a sensor sends.
const ODD_VALUES: [f64; 12] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -1.0,
    0.0,
    -0.0,
    f64::MIN_POSITIVE,
    5e-324,
    1e5,
    1e6,
    1e300,
    f64::MAX,
];

/// The engine fed a sample sequence decoded from `data`, event by event (at most
/// [`ENGINE_MAX_EVENTS`], and up to the event that ran the
/// [`ENGINE_MAX_SEARCHES`]th critical-speed search or the [`ENGINE_MAX_SOLVES`]th
/// modal solve). An event is one op byte and its operands:
/// - bits 0–1, what: speed sample, load sample, tick, or a diagnostics read;
/// - bits 2–3, when: + u16 ms, + u32 ms, − u32 ms (a jump back), or an absolute i64
///   stamp in ns;
/// - bits 4–5, value: a u16 spread over the plausible range (0–12 000 rpm,
///   0–2 000 N·m), the bits of an f64, one of [`ODD_VALUES`] (a u8 index), or the
///   last value of that input plus an i8 step (rpm or N·m).
///
/// Every input starts at the same stamp, so the engine sees a bag loop (a jump back
/// in time) between inputs.
pub fn engine(data: &[u8]) {
    let mut port = engine_port()
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut bytes = Bytes(data);
    let mut stamp: i64 = RECEIPT_NS;
    let (mut speed, mut load) = (3000.0_f64, 600.0_f64);
    let work = |port: &EnginePort| {
        let c = port.engine().counters();
        (c.critical_searches, c.solves)
    };
    let before = work(&port);
    for _ in 0..ENGINE_MAX_EVENTS {
        let now = work(&port);
        if bytes.0.is_empty()
            || now.0 - before.0 >= ENGINE_MAX_SEARCHES
            || now.1 - before.1 >= ENGINE_MAX_SOLVES
        {
            break;
        }
        let op = bytes.u8();
        stamp = match (op >> 2) & 3 {
            0 => stamp.saturating_add(i64::from(bytes.u16()) * 1_000_000),
            1 => stamp.saturating_add(i64::from(bytes.u32()) * 1_000_000),
            2 => stamp.saturating_sub(i64::from(bytes.u32()) * 1_000_000),
            _ => bytes.i64(),
        };
        let what = op & 3;
        let last = if what == 1 { load } else { speed };
        let range = if what == 1 { 2000.0 } else { 12_000.0 };
        let value = match (op >> 4) & 3 {
            0 => f64::from(bytes.u16()) / f64::from(u16::MAX) * range,
            1 => bytes.f64(),
            2 => ODD_VALUES[usize::from(bytes.u8()) % ODD_VALUES.len()],
            _ => last + f64::from(bytes.u8() as i8),
        };
        let out = match what {
            0 => {
                speed = value;
                port.on_speed(stamp, value)
            }
            1 => {
                load = value;
                port.on_load(stamp, value)
            }
            2 => port.on_tick(stamp),
            _ => {
                let status = port.diagnostics();
                assert!(status.values.iter().all(|(k, _)| !k.is_empty()));
                let _ = port.closest_approaches();
                continue;
            }
        };
        // What the node would publish: each message encodes.
        if let Some(m) = &out.modal_state {
            cdr::encode(m).expect("modal_state encodes");
        }
        if let Some(m) = &out.margins {
            cdr::encode(m).expect("margins encode");
        }
        if let Some(a) = &out.alerts {
            cdr::encode(a).expect("alerts encode");
        }
    }
}
