//! The 201-step Campbell sweep of the paper rig (`config/double_helical_rig.yaml`,
//! 1000–6000 rpm, band up to 3000 Hz, rated load), MAC tracking and veering test
//! included. `dense_baseline`: the same sweep with `Solver::Dense` (a full dense solve
//! per speed, in parallel), tracked and veering-tested the same way, in the same run. Small sample
//! size so the run stays under a minute or two.

use criterion::{criterion_group, criterion_main, Criterion};
#[path = "support/ratio.rs"]
#[allow(dead_code)] // each bench uses a part of it
mod ratio;
use geared_rotor_monitor::analysis::{campbell, linspace, CampbellOptions};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::Solver;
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
    let medians = ratio::Medians::new();
    let mut group = c.benchmark_group("campbell");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20))
        .warm_up_time(Duration::from_secs(2));
    group.bench_function("double_helical_rig_201_steps", |b| {
        b.iter(|| black_box(campbell(&system, load, &speeds, &options).map(|c| c.tracks.len())))
    });
    let dense = CampbellOptions {
        solver: Solver::Dense,
        ..options.clone()
    };
    group.bench_function("double_helical_rig_201_steps/dense_baseline", |b| {
        b.iter(|| black_box(campbell(&system, load, &speeds, &dense).map(|c| c.tracks.len())))
    });
    group.finish();
    medians.print_ratio(
        "campbell",
        "double_helical_rig_201_steps/dense_baseline",
        "double_helical_rig_201_steps",
        Some(100e6),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
