//! (a) Linear case — no backlash, constant mesh stiffness, STE at the mesh order:
//! the steady-state DTE amplitude of every helix of the paper rig matches the
//! frequency response (K − ω²M + iωD) x = Σ_h (k_h + iωc_h) A g_h solved directly
//! with faer's complex LU, within 1 %.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::sim::{
    simulate, SimOptions, SpeedProfile, TransmissionError, VariationModel,
};
use std::f64::consts::PI;

#[test]
fn steady_state_dte_matches_the_frequency_response() {
    let model = Model::from_file(&crate::sim_support::rig_path()).expect("rig model");
    let system = System::new(&model).expect("assembly");
    let (speed_rpm, load_nm, ste_m) = (3000.0, 600.0, 1e-6);
    let opts = SimOptions {
        speed: SpeedProfile::Constant { speed_rpm },
        duration_s: 0.08,
        load_nm,
        steps_per_mesh_cycle: 64.0,
        backlash_m: Some(0.0),
        ste: TransmissionError::mesh_order(ste_m),
        variation: VariationModel::Constant,
        ..Default::default()
    };
    let r = simulate(&system, opts).expect("simulation");

    // Reference: the linear model at the same operating point, in the frequency domain.
    let op = system.operating_point(speed_rpm, load_nm).expect("op");
    let mats = system.matrices(&op);
    let omega = 2.0 * PI * 31.0 * speed_rpm / 60.0;
    let n = system.dof_count();
    let a = Mat::from_fn(n, n, |i, j| {
        c64::new(
            mats.stiffness[(i, j)] - omega * omega * mats.mass[(i, j)],
            omega * mats.damping[(i, j)],
        )
    });
    let mut f = Mat::<c64>::zeros(n, 1);
    for ((cpl, m), (&k, &c)) in system.couplings().iter().zip(&model.meshes).zip(
        op.mesh_stiffness_n_per_m
            .iter()
            .zip(&op.mesh_damping_n_s_per_m),
    ) {
        let phase = c64::from_polar(1.0, 2.0 * PI * m.variation_phase);
        for (&i, &g) in cpl.dofs.iter().zip(&cpl.direction) {
            f[(i, 0)] += c64::new(k, omega * c) * phase * (ste_m * g);
        }
    }
    let x = a.partial_piv_lu().solve(&f);

    // Steady state: the last half of the run, a whole number of mesh periods.
    let start = r.time_s.len() / 2;
    let t = &r.time_s[start..];
    for (h, cpl) in r.helices.iter().zip(system.couplings()) {
        let reference: c64 = cpl
            .dofs
            .iter()
            .zip(&cpl.direction)
            .map(|(&i, &g)| x[(i, 0)] * g)
            .sum();
        let (amp, _) = crate::sim_support::fit_harmonic(t, &h.dte_m[start..], omega);
        let rel = (amp - reference.norm()) / reference.norm();
        println!(
            "{}: simulated {:.6e} m, frequency response {:.6e} m, rel {rel:.2e}",
            h.name,
            amp,
            reference.norm()
        );
        assert!(rel.abs() < 0.01, "{}: rel error {rel}", h.name);
        assert!(h.contact.iter().all(|c| !c.is_loss()), "stays in contact");
    }
}
