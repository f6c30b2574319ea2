//! Online update of the paper rig (config/double_helical_rig.yaml, 72 DOF, and the
//! paper's own 42-node model config/double_helical_rig_fine.yaml, 252 DOF): the
//! lowest 30 modes at a new speed and load, as the monitor asks for them (≈ 5 rpm and
//! a few N·m from the last solve). `dense`: the full dense state-space solve of the
//! same points, in the same run; `online`: the monitor's `ModalSession` (continuation
//! from its last solution, every answer verified by its residual).

use crate::ratio;
use criterion::{criterion_group, Criterion};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions, ModalSession, Solver, Want};
use geared_rotor_monitor::model::Model;
use std::hint::black_box;
use std::path::Path;

/// The k-th operating point: speed up and down a 1000 rpm ramp in 5 rpm steps, load
/// wandering by a few N·m.
fn point(k: u64) -> (f64, f64) {
    let leg = k % 400;
    let s = if leg < 200 { leg } else { 400 - leg };
    (2500.0 + 5.0 * s as f64, 600.0 + (k % 7) as f64)
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/double_helical_rig.yaml");
    let system = match Model::from_file(&path).map(|m| System::new(&m)) {
        Ok(Ok(s)) => s,
        Ok(Err(e)) => panic!("{e}"),
        Err(e) => panic!("{e}"),
    };
    let medians = ratio::Medians::new();
    let mut group = c.benchmark_group("online_update_lowest_30");
    group.sample_size(30);
    let mut k = 0u64;
    group.bench_function("rig_12_nodes/dense", |b| {
        b.iter(|| {
            k += 1;
            let (speed, load) = point(k);
            let op = system.operating_point(speed, load).expect("op");
            black_box(
                modal::solve(
                    &system,
                    &op,
                    &ModalOptions {
                        mode_count: Some(30),
                    },
                )
                .expect("dense"),
            )
        })
    });
    let mut session = ModalSession::new(Solver::Fast);
    let mut k = 0u64;
    group.bench_function("rig_12_nodes/online", |b| {
        b.iter(|| {
            k += 1;
            let (speed, load) = point(k);
            let op = system.operating_point(speed, load).expect("op");
            black_box(
                session
                    .solve(&system, &op, &Want::Lowest(30))
                    .expect("online"),
            )
        })
    });
    println!("online session (12 nodes): {:?}", session.stats());

    // The paper's own 42-node model (252 DOF): continued on sparse Jacobians.
    let fine_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/double_helical_rig_fine.yaml");
    let fine = match Model::from_file(&fine_path).map(|m| System::new(&m)) {
        Ok(Ok(s)) => s,
        Ok(Err(e)) => panic!("{e}"),
        Err(e) => panic!("{e}"),
    };
    let mut k = 0u64;
    group.bench_function("rig_42_nodes/dense", |b| {
        b.iter(|| {
            k += 1;
            let (speed, load) = point(k);
            let op = fine.operating_point(speed, load).expect("op");
            black_box(
                modal::solve(
                    &fine,
                    &op,
                    &ModalOptions {
                        mode_count: Some(30),
                    },
                )
                .expect("dense"),
            )
        })
    });
    let mut fine_session = ModalSession::new(Solver::Fast);
    let mut k = 0u64;
    group.bench_function("rig_42_nodes/online", |b| {
        b.iter(|| {
            k += 1;
            let (speed, load) = point(k);
            let op = fine.operating_point(speed, load).expect("op");
            black_box(
                fine_session
                    .solve(&fine, &op, &Want::Lowest(30))
                    .expect("online"),
            )
        })
    });
    group.finish();
    println!("online session (42 nodes): {:?}", fine_session.stats());
    medians.print_ratio(
        "online_update_lowest_30",
        "rig_12_nodes/dense",
        "rig_12_nodes/online",
        Some(0.5e6),
    );
    medians.print_ratio(
        "online_update_lowest_30",
        "rig_42_nodes/dense",
        "rig_42_nodes/online",
        Some(2e6),
    );
}

criterion_group!(benches, bench);
