//! The analysis commands end to end: JSON shapes of `campbell` and
//! `critical-speeds`, exit code 2 on a failing margin and 0 when all pass, a figure
//! written, and errors (exit 1) on bad input.

use crate::common::{bin, repo_path};

fn run(args: &[&str]) -> (i32, serde_json::Value, String) {
    let out = bin().args(args).output().expect("run binary");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let json = serde_json::from_str(&stdout).unwrap_or(serde_json::Value::Null);
    (
        out.status.code().unwrap_or(-1),
        json,
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn campbell_json_shape_and_plot() {
    let rig = repo_path("config/double_helical_rig.yaml");
    let dir = tempfile::tempdir().expect("tempdir");
    let plot = dir.path().join("c.svg");
    let (code, j, err) = run(&[
        "campbell",
        "--model",
        rig.to_str().unwrap_or_default(),
        "--from-rpm",
        "3000",
        "--to-rpm",
        "4600",
        "--steps",
        "6",
        "--max-frequency-hz",
        "2400",
        "--order",
        "mesh A 1x",
        "--format",
        "json",
        "--quiet",
        "--plot",
        plot.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    let speeds = j["speeds_rpm"].as_array().expect("speeds_rpm");
    assert_eq!(speeds.len(), 6);
    assert_eq!(speeds[0].as_f64(), Some(3000.0));
    let tracks = j["tracks"].as_array().expect("tracks");
    assert!(tracks.len() >= 10);
    for t in tracks {
        for key in ["frequencies_hz", "damping_ratios", "whirl", "kind"] {
            assert_eq!(t[key].as_array().map(Vec::len), Some(6), "{key}");
        }
        assert!(t["track"].is_u64());
    }
    assert!(j["veerings"].is_array());
    let cs = j["critical_speeds"].as_array().expect("critical_speeds");
    // 1683, 2246 and 2327 Hz meet the 31× line at 3258, 4348 and 4504 rpm.
    let speeds: Vec<f64> = cs.iter().filter_map(|c| c["speed_rpm"].as_f64()).collect();
    for expect in [3258.3, 4347.8, 4503.8] {
        assert!(
            speeds.iter().any(|s| (s - expect).abs() < 1.0),
            "{expect} not in {speeds:?}"
        );
    }
    let svg = std::fs::read_to_string(&plot).expect("plot written");
    assert!(svg.contains("Reference shaft speed (rpm)") && svg.contains("Frequency (Hz)"));
    // The legend sits in its own panel right of the plot (over the plot it hid order
    // lines and critical speeds): every key's text starts beyond the plot's right edge.
    let width: f64 = svg
        .split("<svg width=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|w| w.parse().ok())
        .expect("svg width");
    let x_of = |text: &str| -> f64 {
        let at = svg
            .find(text)
            .unwrap_or_else(|| panic!("no '{text}' in the figure"));
        let tag = &svg[svg[..at].rfind("<text").expect("a text element")..at];
        tag.split(" x=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|x| x.parse().ok())
            .expect("x")
    };
    for key in [
        "forward whirl",
        "critical speed, margin fails",
        "excitation orders",
    ] {
        assert!(
            x_of(key) > 0.7 * width,
            "{key} at x {} of {width}",
            x_of(key)
        );
    }
}

#[test]
fn critical_speeds_exit_code_two_when_a_margin_fails() {
    let rig = repo_path("config/double_helical_rig.yaml");
    let (code, j, err) = run(&[
        "critical-speeds",
        "--model",
        rig.to_str().unwrap_or_default(),
        "--from-rpm",
        "4400",
        "--to-rpm",
        "4600",
        "--steps",
        "5",
        "--order",
        "mesh A 1×",
        "--max-frequency-hz",
        "2400",
        "--format",
        "json",
    ]);
    // The 2327 Hz lateral mode at 4504 rpm: inside its margin, and the mesh drives it
    // (≈ 1 kN, 7.7 % of the rated mesh force).
    assert_eq!(code, 2, "{err}");
    let cs = j["critical_speeds"].as_array().expect("critical_speeds");
    assert_eq!(cs.len(), 1);
    let c = &cs[0];
    for key in [
        "order",
        "mode",
        "speed_rpm",
        "frequency_hz",
        "damping_ratio",
        "whirl",
        "kind",
        "amplification_factor",
        "required_margin_percent",
        "margin_percent",
        "pass",
    ] {
        assert!(!c[key].is_null(), "{key} missing");
    }
    assert!((c["speed_rpm"].as_f64().unwrap_or(0.0) - 4503.8).abs() < 0.1);
    assert_eq!(c["order"], "mesh A 1×");
    assert_eq!(c["pass"], false);
    assert!(c["margin_percent"].as_f64().unwrap_or(0.0) < 0.0);
    assert_eq!(c["severity"]["excited"], true);
    assert_eq!(c["severity"]["kind"], "mesh_force");

    // A failing margin on a crossing the mesh does not drive does not fail the run: the
    // 1683 Hz coupled mode at 3258 rpm (≈ 21 N, 0.2 % of the rated mesh force).
    let (code, j, err) = run(&[
        "critical-speeds",
        "--model",
        rig.to_str().unwrap_or_default(),
        "--from-rpm",
        "3100",
        "--to-rpm",
        "3400",
        "--steps",
        "5",
        "--order",
        "mesh A 1×",
        "--max-frequency-hz",
        "2400",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let cs = j["critical_speeds"].as_array().expect("critical_speeds");
    assert_eq!(cs.len(), 1);
    assert_eq!(cs[0]["pass"], false);
    assert_eq!(cs[0]["severity"]["excited"], false);
    let ratio = cs[0]["severity"]["ratio"].as_f64().expect("ratio");
    assert!(ratio < 0.05, "{ratio}");
}

#[test]
fn critical_speeds_exit_code_zero_when_all_pass() {
    // Below 1700 rpm on the 31× line only criticals far below the 2000 rpm minimum.
    let rig = repo_path("config/double_helical_rig.yaml");
    let (code, j, err) = run(&[
        "critical-speeds",
        "--model",
        rig.to_str().unwrap_or_default(),
        "--from-rpm",
        "1400",
        "--to-rpm",
        "1600",
        "--steps",
        "5",
        "--order",
        "mesh A 1x",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let cs = j["critical_speeds"].as_array().expect("critical_speeds");
    assert!(cs.len() >= 2);
    assert!(cs.iter().all(|c| c["pass"] == true));
}

#[test]
fn bad_input_is_exit_code_one_with_a_message() {
    let rig = repo_path("config/double_helical_rig.yaml");
    let (code, _, err) = run(&[
        "critical-speeds",
        "--model",
        rig.to_str().unwrap_or_default(),
        "--order",
        "mesh Z 1x",
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("mesh Z 1x") && err.contains("mesh A 1×"),
        "{err}"
    );
    let (code, _, err) = run(&["campbell", "--model", "no/such/file.yaml"]);
    assert_eq!(code, 1);
    assert!(err.contains("no/such/file.yaml"), "{err}");
    let (code, _, err) = run(&[
        "campbell",
        "--model",
        rig.to_str().unwrap_or_default(),
        "--from-rpm",
        "5000",
        "--to-rpm",
        "1000",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("--from-rpm"), "{err}");
}

#[test]
fn convergence_and_mesh_map_print_json() {
    let rig = repo_path("config/double_helical_rig.yaml");
    let (code, j, err) = run(&[
        "convergence",
        "--model",
        rig.to_str().unwrap_or_default(),
        "--refinements",
        "1,2",
        "--max-frequency-hz",
        "1000",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["node_counts"], serde_json::json!([12, 22]));
    assert!(j["max_difference_percent"].as_f64().unwrap_or(9.0) < 0.5);
    let (code, j, err) = run(&[
        "mesh-map",
        "--model",
        rig.to_str().unwrap_or_default(),
        // The 2540 Hz critical at 4915 rpm, which rises with the mesh stiffness.
        "--from-rpm",
        "4850",
        "--to-rpm",
        "5000",
        "--steps",
        "5",
        "--order",
        "mesh A 1x",
        "--max-frequency-hz",
        "2600",
        "--from-factor",
        "0.8",
        "--to-factor",
        "1.2",
        "--factor-steps",
        "3",
        "--format",
        "json",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let curve = &j["curves"][0];
    let s: Vec<f64> = curve["speeds_rpm"]
        .as_array()
        .expect("speeds")
        .iter()
        .filter_map(|v| v.as_f64())
        .collect();
    assert_eq!(s.len(), 3);
    assert!(s[0] < s[1] && s[1] < s[2], "{s:?}");
    assert_eq!(j["ripple_bands"].as_array().map(Vec::len), Some(1));
}

/// Every analysis command takes `--format json` and `--quiet`, and then prints one
/// JSON object on stdout (nothing else), so a script can call any of them alike.
#[test]
fn every_analysis_command_takes_format_json_and_quiet() {
    let rig = repo_path("config/double_helical_rig.yaml");
    let rig = rig.to_str().unwrap_or_default();
    let single = repo_path("config/single_shaft_rotor.yaml");
    let targets = repo_path("config/calibration/single_shaft_rotor.taptest.yaml");
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("sim.csv");
    let commands: Vec<Vec<&str>> = vec![
        vec!["check-model", "--model", rig],
        vec![
            "modal",
            "--model",
            rig,
            "--speed-rpm",
            "3000",
            "--modes",
            "6",
        ],
        vec![
            "campbell",
            "--model",
            rig,
            "--from-rpm",
            "0",
            "--to-rpm",
            "3000",
            "--steps",
            "4",
            "--max-frequency-hz",
            "800",
        ],
        vec![
            "critical-speeds",
            "--model",
            rig,
            "--from-rpm",
            "2000",
            "--to-rpm",
            "2500",
            "--order",
            "mesh A 1x",
        ],
        vec![
            "mesh-map",
            "--model",
            rig,
            "--factor-steps",
            "2",
            "--from-rpm",
            "2000",
            "--to-rpm",
            "2500",
            "--order",
            "mesh A 1x",
        ],
        vec!["convergence", "--model", rig, "--refinements", "1,2"],
        vec![
            "response",
            "--model",
            rig,
            "--unbalance",
            "input:2:100",
            "--probe",
            "input:2",
            "--from-rpm",
            "1000",
            "--to-rpm",
            "2000",
            "--steps",
            "5",
        ],
        vec![
            "stability",
            "--model",
            rig,
            "--speed-rpm",
            "3000",
            "--node",
            "input:3",
            "--steps",
            "3",
        ],
        vec![
            "simulate",
            "--model",
            rig,
            "--speed-rpm",
            "3000",
            "--duration-s",
            "0.005",
            "--out",
            csv.to_str().unwrap_or_default(),
        ],
        vec![
            "calibrate",
            "--model",
            single.to_str().unwrap_or_default(),
            "--targets",
            targets.to_str().unwrap_or_default(),
        ],
    ];
    for args in commands {
        let mut with_flags = args.clone();
        with_flags.extend(["--format", "json", "--quiet"]);
        let (code, json, err) = run(&with_flags);
        // critical-speeds exits 2 when an excited crossing fails its margin; still JSON.
        assert!(
            code == 0 || (args[0] == "critical-speeds" && code == 2),
            "{args:?}: exit {code}\n{err}"
        );
        assert!(
            json.is_object(),
            "{args:?}: stdout is not one JSON object\n{err}"
        );
    }
    // check-model's JSON has the facts of its table.
    let (_, j, _) = run(&["check-model", "--model", rig, "--format", "json"]);
    assert_eq!(j["dof"].as_u64(), Some(72));
    assert_eq!(j["rigid_body_modes"].as_u64(), Some(1));
    assert_eq!(j["bearings"][0]["node"].as_str(), Some("input:1"));
    assert_eq!(
        j["gear_sets"][0]["helices"].as_array().map(Vec::len),
        Some(2)
    );
    // An invalid file: exit 1, and still one object saying so.
    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, "name: [").expect("write");
    let (code, j, err) = run(&[
        "check-model",
        bad.to_str().unwrap_or_default(),
        "--format",
        "json",
    ]);
    assert_eq!(code, 1);
    assert_eq!(j["valid"].as_bool(), Some(false));
    assert!(
        j["error"].as_str().is_some_and(|e| e.contains("bad.yaml")),
        "{j}"
    );
    assert!(err.contains("invalid:"), "{err}");
}
