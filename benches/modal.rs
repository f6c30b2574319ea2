//! Modal solves of the example models. `modal_solve_5000rpm`: one full dense solve
//! of each model (all modes). `online_update`: the lowest 30 modes at a new speed
//! and load, dense baseline beside the sparse shift-invert fast path, in the same
//! run; before timing, the fast modes are checked against the dense ones (1e-6
//! relative frequency; the full check is tests/physics/arnoldi_vs_dense.rs). The large-model
//! counterpart is benches/gearbox.rs.

use crate::ratio;
use criterion::{criterion_group, Criterion};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, arnoldi, ModalOptions};
use geared_rotor_monitor::model::Model;
use std::path::Path;

fn load(file: &str) -> System {
    let model = match Model::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file)) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    System::new(&model).expect("assembly")
}

fn bench_models(c: &mut Criterion) {
    let mut group = c.benchmark_group("modal_solve_5000rpm");
    group.sample_size(20);
    for (name, file, load_nm) in [
        (
            "double_helical_rig_12_nodes",
            "config/double_helical_rig.yaml",
            600.0,
        ),
        (
            "double_helical_rig_42_nodes",
            "config/double_helical_rig_fine.yaml",
            600.0,
        ),
        ("single_shaft_rotor", "config/single_shaft_rotor.yaml", 0.0),
    ] {
        let system = load(file);
        let op = system
            .operating_point(5000.0, load_nm)
            .expect("operating point");
        group.bench_function(name, |b| {
            b.iter(|| modal::solve(&system, &op, &ModalOptions::default()).expect("solve"))
        });
    }
    group.finish();
}

fn bench_online_update(c: &mut Criterion) {
    let medians = ratio::Medians::new();
    let mut group = c.benchmark_group("online_update_lowest_30");
    group.sample_size(20);
    for (name, file) in [
        ("rig_12_nodes", "config/double_helical_rig.yaml"),
        ("rig_42_nodes", "config/double_helical_rig_fine.yaml"),
    ] {
        let system = load(file);
        let options = ModalOptions {
            mode_count: Some(30),
        };
        let op = system.operating_point(4050.0, 503.0).expect("op");
        let dense = modal::solve(&system, &op, &options).expect("dense");
        let quick = arnoldi::solve_lowest(&system, &op, &options).expect("fast");
        assert_eq!(quick.modes.len(), dense.modes.len());
        for (q, d) in quick.modes.iter().zip(&dense.modes) {
            // Clustered overdamped roots of the c = k·1 s bearings are as uncertain in
            // the dense solve; tests/physics/arnoldi_vs_dense.rs compares those as clusters.
            let tolerance = if d.overdamped { 2e-3 } else { 1e-6 };
            assert!(
                (q.frequency_hz - d.frequency_hz).abs() <= tolerance * d.frequency_hz,
                "{name}: fast {} Hz vs dense {} Hz",
                q.frequency_hz,
                d.frequency_hz
            );
        }
        // A new operating point each call, as the node sees: speed and load move.
        let mut k = 0u32;
        group.bench_function(format!("{name}/dense"), |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let op = system
                    .operating_point(4000.0 + (k % 100) as f64, 500.0 + (k % 7) as f64)
                    .expect("op");
                modal::solve(&system, &op, &options).expect("dense")
            })
        });
        group.bench_function(format!("{name}/fast"), |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let op = system
                    .operating_point(4000.0 + (k % 100) as f64, 500.0 + (k % 7) as f64)
                    .expect("op");
                arnoldi::solve_lowest(&system, &op, &options).expect("fast")
            })
        });
    }
    group.finish();
    for (name, target_ns) in [("rig_12_nodes", 0.5e6), ("rig_42_nodes", 2e6)] {
        medians.print_ratio(
            "online_update_lowest_30",
            &format!("{name}/dense"),
            &format!("{name}/fast"),
            Some(target_ns),
        );
    }
}

criterion_group!(benches, bench_models, bench_online_update);
