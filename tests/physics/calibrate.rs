//! `calibrate` (model updating): a generated rotor's known parameters are recovered
//! from its own computed modes (noise-free to 1e-6, with ±0.5 % noise to the
//! tolerance the noise allows), bounds hold, a parameter the targets cannot see is
//! reported unidentifiable, a critical-speed target is met against the independent
//! critical-speed search, and bad input files give errors naming what and where.

use geared_rotor_monitor::analysis::calibrate::{
    calibration_from_yaml, fit, get_value, parameter_from_arg, targets_from_csv,
    updated_machine_file, Calibration, FitOptions, Problem,
};
use geared_rotor_monitor::analysis::{
    critical_speeds_in_window, excitation_orders, CriticalOptions,
};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions, Mode, Whirl};
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::yaml::{self, Value};
use std::path::Path;

/// A two-bearing rotor with a disk, anisotropic bearings: the generated model.
fn rotor_yaml(kxx: f64, kyy: f64, middle_od_mm: f64) -> String {
    format!(
        r#"
name: generated rotor
reference_shaft: rotor
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - name: rotor
    material: steel
    elements:
      - {{ length_mm: 250, outer_diameter_mm: 60 }}
      - {{ length_mm: 300, outer_diameter_mm: {middle_od_mm} }}
      - {{ length_mm: 250, outer_diameter_mm: 60 }}
      - {{ length_mm: 120, outer_diameter_mm: 50 }}
disks:
  - {{ name: wheel, at: {{ shaft: rotor, node: 2 }}, width_mm: 50, outer_diameter_mm: 320, inner_diameter_mm: 70 }}
bearings:
  - name: A
    at: {{ shaft: rotor, node: 0 }}
    stiffness: {{ x_x: {kxx}, y_y: {kyy}, z_z: 2.0e8 }}
    damping: {{ x_x: 2.0e3, y_y: 2.0e3 }}
  - name: B
    at: {{ shaft: rotor, node: 3 }}
    stiffness: {{ x_x: {kxx}, y_y: {kyy} }}
    damping: {{ x_x: 2.0e3, y_y: 2.0e3 }}
operating: {{ min_speed_rpm: 1000, max_continuous_speed_rpm: 6000, trip_speed_rpm: 6600 }}
excitation: {{ mesh_harmonics: [], shaft_orders: [1] }}
"#
    )
}

const TRUTH: (f64, f64, f64) = (4.0e7, 9.0e7, 85.0);

fn truth_modes(speed_rpm: f64) -> Vec<Mode> {
    let model = Model::from_yaml_str(
        &rotor_yaml(TRUTH.0, TRUTH.1, TRUTH.2),
        Path::new("truth.yaml"),
    )
    .expect("truth model");
    let system = System::new(&model).expect("assembly");
    let op = system.operating_point(speed_rpm, 0.0).expect("op");
    modal::solve(&system, &op, &ModalOptions::default())
        .expect("solve")
        .modes
        .into_iter()
        .filter(|m| !m.rigid_body && !m.overdamped)
        .collect()
}

const PARAMS: &str = r#"
parameters:
  - { path: "bearings[0].stiffness.x_x", also: ["bearings[1].stiffness.x_x"], lower: 1.0e6, upper: 1.0e9 }
  - { path: "bearings[0].stiffness.y_y", also: ["bearings[1].stiffness.y_y"], lower: 1.0e6, upper: 1.0e9 }
  - { path: "shafts[0].elements[1].outer_diameter_mm", lower: 62, upper: 120 }
"#;

/// Targets: the lowest `count` oscillating modes of the truth at 3000 rpm, each
/// frequency times (1 + noise_k).
fn targets_yaml(count: usize, noise: &[f64], extra_params: &str) -> String {
    let modes = truth_modes(3000.0);
    let mut s =
        format!("operating: {{ speed_rpm: 3000, load_nm: 0 }}\n{PARAMS}{extra_params}targets:\n");
    for (k, m) in modes.iter().take(count).enumerate() {
        let f = m.frequency_hz * (1.0 + noise.get(k).copied().unwrap_or(0.0));
        // The whirl a measurement would show (forward / backward orbits only).
        let whirl = match m.whirl {
            Whirl::Forward | Whirl::Backward => format!(", whirl: {}", m.whirl.as_str()),
            _ => String::new(),
        };
        s.push_str(&format!(
            "  - {{ name: mode {k}, frequency_hz: {f}, kind: {}{whirl}, overdamped: false }}\n",
            m.kind.as_str()
        ));
    }
    s
}

fn problem(model_text: &str, targets: &str) -> Problem {
    let cal = calibration_from_yaml(targets, Path::new("targets.yaml"), None).expect("targets");
    Problem::new(model_text, Path::new("start.yaml"), cal).expect("problem")
}

fn start_model() -> String {
    // 15 % and 12 % off in stiffness, 6 % off in diameter: close enough that the
    // first pairing by nearest frequency (within kind and whirl) pairs each target
    // with its own mode.
    rotor_yaml(3.4e7, 1.0e8, 80.0)
}

#[test]
fn noise_free_frequencies_give_back_the_parameters_to_1e6() {
    let p = problem(&start_model(), &targets_yaml(8, &[], ""));
    let f = fit(&p).expect("fit");
    assert!(f.converged, "{f:#?}");
    let want = [TRUTH.0, TRUTH.1, TRUTH.2];
    for (fp, w) in f.parameters.iter().zip(want) {
        assert!(
            ((fp.value - w) / w).abs() < 1e-6,
            "{}: {} vs truth {w}",
            fp.path,
            fp.value
        );
        assert!(fp.identifiable, "{fp:?}");
    }
    for r in &f.residuals {
        assert!(r.error_percent.abs() < 1e-6, "{r:?}");
    }
    // Sensitivities are what a finite difference of the *fitted frequencies* says
    // (an independent check of (S1), computed here, not in the library): +1 % on the
    // middle diameter.
    let base = truth_modes(3000.0);
    let model = Model::from_yaml_str(
        &rotor_yaml(TRUTH.0, TRUTH.1, TRUTH.2 * 1.0001),
        Path::new("x.yaml"),
    )
    .expect("model");
    let system = System::new(&model).expect("assembly");
    let op = system.operating_point(3000.0, 0.0).expect("op");
    let moved: Vec<Mode> = modal::solve(&system, &op, &ModalOptions::default())
        .expect("solve")
        .modes
        .into_iter()
        .filter(|m| !m.rigid_body && !m.overdamped)
        .collect();
    for (k, row) in f.sensitivity.iter().enumerate() {
        let fd = (moved[k].frequency_hz / base[k].frequency_hz).ln() / 1.0001f64.ln();
        assert!(
            (row[2] - fd).abs() < 2e-3 * fd.abs().max(0.05),
            "mode {k}: analytic {} vs finite difference {fd}",
            row[2]
        );
    }
}

#[test]
fn half_percent_noise_gives_parameters_within_the_noise_and_reports_their_scatter() {
    // Fixed ±0.5 % pattern (deterministic).
    let noise = [0.005, -0.005, 0.003, -0.004, 0.005, -0.002, 0.004, -0.005];
    let p = problem(&start_model(), &targets_yaml(8, &noise, ""));
    let f = fit(&p).expect("fit");
    assert!(f.converged);
    let want = [TRUTH.0, TRUTH.1, TRUTH.2];
    for (fp, w) in f.parameters.iter().zip(want) {
        let err = ((fp.value - w) / w).abs();
        // A 0.5 % frequency error is a ~1 % stiffness error (f ∝ √k) and less on
        // a diameter; 3 % bounds what the 8 targets leave.
        assert!(
            err < 0.03,
            "{}: {} vs truth {w} ({err:.4})",
            fp.path,
            fp.value
        );
        assert!(
            fp.relative_std.is_finite() && fp.relative_std > 0.0 && fp.relative_std < 0.1,
            "{fp:?}"
        );
    }
    // The residuals are at the noise level, not above it.
    for r in &f.residuals {
        assert!(r.error_percent.abs() < 1.0, "{r:?}");
    }
}

#[test]
fn bounds_hold_when_the_truth_lies_outside_them() {
    let targets = targets_yaml(8, &[], "").replace("upper: 120", "upper: 80");
    let p = problem(&start_model(), &targets);
    let f = fit(&p).expect("fit");
    let d = &f.parameters[2];
    assert!(d.value <= 80.0 && d.value >= 62.0, "{d:?}");
    assert!(d.at_bound, "the truth (85 mm) is above the bound: {d:?}");
    for fp in &f.parameters {
        assert!(fp.value >= fp.lower && fp.value <= fp.upper, "{fp:?}");
    }
}

#[test]
fn a_parameter_the_targets_cannot_see_is_reported_unidentifiable() {
    let extra = "  - { path: \"operating.trip_speed_rpm\", lower: 6100, upper: 9000 }\n";
    let p = problem(&start_model(), &targets_yaml(8, &[], extra));
    let f = fit(&p).expect("fit");
    let trip = &f.parameters[3];
    assert!(!trip.identifiable, "{trip:?}");
    assert!(
        trip.note
            .as_deref()
            .is_some_and(|n| n.contains("do not depend")),
        "{trip:?}"
    );
    assert_eq!(
        trip.value, trip.initial,
        "an unseen parameter must not move"
    );
    // The others are still recovered.
    assert!(((f.parameters[0].value - TRUTH.0) / TRUTH.0).abs() < 1e-6);
    assert!(f.parameters[..3].iter().all(|p| p.identifiable));
}

#[test]
fn more_parameters_than_targets_are_reported_unidentifiable() {
    let p = problem(&start_model(), &targets_yaml(2, &[], ""));
    let f = fit(&p).expect("fit");
    assert!(f.parameters.iter().any(|p| !p.identifiable), "{f:#?}");
}

#[test]
fn a_critical_speed_target_is_met_where_the_critical_speed_search_finds_it() {
    // Truth: the independent critical-speed search on the 1× order.
    let truth = Model::from_yaml_str(&rotor_yaml(TRUTH.0, TRUTH.1, TRUTH.2), Path::new("t"))
        .expect("truth");
    let system = System::new(&truth).expect("assembly");
    let orders = excitation_orders(&truth);
    let cs = critical_speeds_in_window(
        &system,
        0.0,
        1000.0,
        12000.0,
        &orders,
        &CriticalOptions::default(),
    )
    .expect("critical speeds");
    let first = cs.first().expect("a critical speed below 12000 rpm");
    let targets = format!(
        "parameters:\n  - {{ path: \"bearings[0].stiffness.x_x\", also: [\"bearings[1].stiffness.x_x\", \"bearings[0].stiffness.y_y\", \"bearings[1].stiffness.y_y\"], lower: 1.0e6, upper: 1.0e9 }}\n\
         targets:\n  - {{ name: first critical, critical_order: \"{}\", critical_speed_rpm: {} }}\n",
        first.order, first.speed_rpm
    );
    // Start: isotropic bearings at 5e7 (the truth is 4e7/9e7 anisotropic; one
    // stiffness must move until the critical speed matches).
    let cal = calibration_from_yaml(&targets, Path::new("t.yaml"), None).expect("targets");
    let p = Problem::new(&rotor_yaml(1.5e7, 1.5e7, TRUTH.2), Path::new("s.yaml"), cal)
        .expect("problem");
    let f = fit(&p).expect("fit");
    let r = &f.residuals[0];
    assert!(
        r.error_percent.abs() < 1e-3,
        "critical speed {} rpm vs {} rpm of the search",
        r.model_value,
        first.speed_rpm
    );
}

#[test]
fn the_updated_file_marks_each_calibrated_value_and_loads_as_the_fitted_model() {
    let p = problem(&start_model(), &targets_yaml(8, &[], ""));
    let f = fit(&p).expect("fit");
    let text = updated_machine_file(&p, &f, &["test header".into()]).expect("file");
    assert!(text.starts_with("# test header\n"));
    assert_eq!(text.matches("# calibrated (was").count(), 5, "{text}");
    let tree: Value = yaml::from_str(&text).expect("yaml");
    let kxx = get_value(&tree, "bearings[1].stiffness.x_x").expect("value");
    assert!(((kxx - TRUTH.0) / TRUTH.0).abs() < 1e-6);
    Model::from_yaml_str(&text, Path::new("updated.yaml")).expect("loads");
}

#[test]
fn tap_test_csv_targets_fit_like_yaml_ones() {
    // Resonances seen at 3000 rpm with their orbit direction (empty where mixed).
    let modes = truth_modes(3000.0);
    let mut csv = String::from("# measured at 3000 rpm\nname,frequency_hz,kind,whirl\n");
    for (k, m) in modes.iter().take(8).enumerate() {
        let whirl = match m.whirl {
            Whirl::Forward | Whirl::Backward => m.whirl.as_str(),
            _ => "",
        };
        csv.push_str(&format!(
            "tap {k},{},{},{whirl}\n",
            m.frequency_hz,
            m.kind.as_str()
        ));
    }
    let targets = targets_from_csv(&csv, Path::new("tap.csv"), (3000.0, 0.0)).expect("csv");
    assert_eq!(targets.len(), 8);
    let parameters = PARAMS
        .lines()
        .filter_map(|l| l.trim().strip_prefix("- "))
        .map(|l| yaml::from_str(l).expect("parameter"))
        .collect();
    let cal = Calibration {
        parameters,
        targets,
        options: FitOptions::default(),
    };
    let p = Problem::new(&start_model(), Path::new("start.yaml"), cal).expect("problem");
    let f = fit(&p).expect("fit");
    assert!(
        ((f.parameters[1].value - TRUTH.1) / TRUTH.1).abs() < 1e-6,
        "{f:#?}"
    );
}

fn err_of(model: &str, targets: &str) -> String {
    let cal = match calibration_from_yaml(targets, Path::new("targets.yaml"), None) {
        Ok(c) => c,
        Err(e) => return e.to_string(),
    };
    match Problem::new(model, Path::new("start.yaml"), cal) {
        Ok(p) => match fit(&p) {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        },
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_inputs_give_errors_naming_what_and_where() {
    let model = start_model();
    let t = "operating: { speed_rpm: 0 }\ntargets:\n  - { name: a, frequency_hz: 100 }\n";
    let cases: [(String, &str); 11] = [
        (
            format!("parameters:\n  - {{ path: \"bearings[0].stiffness.q_q\", lower: 1, upper: 2 }}\n{t}"),
            "no key \"q_q\"",
        ),
        (
            format!("parameters:\n  - {{ path: \"bearings[5].stiffness.x_x\", lower: 1, upper: 2 }}\n{t}"),
            "index 5 out of range",
        ),
        (
            format!("parameters:\n  - {{ path: \"bearings[0].name\", lower: 1, upper: 2 }}\n{t}"),
            "not a number",
        ),
        (
            format!("parameters:\n  - {{ path: \"bearings[0].stiffness.x_x\", lower: 5, upper: 2 }}\n{t}"),
            "lower < upper",
        ),
        (
            "parameters:\n  - { path: \"bearings[0].stiffness.x_x\", lower: 1, upper: 2e9 }\ntargets:\n  - { name: a, frequency_hz: -3, speed_rpm: 0 }\n".into(),
            "targets[0] (a): frequency_hz: must be a finite number > 0",
        ),
        (
            "parameters:\n  - { path: \"bearings[0].stiffness.x_x\", lower: 1, upper: 2e9 }\ntargets:\n  - { name: a, frequency_hz: 30 }\n".into(),
            "no speed_rpm",
        ),
        (
            "parameters:\n  - { path: \"bearings[0].stiffness.x_x\", lower: 1, upper: 2e9 }\ntargets:\n  - { name: a, frequency_hz: 30, speed_rpm: 0, kind: wobbly }\n".into(),
            "kind \"wobbly\"",
        ),
        (
            "parameters:\n  - { path: \"bearings[0].stiffness.x_x\", lower: 1, upper: 2e9 }\ntargets:\n  - { name: a, critical_order: \"mesh Z 1x\", critical_speed_rpm: 3000 }\n".into(),
            "unknown order \"mesh Z 1x\"",
        ),
        (
            "parameters:\n  - { path: \"bearings[0].stiffness.x_x\", lower: 1, upper: 2e9 }\ntargets:\n  - { name: a, frequency_hz: 30, speed_rpm: 0, colour: red }\n".into(),
            "unknown field `colour`",
        ),
        (
            // A bound the model validation rejects: a negative diameter.
            "parameters:\n  - { path: \"shafts[0].elements[1].outer_diameter_mm\", lower: -10, upper: -5 }\ntargets:\n  - { name: a, frequency_hz: 30, speed_rpm: 0 }\n".into(),
            "outer_diameter_mm",
        ),
        (t.to_string(), "no parameters to fit"),
    ];
    for (targets, want) in cases {
        let e = err_of(&model, &targets);
        assert!(
            e.contains(want),
            "expected {want:?} in {e:?}\nfor\n{targets}"
        );
    }
    // CSV: missing column, bad number with its line.
    let e = targets_from_csv("name,freq\na,1\n", Path::new("tap.csv"), (0.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tap.csv") && e.contains("unknown column \"freq\""),
        "{e}"
    );
    let e = targets_from_csv(
        "name,frequency_hz\na,1\nb,x12\n",
        Path::new("tap.csv"),
        (0.0, 0.0),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("tap.csv:3") && e.contains("\"x12\" is not a number"),
        "{e}"
    );
    let e = parameter_from_arg("bearings[0].stiffness.x_x=1e7")
        .unwrap_err()
        .to_string();
    assert!(e.contains("LOWER..UPPER"), "{e}");
}

#[test]
fn the_command_fits_writes_the_marked_file_and_signals_unidentifiable_by_exit_code() {
    let dir = tempfile::tempdir().expect("tempdir");
    let model = dir.path().join("start.yaml");
    let targets = dir.path().join("targets.yaml");
    let out = dir.path().join("fitted.yaml");
    std::fs::write(&model, start_model()).expect("write");
    std::fs::write(&targets, targets_yaml(8, &[], "")).expect("write");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
            .arg("calibrate")
            .arg("--model")
            .arg(&model)
            .arg("--targets")
            .arg(&targets)
            .args(extra)
            .output()
            .expect("run")
    };
    let o = run(&["--output", out.to_str().expect("path"), "--format", "json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let kxx = json["parameters"][0]["value"].as_f64().expect("value");
    assert!(((kxx - TRUTH.0) / TRUTH.0).abs() < 1e-6, "{kxx}");
    let text = std::fs::read_to_string(&out).expect("fitted file");
    assert!(text.contains("# calibrated (was 34000000"), "{text}");
    // A parameter the targets cannot see: fitted, exit code 2, named in the table.
    let o = run(&["--param", "operating.trip_speed_rpm=6100..9000"]);
    assert_eq!(o.status.code(), Some(2));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("operating.trip_speed_rpm") && table.contains("do not depend"),
        "{table}"
    );
    // A bad path: exit 1 with the path and what is there.
    let o = run(&["--param", "bearings[0].stiffness.k_k=1..2"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bearings[0].stiffness.k_k") && err.contains("no key \"k_k\""),
        "{err}"
    );
}

/// Every oscillating or overdamped (non-rigid) mode of `model_text` at 3000 rpm.
fn all_modes(model_text: &str) -> Vec<Mode> {
    let model = Model::from_yaml_str(model_text, Path::new("m.yaml")).expect("model");
    let system = System::new(&model).expect("assembly");
    let op = system.operating_point(3000.0, 0.0).expect("op");
    modal::solve(&system, &op, &ModalOptions::default())
        .expect("solve")
        .modes
        .into_iter()
        .filter(|m| !m.rigid_body)
        .collect()
}

#[test]
fn a_clear_band_moves_every_mode_out_of_it_and_no_further() {
    // "Nothing was seen below F": F = 1.2 × the truth's lowest mode. One stiffness
    // (all four bearing terms tied) must rise until the lowest mode sits at F.
    let truth = rotor_yaml(TRUTH.0, TRUTH.1, TRUTH.2);
    let lowest = all_modes(&truth)[0].frequency_hz;
    let band = 1.2 * lowest;
    let targets = format!(
        "operating: {{ speed_rpm: 3000, load_nm: 0 }}\n\
         parameters:\n  - {{ path: \"bearings[0].stiffness.x_x\", also: [\"bearings[1].stiffness.x_x\", \"bearings[0].stiffness.y_y\", \"bearings[1].stiffness.y_y\"], lower: 1.0e6, upper: 1.0e10 }}\n\
         targets:\n  - {{ name: quiet band, clear_band_hz: [0, {band}], slots: 4 }}\n"
    );
    let p = problem(&rotor_yaml(TRUTH.0, TRUTH.0, TRUTH.2), &targets);
    let before = all_modes(&rotor_yaml(TRUTH.0, TRUTH.0, TRUTH.2));
    let inside = before.iter().filter(|m| m.frequency_hz < band).count();
    assert!(inside >= 2, "the start has {inside} modes inside the band");
    let f = fit(&p).expect("fit");
    // Checked on the written file, solved again by the plain modal solver.
    let text = updated_machine_file(&p, &f, &["clear band".into()]).expect("file");
    let after = all_modes(&text);
    assert!(
        after[0].frequency_hz >= band * (1.0 - 1e-6),
        "lowest mode {} Hz still inside [0, {band}] Hz",
        after[0].frequency_hz
    );
    // The fit stops at the edge: a Gauss–Newton step aims at it, so it overshoots by
    // no more than the curvature of f(k) over one step.
    assert!(
        after[0].frequency_hz <= 1.02 * band,
        "lowest mode {} Hz pushed past the edge {band} Hz",
        after[0].frequency_hz
    );
    assert!(f.cost < 1e-12, "cost {}", f.cost);
    // The table shows the band once: empty, or with the mode left on its edge.
    let rows: Vec<_> = f
        .residuals
        .iter()
        .filter(|r| r.target == "quiet band")
        .collect();
    assert_eq!(rows.len(), 1, "{rows:?}");
    assert!(
        (rows[0].mode_index.is_none() && rows[0].model_value.is_nan())
            || rows[0].error_percent.abs() < 1e-4,
        "{rows:?}"
    );
}

#[test]
fn a_clear_band_with_mode_targets_keeps_the_measured_modes_out_of_it() {
    // The eight measured modes plus "nothing between mode 0 and mode 1": the truth
    // satisfies both, so the fit still recovers it (a measured mode is not counted
    // as inside a band; the band here is the gap the truth leaves).
    let modes = truth_modes(3000.0);
    let (a, b) = (modes[0].frequency_hz * 1.001, modes[1].frequency_hz * 0.999);
    let targets = targets_yaml(8, &[], "")
        + &format!("  - {{ name: gap, clear_band_hz: [{a}, {b}], slots: 2 }}\n");
    let f = fit(&problem(&start_model(), &targets)).expect("fit");
    let want = [TRUTH.0, TRUTH.1, TRUTH.2];
    for (fp, w) in f.parameters.iter().zip(want) {
        assert!(
            ((fp.value - w) / w).abs() < 1e-6,
            "{}: {}",
            fp.path,
            fp.value
        );
    }
}

#[test]
fn multi_start_points_are_seeded_inside_the_bounds_one_per_stratum() {
    let mut targets = targets_yaml(8, &[], "");
    targets = targets.replacen(
        "operating:",
        "options: { starts: 9, seed: 7 }\noperating:",
        1,
    );
    let p = problem(&start_model(), &targets);
    let starts = geared_rotor_monitor::analysis::calibrate::start_vectors(&p);
    assert_eq!(starts.len(), 9);
    assert_eq!(starts[0], p.initial(), "start 0 is the file's values");
    assert_eq!(
        starts,
        geared_rotor_monitor::analysis::calibrate::start_vectors(&p),
        "the same seed gives the same starts"
    );
    for (k, param) in p.parameters.iter().enumerate() {
        // Log-scaled (bounds > 0): strata of ln p; eight samples, eight strata each.
        let (lo, hi) = (param.lower.ln(), param.upper.ln());
        let mut strata: Vec<usize> = starts[1..]
            .iter()
            .map(|s| {
                assert!(s[k] >= param.lower && s[k] <= param.upper, "{s:?}");
                (((s[k].ln() - lo) / (hi - lo)) * 8.0).floor().min(7.0) as usize
            })
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..8).collect::<Vec<_>>(), "parameter {k}");
    }
    let other = targets.replace("seed: 7", "seed: 8");
    assert_ne!(
        starts,
        geared_rotor_monitor::analysis::calibrate::start_vectors(&problem(&start_model(), &other))
    );
}

#[test]
fn multi_start_keeps_the_lowest_cost_of_its_starts_and_beats_a_far_single_start() {
    // A 60 % stiffness error and a 25 % diameter error, frequencies only (no kind
    // or whirl: a tap test without orbit data): nearest-frequency pairing from the
    // file's values stalls in a local minimum with a cost of ≈ 0.11.
    let far = rotor_yaml(1.6e7, 3.6e8, 64.0);
    let plain = |t: String| {
        t.lines()
            .map(|l| match l.find(", kind:") {
                Some(i) => format!("{}, overdamped: false }}", &l[..i]),
                None => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    };
    let single = fit(&problem(&far, &plain(targets_yaml(8, &[], "")))).expect("fit");
    let targets = plain(targets_yaml(8, &[], "")).replacen(
        "operating:",
        "options: { starts: 12, seed: 3 }\noperating:",
        1,
    );
    let multi = fit(&problem(&far, &targets)).expect("fit");
    assert_eq!(multi.starts.len(), 12);
    // Start 0 is the single fit, run again: the same cost to the last bit.
    assert_eq!(multi.starts[0].cost, Some(single.cost));
    let lowest = multi
        .starts
        .iter()
        .filter_map(|s| s.cost)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(multi.cost, lowest);
    assert_eq!(multi.starts[multi.best_start].cost, Some(multi.cost));
    assert!(
        multi.cost < 0.1 * single.cost,
        "best of 12 starts {:.3e} vs the file's start {:.3e}",
        multi.cost,
        single.cost
    );
    // It is not the truth: frequencies alone leave local minima all over this box
    // (the reason a rig engineer adds kinds, whirls and more targets).
    assert!(multi.initial_cost == multi.starts[0].initial_cost.expect("start 0 ran"));
}
