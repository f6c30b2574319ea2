//! The 201-step Campbell sweep of the paper rig (`config/double_helical_rig.yaml`,
//! 0–10000 rpm, rated load), MAC tracking and veering test included: in process
//! (band up to 3000 Hz) and as the whole `campbell` command a user runs (the default
//! band, the critical-speed refinement, process start and JSON output), and the whole
//! `critical-speeds` command over the rig's envelope. Each against the same work with
//! `Solver::Dense` / `--solver dense` (a full dense solve per speed, in parallel), in
//! the same run. Small sample sizes so the run stays within a few minutes.

use crate::ratio;
use criterion::{criterion_group, Criterion};
use geared_rotor_monitor::analysis::{campbell, linspace, CampbellOptions};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::Solver;
use geared_rotor_monitor::model::Model;
use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// Runs the command-line tool once; panics with its stderr when it fails (exit 2 of
/// `critical-speeds`, "a margin fails", is an answer, not a failure).
fn run_command(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_geared_rotor_monitor"))
        .args(args)
        .output()
        .expect("run geared_rotor_monitor");
    assert!(
        matches!(out.status.code(), Some(0 | 2)),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    black_box(out.stdout.len());
}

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
    let speeds = linspace(0.0, 10000.0, 201);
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
        None,
    );
    commands(c, &path.to_string_lossy());
}

fn commands(c: &mut Criterion, model: &str) {
    let medians = ratio::Medians::new();
    let mut group = c.benchmark_group("commands");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(15))
        .warm_up_time(Duration::from_secs(2));
    let campbell = [
        "campbell",
        "--model",
        model,
        "--from-rpm",
        "0",
        "--to-rpm",
        "10000",
        "--steps",
        "201",
        "--format",
        "json",
        "--quiet",
    ];
    group.bench_function("campbell_rig_201_steps", |b| {
        b.iter(|| run_command(&campbell))
    });
    let mut dense = campbell.to_vec();
    dense.extend(["--solver", "dense"]);
    group.bench_function("campbell_rig_201_steps/dense", |b| {
        b.iter(|| run_command(&dense))
    });
    let critical = [
        "critical-speeds",
        "--model",
        model,
        "--format",
        "json",
        "--quiet",
    ];
    group.bench_function("critical_speeds_rig", |b| b.iter(|| run_command(&critical)));
    let mut dense = critical.to_vec();
    dense.extend(["--solver", "dense"]);
    group.bench_function("critical_speeds_rig/dense", |b| {
        b.iter(|| run_command(&dense))
    });
    group.finish();
    medians.print_ratio(
        "commands",
        "campbell_rig_201_steps/dense",
        "campbell_rig_201_steps",
        Some(100e6),
    );
    medians.print_ratio(
        "commands",
        "critical_speeds_rig/dense",
        "critical_speeds_rig",
        Some(50e6),
    );
}

criterion_group!(benches, bench);
