//! API 684 level I stability (`analysis::stability`, the `stability` command) against
//! the analytic Jeffcott rotor with cross-coupling: a disk on a rigid shaft on two
//! isotropic damped bearings, Q at the disk. In z = x + iy the cylindrical mode obeys
//! m z̈ + c ż + (k − iQ) z = 0, so the forward root is the root of
//! m s² + c s + k − iQ = 0 with Im s > 0, its log dec −2π Re s / Im s, and the log dec
//! reaches 0 exactly at Q = c √(k/m). Tolerances: log dec within 2e-4 absolute, the
//! crossings within 1e-4 relative (the shaft is rigid to ~2e-5).

use crate::common::*;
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

/// Log decs over Q at the input shaft's mid node of `file` at 4000 rpm, 200 N·m.
fn rig_log_decs(file: &str, q: &[f64]) -> geared_rotor_monitor::analysis::stability::Stability {
    let model = geared_rotor_monitor::model::Model::from_file(&repo_path(file)).unwrap();
    let system = System::new(&model).unwrap();
    stability(
        &system,
        &StabilityOptions {
            speed_rpm: 4000.0,
            load_nm: 200.0,
            node: model.shafts[0].file_node(3).unwrap(),
            q_n_per_m: q.to_vec(),
        },
    )
    .unwrap()
}

#[test]
fn the_bundled_rigs_first_forward_mode_is_followed_smoothly_to_instability() {
    // Forward cross-coupling at one node lowers the log dec of the first forward mode
    // steadily: a monotone curve, a frequency that moves by a few per cent at most (the
    // same mode, followed by its shape), and a Q at log dec 0 inside the range.
    let q = linspace(0.0, 5e6, 26);
    let s = rig_log_decs("config/double_helical_rig.yaml", &q);
    let ld = &s.first_forward.log_dec;
    let f = &s.first_forward.frequency_hz;
    assert!(ld.iter().all(|v| v.is_finite()), "the mode is lost: {ld:?}");
    assert!(ld.windows(2).all(|w| w[1] < w[0]), "not monotone: {ld:?}");
    assert!(ld[0] > 0.0 && ld[0] < 1.0, "log dec at Q = 0: {}", ld[0]);
    let (lo, hi) = f
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(
        hi / lo < 1.05,
        "frequency {lo:.1}…{hi:.1} Hz: another mode was taken"
    );
    let q0 = s.q_at_log_dec_0.expect("log dec 0 inside 0…5e6 N/m");
    assert!(q0 > 0.0 && q0 < 5e6);
    // Just below the crossing the curve is above 0 and just above it below (the bisection
    // follows the same shape).
    let near = rig_log_decs("config/double_helical_rig.yaml", &[0.99 * q0, 1.01 * q0]);
    assert!(near.first_forward.log_dec[0] > 0.0 && near.first_forward.log_dec[1] < 0.0);
}

#[test]
fn the_literal_damping_variant_does_not_jump_to_another_mode() {
    // With C = 1 s × K most low modes are overdamped; the followed mode must stay the
    // one it started as (NaN once lost), never a root leaving the overdamped set.
    let q = linspace(0.0, 2e6, 21);
    let s = rig_log_decs(
        "config/variants/double_helical_rig_literal_damping.yaml",
        &q,
    );
    let f = &s.first_forward.frequency_hz;
    let ld = &s.first_forward.log_dec;
    let f0 = f[0];
    assert!(
        f0.is_finite() && ld[0].is_finite(),
        "a forward mode at Q = 0"
    );
    for (k, (&fk, &lk)) in f.iter().zip(ld).enumerate() {
        if fk.is_finite() {
            assert!(
                (fk / f0 - 1.0).abs() < 0.1,
                "step {k}: {fk:.1} Hz vs {f0:.1} Hz at Q = 0"
            );
            assert!(
                lk < 2.0 * ld[0].max(1.0),
                "step {k}: log dec {lk} jumps from {}",
                ld[0]
            );
        }
    }
}
