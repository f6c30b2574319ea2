//! `replay --vibration-topic`: the resonance peaks of a run-up, against the critical
//! speeds the library computes for the model the bag was synthesised from, and
//! `calibrate --targets resonances.csv` recovering a perturbed parameter from them.
//!
//! The run-up bags are written here with the project's own bag writer: the
//! reference speed ramping 1500 → 9000 rpm on `/rig/shaft_speed` (Float64, rpm),
//! a constant 100 N·m on `/rig/mesh_load` and on `/rig/vibration` the sum of
//! single-degree-of-freedom curves |H| = 1/√((1−r²)² + (2ζr)²), r = N/N_c, with ±1 %
//! of deterministic noise, one curve per chosen critical speed N_c (with its ζ) of
//! `config/single_shaft_rotor.yaml` on the order "rotor shaft 1×".

use std::path::{Path, PathBuf};
use std::process::Output;

use geared_rotor_monitor::analysis::calibrate::{targets_from_csv, Quantity};
use geared_rotor_monitor::analysis::{
    critical_speeds_in_window, excitation_orders, find_order, CriticalOptions, CriticalSpeed,
};
use geared_rotor_monitor::bag::{BagWriter, QosProfile};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::ModeKind;
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::msgs::{Float64, WrenchStamped};

const MODEL: &str = "config/single_shaft_rotor.yaml";
const ORDER: &str = "rotor shaft 1×";
const LOAD_NM: f64 = 100.0;
const T0_NS: i64 = 1_700_000_000_000_000_000;
const SPEED: &str = "/rig/shaft_speed";
const LOAD: &str = "/rig/mesh_load";
const VIBRATION: &str = "/rig/vibration";

/// The resonances of the synthetic run-up: two well separated lateral critical
/// speeds of the model on its 1× order between 1500 and 9000 rpm — the lowest
/// (≈ 2820 rpm) and the first above 5000 rpm (≈ 7870 rpm) — each with the model's
/// damping ratio. (The forward mode 4 % above the lowest is left out so that each
/// peak's reference is one curve.)
fn resonances() -> Vec<CriticalSpeed> {
    let model = Model::from_file(&crate::common::repo_path(MODEL)).expect("model");
    let orders = excitation_orders(&model);
    let order = find_order(&orders, ORDER).expect("order").clone();
    let system = System::new(&model).expect("system");
    let all = critical_speeds_in_window(
        &system,
        LOAD_NM,
        1500.0,
        9000.0,
        &[order],
        &CriticalOptions::default(),
    )
    .expect("critical speeds");
    let lateral: Vec<&CriticalSpeed> = all.iter().filter(|c| c.kind == ModeKind::Lateral).collect();
    let lowest = lateral.first().copied().expect("a lateral critical speed");
    let upper = lateral
        .iter()
        .find(|c| c.speed_rpm > 5000.0)
        .copied()
        .expect("a lateral critical speed above 5000 rpm");
    vec![lowest.clone(), upper.clone()]
}

fn sdof(speed_rpm: f64, critical_rpm: f64, zeta: f64) -> f64 {
    let r = speed_rpm / critical_rpm;
    1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
}

/// A 64-bit LCG: ±`half` uniform, the same every run.
struct Noise(u64);
impl Noise {
    fn next(&mut self, half: f64) -> f64 {
        self.0 = (self.0)
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * half
    }
}

/// What goes on the vibration topic of a synthetic bag.
enum VibrationTopic {
    /// Float64 amplitudes of `resonances` at the speed.
    Float64(Vec<(f64, f64)>),
    /// Float32 amplitude 1.0, declared with a bare definition (no comments), as a
    /// recorder may write it.
    Float32Flat,
    /// A WrenchStamped, not an amplitude type.
    Wrench,
}

/// Writes a bag at `dir`: speed `speed_at(t_s)` at 100 Hz for `seconds`, the load at
/// 10 Hz, and the vibration 1 ms after each speed sample.
fn write_bag(dir: &Path, seconds: f64, speed_at: impl Fn(f64) -> f64, vibration: VibrationTopic) {
    let mut w = BagWriter::create_dir(dir).expect("bag");
    let qos = [QosProfile::best_effort(5)];
    let speed = w
        .add_topic(SPEED, "std_msgs/msg/Float64", &qos)
        .expect("topic");
    let load = w
        .add_topic(LOAD, "std_msgs/msg/Float64", &qos)
        .expect("topic");
    let vib = match &vibration {
        VibrationTopic::Float64(_) => w.add_topic(VIBRATION, "std_msgs/msg/Float64", &qos),
        VibrationTopic::Float32Flat => {
            w.add_topic_with_definition(VIBRATION, "std_msgs/msg/Float32", "float32 data\n", &qos)
        }
        VibrationTopic::Wrench => w.add_topic(VIBRATION, "geometry_msgs/msg/WrenchStamped", &qos),
    }
    .expect("vibration topic");
    let mut noise = Noise(2024);
    let samples = (seconds * 100.0).round() as i64;
    for k in 0..=samples {
        let t_ns = T0_NS + k * 10_000_000;
        let t_s = k as f64 * 0.01;
        if k % 10 == 0 {
            w.write(load, t_ns, &Float64 { data: LOAD_NM })
                .expect("load");
        }
        let n = speed_at(t_s);
        w.write(speed, t_ns, &Float64 { data: n }).expect("speed");
        let t_vib = t_ns + 1_000_000;
        match &vibration {
            VibrationTopic::Float64(curves) => {
                // The sensor sees the speed at its own time (1 ms later).
                let n_vib = speed_at(t_s + 0.001);
                let a: f64 = curves.iter().map(|(nc, z)| sdof(n_vib, *nc, *z)).sum();
                let data = a * (1.0 + noise.next(0.01));
                w.write(vib, t_vib, &Float64 { data }).expect("vibration");
            }
            VibrationTopic::Float32Flat => {
                // CDR of a float32: encapsulation header, then the value.
                let mut data = vec![0, 1, 0, 0];
                data.extend_from_slice(&1.0f32.to_le_bytes());
                w.write_raw(vib, t_vib, &data).expect("vibration");
            }
            VibrationTopic::Wrench => {
                w.write(vib, t_vib, &WrenchStamped::default())
                    .expect("vibration");
            }
        }
    }
    w.finish().expect("finish");
}

/// The run-up ramp, 125 rpm/s from 1500 rpm.
fn ramp(t_s: f64) -> f64 {
    1500.0 + 125.0 * t_s
}

fn replay(bag: &Path, out: &Path, extra: &[&str]) -> Output {
    let model = crate::common::repo_path(MODEL);
    let params = crate::common::repo_path("config/monitor.params.yaml");
    let model_param = format!("model_file:={}", model.display());
    let mut args: Vec<&str> = vec![
        "replay",
        bag.to_str().expect("utf-8 path"),
        "--params",
        params.to_str().expect("utf-8 path"),
        "-p",
        &model_param,
        "--out",
        out.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    crate::common::bin()
        .args(&args)
        .output()
        .expect("run replay")
}

/// A row of resonances.csv.
#[derive(Debug)]
struct Row {
    name: String,
    order: String,
    speed_rpm: f64,
    damping_ratio: Option<f64>,
    load_nm: Option<f64>,
    amplitude: f64,
}

fn read_resonances(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("resonances.csv");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("name,critical_order,critical_speed_rpm,damping_ratio,load_nm,amplitude")
    );
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c.len(), 6, "{l}");
            let opt = |s: &str| (!s.is_empty()).then(|| s.parse::<f64>().expect("number"));
            Row {
                name: c[0].to_string(),
                order: c[1].to_string(),
                speed_rpm: c[2].parse().expect("speed"),
                damping_ratio: opt(c[3]),
                load_nm: opt(c[4]),
                amplitude: c[5].parse().expect("amplitude"),
            }
        })
        .collect()
}

/// Replays the synthetic run-up of [`resonances`] into `dir/out`.
fn run_up(dir: &Path) -> (Vec<CriticalSpeed>, PathBuf, Output) {
    let truth = resonances();
    let curves = truth
        .iter()
        .map(|c| (c.speed_rpm, c.damping_ratio))
        .collect();
    let bag = dir.join("runup");
    write_bag(&bag, 60.0, ramp, VibrationTopic::Float64(curves));
    let out = dir.join("out");
    // The engine's solves are beside the point here: two a second keep it quick.
    let o = replay(
        &bag,
        &out,
        &[
            "--vibration-topic",
            VIBRATION,
            "-p",
            "max_recompute_rate_hz:=2.0",
        ],
    );
    (truth, out, o)
}

#[test]
fn replay_finds_the_model_resonances_of_a_run_up_with_their_damping() {
    let dir = tempfile::tempdir().expect("tmp");
    let (truth, out, o) = run_up(dir.path());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows = read_resonances(&out.join("resonances.csv"));
    assert_eq!(rows.len(), truth.len(), "{rows:#?}\n{stdout}");
    for (k, (row, c)) in rows.iter().zip(&truth).enumerate() {
        assert_eq!(row.name, format!("run-up peak {}", k + 1));
        assert_eq!(row.order, ORDER);
        // 0.5 %: 10 rpm bins are 0.35 % of the lower critical speed, the parabola
        // through the bins' maxima takes the peak to well within a bin, and the
        // peak of |H| itself lies at √(1 − 2ζ²)·N_c (0.2 % low for ζ = 0.045).
        let speed_error = row.speed_rpm / c.speed_rpm - 1.0;
        assert!(
            speed_error.abs() < 5e-3,
            "{row:?} vs the model's {} rpm",
            c.speed_rpm
        );
        // 15 %: the half-power ζ is exact to O(ζ²) for one curve; the other
        // curve's tail, the ±1 % noise and the maximum per bin move its points.
        let zeta = row
            .damping_ratio
            .expect("both half-power points in the run");
        let zeta_error = zeta / c.damping_ratio - 1.0;
        assert!(
            zeta_error.abs() < 0.15,
            "{row:?} vs the model's ζ {}",
            c.damping_ratio
        );
        assert_eq!(row.load_nm, Some(LOAD_NM));
        // The peak of |H| is 1/(2ζ√(1−ζ²)); the other curve adds its tail.
        let peak = 1.0 / (2.0 * c.damping_ratio * (1.0 - c.damping_ratio.powi(2)).sqrt());
        assert!(
            (row.amplitude / peak - 1.0).abs() < 0.1,
            "{row:?}: peak {peak}"
        );
        println!(
            "peak {}: {:.2} rpm vs {:.2} ({:+.3} %), ζ {:.5} vs {:.5} ({:+.1} %)",
            k + 1,
            row.speed_rpm,
            c.speed_rpm,
            100.0 * speed_error,
            zeta,
            c.damping_ratio,
            100.0 * zeta_error
        );
    }
    assert!(stdout.contains("run-up peak 1"), "{stdout}");
    assert!(
        stdout.contains(&format!(
            "2 resonance peaks over 1500–9000 rpm on order \"{ORDER}\""
        )),
        "{stdout}"
    );
    // The vibration topic is copied into the output bag beside the inputs.
    let bag = geared_rotor_monitor::bag::Bag::open(&out).expect("output bag");
    assert_eq!(bag.topic(VIBRATION).map(|t| t.message_count), Some(6001));
}

#[test]
fn calibrate_recovers_a_perturbed_modulus_from_the_run_up_resonances() {
    let dir = tempfile::tempdir().expect("tmp");
    let (_, out, o) = run_up(dir.path());
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The model with the steel's Young's modulus 1.3 × the true 2.1e11 Pa.
    let text = std::fs::read_to_string(crate::common::repo_path(MODEL)).expect("model");
    let true_pa = 2.1e11;
    let perturbed_text = text.replace("youngs_modulus_pa: 2.1e11", "youngs_modulus_pa: 2.73e11");
    assert_ne!(perturbed_text, text);
    let perturbed = dir.path().join("perturbed.yaml");
    std::fs::write(&perturbed, perturbed_text).expect("write");
    let targets = out.join("resonances.csv");
    let o = crate::common::bin()
        .args([
            "calibrate",
            "--model",
            perturbed.to_str().expect("utf-8"),
            "--targets",
            targets.to_str().expect("utf-8"),
            "--param",
            "materials.steel.youngs_modulus_pa=1e11..5e11",
            "--format",
            "json",
        ])
        .output()
        .expect("run calibrate");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let fit: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    let p = &fit["parameters"][0];
    assert_eq!(p["path"], "materials.steel.youngs_modulus_pa");
    assert_eq!(p["initial"].as_f64(), Some(2.73e11));
    let fitted = p["value"].as_f64().expect("fitted value");
    let error = fitted / true_pa - 1.0;
    println!(
        "fitted E {fitted:.5e} Pa vs the true {true_pa:.3e} ({:+.3} %), from 2.73e11",
        100.0 * error
    );
    // 1 %: each critical speed scales with about √E, so the peaks' 0.2 % (at most)
    // below the critical speeds moves E by about twice that.
    assert!(error.abs() < 0.01, "{fit:#}");
    let residuals = fit["residuals"].as_array().expect("residuals");
    assert_eq!(residuals.len(), 2, "{fit:#}");
}

#[test]
fn a_steady_bag_has_no_run_up_and_float32_amplitudes_are_read() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = dir.path().join("steady");
    // 3000 rpm with ±2 rpm of wobble, 20 s.
    write_bag(
        &bag,
        20.0,
        |t| 3000.0 + 2.0 * (t * 3.0).sin(),
        VibrationTopic::Float32Flat,
    );
    let out = dir.path().join("out");
    let o = replay(
        &bag,
        &out,
        &["--vibration-topic", VIBRATION, "--speed-bin-rpm", "5"],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}");
    assert!(
        stdout.contains("2001 messages: 2001 paired with a speed"),
        "{stdout}"
    );
    assert!(stdout.contains("no run-up found"), "{stdout}");
    assert!(stdout.contains("2998–3002 rpm"), "{stdout}");
    let rows = read_resonances(&out.join("resonances.csv"));
    assert!(rows.is_empty(), "{rows:?}");
    // The amplitude topic is copied into the output bag with the inputs.
    let written = geared_rotor_monitor::bag::reader::Bag::open(&out).expect("output bag");
    let t = written.topic(VIBRATION).expect("vibration topic copied");
    assert_eq!(t.type_name, "std_msgs/msg/Float32");
    assert_eq!(t.message_count, 2001);
    assert!(!stdout.contains("not copied"), "{stdout}");
}

#[test]
fn a_vibration_topic_of_another_type_or_missing_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tmp");
    let bag = dir.path().join("wrench");
    write_bag(&bag, 1.0, ramp, VibrationTopic::Wrench);

    let o = replay(
        &bag,
        &dir.path().join("out1"),
        &["--vibration-topic", VIBRATION],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "declares the vibration topic {VIBRATION} as geometry_msgs/msg/WrenchStamped"
        )) && err.contains("std_msgs/msg/Float64 or std_msgs/msg/Float32"),
        "{err}"
    );

    let o = replay(
        &bag,
        &dir.path().join("out2"),
        &["--vibration-topic", "/rig/accel"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("has no topic /rig/accel [std_msgs/msg/Float64 | std_msgs/msg/Float32]")
            && err.contains(&format!("{VIBRATION} [geometry_msgs/msg/WrenchStamped]")),
        "{err}"
    );

    // The speed input is no amplitude; an order the model lacks is named.
    let o = replay(
        &bag,
        &dir.path().join("out3"),
        &["--vibration-topic", SPEED],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("is the monitor's speed input"), "{err}");
    let o = replay(
        &bag,
        &dir.path().join("out4"),
        &[
            "--vibration-topic",
            VIBRATION,
            "--resonance-order",
            "rotor shaft 3x",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--resonance-order \"rotor shaft 3x\": no such order")
            && err.contains("rotor shaft 1×, rotor shaft 2×"),
        "{err}"
    );
}

#[test]
fn calibrate_targets_csv_reads_critical_speeds_and_still_reads_tap_tests() {
    let file = Path::new("resonances.csv");
    let text = "name,critical_order,critical_speed_rpm,damping_ratio,load_nm,amplitude\n\
                run-up peak 1,rotor shaft 1×,2815.5,0.0171,100.0,29.3\n\
                run-up peak 2,rotor shaft 1×,7860.0,,,11.1\n";
    let targets = targets_from_csv(text, file, (0.0, 50.0)).expect("targets");
    assert_eq!(targets.len(), 2);
    assert_eq!(targets[0].name, "run-up peak 1");
    assert_eq!(
        targets[0].quantity,
        Quantity::Critical {
            order: ORDER.into(),
            speed_rpm: 2815.5
        }
    );
    assert_eq!(targets[0].load_nm, 100.0);
    // No load cell: the default load.
    assert_eq!(targets[1].load_nm, 50.0);
    // The tap-test form is unchanged.
    let tap = "frequency_hz,damping_ratio,kind\n48.5,0.02,lateral\n";
    let targets = targets_from_csv(tap, Path::new("tap.csv"), (0.0, 0.0)).expect("tap");
    assert_eq!(
        targets[0].quantity,
        Quantity::Mode {
            frequency_hz: 48.5,
            damping_ratio: Some(0.02)
        }
    );
    // A bad cell of the new columns is named.
    let bad = "critical_order,critical_speed_rpm,amplitude\nrotor shaft 1×,2815,big\n";
    let e = targets_from_csv(bad, file, (0.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("resonances.csv:2") && e.contains("amplitude: \"big\""),
        "{e}"
    );
    let none = "name,amplitude\npeak,1\n";
    let e = targets_from_csv(none, file, (0.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no frequency_hz or critical_order column"),
        "{e}"
    );
}
