//! Simulated seconds per wall-clock second of the paper rig (72 DOF, two helices)
//! at 5000 rpm with 2 µm STE, the model's backlash and stiffness ripple.

use criterion::{criterion_group, Criterion};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::model::Model;
use geared_rotor_monitor::sim::{simulate, SimOptions, SpeedProfile, TransmissionError};
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

const SIMULATED_S: f64 = 0.01;

fn options() -> SimOptions {
    SimOptions {
        speed: SpeedProfile::Constant { speed_rpm: 5000.0 },
        duration_s: SIMULATED_S,
        load_nm: 600.0,
        ste: TransmissionError::mesh_order(2e-6),
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/double_helical_rig.yaml");
    let Ok(model) = Model::from_file(&path) else {
        eprintln!("cannot read {}", path.display());
        return;
    };
    let Ok(system) = System::new(&model) else {
        eprintln!("cannot assemble the rig");
        return;
    };
    // One timed run to report the figure of merit directly.
    let t0 = Instant::now();
    match simulate(&system, options()) {
        Ok(r) => {
            let wall = t0.elapsed().as_secs_f64();
            eprintln!(
                "rig, 5000 rpm: {SIMULATED_S} s simulated in {} steps, {wall:.3} s wall: {:.4} simulated s per wall s",
                r.stats.output_steps,
                SIMULATED_S / wall
            );
        }
        Err(e) => eprintln!("simulation failed: {e}"),
    }
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    group.bench_function("rig_5000rpm_10ms", |b| {
        b.iter(|| simulate(black_box(&system), options()).map(|r| r.time_s.len()))
    });
    group.finish();
}

criterion_group!(benches, bench);
