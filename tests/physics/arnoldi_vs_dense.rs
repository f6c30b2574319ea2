//! The shift-invert Arnoldi fast path against the dense state-space solve: the same
//! lowest modes at several operating points of the rig models and of the generated
//! gearbox the large-model benchmark uses.
//!
//! Every reported mode must match: frequency to 1e-6 relative; damping ratio to 1e-6
//! relative above ζ = [`ZETA_FLOOR`] and to 1e-6 · ZETA_FLOOR absolute below it. Why
//! a floor: ζ = −Re λ / |λ| carries an absolute error of the order of the solvers'
//! backward error, not one relative to ζ. On the rigs (bearing damping c = k · 1 s,
//! a badly scaled quadratic problem) both the dense and the fast solution leave
//! relative residuals ‖(λ²M + λD + K)φ‖ of 1e-9 to 1e-7, and on the 772 Hz mode of
//! the 42-node rig (ζ ≈ 0.009) their ζ differ by 1e-8 to 6e-8 absolute depending on
//! the order of round-off — tightening the fast path's own convergence test does not
//! move it. A relative check there would test the dense reference's round-off, not
//! the fast path. (The dense solver itself reports |ζ| < 1e-9 as exactly 0.)
//! Roots in tight clusters (the equal real relaxation roots of the rigs' c = k·1 s
//! bearings, split only by round-off, and the double zero roots of rigid-body modes)
//! are located to 2e-3: there the dense solver is no more accurate than that itself.

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, arnoldi, ModalOptions};

/// Below this damping ratio the ζ check is absolute (see the module doc).
const ZETA_FLOOR: f64 = 0.1;
const RELATIVE: f64 = 1e-6;

fn compare(label: &str, system: &System, count: usize, points: &[(f64, f64)]) {
    for &(speed, load) in points {
        let op = system.operating_point(speed, load).unwrap();
        let dense = modal::solve(
            system,
            &op,
            &ModalOptions {
                mode_count: Some(count + 10),
            },
        )
        .unwrap();
        let quick = arnoldi::solve_lowest(
            system,
            &op,
            &ModalOptions {
                mode_count: Some(count),
            },
        )
        .unwrap();
        assert_eq!(quick.modes.len(), count, "{label} at {speed} rpm");
        let freqs: Vec<f64> = dense.modes.iter().map(|m| m.frequency_hz).collect();
        let clustered = |f: f64| {
            freqs
                .iter()
                .filter(|&&g| (g - f).abs() <= 1e-3 * f.max(1e-9))
                .count()
                > 1
        };
        for (k, m) in quick.modes.iter().enumerate() {
            let d = &dense.modes[k];
            assert_eq!(m.rigid_body, d.rigid_body, "{label} {speed} rpm mode {k}");
            if clustered(d.frequency_hz) || m.rigid_body {
                assert!(
                    (m.frequency_hz - d.frequency_hz).abs() <= 2e-3 * d.frequency_hz.max(1e-9),
                    "{label} {speed} rpm mode {k}"
                );
                continue;
            }
            let rel = (m.frequency_hz - d.frequency_hz).abs() / d.frequency_hz;
            assert!(
                rel < RELATIVE,
                "{label} {speed} rpm mode {k}: fast {} vs dense {} Hz",
                m.frequency_hz,
                d.frequency_hz
            );
            assert!(
                (m.damping_ratio - d.damping_ratio).abs()
                    <= RELATIVE * d.damping_ratio.abs().max(ZETA_FLOOR),
                "{label} {speed} rpm mode {k}: ζ {} vs {}",
                m.damping_ratio,
                d.damping_ratio
            );
            assert_eq!(m.overdamped, d.overdamped);
            assert_eq!(m.kind, d.kind, "mode {k} at {} Hz", d.frequency_hz);
        }
    }
}

use crate::common::system_of as rig;

const RIG_POINTS: [(f64, f64); 4] = [
    (0.0, 600.0),
    (2500.0, 100.0),
    (5000.0, 600.0),
    (6000.0, 1000.0),
];

#[test]
fn fast_path_matches_dense_on_the_12_node_rig() {
    let file = "config/double_helical_rig.yaml";
    compare(file, &rig(file), 30, &RIG_POINTS);
}

#[test]
fn fast_path_matches_dense_on_the_42_node_rig() {
    let file = "config/double_helical_rig_fine.yaml";
    compare(file, &rig(file), 30, &RIG_POINTS);
}

#[test]
fn fast_path_matches_dense_on_the_single_shaft_rotor() {
    let file = "config/single_shaft_rotor.yaml";
    compare(file, &rig(file), 20, &RIG_POINTS);
}

/// Pedestals (DOFs after the nodes'), bearing added mass on a speed table and a seal's
/// negative stiffness.
#[test]
fn fast_path_matches_dense_on_the_rotor_on_pedestals() {
    let file = "tests/data/supported_rotor.yaml";
    compare(file, &rig(file), 20, &RIG_POINTS);
}

#[test]
fn fast_path_matches_dense_on_the_tapered_sleeved_rotor() {
    // Conical elements, a stiffening sleeve and a mass-only hub layer.
    let file = "config/tapered_sleeved_rotor.yaml";
    compare(file, &rig(file), 20, &RIG_POINTS);
}

#[test]
fn fast_path_matches_dense_on_a_coarse_generated_gearbox() {
    let system = crate::gearbox::gearbox(2);
    assert_eq!(system.dof_count(), crate::gearbox::dof_count(2));
    compare(
        "gearbox, subdivide 2",
        &system,
        20,
        &[(0.0, 400.0), (1500.0, 50.0), (3000.0, 400.0)],
    );
}

#[test]
fn fast_path_matches_dense_on_a_finer_generated_gearbox() {
    let system = crate::gearbox::gearbox(5);
    compare("gearbox, subdivide 5", &system, 20, &[(2500.0, 350.0)]);
}

/// The benchmark's model itself. The dense reference solve of 4,080 states takes
/// minutes (more in the test profile), so this one runs on request.
#[test]
#[ignore = "dense 2,040-DOF reference solve takes minutes; run with --ignored"]
fn fast_path_matches_dense_on_the_full_size_generated_gearbox() {
    let system = crate::gearbox::gearbox(crate::gearbox::FULL_SIZE_SUBDIVIDE);
    assert!(system.dof_count() >= 2000);
    compare("gearbox, full size", &system, 20, &[(2500.0, 350.0)]);
}
