//! The shift-invert Arnoldi fast path against the dense state-space solve: the same
//! lowest modes, frequencies to 1e-6 relative and damping ratios to 1e-6, at several
//! operating points of both rig models. Roots in tight clusters (equal real roots of
//! the c = k·1 s bearings, split only by round-off) are compared as clusters.

mod common;
use common::*;
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, fast, ModalOptions};
use geared_rotor_monitor::model::Model;

fn compare(file: &str, count: usize) {
    let model = Model::from_file(&repo_path(file)).unwrap();
    let system = System::new(&model).unwrap();
    for (speed, load) in [
        (0.0, 600.0),
        (2500.0, 100.0),
        (5000.0, 600.0),
        (6000.0, 1000.0),
    ] {
        let op = system.operating_point(speed, load).unwrap();
        let dense = modal::solve(
            &system,
            &op,
            &ModalOptions {
                mode_count: Some(count + 10),
            },
        )
        .unwrap();
        let quick = fast::solve_lowest(
            &system,
            &op,
            &ModalOptions {
                mode_count: Some(count),
            },
        )
        .unwrap();
        assert_eq!(quick.modes.len(), count, "{file} at {speed} rpm");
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
            if clustered(d.frequency_hz) || m.rigid_body {
                assert!(
                    (m.frequency_hz - d.frequency_hz).abs() <= 2e-3 * d.frequency_hz.max(1e-9),
                    "{file} {speed} rpm mode {k}"
                );
                continue;
            }
            let rel = (m.frequency_hz - d.frequency_hz).abs() / d.frequency_hz;
            assert!(
                rel < 1e-6,
                "{file} {speed} rpm mode {k}: fast {} vs dense {} Hz",
                m.frequency_hz,
                d.frequency_hz
            );
            assert!(
                (m.damping_ratio - d.damping_ratio).abs() < 1e-6,
                "{file} {speed} rpm mode {k}: ζ {} vs {}",
                m.damping_ratio,
                d.damping_ratio
            );
            assert_eq!(m.overdamped, d.overdamped);
            assert_eq!(m.kind, d.kind, "mode {k} at {} Hz", d.frequency_hz);
        }
    }
}

#[test]
fn fast_path_matches_dense_on_the_12_node_rig() {
    compare("config/double_helical_rig.yaml", 30);
}

#[test]
fn fast_path_matches_dense_on_the_42_node_rig() {
    compare("config/double_helical_rig_fine.yaml", 30);
}

#[test]
fn fast_path_matches_dense_on_the_single_shaft_rotor() {
    compare("config/single_shaft_rotor.yaml", 20);
}
