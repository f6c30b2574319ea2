//! (e) The `simulate` command end to end on the paper rig: the CSV header and row
//! count, the summary JSON's keys and labelled peaks, the plot file, and a bag that
//! `bag::reader` opens with the right topics, types, counts and values; bad input
//! gives exit code 1 and a message naming it.

use geared_rotor_monitor::bag::{cdr, Bag};
use geared_rotor_monitor::msgs::Float64;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
}

#[test]
fn simulate_writes_csv_json_plot_and_bag() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (csv, json, svg, bag) = (
        dir.path().join("run.csv"),
        dir.path().join("summary.json"),
        dir.path().join("run.svg"),
        dir.path().join("rig_bag"),
    );
    let out = bin()
        .args(["simulate", "--model"])
        .arg(crate::sim_support::rig_path())
        .args([
            "--speed-rpm",
            "4000",
            "--duration",
            "0.05",
            "--load-nm",
            "500",
        ])
        .args([
            "--ste-um",
            "2",
            "--backlash-um",
            "25",
            "--probe",
            "input:2:y",
            "--out",
        ])
        .arg(&csv)
        .arg("--summary-json")
        .arg(&json)
        .arg("--plot")
        .arg(&svg)
        .arg("--bag")
        .arg(&bag)
        .output()
        .expect("run simulate");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "simulate failed: {stderr}");
    assert!(
        stderr.is_empty(),
        "no progress bar off a terminal: {stderr}"
    );

    // CSV: header and one row per output step plus t = 0.
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "time_s,speed_rpm,A.1_mesh_force_n,A.1_dte_um,A.1_in_contact,\
             A.2_mesh_force_n,A.2_dte_um,A.2_in_contact,probe_node2_y_um"
        )
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    // h = 1 / (40 × 31 × 4000/60) s: 0.05 s is 4133.3 → 4133 steps.
    assert_eq!(rows.len(), 4133 + 1);
    assert!(rows.iter().all(|r| r.len() == 9 && r[1] == 4000.0));
    // The helix node of the input shaft moves under the mesh load.
    assert!(rows.iter().any(|r| r[8].abs() > 0.01), "probe moves");
    let last_t = rows[rows.len() - 1][0];
    assert!(
        (last_t - 4133.0 / (40.0 * 31.0 * 4000.0 / 60.0)).abs() < 1e-8,
        "{last_t}"
    );

    // Summary JSON.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("valid json");
    for key in [
        "contact_loss_fraction",
        "max_mesh_force_n",
        "rms_dte_um",
        "contact_loss_onset_speed_rpm",
        "spectrum_peaks",
        "helices",
    ] {
        assert!(v.get(key).is_some(), "summary has {key}");
    }
    assert_eq!(v["contact_loss_fraction"].as_f64(), Some(0.0));
    assert!(v["contact_loss_onset_speed_rpm"].is_null());
    let max_force = v["max_mesh_force_n"].as_f64().expect("number");
    let csv_max = rows.iter().map(|r| r[2].max(r[5])).fold(0.0, f64::max);
    assert!(
        (max_force - csv_max).abs() < 1e-3 * max_force,
        "{max_force} vs {csv_max}"
    );
    assert!(v["rms_dte_um"].as_f64().expect("number") > 0.0);
    let peaks = v["spectrum_peaks"].as_array().expect("peaks");
    assert!(!peaks.is_empty());
    // 2 µm of STE at 31 × 4000/60 = 2066.7 Hz: a labelled mesh-order peak there.
    assert!(
        peaks.iter().any(|p| p["label"] == "mesh A 1×"
            && (p["frequency_hz"].as_f64().unwrap_or(0.0) - 2066.7).abs() < 30.0),
        "{peaks:?}"
    );
    let svg_text = std::fs::read_to_string(&svg).expect("svg");
    assert!(svg_text.starts_with("<svg") && svg_text.contains("Mesh force per helix"));
    // A zoomed panel of the last mesh periods (over the whole run the signal is a
    // solid band), and tick labels without a trailing ".0".
    assert!(svg_text.contains("mesh periods)"), "no zoomed force panel");
    for line in svg_text.lines() {
        let t = line.trim();
        assert!(
            !(t.ends_with(".0") && t.parse::<f64>().is_ok()),
            "tick label {t}"
        );
    }

    // Bag: 50 Hz speed, 10 Hz load, 1 kHz mesh force per helix over 0.05 s.
    let b = Bag::open(&bag).expect("bag opens");
    let count = |t: &str| b.topic(t).map(|i| (i.message_count, i.type_name.clone()));
    let f64_type = "std_msgs/msg/Float64".to_string();
    assert_eq!(count("/rig/shaft_speed"), Some((3, f64_type.clone())));
    assert_eq!(count("/rig/mesh_load"), Some((1, f64_type.clone())));
    assert_eq!(
        count("/rig/mesh_force/helix_1"),
        Some((51, f64_type.clone()))
    );
    assert_eq!(count("/rig/mesh_force/helix_2"), Some((51, f64_type)));
    let (msgs, err) = b.read_all();
    assert!(err.is_none(), "{err:?}");
    assert_eq!(msgs.len(), 3 + 1 + 51 + 51);
    assert!(msgs
        .windows(2)
        .all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    for m in &msgs {
        let x: Float64 = cdr::decode(&m.data).expect("Float64");
        match &*m.topic {
            "/rig/shaft_speed" => assert_eq!(x.data, 4000.0),
            "/rig/mesh_load" => assert_eq!(x.data, 500.0),
            _ => assert!(x.data > 0.0 && x.data < 2.0 * max_force),
        }
    }
}

#[test]
fn simulate_names_bad_input() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("nope.yaml");
    let out = bin()
        .args(["simulate", "--model"])
        .arg(&missing)
        .args(["--speed-rpm", "1000", "--duration", "0.01", "--out"])
        .arg(dir.path().join("x.csv"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.yaml"));

    let out = bin()
        .args(["simulate", "--model"])
        .arg(crate::sim_support::rig_path())
        .args(["--speed-rpm", "1000", "--duration", "0", "--out"])
        .arg(dir.path().join("x.csv"))
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--duration-s"));
}
