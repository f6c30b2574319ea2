//! A 12,006-DOF model through the commands a user runs on it: `check-model` works
//! on the sparse storage, a dense `modal` is refused up front with the memory it
//! would need, and the lowest 20 modes (shift-invert Arnoldi, chosen by the session)
//! are verified and equal the analytic Timoshenko pinned–pinned bending and free–free
//! torsion frequencies of the uniform shaft. At standstill every bending frequency is
//! an exactly degenerate pair: it must come back as two orthogonal shapes, one forward
//! and one backward whirl (the split the pair takes as speed rises).
//!
//! Wall times of the same commands are in `benches/large_model.rs` (timed assertions
//! in tests are flaky).

use crate::common::bin;
use std::f64::consts::PI;
use std::path::PathBuf;

const E: f64 = 2.1e11;
const RHO: f64 = 7800.0;
const NU: f64 = 0.3;
const LENGTH: f64 = 20.0;
const DIAMETER: f64 = 0.2;

/// A uniform steel shaft in two equal halves, pinned laterally at both ends by springs,
/// held axially at one end, torsionally free.
struct LineShaft {
    name: &'static str,
    half_length_mm: u32,
    diameter_mm: u32,
    elements_per_half: u32,
    lateral_n_m: &'static str,
    axial_n_m: &'static str,
    max_rpm: u32,
    trip_rpm: u32,
}

fn line_shaft_yaml(s: &LineShaft) -> String {
    let element = format!(
        "      - {{ length_mm: {}, outer_diameter_mm: {}, subdivide: {} }}\n",
        s.half_length_mm, s.diameter_mm, s.elements_per_half
    );
    format!(
        "name: {}\nreference_shaft: s\nmaterials:\n  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}\n\
         shafts:\n  - name: s\n    material: steel\n    elements:\n{element}{element}\
         bearings:\n  - {{ name: left, at: {{ shaft: s, node: 0 }}, stiffness: {{ x_x: {k}, y_y: {k}, z_z: {a} }} }}\n\
         \x20 - {{ name: right, at: {{ shaft: s, node: 2 }}, stiffness: {{ x_x: {k}, y_y: {k} }} }}\n\
         operating: {{ min_speed_rpm: 0, max_continuous_speed_rpm: {}, trip_speed_rpm: {} }}\n",
        s.name,
        s.max_rpm,
        s.trip_rpm,
        k = s.lateral_n_m,
        a = s.axial_n_m,
    )
}

/// A 20 m, 200 mm steel shaft in 2000 elements (2001 nodes, 12,006 DOF), pinned at
/// both ends by stiff springs (1e14 N/m against a bending stiffness ~1e5 N/m: the
/// supports move the frequencies by ~1e-9), axially held at one end, torsionally free.
fn write_model() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("grm-large-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("line_shaft.yaml");
    std::fs::write(
        &path,
        line_shaft_yaml(&LineShaft {
            name: "20 m line shaft, 2000 elements",
            half_length_mm: 10000,
            diameter_mm: 200,
            elements_per_half: 1000,
            lateral_n_m: "1.0e14",
            axial_n_m: "1.0e12",
            max_rpm: 1000,
            trip_rpm: 1100,
        }),
    )
    .unwrap();
    path
}

/// Pinned–pinned Timoshenko beam, mode n (as in tests/physics/analytic_shaft.rs).
fn timoshenko_pinned_hz(n: usize) -> f64 {
    let g = E / (2.0 * (1.0 + NU));
    let a = PI * DIAMETER * DIAMETER / 4.0;
    let i = PI * DIAMETER.powi(4) / 64.0;
    let kappa = 6.0 * (1.0 + NU) / (7.0 + 6.0 * NU);
    let k = n as f64 * PI / LENGTH;
    let (p, q, r) = (
        kappa * g * a * k * k,
        E * i * k * k + kappa * g * a,
        (kappa * g * a * k).powi(2),
    );
    let (qa, qb, qc) = (RHO * a * RHO * i, p * RHO * i + q * RHO * a, p * q - r);
    let s = (qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    s.sqrt() / (2.0 * PI)
}

#[test]
fn check_model_of_12000_dof_runs_on_the_sparse_storage() {
    let model = write_model();
    let out = bin().arg("check-model").arg(&model).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("12006"), "DOF count missing:\n{text}");
}

#[test]
fn dense_modal_of_12000_dof_is_refused_with_the_memory_it_needs() {
    let model = write_model();
    let out = bin()
        .args(["modal", "--speed-rpm", "0", "--model"])
        .arg(&model)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    // 61·8·n² bytes for n = 12006: 65.5 GiB.
    assert!(err.contains("12006 DOF needs about 65.5 GiB"), "{err}");
    assert!(err.contains("--modes"), "no hint: {err}");
}

#[test]
fn lowest_20_modes_of_12000_dof_are_verified_and_analytic() {
    let model = write_model();
    let out = bin()
        .args([
            "modal",
            "--speed-rpm",
            "0",
            "--modes",
            "20",
            "--format",
            "json",
            "--timing",
        ])
        .arg("--model")
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["dof"], 12006);
    assert_eq!(v["timing"]["method"], "arnoldi", "{}", v["timing"]);
    assert_eq!(
        v["verified"], true,
        "worst residual {}",
        v["worst_residual"]
    );
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 20);
    assert_eq!(
        modes[0]["rigid_body"], true,
        "free torsional rotation first"
    );
    assert_eq!(modes[0]["kind"], "torsional");
    let hz = |m: &serde_json::Value| m["frequency_hz"].as_f64().unwrap();

    // Bending: mode n of the beam is the pair 2n−1, 2n among the lateral modes.
    let lateral: Vec<&serde_json::Value> =
        modes.iter().filter(|m| m["kind"] == "lateral").collect();
    assert!(lateral.len() >= 16, "{} lateral modes", lateral.len());
    let mut worst: f64 = 0.0;
    for n in 1..=8 {
        let want = timoshenko_pinned_hz(n);
        let pair = [lateral[2 * n - 2], lateral[2 * n - 1]];
        for m in pair {
            let err = (hz(m) - want).abs() / want;
            worst = worst.max(err);
            // 2000 cubic elements leave a discretisation error of ~1e-9 at n = 8.
            assert!(
                err < 1e-6,
                "bending n = {n}: {} Hz against {want} Hz",
                hz(m)
            );
        }
        let whirls: Vec<&str> = pair.iter().map(|m| m["whirl"].as_str().unwrap()).collect();
        assert!(
            whirls.contains(&"forward") && whirls.contains(&"backward"),
            "bending n = {n} at standstill: whirls {whirls:?} (want one forward, one backward)"
        );
    }
    eprintln!("worst bending error against Timoshenko: {worst:.2e}");

    // Torsion, free–free: f = n/(2L)·√(G/ρ).
    let g = E / (2.0 * (1.0 + NU));
    let torsion_hz = (g / RHO).sqrt() / (2.0 * LENGTH);
    let torsional: Vec<f64> = modes
        .iter()
        .filter(|m| m["kind"] == "torsional" && m["rigid_body"] == false)
        .map(hz)
        .collect();
    assert!(!torsional.is_empty(), "no torsional mode below the 20th");
    let err = (torsional[0] - torsion_hz).abs() / torsion_hz;
    assert!(
        err < 1e-6,
        "torsion: {} Hz against {torsion_hz} Hz",
        torsional[0]
    );

    for m in modes {
        let r = m["relative_residual"].as_f64().unwrap_or(f64::INFINITY);
        assert!(r.is_finite(), "mode {} has no residual", m["index"]);
    }
}

/// Past the continuation's size (here 606 DOF: a 5 m, 100 mm shaft in 100 elements)
/// the critical speeds are refined by Newton on the sparse bordered Jacobian (no dense
/// (n+1)² factorisation exists there). Each one must be a root of the plain
/// definition, g(N) = f_mode(N) − f_order(N): g changes sign between N_c ∓ 2× the
/// tolerance, each side solved afresh by the session's own Arnoldi path, the mode
/// picked by its MAC with the crossing's shape. Forward and backward whirl of each
/// bending pair split by a fraction of an rpm here, so the pick must tell them apart.
#[test]
fn critical_speeds_past_the_continuation_size_are_roots_of_their_order_line() {
    use geared_rotor_monitor::analysis::{
        critical_speeds_in_window, excitation_orders, tracking::mac_matrix, CriticalOptions,
    };
    use geared_rotor_monitor::fem::System;
    use geared_rotor_monitor::modal::{ModalSession, Solver, Want};
    use geared_rotor_monitor::model::Model;

    let text = line_shaft_yaml(&LineShaft {
        name: "5 m shaft, 100 elements",
        half_length_mm: 2500,
        diameter_mm: 100,
        elements_per_half: 50,
        lateral_n_m: "1.0e12",
        axial_n_m: "1.0e10",
        max_rpm: 2500,
        trip_rpm: 2750,
    });
    let model = Model::from_yaml_str(&text, std::path::Path::new("shaft_606.yaml")).unwrap();
    let system = System::new(&model).unwrap();
    assert_eq!(system.dof_count(), 606);
    assert!(system.dof_count() > geared_rotor_monitor::modal::session::CONTINUATION_MAX_DOF);
    let orders = excitation_orders(&model);
    let options = CriticalOptions::default();
    let found = critical_speeds_in_window(&system, 0.0, 0.0, 2500.0, &orders, &options).unwrap();
    // 1× and 2× of the first two bending pairs (≈ 8 and 33 Hz) lie below 2500 rpm.
    assert!(found.len() >= 6, "{} critical speeds", found.len());
    let mut session = ModalSession::new(Solver::Fast);
    for c in &found {
        let order = orders.iter().find(|o| o.name == c.order).unwrap();
        let g = |speed: f64, session: &mut ModalSession| {
            let op = system.operating_point(speed, 0.0).unwrap();
            let r = session
                .solve(&system, &op, &Want::Lowest(c.mode + 6))
                .unwrap();
            assert!(r.verified, "{speed} rpm: unverified");
            let shapes: Vec<&[_]> = r.modes.iter().map(|m| m.shape.as_slice()).collect();
            let macs = mac_matrix(&[c.shape.as_slice()], &shapes);
            let (best, score) =
                macs[0]
                    .iter()
                    .enumerate()
                    .fold((0, 0.0), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
            assert!(score > 0.9, "{} at {speed} rpm: best MAC {score}", c.order);
            r.modes[best].damped_frequency_hz - order.frequency_hz(speed)
        };
        let step = 2.0 * options.tolerance_rpm;
        let (below, above) = (
            g(c.speed_rpm - step, &mut session),
            g(c.speed_rpm + step, &mut session),
        );
        assert!(
            below * above <= 0.0,
            "{} mode {} at {:.4} rpm: g = {below:.3e} Hz at −{step} rpm and {above:.3e} Hz at +{step} rpm",
            c.order,
            c.mode,
            c.speed_rpm
        );
    }
}
