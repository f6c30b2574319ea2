//! Memory of a long offline replay stays flat: the `replay` command over a
//! 6-minute and a 60-minute bag (50 Hz speed, 10 Hz load, generated here with
//! our writer) peaks within a few MB of each other. The bag is streamed chunk
//! by chunk and the outputs are written as they come, so nothing grows with
//! the bag's length but the alert list. Reading the whole bag at once, as the
//! reader used to, adds ≈ 100 B per message: ≈ 20 MB for the hour.

use std::path::{Path, PathBuf};
use std::process::Command;

use geared_rotor_monitor::bag::{BagWriter, QosProfile};
use geared_rotor_monitor::msgs::Float64;

const SPEED_PERIOD_NS: i64 = 20_000_000;
const START_NS: i64 = 1_700_000_000_000_000_000;

fn root() -> PathBuf {
    crate::common::repo_path("")
}

/// Steady running at 1200 rpm and 400 N·m with a little noise, far from any
/// critical speed: one modal solve, so the run time is the per-sample path.
fn steady_bag(dir: &Path, name: &str, minutes: i64) -> PathBuf {
    let out = dir.join(name);
    let mut w = BagWriter::create_dir(&out).expect("writer");
    let qos = [QosProfile::reliable_volatile(10)];
    let speed = w
        .add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &qos)
        .expect("speed topic");
    let load = w
        .add_topic("/rig/mesh_load", "std_msgs/msg/Float64", &qos)
        .expect("load topic");
    let samples = minutes * 60 * 1_000_000_000 / SPEED_PERIOD_NS;
    for k in 0..samples {
        let t = START_NS + k * SPEED_PERIOD_NS;
        // Deterministic ±1 rpm wobble, inside the 5 rpm deadband.
        let wobble = ((k * 7919) % 201 - 100) as f64 * 0.01;
        w.write(
            speed,
            t,
            &Float64 {
                data: 1200.0 + wobble,
            },
        )
        .expect("speed");
        if k % 5 == 0 {
            w.write(
                load,
                t + 1_000_000,
                &Float64 {
                    data: 400.0 + wobble,
                },
            )
            .expect("load");
        }
    }
    w.finish().expect("finish");
    out
}

/// Runs `replay` and returns (messages replayed, peak resident MB).
fn replay_peak(bag: &Path, out: &Path) -> (u64, f64) {
    let output = Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("replay")
        .arg(bag)
        .arg("--params")
        .arg(root().join("config/monitor.params.yaml"))
        .arg("--out")
        .arg(out)
        .output()
        .expect("run replay");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "replay failed: {stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let messages: u64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("replayed "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no message count in: {stdout}"));
    let peak: f64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("peak resident memory: "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no peak memory line in: {stdout}"));
    (messages, peak)
}

#[test]
fn replay_memory_is_flat_from_six_minutes_to_an_hour() {
    let dir = tempfile::tempdir().expect("tmp");
    let short = steady_bag(dir.path(), "six_minutes", 6);
    let long = steady_bag(dir.path(), "one_hour", 60);
    // Each replay's peak is the lower of two runs: a run's peak moves by a few MB
    // with how its threads' allocations met (61–65 MB for the same 6-minute bag on a
    // loaded machine), and only the growth with the bag's length is the question.
    let lower_of_two = |bag: &Path, out: &str| {
        let (n, a) = replay_peak(bag, &dir.path().join(format!("{out}_a")));
        let (m, b) = replay_peak(bag, &dir.path().join(format!("{out}_b")));
        assert_eq!(n, m, "the same bag replayed twice");
        (n, a.min(b))
    };
    let (n_short, peak_short) = lower_of_two(&short, "out_short");
    let (n_long, peak_long) = lower_of_two(&long, "out_long");
    println!(
        "6 min: {n_short} messages, peak {peak_short:.1} MB; 60 min: {n_long} messages, peak {peak_long:.1} MB"
    );
    assert_eq!(n_short, 6 * 60 * 60);
    assert_eq!(n_long, 60 * 60 * 60);
    assert!(
        peak_long < peak_short + 8.0,
        "peak memory grew from {peak_short:.1} MB (6 min) to {peak_long:.1} MB (60 min)"
    );
}
