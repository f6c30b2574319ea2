//! Unbalance response (`analysis::response`, the `response` command) against
//! analytic and independent references:
//!
//! * a Jeffcott rotor (a disk on a rigid shaft on two isotropic damped bearings):
//!   amplitude and phase at every speed against
//!   X = m e Ω² / (k − m Ω² + i c Ω), the peak at Ω = ω_n/√(1 − 2ζ²), the half-power
//!   AF against the same construction on the analytic curve, and the orbit circular
//!   forward;
//! * ROSS's `run_unbalance_response` on a two-disk shaft and a spur gear pair
//!   (`benches/peer/ross_unbalance.py --check`: amplitudes within 2e-3 of the
//!   probe's largest amplitude and phases within 0.5° at every speed), when a
//!   Python with ROSS is given in `GRM_PEER_PYTHON` (as `tests/cli/peer_ross.rs`);
//! * the command's JSON shape and its errors on bad input.

use crate::common::*;
use geared_rotor_monitor::analysis::linspace;
use geared_rotor_monitor::analysis::response::{
    response_at, unbalance_response, Probe, ProbeDirection, ResponseOptions, Unbalance,
};
use geared_rotor_monitor::fem::System;
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

const ZETA: f64 = JEFFCOTT_ZETA;
const ME_KG_M: f64 = 1.0e-4;

fn analytic(m: f64, k: f64, c: f64, w: f64) -> num_complex::Complex64 {
    num_complex::Complex64::new(ME_KG_M * w * w, 0.0)
        / num_complex::Complex64::new(k - m * w * w, c * w)
}

fn rpm(w: f64) -> f64 {
    w * 30.0 / PI
}

#[test]
fn jeffcott_amplitude_phase_peak_and_af_are_analytic() {
    let (model, m, k, c) = jeffcott();
    let system = System::new(&model).unwrap();
    let node = model.shafts[0].file_node(1).unwrap();
    let unbalance = [Unbalance {
        shaft: 0,
        node,
        mass_eccentricity_kg_m: ME_KG_M,
        phase_deg: 0.0,
    }];
    let probes = [
        Probe {
            name: "x".into(),
            node,
            direction: ProbeDirection::X,
        },
        Probe {
            name: "y".into(),
            node,
            direction: ProbeDirection::Y,
        },
        Probe {
            name: "major".into(),
            node,
            direction: ProbeDirection::Major,
        },
    ];
    let wn = (k / m).sqrt();
    let speeds = linspace(0.2 * rpm(wn), 3.0 * rpm(wn), 141);
    let r = unbalance_response(
        &system,
        &unbalance,
        &probes,
        &ResponseOptions {
            load_nm: 0.0,
            speeds_rpm: speeds.clone(),
            min_peak_fraction: 0.01,
        },
    )
    .unwrap();
    // Amplitude within 1e-4 relative, phase within 0.01° at every speed (the shaft's
    // flexibility is ~2e-5 of the bearings').
    for (i, &n) in speeds.iter().enumerate() {
        let x = analytic(m, k, c, n * PI / 30.0);
        for p in &r.probes {
            let a = p.amplitude_m[i];
            assert!(
                (a - x.norm()).abs() <= 1e-4 * x.norm(),
                "{} at {n} rpm: {a} vs {}",
                p.name,
                x.norm()
            );
        }
        let phase_x = r.probes[0].phase_deg[i];
        let want = x.arg().to_degrees();
        let d = (phase_x - want + 540.0).rem_euclid(360.0) - 180.0;
        assert!(d.abs() < 0.01, "x phase at {n} rpm: {phase_x} vs {want}");
        // Forward circular orbit: y lags x by 90°.
        let dy = (r.probes[1].phase_deg[i] - phase_x + 90.0 + 540.0).rem_euclid(360.0) - 180.0;
        assert!(dy.abs() < 0.01, "y − x phase at {n} rpm: {dy}");
    }
    // Phase: ~0 well below, −90° at ω_n, towards −180° well above.
    let at_wn = response_at(&system, 0.0, rpm(wn), &unbalance, &probes[..1]).unwrap()[0];
    assert!(
        (at_wn.1.to_degrees() + 90.0).abs() < 0.01,
        "{}",
        at_wn.1.to_degrees()
    );

    // One peak per probe, at the analytic peak speed within 2e-5.
    let peak_w = wn / (1.0 - 2.0 * ZETA * ZETA).sqrt();
    assert_eq!(r.peaks.len(), 3, "{:?}", r.peaks);
    // Half-power points of the analytic curve, by bisection on |X(Ω)|.
    let amp = |w: f64| analytic(m, k, c, w).norm();
    let half = amp(peak_w) / 2f64.sqrt();
    let bisect = |mut a: f64, mut b: f64| {
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if (amp(mid) >= half) == (amp(a) >= half) {
                a = mid
            } else {
                b = mid
            }
        }
        0.5 * (a + b)
    };
    let (w1, w2) = (bisect(0.5 * wn, peak_w), bisect(peak_w, 2.0 * wn));
    let af_analytic = peak_w / (w2 - w1);
    for p in &r.peaks {
        assert!(
            (p.speed_rpm - rpm(peak_w)).abs() < 2e-5 * rpm(peak_w),
            "{}: {} vs {}",
            p.probe,
            p.speed_rpm,
            rpm(peak_w)
        );
        assert!((p.amplitude_m - amp(peak_w)).abs() < 1e-4 * amp(peak_w));
        let af = p
            .amplification_factor
            .expect("both half-power points inside the sweep");
        assert!(
            (af - af_analytic).abs() < 1e-4 * af_analytic,
            "AF {af} vs {af_analytic}"
        );
        // And the modal AF 1/(2ζ) of the cylindrical mode, within 1e-3.
        let modal = p.nearest_mode.expect("a mode near the peak");
        assert!(
            (modal.amplification_factor - 1.0 / (2.0 * ZETA)).abs() < 1e-3 / (2.0 * ZETA),
            "{modal:?}"
        );
        // Separation margin from the envelope: the peak (≈500 rpm) is below 1500 rpm.
        let sm = 100.0 * (1500.0 - p.speed_rpm) / 1500.0;
        assert!(
            (p.margin.margin_percent - sm).abs() < 1e-9,
            "{:?}",
            p.margin
        );
    }
    // The analytic AF differs from 1/(2ζ) by O(ζ²) only.
    assert!(
        (af_analytic * 2.0 * ZETA - 1.0).abs() < 0.02,
        "{af_analytic}"
    );
}

#[test]
fn two_unbalances_superpose_and_phase_rotates_the_response() {
    let (model, ..) = jeffcott();
    let system = System::new(&model).unwrap();
    let node = model.shafts[0].file_node(1).unwrap();
    let probe = [Probe {
        name: "x".into(),
        node,
        direction: ProbeDirection::X,
    }];
    let u = |phase_deg: f64| Unbalance {
        shaft: 0,
        node,
        mass_eccentricity_kg_m: ME_KG_M,
        phase_deg,
    };
    let one = response_at(&system, 0.0, 900.0, &[u(0.0)], &probe).unwrap()[0];
    let turned = response_at(&system, 0.0, 900.0, &[u(40.0)], &probe).unwrap()[0];
    assert!((turned.0 - one.0).abs() < 1e-12 * one.0);
    let d = (turned.1 - one.1).to_degrees();
    assert!((d - 40.0).abs() < 1e-9, "{d}");
    // Opposite unbalances in one plane cancel.
    let none = response_at(&system, 0.0, 900.0, &[u(0.0), u(180.0)], &probe).unwrap()[0];
    assert!(none.0 < 1e-12 * one.0, "{}", none.0);
}

#[test]
fn response_command_json_has_the_documented_shape() {
    let out = bin()
        .args(["response", "--model"])
        .arg(repo_path("config/single_shaft_rotor.yaml"))
        .args([
            "--unbalance",
            "rotor:1:100",
            "--unbalance",
            "rotor:2:100:90",
        ])
        .args(["--probe", "rotor:1:major", "--probe", "rotor:3"])
        .args([
            "--from-rpm",
            "1000",
            "--to-rpm",
            "12000",
            "--steps",
            "60",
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
    assert_eq!(v["speeds_rpm"].as_array().unwrap().len(), 60);
    let probes = v["probes"].as_array().unwrap();
    assert_eq!(probes.len(), 2);
    assert_eq!(probes[0]["name"], "rotor:1:major");
    assert_eq!(probes[1]["name"], "rotor:3:x");
    for p in probes {
        assert_eq!(p["amplitude_um"].as_array().unwrap().len(), 60);
        assert_eq!(p["phase_deg"].as_array().unwrap().len(), 60);
    }
    let peaks = v["peaks"].as_array().unwrap();
    assert!(!peaks.is_empty(), "the rotor has criticals below 12000 rpm");
    for k in peaks {
        for key in [
            "probe",
            "speed_rpm",
            "amplitude_um",
            "amplification_factor",
            "separation_margin_percent",
        ] {
            assert!(k.get(key).is_some(), "peak lacks {key}: {k}");
        }
        // The response AF and the modal AF of the nearest mode agree within 25 % on
        // this lightly damped rotor (they differ by the modes' overlap and ζ²).
        let (af, modal) = (
            k["amplification_factor"].as_f64().unwrap(),
            k["modal_amplification_factor"].as_f64().unwrap(),
        );
        assert!((af / modal - 1.0).abs() < 0.25, "{k}");
    }
}

#[test]
fn response_command_rejects_bad_unbalance_and_probe() {
    let model = repo_path("config/single_shaft_rotor.yaml");
    for (args, needle) in [
        (
            vec!["--unbalance", "rotor:9:100", "--probe", "rotor:1"],
            "has nodes 0..=4, not 9",
        ),
        (
            vec!["--unbalance", "shaft:1:100", "--probe", "rotor:1"],
            "no shaft \"shaft\"",
        ),
        (
            vec!["--unbalance", "rotor:1:ten", "--probe", "rotor:1"],
            "is not a number",
        ),
        (
            vec!["--unbalance", "rotor:1:10", "--probe", "rotor:1:z"],
            "is not x, y or major",
        ),
        (
            vec!["--unbalance", "rotor:1", "--probe", "rotor:1"],
            "expected SHAFT:NODE:G_MM",
        ),
    ] {
        let out = bin()
            .args(["response", "--model"])
            .arg(&model)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn ross_agrees_on_the_unbalance_response_of_a_two_disk_shaft_and_a_spur_pair() {
    let python = match std::env::var_os("GRM_PEER_PYTHON").filter(|p| !p.is_empty()) {
        Some(p) => p,
        None => {
            assert!(
                std::env::var_os("CI").is_none_or(|v| v.is_empty()),
                "CI is set but GRM_PEER_PYTHON is not: the ROSS unbalance comparison cannot run"
            );
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "SKIPPED ross unbalance comparison: GRM_PEER_PYTHON is not set (see tests/cli/peer_ross.rs)"
            );
            return;
        }
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/peer/ross_unbalance.py");
    let out = Command::new(python)
        .arg(&script)
        .arg("--bin")
        .arg(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .arg("--check")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("worst amplitude difference"), "{stdout}");
    for case in ["single ", "spur "] {
        assert_eq!(
            stdout.lines().filter(|l| l.starts_with(case)).count(),
            4,
            "{stdout}"
        );
    }
}
