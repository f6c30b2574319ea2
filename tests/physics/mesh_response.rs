//! Mesh-excitation forced response (`analysis::mesh_response`, `response --excitation
//! mesh`) against analytic and independent references:
//!
//! * a spur pair on rigid supports (bearings 1e12 N/m, short thick shafts) is the
//!   one-DOF torsional mesh model m_e δ̈ + c δ̇ + k δ = k e + c ė − k ρ δ_s with
//!   m_e = 1/(r_a²/J_a + r_b²/J_b): against it, the DTE and the dynamic mesh force
//!   for an STE, δ/e = (1 + 2iζr)/(1 − r² + 2iζr) (the damper acts on δ̇ − ė, as in
//!   `sim`), and for a stiffness ripple, δ/(−Pδ_s) = 1/(1 − r² + 2iζr); the force
//!   |F| = m_e ω²|δ|; the force peak at r = 1/√(1 − 2ζ²); each bearing half the
//!   mesh force;
//! * the time-domain simulation (`sim`) of the paper rig, linear (no backlash) with
//!   the same STE and cosine ripple: steady-state amplitudes of helix forces, DTE and
//!   bearing forces at three speeds;
//! * the command's JSON shape and its errors on bad input.

use crate::common::*;
use geared_rotor_monitor::analysis::linspace;
use geared_rotor_monitor::analysis::mesh_response::{
    mesh_response, MeshExcitation, MeshResponseOptions, RippleShape, SteAmplitude,
};
use geared_rotor_monitor::fem::{Dof, System};
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::sim::{
    simulate, SimOptions, SpeedProfile, SteHarmonic, TransmissionError, VariationModel,
};
use num_complex::Complex64;
use std::f64::consts::PI;

const ZETA: f64 = 0.05;
const K_MESH: f64 = 5.0e7;
const PINION_TEETH: f64 = 30.0;

fn spur_on_rigid_supports(damping_n_s_per_m: f64, ripple_p2p: f64) -> Model {
    let bearing =
        "stiffness: { x_x: 1.0e12, y_y: 1.0e12, z_z: 1.0e12, rx_rx: 1.0e12, ry_ry: 1.0e12 }";
    let shaft = "elements: [ { length_mm: 10, outer_diameter_mm: 100 }, { length_mm: 10, outer_diameter_mm: 100 } ]";
    model_from_yaml(&format!(
        r#"
name: spur pair on rigid supports
reference_shaft: pinion
materials:
  steel: {{ youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }}
shafts:
  - {{ name: pinion, material: steel, {shaft} }}
  - {{ name: wheel, material: steel, {shaft} }}
bearings:
  - {{ name: A, at: {{ shaft: pinion, node: 0 }}, {bearing} }}
  - {{ name: B, at: {{ shaft: pinion, node: 2 }}, {bearing} }}
  - {{ name: C, at: {{ shaft: wheel, node: 0 }}, {bearing} }}
  - {{ name: D, at: {{ shaft: wheel, node: 2 }}, {bearing} }}
gear_sets:
  - name: S
    type: spur
    gear_a: {{ shaft: pinion, teeth: {PINION_TEETH}, nodes: [1], body_bore_diameter_mm: 100 }}
    gear_b: {{ shaft: wheel, teeth: 45, nodes: [1], body_bore_diameter_mm: 100 }}
    normal_module_mm: 6.0
    face_width_mm: 40.0
    stiffness: {{ model: constant, stiffness_n_per_m: {K_MESH} }}
    damping: {{ coefficient_n_s_per_m: {damping_n_s_per_m} }}
    variation: {{ peak_to_peak_fraction: {ripple_p2p} }}
operating: {{ min_speed_rpm: 100, max_continuous_speed_rpm: 20000, trip_speed_rpm: 22000 }}
excitation: {{ mesh_harmonics: [1], shaft_orders: [1] }}
"#
    ))
}

/// Rigid-rotation polar inertia of shaft `s` (gear body included): uᵀMu with u the
/// unit θz of every node of the shaft.
fn shaft_polar_inertia(system: &System, s: usize) -> f64 {
    let model = system.model();
    let m = system.mass_matrix();
    let dofs: Vec<usize> = (0..model.shafts[s].node_count())
        .map(|k| model.shafts[s].node(k).dof(Dof::ThetaZ))
        .collect();
    dofs.iter()
        .flat_map(|&i| dofs.iter().map(move |&j| (i, j)))
        .map(|(i, j)| m[(i, j)])
        .sum()
}

/// (model with c = 2ζ√(k m_e), m_e, ω_n).
fn rigid_spur(ripple_p2p: f64) -> (Model, f64, f64) {
    let probe = System::new(&spur_on_rigid_supports(0.0, ripple_p2p)).unwrap();
    let g = &probe.model().meshes[0].geometry;
    let (ra, rb) = (g.base_radius_a_m(), g.base_radius_b_m());
    let me =
        1.0 / (ra * ra / shaft_polar_inertia(&probe, 0) + rb * rb / shaft_polar_inertia(&probe, 1));
    let c = 2.0 * ZETA * (K_MESH * me).sqrt();
    (
        spur_on_rigid_supports(c, ripple_p2p),
        me,
        (K_MESH / me).sqrt(),
    )
}

/// Reference speed (rpm) whose mesh frequency is `w` rad/s.
fn rpm_of_mesh(w: f64) -> f64 {
    w / PINION_TEETH * 30.0 / PI
}

#[test]
fn ste_response_of_a_rigid_spur_pair_is_the_one_dof_mesh_model() {
    let (model, me, wn) = rigid_spur(0.0);
    let system = System::new(&model).unwrap();
    let ste_m = 1.0e-6;
    let ratios = linspace(0.3, 2.0, 86);
    let speeds: Vec<f64> = ratios.iter().map(|r| rpm_of_mesh(r * wn)).collect();
    let r = mesh_response(
        &system,
        &MeshExcitation {
            ste: vec![SteAmplitude {
                gear_set: 0,
                harmonic: 1,
                amplitude_m: ste_m,
                phase_rad: 0.0,
            }],
            ripple: None,
        },
        &[],
        &MeshResponseOptions {
            load_nm: 0.0,
            speeds_rpm: speeds,
            gear_sets: vec![0],
            harmonics: vec![1],
            min_peak_fraction: 0.1,
        },
    )
    .unwrap();
    assert_eq!(r.lines.len(), 1);
    let line = &r.lines[0];
    let (mut worst_far, mut worst_near, mut worst_bearing) = (0.0f64, 0.0f64, 0.0f64);
    for (k, &ratio) in ratios.iter().enumerate() {
        let two_zr = Complex64::new(0.0, 2.0 * ZETA * ratio);
        let dte = (1.0 + two_zr) / (1.0 - ratio * ratio + two_zr) * ste_m;
        let force = me * (ratio * wn).powi(2) * dte.norm();
        let e_dte = line.helices[0].dte_m[k] / dte.norm() - 1.0;
        let e_force = line.set_force_n[k] / force - 1.0;
        assert!((line.frequency_hz[k] * 2.0 * PI / (ratio * wn) - 1.0).abs() < 1e-12);
        let worst = e_dte.abs().max(e_force.abs());
        if (ratio - 1.0).abs() > 0.1 {
            worst_far = worst_far.max(worst);
        } else {
            worst_near = worst_near.max(worst);
        }
        // Rigid supports: each bearing of the symmetric shaft carries half the force
        // less the inertia of the gear on the shafts' shear stiffness, m ω²/k_lateral:
        // measured 2.5e-3 at r = 1, growing as r² (1e-2 at r = 2).
        for b in &line.bearings {
            let rel = b.force_n[k] / (0.5 * line.set_force_n[k]) - 1.0;
            worst_bearing = worst_bearing.max(rel.abs() / ratio.max(1.0).powi(2));
        }
    }
    println!(
        "STE: worst relative error {worst_far:.2e} away from resonance, {worst_near:.2e} \
         near, bearings {worst_bearing:.2e} × max(1, r²)"
    );
    // The residue is the supports' finite rigidity: shear compliance of the shafts in
    // series with the mesh and the gear mass on it (~1e-3 at r = 1, growing as r²).
    assert!(worst_far < 0.01, "{worst_far}");
    assert!(worst_near < 0.01, "{worst_near}");
    assert!(
        worst_bearing < 4e-3,
        "bearing error / max(1, r²): {worst_bearing}"
    );
}

#[test]
fn ripple_response_of_a_rigid_spur_pair_is_the_one_dof_mesh_model() {
    let p2p = 0.1;
    let (model, me, wn) = rigid_spur(p2p);
    let system = System::new(&model).unwrap();
    let load_nm = 200.0;
    let ratios = linspace(0.3, 2.0, 86);
    let speeds: Vec<f64> = ratios.iter().map(|r| rpm_of_mesh(r * wn)).collect();
    let r = mesh_response(
        &system,
        &MeshExcitation {
            ste: Vec::new(),
            ripple: Some(RippleShape::Cosine),
        },
        &[],
        &MeshResponseOptions {
            load_nm,
            speeds_rpm: speeds,
            gear_sets: vec![0],
            harmonics: vec![1, 2],
            min_peak_fraction: 0.1,
        },
    )
    .unwrap();
    // A cosine ripple has no second harmonic: only h = 1 is a line.
    assert_eq!(
        r.lines.len(),
        1,
        "{:?}",
        r.lines.iter().map(|l| l.harmonic).collect::<Vec<_>>()
    );
    let line = &r.lines[0];
    // Spur, θz free in every bearing: the mesh carries W = T/r_base,a.
    let w_static = load_nm / model.meshes[0].geometry.base_radius_a_m();
    let rel_w = line.helices[0].static_force_n[0] / w_static - 1.0;
    assert!(rel_w.abs() < 1e-9, "static force {rel_w}");
    let delta_s = w_static / K_MESH;
    let mut worst_far = 0.0f64;
    for (k, &ratio) in ratios.iter().enumerate() {
        let dte =
            0.5 * p2p * delta_s / Complex64::new(1.0 - ratio * ratio, 2.0 * ZETA * ratio).norm();
        let force = me * (ratio * wn).powi(2) * dte;
        let worst = (line.helices[0].dte_m[k] / dte - 1.0)
            .abs()
            .max((line.set_force_n[k] / force - 1.0).abs());
        if (ratio - 1.0).abs() > 0.1 {
            worst_far = worst_far.max(worst);
        }
        assert!(worst < 0.01, "r = {ratio}: {worst}");
    }
    println!("ripple: worst relative error {worst_far:.2e} away from resonance");
    assert!(worst_far < 0.01, "{worst_far}");
    // The force peak |r²/(1 − r² + 2iζr)| is at r = 1/√(1 − 2ζ²).
    assert_eq!(r.peaks.len(), 1, "{:?}", r.peaks);
    let peak = &r.peaks[0];
    let want = rpm_of_mesh(wn / (1.0 - 2.0 * ZETA * ZETA).sqrt());
    let rel = peak.speed_rpm / want - 1.0;
    println!(
        "force peak at {:.2} rpm, analytic {want:.2} rpm ({rel:.2e})",
        peak.speed_rpm
    );
    assert!(rel.abs() < 0.005, "{rel}");
    let mode = peak.nearest_mode.expect("a mode near the peak");
    assert!(
        (mode.frequency_hz * 2.0 * PI / wn - 1.0).abs() < 0.01,
        "{mode:?}"
    );
    assert!((mode.damping_ratio / ZETA - 1.0).abs() < 0.05, "{mode:?}");
}

/// Complex amplitude Y (signal Re(Y e^{iωt})) of the steady part of a trace.
fn phasor(t: &[f64], y: &[f64], w: f64) -> Complex64 {
    let (amp, phase) = crate::sim_support::fit_harmonic(t, y, w);
    Complex64::from_polar(amp, phase - 0.5 * PI)
}

#[test]
fn rig_mesh_response_matches_the_linear_time_domain_simulation() {
    let mut model = Model::from_file(&crate::sim_support::rig_path()).unwrap();
    // Small ripple: the linearisation drops k̄ρ(δ_d − e), whose share at the mesh
    // frequency is second order, ~(p/2)²·(amplification)².
    let p2p = 0.04;
    for m in &mut model.meshes {
        m.variation_peak_to_peak = p2p;
    }
    let system = System::new(&model).unwrap();
    let (load_nm, ste_m) = (600.0, 0.5e-6);
    let speeds = [2500.0, 3500.0, 4500.0];
    let excitation = MeshExcitation {
        ste: vec![SteAmplitude {
            gear_set: 0,
            harmonic: 1,
            amplitude_m: ste_m,
            phase_rad: 0.0,
        }],
        ripple: Some(RippleShape::Cosine),
    };
    let r = mesh_response(
        &system,
        &excitation,
        &[],
        &MeshResponseOptions {
            load_nm,
            speeds_rpm: speeds.to_vec(),
            gear_sets: vec![0],
            harmonics: vec![1],
            min_peak_fraction: 0.5,
        },
    )
    .unwrap();
    let line = &r.lines[0];
    let mut worst = 0.0f64;
    for (k, &speed_rpm) in speeds.iter().enumerate() {
        let sim = simulate(
            &system,
            SimOptions {
                speed: SpeedProfile::Constant { speed_rpm },
                load_nm,
                steps_per_mesh_cycle: 256.0,
                duration_s: 0.2,
                backlash_m: Some(0.0),
                ste: TransmissionError {
                    harmonics: vec![SteHarmonic {
                        order: 1,
                        amplitude_m: ste_m,
                        phase_rad: 0.0,
                    }],
                },
                variation: VariationModel::Cosine { peak_to_peak: None },
                ..Default::default()
            },
        )
        .unwrap();
        let w = 2.0 * PI * line.frequency_hz[k];
        // Steady state: the last 40 % of the run.
        let start = 6 * sim.time_s.len() / 10;
        let t = &sim.time_s[start..];
        let mut set_force = Complex64::new(0.0, 0.0);
        for (h, series) in sim.helices.iter().zip(&line.helices) {
            assert!(h.contact.iter().all(|c| !c.is_loss()), "stays in contact");
            let rel_static = series.static_force_n[k] / h.static_force_n - 1.0;
            assert!(rel_static.abs() < 1e-6, "{}: static {rel_static}", h.name);
            let f = phasor(t, &h.force_n[start..], w);
            set_force += f;
            let d = phasor(t, &h.dte_m[start..], w).norm();
            let (ef, ed) = (
                f.norm() / series.force_n[k] - 1.0,
                d / series.dte_m[k] - 1.0,
            );
            println!(
                "{speed_rpm} rpm {}: force sim {:.4e} N, freq {:.4e} N ({ef:+.2e}); DTE {ed:+.2e}",
                h.name,
                f.norm(),
                series.force_n[k]
            );
            worst = worst.max(ef.abs()).max(ed.abs());
        }
        let es = set_force.norm() / line.set_force_n[k] - 1.0;
        worst = worst.max(es.abs());
        for (b, series) in sim.bearings.iter().zip(&line.bearings) {
            let (fx, fy) = (
                phasor(t, &b.fx_n[start..], w),
                phasor(t, &b.fy_n[start..], w),
            );
            let major = geared_rotor_monitor::analysis::response::probe_reading(
                geared_rotor_monitor::analysis::response::ProbeDirection::Major,
                fx,
                fy,
            )
            .0;
            let eb = major / series.force_n[k] - 1.0;
            println!("{speed_rpm} rpm bearing {}: {eb:+.2e}", b.name);
            worst = worst.max(eb.abs());
        }
    }
    println!("worst relative difference {worst:.2e}");
    // Measured 2.8e-3 at 256 steps per mesh cycle (1.2e-2 at 128, 6e-2 at 64: the
    // Newmark period error, O(h²), amplified near the rig's modes).
    assert!(worst < 0.01, "{worst}");
}

#[test]
fn response_command_mesh_json_has_the_documented_shape() {
    let out = bin()
        .args(["response", "--model"])
        .arg(repo_path("config/double_helical_rig.yaml"))
        .args(["--excitation", "mesh", "--ste-um", "1", "--ste-um", "0.5:2"])
        .args(["--from-rpm", "2000", "--to-rpm", "5000", "--steps", "31"])
        .args(["--probe", "input:2", "--format", "json", "--quiet"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["speeds_rpm"].as_array().unwrap().len(), 31);
    assert!(v.get("probes").is_none(), "no unbalance part: {v}");
    let lines = v["mesh_forces"].as_array().unwrap();
    // Harmonic 1 (STE + cosine ripple) and 2 (STE only) of the one gear set.
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["gear_set"], "A");
    assert_eq!(lines[1]["harmonic"], 2);
    for l in lines {
        assert_eq!(l["set_force_n"].as_array().unwrap().len(), 31);
        let helices = l["helices"].as_array().unwrap();
        assert_eq!(helices.len(), 2, "double helical");
        for h in helices {
            for key in ["static_force_n", "force_n", "dte_um"] {
                assert_eq!(h[key].as_array().unwrap().len(), 31, "{key}");
            }
        }
        // The second harmonic runs at twice the first's frequency.
        let f = l["frequency_hz"][0].as_f64().unwrap();
        let h = l["harmonic"].as_f64().unwrap();
        assert!((f - h * 31.0 * 2000.0 / 60.0).abs() < 1e-6, "{f}");
    }
    assert_eq!(v["bearing_forces"].as_array().unwrap().len(), 2 * 4);
    assert_eq!(v["mesh_probes"].as_array().unwrap().len(), 2);
    let peaks = v["mesh_peaks"].as_array().unwrap();
    assert!(!peaks.is_empty());
    for k in peaks {
        for key in ["speed_rpm", "frequency_hz", "force_n", "modal_frequency_hz"] {
            assert!(k[key].is_number(), "peak lacks {key}: {k}");
        }
    }
}

#[test]
fn response_command_csv_carries_unbalance_and_mesh_columns() {
    let out = bin()
        .args(["response", "--model"])
        .arg(repo_path("config/double_helical_rig.yaml"))
        .args(["--excitation", "both", "--unbalance", "input:2:100"])
        .args(["--probe", "input:2", "--no-ripple", "--ste-um", "1"])
        .args(["--from-rpm", "2000", "--to-rpm", "5000", "--steps", "11"])
        .args(["--format", "csv", "--quiet"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 12);
    let header: Vec<&str> = rows[0].split(',').collect();
    // speed, probe amplitude + phase, set force, 2 × (helix force, DTE), 4 bearings.
    assert_eq!(header.len(), 1 + 2 + 1 + 4 + 4, "{header:?}");
    assert!(header.contains(&"A h1 set_force_n"), "{header:?}");
    assert!(header.contains(&"A h1 A.2 dte_um"), "{header:?}");
    for r in &rows[1..] {
        assert_eq!(r.split(',').count(), header.len());
        let set: f64 = r.split(',').nth(3).unwrap().parse().unwrap();
        assert!(set > 0.0, "{r}");
    }
}

#[test]
fn response_command_rejects_bad_mesh_input() {
    let model = repo_path("config/double_helical_rig.yaml");
    for (args, needle) in [
        (
            vec!["--excitation", "mesh", "--gear-set", "Z"],
            "no gear set \"Z\" (known: A)",
        ),
        (
            vec!["--excitation", "mesh", "--ste-um", "1:0"],
            "harmonic 0 is the static load",
        ),
        (
            vec!["--excitation", "mesh", "--ste-um=-1"],
            "must be finite and ≥ 0",
        ),
        (
            vec!["--excitation", "mesh", "--ste-um", "one"],
            "is not a number",
        ),
        (vec!["--excitation", "mesh", "--no-ripple"], "no source"),
        (
            vec!["--excitation", "both", "--ste-um", "1"],
            "needs at least one --unbalance",
        ),
        (
            vec![
                "--ste-um",
                "1",
                "--unbalance",
                "input:2:10",
                "--probe",
                "input:2",
            ],
            "need --excitation mesh or both",
        ),
    ] {
        let out = bin()
            .args(["response", "--model"])
            .arg(&model)
            .args(["--steps", "5"])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
