//! (b) Undamped, unforced free vibration from an initial displacement: average-
//! acceleration Newmark conserves ½q̇ᵀMq̇ + ½qᵀKq to round-off, at standstill and
//! with the (skew) gyroscopic terms of both shafts at speed.

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::sim::{SimOptions, Simulation, SpeedProfile, VariationModel};

fn energy_drift(speed_rpm: f64, steps: usize) -> (f64, f64) {
    let model = crate::sim_support::spur_model(0.0, 0.0, 0.0);
    let system = System::new(&model).expect("assembly");
    let n = system.dof_count();
    // A deterministic spread of initial displacements over every DOF, ~1 µm / 1 mrad.
    let u0: Vec<f64> = (0..n)
        .map(|i| 1e-6 * ((i as f64 * 1.618).sin() + 0.3 * (i as f64 * 0.37).cos()))
        .collect();
    let opts = SimOptions {
        speed: SpeedProfile::Constant { speed_rpm },
        duration_s: 1.0,
        time_step_s: Some(2e-6),
        load_nm: 0.0,
        backlash_m: Some(0.0),
        variation: VariationModel::Constant,
        initial_displacement: Some(u0),
        ..Default::default()
    };
    let mut sim = Simulation::new(&system, opts).expect("setup");
    let op = system.operating_point(speed_rpm, 0.0).expect("op");
    let mats = system.matrices(&op);
    // Gyroscopic only: the fixture has no bearing or mesh damping.
    let skew = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| (mats.damping[(i, j)] + mats.damping[(j, i)]).abs())
        .fold(0.0, f64::max);
    assert!(skew < 1e-12, "D is skew: {skew}");
    let gyro = mats.damping.norm_max();
    let quad = |a: &faer::Mat<f64>, x: &[f64]| -> f64 {
        (0..n)
            .map(|i| x[i] * (0..n).map(|j| a[(i, j)] * x[j]).sum::<f64>())
            .sum()
    };
    let energy = |s: &geared_rotor_monitor::sim::State| {
        0.5 * quad(&mats.mass, &s.v) + 0.5 * quad(&mats.stiffness, &s.q)
    };
    let e0 = energy(sim.state());
    let mut worst = 0.0f64;
    for _ in 0..steps {
        sim.step().expect("step");
        worst = worst.max((energy(sim.state()) - e0).abs() / e0);
    }
    (worst, gyro)
}

#[test]
fn energy_is_conserved_at_standstill() {
    let (drift, _) = energy_drift(0.0, 5000);
    println!("standstill: max relative energy change {drift:.3e} over 5000 steps");
    assert!(drift < 1e-9, "{drift}");
}

#[test]
fn energy_is_conserved_with_gyroscopic_terms() {
    let (drift, gyro) = energy_drift(9000.0, 5000);
    println!(
        "9000 rpm: max relative energy change {drift:.3e} over 5000 steps, |Ω G|max {gyro:.3e}"
    );
    assert!(gyro > 0.0, "the gyroscopic term is present");
    assert!(drift < 1e-9, "{drift}");
}
