//! API 684 level I stability (`analysis::stability`, the `stability` command) against
//! the analytic Jeffcott rotor with cross-coupling: a disk on a rigid shaft on two
//! isotropic damped bearings, Q at the disk. In z = x + iy the cylindrical mode obeys
//! m z̈ + c ż + (k − iQ) z = 0, so the forward root is the root of
//! m s² + c s + k − iQ = 0 with Im s > 0, its log dec −2π Re s / Im s, and the log dec
//! reaches 0 exactly at Q = c √(k/m). Tolerances: log dec within 2e-4 absolute, the
//! crossings within 1e-4 relative (the shaft is rigid to ~2e-5).

mod common;
use common::*;
use geared_rotor_monitor::analysis::linspace;
use geared_rotor_monitor::analysis::stability::{stability, StabilityOptions};
use geared_rotor_monitor::fem::System;
use num_complex::Complex64;
use std::f64::consts::PI;
use std::process::Command;

const ZETA: f64 = JEFFCOTT_ZETA;

fn analytic_log_dec(m: f64, k: f64, c: f64, q: f64) -> f64 {
    let disc = (Complex64::new(c * c, 0.0) - 4.0 * m * Complex64::new(k, -q)).sqrt();
    let roots = [(-c + disc) / (2.0 * m), (-c - disc) / (2.0 * m)];
    let s = roots
        .into_iter()
        .find(|s| s.im > 0.0)
        .expect("a forward root");
    -2.0 * PI * s.re / s.im
}

#[test]
fn jeffcott_log_dec_and_threshold_are_analytic() {
    let (model, m, k, c) = jeffcott();
    let system = System::new(&model).unwrap();
    let q_threshold = c * (k / m).sqrt();
    let q = linspace(0.0, 2.0 * q_threshold, 21);
    let s = stability(
        &system,
        &StabilityOptions {
            speed_rpm: 3000.0,
            load_nm: 0.0,
            node: model.shafts[0].file_node(1).unwrap(),
            q_n_per_m: q.clone(),
        },
    )
    .unwrap();
    for (i, &qv) in q.iter().enumerate() {
        let want = analytic_log_dec(m, k, c, qv);
        let got = s.first_forward.log_dec[i];
        assert!((got - want).abs() < 2e-4, "Q {qv}: log dec {got} vs {want}");
    }
    let q0 = s.q_at_log_dec_0.expect("crosses 0 inside 0..2Q*");
    assert!(
        (q0 / q_threshold - 1.0).abs() < 1e-4,
        "{q0} vs {q_threshold}"
    );
    // The 0.1 crossing against the analytic curve, by bisection on it.
    let (mut a, mut b) = (0.0, q_threshold);
    for _ in 0..100 {
        let mid = 0.5 * (a + b);
        if analytic_log_dec(m, k, c, mid) >= 0.1 {
            a = mid
        } else {
            b = mid
        }
    }
    let q01 = s.q_at_log_dec_0_1.expect("crosses 0.1");
    assert!((q01 / a - 1.0).abs() < 1e-3, "{q01} vs {a}");
    // At Q = 0 the log dec is the viscous one, 2πζ/√(1 − ζ²).
    let ld0 = 2.0 * PI * ZETA / (1.0 - ZETA * ZETA).sqrt();
    assert!((s.first_forward.log_dec[0] - ld0).abs() < 2e-4);
}

#[test]
fn stability_command_json_and_errors() {
    let model = repo_path("config/single_shaft_rotor.yaml");
    let out = Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .args(["stability", "--model"])
        .arg(&model)
        .args([
            "--speed-rpm",
            "9000",
            "--node",
            "rotor:1",
            "--q-max",
            "1e6",
            "--steps",
            "6",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["q_n_per_m"].as_array().unwrap().len(), 6);
    let ld = v["log_dec"].as_array().unwrap();
    assert_eq!(ld.len(), 6);
    // Forward cross-coupling destabilises the first forward mode: log dec falls with Q.
    let ld: Vec<f64> = ld.iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(ld.windows(2).all(|w| w[1] < w[0]), "{ld:?}");
    let q0 = v["q_at_log_dec_0"]
        .as_f64()
        .expect("crosses 0 below 1e6 N/m");
    assert!(q0 > 0.0 && q0 < 1e6);

    for (args, needle) in [
        (vec!["--node", "rotor:7"], "has nodes 0..=4, not 7"),
        (vec!["--node", "rotor"], "expected SHAFT:NODE"),
        (vec!["--node", "rotor:1", "--q-max", "-5"], "need Q > 0"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
            .args(["stability", "--model"])
            .arg(&model)
            .args(["--speed-rpm", "9000"])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}
