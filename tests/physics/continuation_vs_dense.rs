//! The continuation solver (`modal::continuation`) and the Campbell sweep built on it,
//! against the dense state-space solve at the same operating points: frequencies to
//! 1e-6 relative, damping ratios to 1e-6 absolute (ζ is −Re λ/|λ|, so a relative
//! error ε in λ moves ζ by at most ε: an absolute bound is the natural one, and it
//! also covers the near-zero ζ of the lightly damped axial and torsional modes, where
//! a relative one would be meaningless). Every mode is held to that, the members of
//! the near-defective clusters (the equal relaxation roots of the c = k·1 s bearings)
//! and near-critically damped pairs included; the rigid-body mode is 0 Hz in both.

use crate::campbell_steps::in_band_steps;
use crate::common::*;
use geared_rotor_monitor::analysis::campbell::RESONANT_DAMPING_LIMIT;
use geared_rotor_monitor::analysis::{campbell, linspace, CampbellOptions};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{
    self, Continuation, ContinuationOptions, ModalOptions, ModalResult, UpdateKind,
};

use crate::common::system_of as rig;

fn dense(system: &System, speed: f64, load: f64, count: Option<usize>) -> ModalResult {
    let op = system.operating_point(speed, load).unwrap();
    modal::solve(system, &op, &ModalOptions { mode_count: count }).unwrap()
}

/// A mode that makes critical speeds: oscillating, not rigid, ζ below the resonant limit.
fn resonant(m: &geared_rotor_monitor::modal::Mode) -> bool {
    !m.rigid_body && !m.overdamped && m.damping_ratio < RESONANT_DAMPING_LIMIT
}

/// Mode-by-mode agreement of the lowest modes; returns the worst relative frequency
/// error over the simple (non-cluster) modes.
fn agree(fast: &ModalResult, dense: &ModalResult, what: &str) -> f64 {
    assert_eq!(fast.modes.len(), dense.modes.len(), "{what}: mode count");
    // Members of a cluster no solver resolves (the equal relaxation roots: within 1e-4
    // of another root) have no individual shapes, so no individual kind or whirl.
    let clustered = |d: &geared_rotor_monitor::modal::Mode| {
        dense
            .modes
            .iter()
            .filter(|o| (o.eigenvalue - d.eigenvalue).norm() <= 1e-4 * d.eigenvalue.norm())
            .count()
            > 1
    };
    let mut worst = 0.0f64;
    for (k, (m, d)) in fast.modes.iter().zip(&dense.modes).enumerate() {
        assert_eq!(m.rigid_body, d.rigid_body, "{what} mode {k}");
        assert_eq!(m.overdamped, d.overdamped, "{what} mode {k}");
        if d.rigid_body {
            assert_eq!(m.frequency_hz, 0.0, "{what} mode {k}");
            continue;
        }
        let rel = (m.frequency_hz - d.frequency_hz).abs() / d.frequency_hz;
        worst = worst.max(rel);
        assert!(
            rel < 1e-6,
            "{what} mode {k}: online {} vs dense {} Hz",
            m.frequency_hz,
            d.frequency_hz
        );
        assert!(
            (m.damping_ratio - d.damping_ratio).abs() < 1e-6,
            "{what} mode {k}: ζ {} vs {}",
            m.damping_ratio,
            d.damping_ratio
        );
        assert!(
            (m.damped_frequency_hz - d.damped_frequency_hz).abs()
                <= 1e-6 * d.frequency_hz.max(1e-9),
            "{what} mode {k}: damped frequency"
        );
        if !clustered(d) {
            assert_eq!(m.kind, d.kind, "{what} mode {k} at {} Hz", d.frequency_hz);
            assert_eq!(m.whirl, d.whirl, "{what} mode {k} at {} Hz", d.frequency_hz);
        }
    }
    worst
}

/// A run-up in 5 rpm steps (the monitor's deadband) with load changes of a few N·m,
/// then a jump in speed and load that the continuation must refuse.
fn run_up_then_jump(file: &str, count: usize) {
    let system = rig(file);
    let mut solver = Continuation::new(ContinuationOptions {
        mode_count: count,
        ..ContinuationOptions::default()
    });
    let mut continued = 0;
    let steps = 60;
    for k in 0..steps {
        let speed = 2500.0 + 5.0 * k as f64;
        let load = 600.0 + 3.0 * (k % 4) as f64;
        let op = system.operating_point(speed, load).unwrap();
        let (fast, kind) = solver.solve(&system, &op).unwrap();
        if kind == UpdateKind::Continued {
            continued += 1;
        }
        agree(
            &fast,
            &dense(&system, speed, load, Some(count)),
            &format!("{file} {speed} rpm {load} N·m"),
        );
    }
    // The fast path must actually be the one taken on small steps.
    assert!(
        continued >= steps - 3,
        "only {continued} of {steps} continued"
    );
    // Large jumps from one solution: whatever path is taken (the continuation may
    // well converge across 2500 rpm), the result must be the dense one.
    for (s2, l2) in [(5300.0, 200.0), (1000.0, 1500.0), (200.0, 50.0)] {
        let mut probe = Continuation::new(ContinuationOptions {
            mode_count: count,
            ..ContinuationOptions::default()
        });
        probe
            .solve(&system, &system.operating_point(2795.0, 600.0).unwrap())
            .unwrap();
        let (fast, _) = probe
            .solve(&system, &system.operating_point(s2, l2).unwrap())
            .unwrap();
        agree(
            &fast,
            &dense(&system, s2, l2, Some(count)),
            &format!("jump to {s2} rpm {l2} N·m"),
        );
    }
    // Near zero load the ISO 6336 mesh stiffness drops steeply: the mesh-dominated
    // modes move by more than the trust region, so this jump must fall back.
    let op = system.operating_point(5300.0, 20.0).unwrap();
    let (fast, kind) = solver.solve(&system, &op).unwrap();
    agree(
        &fast,
        &dense(&system, 5300.0, 20.0, Some(count)),
        "after the jump",
    );
    assert!(matches!(kind, UpdateKind::Dense(_)), "{kind:?}");
    // And it continues from there again.
    let op = system.operating_point(5305.0, 20.0).unwrap();
    let (fast, kind) = solver.solve(&system, &op).unwrap();
    assert_eq!(kind, UpdateKind::Continued);
    agree(
        &fast,
        &dense(&system, 5305.0, 20.0, Some(count)),
        "after the jump + 5 rpm",
    );
}

#[test]
fn online_matches_dense_on_a_run_up_and_falls_back_on_a_jump_30_modes() {
    run_up_then_jump("config/double_helical_rig.yaml", 30);
}

#[test]
fn online_matches_dense_with_40_modes() {
    run_up_then_jump("config/double_helical_rig.yaml", 40);
}

#[test]
fn online_matches_dense_through_standstill_and_a_load_ramp() {
    let system = rig("config/double_helical_rig.yaml");
    let mut solver = Continuation::new(ContinuationOptions::default());
    // Speed through zero (gyroscopics vanish) and a load ramp at constant speed.
    let points: Vec<(f64, f64)> = (0..8)
        .map(|k| (-35.0 + 10.0 * k as f64, 400.0))
        .chain((0..10).map(|k| (1500.0, 400.0 + 10.0 * k as f64)))
        .collect();
    for (speed, load) in points {
        let op = system.operating_point(speed, load).unwrap();
        let (fast, _) = solver.solve(&system, &op).unwrap();
        agree(
            &fast,
            &dense(&system, speed, load, Some(30)),
            &format!("{speed} rpm {load} N·m"),
        );
    }
    assert!(solver.stats().continued >= 10, "{:?}", solver.stats());
}

#[test]
fn online_campbell_has_the_dense_modes_at_every_step() {
    let system = rig("config/double_helical_rig.yaml");
    let speeds = linspace(1000.0, 6000.0, 41);
    let options = CampbellOptions {
        max_frequency_hz: 3000.0,
        parallel: false,
        ..CampbellOptions::default()
    };
    let c = campbell(&system, 600.0, &speeds, &options).unwrap();
    let want: Vec<Vec<(f64, f64)>> = speeds
        .iter()
        .map(|&speed| {
            let mut v: Vec<(f64, f64)> = dense(&system, speed, 600.0, None)
                .modes
                .iter()
                .filter(|m| resonant(m) && m.damped_frequency_hz <= 3000.0)
                .map(|m| (m.damped_frequency_hz, m.damping_ratio))
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        })
        .collect();
    assert_same_steps(&in_band_steps(&c), &want, "rig, band 3000 Hz");
    // The same sweep in parallel (one solver per core) gives the same tracks.
    let par = campbell(
        &system,
        600.0,
        &speeds,
        &CampbellOptions {
            parallel: true,
            ..options.clone()
        },
    )
    .unwrap();
    assert_eq!(par.tracks.len(), c.tracks.len());
    for (a, b) in par.tracks.iter().zip(&c.tracks) {
        for (x, y) in a.frequencies_hz.iter().zip(&b.frequencies_hz) {
            assert!(
                (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-6 * y,
                "{x} vs {y}"
            );
        }
    }
}

#[test]
fn newton_critical_speeds_are_the_plain_dense_ones() {
    use geared_rotor_monitor::analysis::{
        critical_speeds_in_window, excitation_orders, CriticalOptions,
    };
    use geared_rotor_monitor::modal::Solver;
    let system = rig("config/double_helical_rig.yaml");
    let orders = excitation_orders(system.model());
    for (load, lo, hi) in [(600.0, 1500.0, 2500.0), (200.0, 3000.0, 4400.0)] {
        let options = CriticalOptions {
            max_frequency_hz: Some(5000.0),
            ..CriticalOptions::default()
        };
        let got = critical_speeds_in_window(&system, load, lo, hi, &orders, &options).unwrap();
        let want = critical_speeds_in_window(
            &system,
            load,
            lo,
            hi,
            &orders,
            &CriticalOptions {
                solver: Solver::Dense,
                ..options.clone()
            },
        )
        .unwrap();
        assert!(!want.is_empty(), "the window must hold critical speeds");
        assert_eq!(got.len(), want.len(), "{load} N·m {lo}..{hi} rpm");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!((g.order.as_str(), g.mode), (w.order.as_str(), w.mode));
            assert_within_twice_the_tolerance(
                &w.order,
                g.speed_rpm,
                w.speed_rpm,
                options.tolerance_rpm,
            );
            assert!((g.damping_ratio - w.damping_ratio).abs() < 1e-6);
            assert_eq!(g.kind, w.kind);
            assert_eq!(g.whirl, w.whirl);
        }
    }
}

/// The same sweep with the default (fast) solver and with the dense one.
fn fast_and_dense(
    system: &System,
    load: f64,
    speeds: &[f64],
    options: &CampbellOptions,
) -> (
    geared_rotor_monitor::analysis::Campbell,
    geared_rotor_monitor::analysis::Campbell,
) {
    use geared_rotor_monitor::modal::Solver;
    let fast = campbell(system, load, speeds, options).unwrap();
    let dense = campbell(
        system,
        load,
        speeds,
        &CampbellOptions {
            solver: Solver::Dense,
            ..options.clone()
        },
    )
    .unwrap();
    (fast, dense)
}

fn assert_same_steps(got: &[Vec<(f64, f64)>], want: &[Vec<(f64, f64)>], what: &str) {
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.len(), w.len(), "{what}, step {k}: in-band mode count");
        for ((gf, gz), (wf, wz)) in g.iter().zip(w) {
            assert!(
                (gf - wf).abs() <= 1e-6 * wf,
                "{what}, step {k}: {gf} vs {wf} Hz"
            );
            assert!((gz - wz).abs() <= 1e-6, "{what}, step {k}: ζ {gz} vs {wz}");
        }
    }
}

/// The band sweep of `system` on the fast path against the dense one, every step.
fn band_sweep_matches_dense(system: &System, speeds: &[f64], band_hz: f64, what: &str) {
    let options = CampbellOptions {
        max_frequency_hz: band_hz,
        ..CampbellOptions::default()
    };
    let (fast, dense) = fast_and_dense(system, 600.0, speeds, &options);
    let want = in_band_steps(&dense);
    let counts: Vec<usize> = want.iter().map(Vec::len).collect();
    assert!(
        counts.iter().all(|&c| c >= 5),
        "{what}: in-band modes per step: {counts:?}"
    );
    assert_same_steps(&in_band_steps(&fast), &want, what);
}

#[test]
fn campbell_of_the_42_node_rig_on_sparse_jacobians_has_the_dense_modes_at_every_step() {
    use geared_rotor_monitor::modal::continuation::SPARSE_JACOBIAN_MIN_DOF;
    use geared_rotor_monitor::modal::session::CONTINUATION_MAX_DOF;
    // 252 DOF: continued from point to point, each simple root's chord-Newton on a
    // sparse LU of P(σ) (block elimination of the bordered Jacobian).
    let system = rig("config/double_helical_rig_fine.yaml");
    assert!(system.dof_count() >= SPARSE_JACOBIAN_MIN_DOF);
    assert!(system.dof_count() <= CONTINUATION_MAX_DOF);
    band_sweep_matches_dense(
        &system,
        &linspace(0.0, 6000.0, 25),
        2600.0,
        "fine rig, band 2600 Hz",
    );
}

#[test]
fn arnoldi_campbell_of_a_large_model_has_the_dense_modes_at_every_step() {
    use geared_rotor_monitor::modal::session::CONTINUATION_MAX_DOF;
    // Above the continuation's size limit (the generated gearbox at subdivide 3, 456
    // DOF), so every step is a shift-invert Arnoldi solve.
    let system = System::new(&model_from_yaml(&crate::gearbox::gearbox_yaml(3))).unwrap();
    assert!(system.dof_count() > CONTINUATION_MAX_DOF);
    band_sweep_matches_dense(
        &system,
        &linspace(1500.0, 3500.0, 4),
        900.0,
        "gearbox 456 DOF, band 900 Hz",
    );
}

#[test]
fn campbell_mode_count_keeps_the_lowest_modes_on_both_fast_paths() {
    // The rig takes the continuation path on dense Jacobians, the fine rig on sparse
    // ones; a 21-step sweep is one continuation run (fewer than 16 steps per core).
    for (file, steps) in [
        ("config/double_helical_rig.yaml", 21),
        ("config/double_helical_rig_fine.yaml", 4),
    ] {
        let system = rig(file);
        let speeds = linspace(1000.0, 6000.0, steps);
        let options = CampbellOptions {
            mode_count: Some(14),
            ..CampbellOptions::default()
        };
        let (fast, dense) = fast_and_dense(&system, 400.0, &speeds, &options);
        // The reference: the lowest 14 modes of a plain dense solve, oscillating ones kept.
        let want: Vec<Vec<(f64, f64)>> = speeds
            .iter()
            .map(|&n| {
                let mut v: Vec<(f64, f64)> = dense_lowest(&system, n, 400.0, 14);
                v.sort_by(|a, b| a.0.total_cmp(&b.0));
                v
            })
            .collect();
        assert_same_steps(&in_band_steps(&dense), &want, &format!("{file}: dense"));
        assert_same_steps(&in_band_steps(&fast), &want, &format!("{file}: fast"));
    }
}

fn dense_lowest(system: &System, speed: f64, load: f64, count: usize) -> Vec<(f64, f64)> {
    dense(system, speed, load, None)
        .modes
        .iter()
        .take(count)
        .filter(|m| resonant(m))
        .map(|m| (m.damped_frequency_hz, m.damping_ratio))
        .collect()
}

#[test]
fn fast_critical_speeds_of_a_large_model_are_the_dense_ones() {
    use geared_rotor_monitor::analysis::{
        critical_speeds_in_window, excitation_orders, CriticalOptions,
    };
    use geared_rotor_monitor::modal::Solver;
    let system = rig("config/double_helical_rig_fine.yaml");
    let orders = excitation_orders(system.model());
    let options = CriticalOptions {
        max_frequency_hz: Some(900.0),
        ..CriticalOptions::default()
    };
    let (lo, hi) = (1000.0, 1700.0);
    let got = critical_speeds_in_window(&system, 600.0, lo, hi, &orders, &options).unwrap();
    let want = critical_speeds_in_window(
        &system,
        600.0,
        lo,
        hi,
        &orders,
        &CriticalOptions {
            solver: Solver::Dense,
            ..options.clone()
        },
    )
    .unwrap();
    assert!(!want.is_empty(), "the window must hold critical speeds");
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert_eq!((g.order.as_str(), g.mode), (w.order.as_str(), w.mode));
        assert_within_twice_the_tolerance(
            &w.order,
            g.speed_rpm,
            w.speed_rpm,
            options.tolerance_rpm,
        );
        assert!((g.damping_ratio - w.damping_ratio).abs() <= 1e-6);
    }
}

/// The joint Newton of `modal::crossing` on the 252-DOF rig: from a dense mode 1 % off
/// each dense critical speed of the window above, it reaches that critical speed (to
/// twice the tolerance) and its mode (frequency to 1e-6, ζ to 1e-6) in a few steps, so
/// the critical-speed search refines by Newton at this size, not by its plain fallback.
#[test]
fn crossing_newton_on_the_42_node_rig_reaches_the_dense_critical_speeds() {
    use geared_rotor_monitor::analysis::{
        critical_speeds_in_window, excitation_orders, CriticalOptions,
    };
    use geared_rotor_monitor::modal::classify::mac;
    use geared_rotor_monitor::modal::crossing::{solve_crossing, CrossingStart};
    use geared_rotor_monitor::modal::Solver;
    let system = rig("config/double_helical_rig_fine.yaml");
    let orders = excitation_orders(system.model());
    let load = 600.0;
    let options = CriticalOptions {
        max_frequency_hz: Some(900.0),
        solver: Solver::Dense,
        ..CriticalOptions::default()
    };
    let want = critical_speeds_in_window(&system, load, 1000.0, 1700.0, &orders, &options).unwrap();
    assert!(!want.is_empty(), "the window must hold critical speeds");
    let op_at = |n: f64| system.operating_point(n, load).ok();
    for w in &want {
        let start_rpm = 1.01 * w.speed_rpm;
        let near = dense(&system, start_rpm, load, None);
        let m = near
            .modes
            .iter()
            .max_by(|a, b| mac(&a.shape, &w.shape).total_cmp(&mac(&b.shape, &w.shape)))
            .unwrap();
        let omega_per_rpm = 2.0 * std::f64::consts::PI * w.order_per_rev / 60.0;
        let crossing = solve_crossing(
            &system,
            &op_at,
            CrossingStart {
                lambda: m.eigenvalue,
                shape: m.shape.clone(),
                speed_rpm: start_rpm,
            },
            omega_per_rpm,
            (0.9 * w.speed_rpm, 1.1 * w.speed_rpm),
            options.tolerance_rpm,
            12,
        )
        .unwrap_or_else(|| {
            panic!(
                "{} at {} rpm: Newton did not converge",
                w.order, w.speed_rpm
            )
        });
        assert_within_twice_the_tolerance(
            &w.order,
            crossing.speed_rpm,
            w.speed_rpm,
            options.tolerance_rpm,
        );
        assert!(crossing.steps <= 8, "{}: {} steps", w.order, crossing.steps);
        let f = crossing.mode.damped_frequency_hz;
        assert!(
            relative_difference(f, w.frequency_hz) <= 1e-6,
            "{}: {f} vs {} Hz",
            w.order,
            w.frequency_hz
        );
        assert!((crossing.mode.damping_ratio - w.damping_ratio).abs() <= 1e-6);
    }
}

/// Two refinements of one critical speed, each within `tolerance_rpm` of the root, are
/// within twice that of each other.
fn assert_within_twice_the_tolerance(what: &str, got_rpm: f64, want_rpm: f64, tolerance_rpm: f64) {
    assert!(
        (got_rpm - want_rpm).abs() <= 2.0 * tolerance_rpm,
        "{what}: {got_rpm} vs {want_rpm} rpm"
    );
}

/// Relative difference of `got` from `want`, 0 when both are 0.
fn relative_difference(got: f64, want: f64) -> f64 {
    if got == want {
        0.0
    } else {
        (got - want).abs() / want.abs().max(got.abs())
    }
}

#[test]
fn ross_models_on_arnoldi_references_have_the_dense_modes_at_every_step() {
    use geared_rotor_monitor::analysis::Campbell;
    use geared_rotor_monitor::modal::session::{CONTINUATION_MAX_DOF, FIRST_ANSWER_ARNOLDI_DOF};
    use geared_rotor_monitor::modal::{Method, ModalSession, Solver, Want};
    // The 300-DOF models of the ROSS comparison (benches/peer): past
    // FIRST_ANSWER_ARNOLDI_DOF the session's continuation starts from, and re-references
    // on, Arnoldi answers (no dense solve on the fast path), the single rotor's
    // gyroscopic pairs make it fall back to Arnoldi alone after two costly points; the
    // 21-speed Campbell of `campbell --modes 14 --max-frequency-hz 5000` on both fast
    // paths against dense, every step, each frequency and ζ to 1e-6 relative.
    for (file, min_continued) in [
        ("tests/data/ross_single_rotor.yaml", 1),
        ("tests/data/ross_spur_pair.yaml", 15),
    ] {
        let system = rig(file);
        let n = system.dof_count();
        assert!(
            n > FIRST_ANSWER_ARNOLDI_DOF && n <= CONTINUATION_MAX_DOF,
            "{n}"
        );
        let speeds = linspace(0.0, 6000.0, 21);
        // The session itself, mode by mode (rigid-body, kind and whirl included).
        let mut session = ModalSession::new(Solver::Fast);
        let (mut worst_f, mut worst_z) = (0.0f64, 0.0f64);
        // One full dense solve per speed: its lowest 14 modes are the session's
        // reference, and those of them in the band the Campbell sweep's (below: the
        // sweep asks for 14 modes).
        let mut dense_in_band = Vec::with_capacity(speeds.len());
        for &speed in &speeds {
            let op = system.operating_point(speed, 0.0).unwrap();
            let fast = session.solve(&system, &op, &Want::Lowest(14)).unwrap();
            assert!(fast.verified, "{file} {speed} rpm: unverified");
            let mut want = dense(&system, speed, 0.0, None);
            want.modes.truncate(14);
            let mut in_band: Vec<(f64, f64)> = want
                .modes
                .iter()
                .filter(|m| resonant(m) && (0.0..=5000.0).contains(&m.damped_frequency_hz))
                .map(|m| (m.damped_frequency_hz, m.damping_ratio))
                .collect();
            in_band.sort_by(|a, b| a.0.total_cmp(&b.0));
            dense_in_band.push(in_band);
            agree(&fast, &want, &format!("{file} {speed} rpm"));
            for (m, d) in fast.modes.iter().zip(&want.modes) {
                worst_f = worst_f.max(relative_difference(m.frequency_hz, d.frequency_hz));
                // ζ relative where the dense ζ is above round-off (the single rotor is
                // undamped: ζ ≈ 1e-17 in both).
                if d.damping_ratio.abs() > 1e-12 {
                    worst_z = worst_z.max(relative_difference(m.damping_ratio, d.damping_ratio));
                } else {
                    assert!(m.damping_ratio.abs() <= 1e-9, "{file} {speed} rpm: ζ");
                }
            }
        }
        let stats = session.stats();
        assert_eq!(stats.answers.get(&Method::Dense), None, "{file}: {stats:?}");
        assert!(
            stats
                .answers
                .get(&Method::Continuation)
                .copied()
                .unwrap_or(0)
                >= min_continued,
            "{file}: {stats:?}"
        );
        assert_eq!((stats.recomputed, stats.unverified), (0, 0), "{file}");
        assert!(worst_f < 1e-6, "{file}: frequency {worst_f:e}");
        assert!(worst_z < 1e-6, "{file}: ζ {worst_z:e}");
        // The Campbell sweep of the comparison, in one run and in parallel runs, against
        // the dense solves above: at each step exactly the lowest 14 dense modes it must
        // track (oscillating, ζ below the resonant limit, damped frequency in the band).
        let options = |parallel| CampbellOptions {
            mode_count: Some(14),
            min_frequency_hz: 0.0,
            max_frequency_hz: 5000.0,
            parallel,
            ..CampbellOptions::default()
        };
        for parallel in [false, true] {
            let fast: Campbell = campbell(&system, 0.0, &speeds, &options(parallel)).unwrap();
            assert_eq!(fast.solver_stats.answers.get(&Method::Dense), None);
            assert_eq!(fast.solver_stats.unverified, 0);
            let (got, want) = (in_band_steps(&fast), &dense_in_band);
            assert_eq!(got.len(), want.len());
            for (k, (g, w)) in got.iter().zip(want).enumerate() {
                assert_eq!(g.len(), w.len(), "{file} step {k}: in-band mode count");
                for ((gf, gz), (wf, wz)) in g.iter().zip(w) {
                    assert!(
                        relative_difference(*gf, *wf) < 1e-6,
                        "{file} step {k}: {gf} vs {wf} Hz"
                    );
                    let z = if wz.abs() > 1e-12 {
                        relative_difference(*gz, *wz)
                    } else {
                        gz.abs()
                    };
                    assert!(z < 1e-6, "{file} step {k}: ζ {gz} vs {wz}");
                }
            }
        }
        eprintln!("{file}: worst frequency {worst_f:.1e}, ζ {worst_z:.1e} relative; {stats:?}");
    }
}
