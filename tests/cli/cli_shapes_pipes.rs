//! `modal --shapes` / `--plot-mode`, `modal`'s default load, and every printing
//! command ending quietly with exit code 0 when its stdout is closed early.

use crate::common::*;
use std::io::Read;
use std::process::Stdio;

#[test]
fn modal_shapes_are_normalised_to_a_real_unit_translation() {
    let out = bin()
        .args(["modal", "--model"])
        .arg(repo_path("config/single_shaft_rotor.yaml"))
        .args([
            "--speed-rpm",
            "3000",
            "--modes",
            "8",
            "--format",
            "json",
            "--shapes",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 8);
    for m in modes
        .iter()
        .filter(|m| m["kind"] == "lateral" && m["rigid_body"] == false)
    {
        let shape = m["shape"].as_array().expect("shape per mode");
        // 4 file elements subdivided 3, 3, 3, 1: 10 elements, 11 nodes.
        assert_eq!(shape.len(), 11, "{m}");
        let mut largest = (0.0f64, 0.0f64, 0.0f64);
        let mut rotation = (0.0f64, 0.0f64, 0.0f64);
        for n in shape {
            assert_eq!(n["shaft"], "rotor");
            for key in ["x", "y", "z", "rx", "ry", "rz"] {
                assert_eq!(n[key].as_array().map(|a| a.len()), Some(2), "{key}: {n}");
            }
            for key in ["x", "y", "z", "rx", "ry", "rz"] {
                let (re, im) = (n[key][0].as_f64().unwrap(), n[key][1].as_f64().unwrap());
                let a = re.hypot(im);
                let slot = if key.starts_with('r') {
                    &mut rotation
                } else {
                    &mut largest
                };
                if a > slot.0 {
                    *slot = (a, re, im);
                }
            }
        }
        // The largest translation is exactly 1 + 0i.
        assert!(
            (largest.0 - 1.0).abs() < 1e-12,
            "mode {}: {largest:?}",
            m["index"]
        );
        assert!(
            (largest.1 - 1.0).abs() < 1e-12 && largest.2.abs() < 1e-12,
            "{largest:?}"
        );
        // File nodes are named as in the file: 0, 1, 2, 3, 4 at FE nodes 0, 3, 6, 9, 10.
        let file: Vec<(u64, u64)> = shape
            .iter()
            .filter_map(|n| Some((n["node"].as_u64()?, n["file_node"].as_u64()?)))
            .collect();
        assert_eq!(file, vec![(0, 0), (3, 1), (6, 2), (9, 3), (10, 4)]);
    }
}

#[test]
fn modal_plot_mode_writes_the_figure_and_load_defaults_to_rated() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mode.svg");
    let out = bin()
        .args(["modal", "--model"])
        .arg(repo_path("config/double_helical_rig.yaml"))
        .args([
            "--speed-rpm",
            "6000",
            "--modes",
            "30",
            "--format",
            "json",
            "--plot-mode",
            "25",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The rig's rated load (README: every analysis command defaults to it).
    assert_eq!(v["load_nm"], 600.0);
    let svg = std::fs::read_to_string(&file).unwrap();
    assert!(svg.contains("<svg") && svg.contains("shaft input") && svg.contains("shaft output"));
    // A bad mode index is an error naming it.
    let out = bin()
        .args(["modal", "--model"])
        .arg(repo_path("config/double_helical_rig.yaml"))
        .args(["--speed-rpm", "6000", "--modes", "5", "--plot-mode", "9"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--plot-mode 9"));
}

/// Runs a command whose stdout reader has gone before it prints: it must exit 0 with
/// nothing on stderr (no "Broken pipe" panic).
fn closed_pipe(args: &[&str]) {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{args:?}: {status} {err}");
    assert!(err.is_empty(), "{args:?}: {err}");
}

#[test]
fn commands_end_quietly_on_a_closed_stdout() {
    let rig = repo_path("config/double_helical_rig.yaml");
    let rig = rig.to_str().unwrap();
    let single = repo_path("config/single_shaft_rotor.yaml");
    let single = single.to_str().unwrap();
    closed_pipe(&[
        "campbell", "--model", rig, "--format", "csv", "--quiet", "--steps", "5",
    ]);
    closed_pipe(&["campbell", "--model", rig, "--quiet", "--steps", "5"]);
    closed_pipe(&["modal", "--model", rig, "--speed-rpm", "3000"]);
    closed_pipe(&["check-model", rig]);
    closed_pipe(&[
        "response",
        "--model",
        single,
        "--unbalance",
        "rotor:1:10",
        "--probe",
        "rotor:1",
        "--steps",
        "5",
        "--format",
        "csv",
    ]);
    closed_pipe(&[
        "stability",
        "--model",
        single,
        "--speed-rpm",
        "3000",
        "--node",
        "rotor:1",
        "--steps",
        "3",
    ]);
}

/// Axial and torsional modes are normalised like lateral ones: the largest
/// translation (z for an axial mode) is 1 + 0i, or, for a torsional mode that hardly
/// translates, the largest rotation (rz) is.
#[test]
fn axial_and_torsional_shapes_are_normalised_too() {
    let out = bin()
        .args(["modal", "--model"])
        .arg(repo_path("config/single_shaft_rotor.yaml"))
        .args([
            "--speed-rpm",
            "3000",
            "--modes",
            "8",
            "--format",
            "json",
            "--shapes",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut seen = Vec::new();
    for m in v["modes"].as_array().unwrap() {
        let kind = m["kind"].as_str().unwrap();
        if m["rigid_body"] == true || !(kind == "axial" || kind == "torsional") {
            continue;
        }
        let largest = |keys: &[&str]| {
            let mut best = (0.0f64, 0.0f64, 0.0f64);
            for n in m["shape"].as_array().expect("shape") {
                for key in keys {
                    let (re, im) = (n[key][0].as_f64().unwrap(), n[key][1].as_f64().unwrap());
                    if re.hypot(im) > best.0 {
                        best = (re.hypot(im), re, im);
                    }
                }
            }
            best
        };
        let translation = largest(&["x", "y", "z"]);
        let rotation = largest(&["rx", "ry", "rz"]);
        let pivot = if translation.0 >= 1e-3 * rotation.0 {
            translation
        } else {
            rotation
        };
        assert!(
            (pivot.1 - 1.0).abs() < 1e-9 && pivot.2.abs() < 1e-9,
            "{kind} mode {}: pivot {pivot:?}",
            m["index"]
        );
        seen.push(kind.to_string());
    }
    assert!(
        seen.iter().any(|k| k == "axial") && seen.iter().any(|k| k == "torsional"),
        "{seen:?}"
    );
}
