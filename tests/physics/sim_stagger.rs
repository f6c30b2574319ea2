//! Parametric excitation of the double-helical rig by the time-varying mesh
//! stiffness alone (no STE, no backlash): with the helices in phase the total
//! dynamic mesh force has a strong mesh-order component; staggering the second
//! helix by half a mesh period cancels most of it in the total (the two helices are
//! nearly mirror images), while each helix's own ripple stays.

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::sim::report::total_dynamic_force;
use geared_rotor_monitor::sim::{simulate, SimOptions, SpeedProfile, VariationModel};
use std::f64::consts::PI;

/// (mesh-order amplitude of the total dynamic force, of helix 1's dynamic force), N.
fn mesh_order_amplitudes(stagger: f64) -> (f64, f64) {
    let mut model = Model::from_file(&crate::sim_support::rig_path()).expect("rig");
    model.meshes[1].variation_phase = stagger;
    let system = System::new(&model).expect("assembly");
    let opts = SimOptions {
        speed: SpeedProfile::Constant { speed_rpm: 3000.0 },
        duration_s: 0.05,
        load_nm: 600.0,
        backlash_m: Some(0.0),
        variation: VariationModel::Rectangular {
            peak_to_peak: Some(0.15),
        },
        ..Default::default()
    };
    let r = simulate(&system, opts).expect("simulation");
    let omega = 2.0 * PI * 31.0 * 3000.0 / 60.0;
    let start = r.time_s.len() / 2;
    let total = total_dynamic_force(&r);
    let (a_total, _) = crate::sim_support::fit_harmonic(&r.time_s[start..], &total[start..], omega);
    let h1: Vec<f64> = r.helices[0]
        .force_n
        .iter()
        .map(|f| f - r.helices[0].static_force_n)
        .collect();
    let (a_h1, _) = crate::sim_support::fit_harmonic(&r.time_s[start..], &h1[start..], omega);
    (a_total, a_h1)
}

#[test]
fn half_period_stagger_cancels_the_mesh_order_force() {
    let (in_phase_total, in_phase_h1) = mesh_order_amplitudes(0.0);
    let (staggered_total, staggered_h1) = mesh_order_amplitudes(0.5);
    println!(
        "mesh order: total {in_phase_total:.2} N in phase, {staggered_total:.2} N staggered; \
         helix 1 {in_phase_h1:.2} N / {staggered_h1:.2} N"
    );
    assert!(in_phase_total > 50.0, "ripple excites the mesh order");
    // Staggered, the helices' mesh-order forces are near mirror images and cancel in
    // the total. Each helix rings more than in phase (≈ 2.5×, measured): their opposite
    // axial thrusts now drive the rig's axial/rocking modes near 1.34 kHz, which the
    // calibrated bearing damping leaves resonant (C = 1 s × K locked them). The total
    // still falls by more than half.
    assert!(
        staggered_total < 0.25 * 2.0 * staggered_h1,
        "the helices cancel in the total"
    );
    assert!(staggered_total < 0.5 * in_phase_total);
    assert!(staggered_h1 > 0.2 * in_phase_h1, "each helix still rings");
}
