//! The lowest 20 modes of a generated four-shaft, four-mesh gearbox of ≥ 2,000 DOF
//! (`support/gearbox.rs`) at a new speed and load each call: the sparse shift-invert
//! fast path, with a full dense state-space solve of the same model in the same run
//! as the baseline.
//!
//! The dense baseline (eigen-decomposition of a 4,080-state matrix, then every mode's
//! quantities) takes minutes, so criterion's minimum of 10 samples would take the
//! better part of an hour: it is timed once, printed, and its modes are the reference
//! the fast path's are checked against (1e-6 relative) before the fast path is timed.
//! Set `GEARBOX_BENCH_SKIP_DENSE=1` to time the fast paths alone, and
//! `GEARBOX_BENCH_ONLY=modal` or `=campbell` to run one of the two groups (the dense
//! baselines run outside criterion's filter).
//!
//! `gearbox_campbell_51`: the 51-speed Campbell sweep (0–3600 rpm, 350 N·m, the lowest
//! 20 modes) of the same gearbox at ≈ 1000 DOF (subdivide 7: 1,032 DOF) on the fast
//! path, against dense. A dense point costs the same at every speed (one
//! eigen-decomposition of the 2,064-state matrix), so the dense sweep is timed once on
//! every tenth speed (6 of the 51) and scaled to 51 points; those six steps of the fast
//! sweep are checked against it (1e-6 relative) before the fast sweep is timed.

use crate::ratio;
use crate::support_gearbox as gearbox;

use crate::campbell_steps::in_band_steps;
use criterion::{criterion_group, Criterion};
use geared_rotor_monitor::analysis::{campbell, linspace, CampbellOptions};
use geared_rotor_monitor::modal::{self, arnoldi, ModalOptions, ModalResult, Solver};
use std::time::Instant;

const MODES: usize = 20;

/// Largest relative frequency and damping-ratio deviation of the fast modes from the
/// dense ones (ζ relative to max(ζ, 0.1): see tests/physics/arnoldi_vs_dense.rs).
fn deviation(quick: &ModalResult, dense: &ModalResult) -> (f64, f64) {
    let (mut f, mut z) = (0.0f64, 0.0f64);
    for (q, d) in quick.modes.iter().zip(&dense.modes) {
        if d.frequency_hz > 0.0 {
            f = f.max((q.frequency_hz - d.frequency_hz).abs() / d.frequency_hz);
        }
        z = z.max((q.damping_ratio - d.damping_ratio).abs() / d.damping_ratio.abs().max(0.1));
    }
    (f, z)
}

/// Whether `GEARBOX_BENCH_ONLY` leaves the group `name` out.
fn left_out(name: &str) -> bool {
    std::env::var("GEARBOX_BENCH_ONLY").is_ok_and(|only| only != name)
}

fn bench_gearbox(c: &mut Criterion) {
    if left_out("modal") {
        return;
    }
    let system = gearbox::gearbox(gearbox::FULL_SIZE_SUBDIVIDE);
    let dof = system.dof_count();
    let options = ModalOptions {
        mode_count: Some(MODES),
    };
    let op = system
        .operating_point(2500.0, 350.0)
        .expect("operating point");
    let medians = ratio::Medians::new();
    let mut dense_ns = None;
    if std::env::var_os("GEARBOX_BENCH_SKIP_DENSE").is_none() {
        let start = Instant::now();
        let dense = modal::solve(&system, &op, &options).expect("dense");
        let dense_time = start.elapsed();
        dense_ns = Some(dense_time.as_secs_f64() * 1e9);
        let quick = arnoldi::solve_lowest(&system, &op, &options).expect("fast");
        let (f, z) = deviation(&quick, &dense);
        println!(
            "gearbox_lowest_20/{dof}_dof/dense: one timed run (criterion's 10 samples would take too long): {:.1} s; fast vs dense: max |Δf|/f = {f:.1e}, max |Δζ|/max(ζ, 0.1) = {z:.1e}",
            dense_time.as_secs_f64()
        );
        assert!(
            quick.modes.len() == MODES && f < 1e-6 && z < 1e-6,
            "fast path disagrees with the dense solve"
        );
    }
    let mut group = c.benchmark_group("gearbox_lowest_20");
    group.sample_size(20);
    // A new operating point each call, as the node sees: speed and load move.
    let mut k = 0u32;
    group.bench_function(format!("{dof}_dof/fast"), |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let op = system
                .operating_point(2000.0 + (k % 100) as f64, 300.0 + (k % 7) as f64)
                .expect("op");
            arnoldi::solve_lowest(&system, &op, &options).expect("fast")
        })
    });
    group.finish();
    let fast_id = format!("{dof}_dof/fast");
    match dense_ns {
        Some(ns) => medians.print_ratio_to(
            "gearbox_lowest_20",
            "dense (one run)",
            ns,
            &fast_id,
            Some(100e6),
        ),
        None => medians.print_target("gearbox_lowest_20", &fast_id, 100e6),
    }
}

/// Subdivision of the ≈ 1000-DOF gearbox of the Campbell bench (1,032 DOF).
const CAMPBELL_SUBDIVIDE: usize = 7;

fn bench_gearbox_campbell(c: &mut Criterion) {
    if left_out("campbell") {
        return;
    }
    let system = gearbox::gearbox(CAMPBELL_SUBDIVIDE);
    let dof = system.dof_count();
    let load_nm = 350.0;
    let speeds = linspace(0.0, 3600.0, 51);
    let options = CampbellOptions {
        mode_count: Some(MODES),
        ..CampbellOptions::default()
    };
    let medians = ratio::Medians::new();
    let mut dense_ns = None;
    if std::env::var_os("GEARBOX_BENCH_SKIP_DENSE").is_none() {
        let every_tenth: Vec<f64> = speeds.iter().step_by(10).copied().collect();
        let dense_options = CampbellOptions {
            solver: Solver::Dense,
            ..options.clone()
        };
        let start = Instant::now();
        let dense = campbell(&system, load_nm, &every_tenth, &dense_options).expect("dense");
        let per_point = start.elapsed().as_secs_f64() / every_tenth.len() as f64;
        dense_ns = Some(per_point * speeds.len() as f64 * 1e9);
        let fast = campbell(&system, load_nm, &speeds, &options).expect("fast");
        let (want, got) = (in_band_steps(&dense), in_band_steps(&fast));
        let mut worst = 0.0f64;
        for (k, w) in want.iter().enumerate() {
            let g = &got[10 * k];
            assert_eq!(g.len(), w.len(), "step {}: mode count", 10 * k);
            for ((gf, gz), (wf, wz)) in g.iter().zip(w) {
                worst = worst.max((gf - wf).abs() / wf.max(1e-9));
                worst = worst.max((gz - wz).abs() / wz.abs().max(0.1));
            }
        }
        assert!(worst < 1e-6, "fast sweep disagrees with dense: {worst:e}");
        println!(
            "gearbox_campbell_51/{dof}_dof/dense: {} speeds timed once, {:.2} s a point, {:.0} s for 51; fast vs dense on those steps: worst {worst:.1e} relative; fast: {:?}",
            every_tenth.len(),
            per_point,
            per_point * speeds.len() as f64,
            fast.solver_stats
        );
    }
    let mut group = c.benchmark_group("gearbox_campbell_51");
    group.sample_size(10);
    group.bench_function(format!("{dof}_dof/fast"), |b| {
        b.iter(|| campbell(&system, load_nm, &speeds, &options).expect("fast"))
    });
    group.finish();
    let fast_id = format!("{dof}_dof/fast");
    match dense_ns {
        Some(ns) => medians.print_ratio_to(
            "gearbox_campbell_51",
            "dense (6 of 51 points timed, scaled)",
            ns,
            &fast_id,
            None,
        ),
        None => println!("gearbox_campbell_51: dense skipped"),
    }
}

criterion_group!(benches, bench_gearbox, bench_gearbox_campbell);
