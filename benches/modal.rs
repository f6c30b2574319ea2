//! One modal solve of each example model at 5000 rpm (dense state-space baseline).

use criterion::{criterion_group, criterion_main, Criterion};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions};
use geared_rotor_monitor::model::Model;
use std::path::Path;

fn bench_models(c: &mut Criterion) {
    let mut group = c.benchmark_group("modal_solve_5000rpm");
    group.sample_size(20);
    for (name, file, load) in [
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
        let model = match Model::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file)) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        let system = System::new(&model).expect("assembly");
        let op = system
            .operating_point(5000.0, load)
            .expect("operating point");
        group.bench_function(name, |b| {
            b.iter(|| modal::solve(&system, &op, &ModalOptions::default()).expect("solve"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_models);
criterion_main!(benches);
