//! A 12,006-DOF shaft (the one `tests/physics/large_model.rs` checks against Timoshenko), as
//! the whole commands a user runs on it: `check-model` (target < 1 s; its peak
//! memory is printed from the child's rusage, target < 200 MB) and `modal --modes 20`
//! (target < 1 s; the session chooses shift-invert Arnoldi), and `campbell --steps 51
//! --modes 20` over 0–1000 rpm (target ≤ 10 s). There is no dense baseline: a dense
//! solve of this model would need ~65 GiB, which is the point.

use crate::ratio;

use criterion::{criterion_group, Criterion};
use std::hint::black_box;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

fn write_model() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("grm-large-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("line_shaft.yaml");
    std::fs::write(
        &path,
        r#"name: 20 m line shaft, 2000 elements
reference_shaft: s
materials:
  steel: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }
shafts:
  - name: s
    material: steel
    elements:
      - { length_mm: 10000, outer_diameter_mm: 200, subdivide: 1000 }
      - { length_mm: 10000, outer_diameter_mm: 200, subdivide: 1000 }
bearings:
  - { name: left, at: { shaft: s, node: 0 }, stiffness: { x_x: 1.0e14, y_y: 1.0e14, z_z: 1.0e12 } }
  - { name: right, at: { shaft: s, node: 2 }, stiffness: { x_x: 1.0e14, y_y: 1.0e14 } }
operating: { min_speed_rpm: 0, max_continuous_speed_rpm: 1000, trip_speed_rpm: 1100 }
"#,
    )
    .expect("write model");
    path
}

fn run(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .args(args)
        .output()
        .expect("run geared_rotor_monitor");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    black_box(out.stdout.len());
}

/// Peak resident memory (MB) of one run of the command, from `/usr/bin/time` when the
/// machine has it.
fn peak_mb(args: &[&str]) -> Option<f64> {
    let out = Command::new("/usr/bin/time")
        .args(["-f", "%M"])
        .arg(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .args(args)
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stderr);
    let kb: f64 = text.lines().last()?.trim().parse().ok()?;
    Some(kb / 1024.0)
}

fn bench(c: &mut Criterion) {
    let model = write_model();
    let model = model.to_string_lossy().into_owned();
    let check = ["check-model", model.as_str()];
    let modal = [
        "modal",
        "--model",
        &model,
        "--speed-rpm",
        "500",
        "--modes",
        "20",
        "--format",
        "json",
    ];
    let sweep = [
        "campbell",
        "--model",
        &model,
        "--from-rpm",
        "0",
        "--to-rpm",
        "1000",
        "--steps",
        "51",
        "--modes",
        "20",
        "--format",
        "json",
    ];
    let medians = ratio::Medians::new();
    let mut group = c.benchmark_group("large_model_12006_dof");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(12))
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("check_model", |b| b.iter(|| run(&check)));
    group.bench_function("modal_lowest_20", |b| b.iter(|| run(&modal)));
    group.bench_function("campbell_51_lowest_20", |b| b.iter(|| run(&sweep)));
    group.finish();
    medians.print_target("large_model_12006_dof", "check_model", 1e9);
    medians.print_target("large_model_12006_dof", "modal_lowest_20", 1e9);
    medians.print_target("large_model_12006_dof", "campbell_51_lowest_20", 10e9);
    for (name, args) in [
        ("check-model", &check[..]),
        ("modal --modes 20", &modal[..]),
    ] {
        match peak_mb(args) {
            Some(mb) => println!("peak memory {name}: {mb:.0} MB (check-model target < 200 MB)"),
            None => println!("peak memory {name}: /usr/bin/time not available"),
        }
    }
}

criterion_group!(benches, bench);
