//! The 201-step Campbell sweep of the paper rig (`config/double_helical_rig.yaml`,
//! 1000–6000 rpm, band up to 3000 Hz, rated load), MAC tracking and veering test
//! included. Small sample size so the run stays under a minute.

use criterion::{criterion_group, criterion_main, Criterion};
use geared_rotor_monitor::analysis::{campbell, linspace, CampbellOptions};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::model::Model;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/double_helical_rig.yaml");
    let model = match Model::from_file(&path) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("skipping: {e}");
            return;
        }
    };
    let system = match System::new(&model) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("skipping: {e}");
            return;
        }
    };
    let speeds = linspace(1000.0, 6000.0, 201);
    let options = CampbellOptions {
        max_frequency_hz: 3000.0,
        ..CampbellOptions::default()
    };
    let load = model.operating.rated_load_nm;
    let mut group = c.benchmark_group("campbell");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(2));
    group.bench_function("double_helical_rig_201_steps", |b| {
        b.iter(|| black_box(campbell(&system, load, &speeds, &options).map(|c| c.tracks.len())))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
