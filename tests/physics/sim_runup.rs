//! (d) A run-up through the mesh-order critical speed of the spur pair: the DTE
//! envelope peaks at the speed where 20 × n/60 meets the mesh mode's natural
//! frequency, found here by bisection on `modal::solve`, within 3 % (the ramp's
//! window resolution plus the damped peak shift); with an STE large enough to
//! lose contact only near resonance, the reported onset speed lies on the
//! resonance's rising flank.

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions};
use geared_rotor_monitor::sim::{
    simulate, summarize, SimOptions, SimResult, SpeedProfile, TransmissionError, VariationModel,
};
use num_complex::Complex64;

/// Natural frequency (Hz) of the mode with the largest share of its strain energy in the mesh.
fn mesh_mode_hz(system: &System, speed_rpm: f64) -> f64 {
    let op = system.operating_point(speed_rpm, 100.0).expect("op");
    let k = system.matrices(&op).stiffness;
    let res = modal::solve(system, &op, &ModalOptions::default()).expect("modal");
    let cpl = &system.couplings()[0];
    let km = op.mesh_stiffness_n_per_m[0];
    let n = system.dof_count();
    let mut best = (0.0, 0.0);
    for m in res.modes.iter().filter(|m| !m.rigid_body && !m.overdamped) {
        let phi = &m.shape;
        let d: Complex64 = cpl
            .dofs
            .iter()
            .zip(&cpl.direction)
            .map(|(&i, &g)| phi[i] * g)
            .sum();
        let total: f64 = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| (phi[i].conj() * phi[j] * k[(i, j)]).re)
                    .sum::<f64>()
            })
            .sum();
        let share = km * d.norm_sqr() / total;
        if share > best.0 {
            best = (share, m.frequency_hz);
        }
    }
    best.1
}

/// Speed where the mesh-order line z·n/60 meets the mesh mode, by bisection.
fn critical_speed_rpm(system: &System) -> f64 {
    let f = |n: f64| mesh_mode_hz(system, n) - 20.0 * n / 60.0;
    let (mut lo, mut hi) = (1000.0, 20000.0);
    assert!(f(lo) > 0.0 && f(hi) < 0.0);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn run_up(system: &System, nc: f64, ste_m: f64) -> SimResult {
    let opts = SimOptions {
        speed: SpeedProfile::Ramp {
            from_rpm: 0.8 * nc,
            to_rpm: 1.2 * nc,
            duration_s: 0.3,
        },
        duration_s: 0.3,
        load_nm: 100.0,
        ste: TransmissionError::mesh_order(ste_m),
        variation: VariationModel::Constant,
        ..Default::default()
    };
    simulate(system, opts).expect("run-up")
}

#[test]
fn run_up_peaks_at_the_modal_critical_speed() {
    let model = crate::sim_support::spur_model(0.03, 5e-4, 20.0);
    let system = System::new(&model).expect("assembly");
    let nc = critical_speed_rpm(&system);
    println!(
        "critical speed from the modal model: {nc:.1} rpm ({:.1} Hz)",
        20.0 * nc / 60.0
    );

    let r = run_up(&system, nc, 1e-6);
    // Envelope of |DTE| in 2 ms windows (0.27 % of the sweep each).
    let dte = &r.helices[0].dte_m;
    let win = (2e-3 / r.time_step_s) as usize;
    let mut best = (0.0, 0.0);
    for (w, chunk) in dte.chunks(win).enumerate().skip(5) {
        let peak = chunk.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if peak > best.0 {
            best = (
                peak,
                r.speed_rpm[(w * win + win / 2).min(r.speed_rpm.len() - 1)],
            );
        }
    }
    let rel = (best.1 - nc) / nc;
    println!(
        "DTE envelope peak {:.3e} m at {:.1} rpm: {rel:+.3e} of the critical speed",
        best.0, best.1
    );
    assert!(
        rel.abs() < 0.03,
        "peak at {} rpm vs critical {nc} rpm",
        best.1
    );
    let s = summarize(&model, &r, 0.0, 3);
    assert_eq!(s.contact_loss_onset_speed_rpm, None, "1 µm keeps contact");

    // Larger STE: contact lost near resonance only, first on the rising flank.
    // 1.5 × the STE whose resonant DTE equals the static deflection.
    let ste_big = 1.5 * r.helices[0].static_deflection_m * 1e-6 / best.0;
    println!("STE for contact loss at resonance: {:.2} µm", ste_big * 1e6);
    let big = run_up(&system, nc, ste_big);
    let sb = summarize(&model, &big, 0.0, 3);
    let onset = sb
        .contact_loss_onset_speed_rpm
        .expect("contact lost near resonance");
    println!(
        "onset of contact loss at {onset:.1} rpm ({:+.3} of critical), loss fraction {:.3}",
        (onset - nc) / nc,
        sb.contact_loss_fraction
    );
    assert!(onset > 0.85 * nc && onset < 1.02 * nc, "onset {onset} rpm");
    assert!(sb.contact_loss_fraction > 0.0 && sb.contact_loss_fraction < 0.5);
}
