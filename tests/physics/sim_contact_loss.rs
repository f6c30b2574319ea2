//! (c) Contact loss appears only when the dynamic mesh force would exceed the
//! static one: a linear run gives the largest drop of the mesh force below its
//! static value per µm of STE, hence the threshold amplitude A*; with backlash,
//! a sweep of 0.5–0.95 A* keeps contact everywhere (contact_loss_fraction = 0)
//! and 1.05–1.5 A* loses it, more with more amplitude.

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::sim::{
    simulate, summarize, SimOptions, SimResult, SpeedProfile, TransmissionError, VariationModel,
};

fn run(system: &System, ste_m: f64, backlash_m: f64) -> SimResult {
    let opts = SimOptions {
        speed: SpeedProfile::Constant { speed_rpm: 4000.0 },
        duration_s: 0.04,
        load_nm: 100.0,
        backlash_m: Some(backlash_m),
        ste: TransmissionError::mesh_order(ste_m),
        variation: VariationModel::Constant,
        ..Default::default()
    };
    simulate(system, opts).expect("simulation")
}

#[test]
fn contact_loss_starts_at_the_static_force() {
    let model = crate::sim_support::spur_model(0.03, 5e-4, 20.0);
    let system = System::new(&model).expect("assembly");
    // Linear reference with 1 µm of STE and no backlash.
    let lin = run(&system, 1e-6, 0.0);
    let h = &lin.helices[0];
    assert!(
        h.static_force_n > 1000.0,
        "mesh loaded: {} N",
        h.static_force_n
    );
    let drop_per_um = h
        .force_n
        .iter()
        .map(|f| h.static_force_n - f)
        .fold(0.0, f64::max);
    let threshold_um = h.static_force_n / drop_per_um;
    println!(
        "static force {:.1} N, largest drop {drop_per_um:.1} N/µm: threshold {threshold_um:.3} µm",
        h.static_force_n
    );
    // Sweep the STE amplitude across the threshold.
    let mut fractions = Vec::new();
    for factor in [0.5, 0.9, 0.95, 1.05, 1.2, 1.5] {
        let r = run(&system, factor * threshold_um * 1e-6, 20e-6);
        let s = summarize(&model, &r, 0.0, 3);
        println!(
            "{factor:.2} A*: contact loss {:.4}, events {}, onset {:?} rpm, min force {:.1} N",
            s.contact_loss_fraction,
            s.contact_events,
            s.contact_loss_onset_speed_rpm,
            s.helices[0].min_mesh_force_n
        );
        if factor < 1.0 {
            assert_eq!(s.contact_loss_fraction, 0.0, "{factor} A*");
            assert_eq!(s.contact_loss_onset_speed_rpm, None);
            assert!(s.helices[0].min_mesh_force_n > 0.0);
        } else {
            assert!(s.contact_loss_fraction > 0.0, "{factor} A*");
            assert_eq!(s.contact_loss_onset_speed_rpm, Some(4000.0));
        }
        fractions.push(s.contact_loss_fraction);
    }
    assert!(
        fractions.windows(2).all(|w| w[1] >= w[0]),
        "loss grows with amplitude: {fractions:?}"
    );
    let above = run(&system, 1.05 * threshold_um * 1e-6, 20e-6);
    // In the gap the force is zero, never tensile beyond the damping share.
    let gap_forces: Vec<f64> = above.helices[0]
        .force_n
        .iter()
        .zip(&above.helices[0].contact)
        .filter(|(_, c)| c.is_loss())
        .map(|(f, _)| *f)
        .collect();
    assert!(
        gap_forces.iter().all(|f| *f == 0.0),
        "zero force in the gap"
    );
}
