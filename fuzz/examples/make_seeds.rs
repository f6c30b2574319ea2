//! Writes the seed inputs of the fuzz targets: the small storage files the
//! `bag_metadata` target lists (`fuzz/data/`) and one seed directory per target
//! (`<out>/<target>/seed_*`, default `fuzz/seeds`), from the bundled configuration
//! files and from messages, bags and sample sequences made here.
//!
//! Run from `fuzz/`: `cargo run --example make_seeds [-- OUT]` (stable; no fuzzer
//! flags). The fuzzers start from these seeds; the committed corpora
//! (`fuzz/corpus/`) are what `cargo fuzz cmin` kept of the seeds and of what the
//! runs found.

use std::path::{Path, PathBuf};

use geared_rotor_monitor::bag::cdr::{self, ByteOrder};
use geared_rotor_monitor::bag::{BagWriter, QosProfile, WriterOptions};
use geared_rotor_monitor::msgs::{
    Clock, Float32, Float64, Header, JointState, Time, Vector3, Wrench, WrenchStamped,
};

const T0: i64 = 1_700_000_000_000_000_000;
const MS: i64 = 1_000_000;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn put(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::create_dir_all(dir).expect("seed directory");
    std::fs::write(dir.join(name), bytes).expect("write a seed");
}

fn copy(dir: &Path, name: &str, from: &str) {
    let bytes = std::fs::read(root().join(from)).expect("a bundled file");
    put(dir, name, &bytes);
}

fn header(ms: i64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(T0 + ms * MS),
        frame_id: frame.into(),
    }
}

fn joints(ms: i64, speed_rad_s: f64, torque: f64) -> JointState {
    JointState {
        header: header(ms, ""),
        name: vec!["input_shaft".into(), "output_shaft".into()],
        position: vec![],
        velocity: vec![speed_rad_s, speed_rad_s / 2.4],
        effort: vec![torque, torque * 2.4],
    }
}

fn wrench(ms: i64, torque: f64) -> WrenchStamped {
    WrenchStamped {
        header: header(ms, "input_shaft"),
        wrench: Wrench {
            force: Vector3::default(),
            torque: Vector3 {
                x: 0.0,
                y: 0.0,
                z: torque,
            },
        },
    }
}

fn cdr_seeds(out: &Path) {
    let le = |v: &dyn Fn(ByteOrder) -> Vec<u8>| v(ByteOrder::LittleEndian);
    let be = |v: &dyn Fn(ByteOrder) -> Vec<u8>| v(ByteOrder::BigEndian);
    let f64_of = |x: f64| move |o| cdr::encode_with(&Float64 { data: x }, o).expect("encode");
    let dir = out.join("cdr_float64");
    put(&dir, "seed_3000_le", &le(&f64_of(3000.0)));
    put(&dir, "seed_nan_be", &be(&f64_of(f64::NAN)));
    put(
        &dir,
        "seed_f32",
        &cdr::encode(&Float32 { data: 12.5 }).expect("encode"),
    );

    let dir = out.join("cdr_joint_state");
    let js = joints(20, 314.159, 600.0);
    put(
        &dir,
        "seed_le",
        &cdr::encode_with(&js, ByteOrder::LittleEndian).expect("encode"),
    );
    put(
        &dir,
        "seed_be",
        &cdr::encode_with(&js, ByteOrder::BigEndian).expect("encode"),
    );
    let only = JointState {
        header: header(0, "base"),
        name: vec!["input_shaft".into()],
        position: vec![0.5],
        velocity: vec![100.0],
        effort: vec![],
    };
    put(&dir, "seed_no_effort", &cdr::encode(&only).expect("encode"));
    put(
        &dir,
        "seed_empty",
        &cdr::encode(&JointState::default()).expect("encode"),
    );

    let dir = out.join("cdr_wrench_stamped");
    put(
        &dir,
        "seed_le",
        &cdr::encode(&wrench(5, 350.0)).expect("encode"),
    );
    put(
        &dir,
        "seed_be",
        &cdr::encode_with(&wrench(0, -1.0), ByteOrder::BigEndian).expect("encode"),
    );

    let dir = out.join("cdr_header");
    put(
        &dir,
        "seed_header",
        &cdr::encode(&header(7, "input_shaft")).expect("encode"),
    );
    put(
        &dir,
        "seed_time",
        &cdr::encode(&Time { sec: 2, nanosec: 5 }).expect("encode"),
    );
    put(
        &dir,
        "seed_clock_be",
        &cdr::encode_with(
            &Clock {
                clock: Time::from_nanos(T0),
            },
            ByteOrder::BigEndian,
        )
        .expect("encode"),
    );
}

/// A small MCAP bag of the input types the session reads.
fn write_mcap(path: &Path, options: WriterOptions, samples: i64) {
    let _ = std::fs::remove_file(path);
    let mut w = BagWriter::create_file_with_options(path, options).expect("create");
    let qos = [QosProfile::reliable_volatile(10)];
    let speed = w
        .add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &qos)
        .expect("topic");
    let load = w
        .add_topic("/rig/mesh_load", "std_msgs/msg/Float64", &qos)
        .expect("topic");
    let js = w
        .add_topic("/rig/joint_states", "sensor_msgs/msg/JointState", &qos)
        .expect("topic");
    let torque = w
        .add_topic("/rig/torque", "geometry_msgs/msg/WrenchStamped", &qos)
        .expect("topic");
    for k in 0..samples {
        let t = T0 + k * 20 * MS;
        w.write(
            speed,
            t,
            &Float64 {
                data: 3000.0 + k as f64,
            },
        )
        .expect("write");
        if k % 4 == 0 {
            w.write(load, t + MS, &Float64 { data: 600.0 })
                .expect("write");
            w.write(js, t + 2 * MS, &joints(k * 20, 314.0, 600.0))
                .expect("write");
            w.write(torque, t + 3 * MS, &wrench(k * 20, 600.0))
                .expect("write");
        }
    }
    w.finish().expect("finish");
}

/// A rosbag2 sqlite3 file: schema 4 (Jazzy, with `type_description_hash`) or, with
/// `old`, the layout without the `schema` table and QoS column (schema 1).
fn write_db3(path: &Path, old: bool, samples: i64) {
    let _ = std::fs::remove_file(path);
    let conn = rusqlite::Connection::open(path).expect("sqlite");
    conn.execute_batch("PRAGMA page_size = 512;")
        .expect("page size");
    let ddl = if old {
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
         serialization_format TEXT NOT NULL);"
    } else {
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
         INSERT INTO schema VALUES (4, 'jazzy');
         CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
         serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, \
         type_description_hash TEXT NOT NULL);"
    };
    conn.execute_batch(ddl).expect("topics");
    conn.execute_batch(
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
         timestamp INTEGER NOT NULL, data BLOB NOT NULL);
         CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    )
    .expect("messages");
    let topics = [
        (1, "/rig/shaft_speed", "std_msgs/msg/Float64"),
        (2, "/rig/mesh_load", "std_msgs/msg/Float64"),
        (3, "/rig/torque", "geometry_msgs/msg/WrenchStamped"),
    ];
    let qos = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n";
    for (id, name, ty) in topics {
        if old {
            conn.execute(
                "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr')",
                rusqlite::params![id, name, ty],
            )
        } else {
            conn.execute(
                "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', ?4, '')",
                rusqlite::params![id, name, ty, qos],
            )
        }
        .expect("topic row");
    }
    for k in 0..samples {
        let t = T0 + k * 20 * MS;
        let speed = cdr::encode(&Float64 {
            data: 3000.0 + k as f64,
        })
        .expect("encode");
        conn.execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, ?2)",
            rusqlite::params![t, speed],
        )
        .expect("row");
        if k % 4 == 0 {
            let load = cdr::encode(&Float64 { data: 600.0 }).expect("encode");
            let w = cdr::encode(&wrench(k * 20, 600.0)).expect("encode");
            conn.execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (2, ?1, ?2), (3, ?1, ?3)",
                rusqlite::params![t + MS, load, w],
            )
            .expect("row");
        }
    }
    conn.execute_batch("VACUUM;").expect("vacuum");
}

fn bag_seeds(out: &Path, data: &Path) {
    std::fs::create_dir_all(data).expect("data directory");
    let small = |compress| WriterOptions {
        chunk_size_bytes: 1024,
        compress,
    };
    // The storage files the bag_metadata target writes beside its metadata.yaml.
    write_mcap(&data.join("small_0.mcap"), small(true), 24);
    write_db3(&data.join("small_0.db3"), false, 12);
    let mcap = std::fs::read(data.join("small_0.mcap")).expect("read");
    let zstd = zstd::encode_all(mcap.as_slice(), 3).expect("zstd");
    std::fs::write(data.join("small_0.mcap.zstd"), zstd).expect("write");

    let dir = out.join("bag_mcap");
    std::fs::create_dir_all(&dir).expect("seed directory");
    put(&dir, "seed_zstd_chunks.mcap", &mcap);
    write_mcap(&dir.join("seed_plain_chunks.mcap"), small(false), 16);
    write_mcap(
        &dir.join("seed_one_chunk.mcap"),
        WriterOptions {
            chunk_size_bytes: 1 << 20,
            compress: false,
        },
        8,
    );
    // No summary (cut before the footer): topics by a scan, messages read whole.
    let plain = std::fs::read(dir.join("seed_plain_chunks.mcap")).expect("read");
    put(&dir, "seed_truncated.mcap", &plain[..plain.len() * 3 / 5]);

    let dir = out.join("bag_sqlite");
    std::fs::create_dir_all(&dir).expect("seed directory");
    write_db3(&dir.join("seed_v4.db3"), false, 8);
    write_db3(&dir.join("seed_v1.db3"), true, 8);

    let dir = out.join("bag_metadata");
    let source = [
        (
            "seed_jazzy_mcap",
            "tests/data/runup/metadata.yaml",
            "runup.mcap",
            "small_0.mcap",
        ),
        (
            "seed_sqlite3",
            "tests/data/steady_sqlite3/metadata.yaml",
            "steady_sqlite3.db3",
            "small_0.db3",
        ),
        (
            "seed_humble",
            "tests/data/steady_humble/metadata.yaml",
            "steady_humble.db3",
            "small_0.db3",
        ),
        (
            "seed_zstd_file",
            "tests/data/steady_zstd_file/metadata.yaml",
            "steady_zstd_file.mcap.zstd",
            "small_0.mcap.zstd",
        ),
        (
            "seed_zstd_message",
            "tests/data/steady_zstd_message/metadata.yaml",
            "steady_zstd_message.db3",
            "small_0.db3",
        ),
    ];
    for (name, from, file, small_file) in source {
        let text = std::fs::read_to_string(root().join(from)).expect("metadata");
        put(&dir, name, text.replace(file, small_file).as_bytes());
    }
}

fn text_seeds(out: &Path) {
    let dir = out.join("model_file");
    for f in [
        "double_helical_rig.yaml",
        "single_shaft_rotor.yaml",
        "tapered_sleeved_rotor.yaml",
        "double_helical_rig_paper.yaml",
    ] {
        copy(&dir, &format!("seed_{f}"), &format!("config/{f}"));
    }
    copy(
        &dir,
        "seed_supported_rotor.yaml",
        "tests/data/supported_rotor.yaml",
    );

    let dir = out.join("params_file");
    copy(
        &dir,
        "seed_monitor.params.yaml",
        "config/monitor.params.yaml",
    );
    put(
        &dir,
        "seed_namespaced.yaml",
        b"rig:\n  left:\n    geared_rotor_monitor:\n      ros__parameters:\n        modes: 12\n        \
          orders: [\"1x input\", \"mesh 1\"]\n        speed_unit: hz\n        warn_margin_factor: 2.0\n",
    );
    put(
        &dir,
        "seed_wildcards.yaml",
        b"/**/geared_rotor_monitor:\n  ros__parameters:\n    speed_deadband_rpm: 1\n    \
          nested:\n      value: [1, 2, 3]\n/*:\n  ros__parameters:\n    use_sim_time: true\n",
    );

    let dir = out.join("ros_args");
    let lines: [&[&str]; 4] = [
        &[
            "--ros-args",
            "-r",
            "__node:=monitor",
            "-r",
            "__ns:=/rig",
            "-p",
            "modes:=12",
        ],
        &[
            "replay",
            "--ros-args",
            "--params-file",
            "config/monitor.params.yaml",
            "-r",
            "geared_rotor_monitor:shaft_speed:=/rig/speed",
            "--log-level",
            "geared_rotor_monitor:=debug",
            "--",
            "bag",
        ],
        &[
            "--ros-args",
            "-p",
            "orders:=[\"1x input\", \"mesh 1\"]",
            "-p",
            "max_speed_rpm:=1e5",
            "-p",
            "use_sim_time:=true",
            "--disable-rosout-logs",
        ],
        &[
            "--ros-args",
            "-r",
            "~/critical_speed_margins:=margins",
            "--enable-stdout-logs",
        ],
    ];
    for (i, argv) in lines.iter().enumerate() {
        put(&dir, &format!("seed_{i}"), argv.join("\0").as_bytes());
    }

    let dir = out.join("calibration_yaml");
    copy(
        &dir,
        "seed_paper.targets.yaml",
        "config/calibration/double_helical_rig_paper.targets.yaml",
    );
    copy(
        &dir,
        "seed_taptest.yaml",
        "config/calibration/single_shaft_rotor.taptest.yaml",
    );

    let dir = out.join("calibration_csv");
    put(
        &dir,
        "seed_taptest.csv",
        b"name,frequency_hz,kind,whirl,weight\nfirst bending,812.5,lateral,forward,1\n\
          # comment\nsecond,1650,,,0.5\n",
    );
    put(
        &dir,
        "seed_resonances.csv",
        b"critical_order,critical_speed_rpm,damping_ratio,amplitude,speed_rpm,load_nm\n\
          1x input,4120,0.03,1.2e-5,0,600\nmesh 1,,0.02,,0,600\n",
    );
    put(
        &dir,
        "seed_params.csv",
        b"bearings[0].stiffness.x_x=1e7..1e9\nshafts[1].elements[2].outer_diameter_mm=40..80\n",
    );
}

/// One engine event (see `entry::engine`).
fn event(out: &mut Vec<u8>, what: u8, when: u8, value: u8, operands: &[u8]) {
    out.push(what | (when << 2) | (value << 4));
    out.extend_from_slice(operands);
}

fn u16_of(x: f64, range: f64) -> [u8; 2] {
    ((x / range * f64::from(u16::MAX)).round() as u16).to_le_bytes()
}

fn engine_seeds(out: &Path) {
    let dir = out.join("engine");
    // A run-up through the envelope at 600 N·m, 20 ms apart.
    let mut runup = Vec::new();
    let mut ops = 0u16.to_le_bytes().to_vec();
    ops.extend_from_slice(&u16_of(600.0, 2000.0));
    event(&mut runup, 1, 0, 0, &ops);
    for k in 0..200 {
        let mut ops = 20u16.to_le_bytes().to_vec();
        ops.extend_from_slice(&u16_of(2000.0 + 20.0 * f64::from(k), 12_000.0));
        event(&mut runup, 0, 0, 0, &ops);
    }
    put(&dir, "seed_runup", &runup);

    // Load steps at a steady speed, with ticks and diagnostics.
    let mut steps = Vec::new();
    for (k, load) in [0.0, 300.0, 600.0, 900.0, 1500.0].iter().enumerate() {
        let mut ops = 200u16.to_le_bytes().to_vec();
        ops.extend_from_slice(&u16_of(*load, 2000.0));
        event(&mut steps, 1, 0, 0, &ops);
        for _ in 0..10 {
            let mut ops = 50u16.to_le_bytes().to_vec();
            ops.push((k as u8).wrapping_mul(3));
            event(&mut steps, 0, 0, 3, &ops);
        }
        event(&mut steps, 2, 0, 0, &[100, 0, 0, 0]);
        event(&mut steps, 3, 0, 0, &[0, 0, 0, 0]);
    }
    put(&dir, "seed_load_steps", &steps);

    // Bad samples: NaN, infinities, negative, absurd; a jump back; a gap to STALE.
    let mut bad = Vec::new();
    event(&mut bad, 1, 0, 0, &[10, 0, 0x33, 0x4c]);
    event(&mut bad, 0, 0, 0, &[10, 0, 0, 0x40]);
    for i in 0..12u8 {
        event(&mut bad, i % 2, 0, 2, &[5, 0, i]);
    }
    event(&mut bad, 0, 2, 0, &[0xe8, 0x03, 0, 0, 0, 0x40]);
    event(&mut bad, 0, 2, 0, &[0x30, 0x75, 0, 0, 0, 0x40]);
    event(&mut bad, 2, 1, 0, &[0x88, 0x13, 0, 0, 0, 0]);
    event(&mut bad, 0, 3, 1, &[0; 16]);
    put(&dir, "seed_bad_samples", &bad);
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("seeds"));
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data");
    cdr_seeds(&out);
    bag_seeds(&out, &data);
    text_seeds(&out);
    engine_seeds(&out);
    println!(
        "seeds in {}, storage files in {}",
        out.display(),
        data.display()
    );
}
