//! Every fast answer equals the plain dense one: the modal session and the Campbell
//! sweep built on it against full dense solves at the same operating points, over
//! random speed grids — from, through and down to 0 rpm, ascending and descending,
//! 2–400 steps, 1, 2 or 4 worker threads — on every model in `config/` and on
//! generated gearboxes (168 and 312 DOF, both on the continuation path; the Arnoldi
//! path past 400 DOF is held to dense in tests/physics/continuation_vs_dense.rs, off standstill).
//!
//! Agreement: frequencies to 1e-6 relative and damping ratios to 1e-6 absolute (ζ is
//! −Re λ/|λ|, so a relative error ε in λ moves ζ by at most ε), for every mode the
//! fast path returns — overdamped roots, the near-defective relaxation roots of
//! c = k·1 s bearings and the near-critically damped pairs included — and every answer
//! verified by the session. Members of a degenerate or near-degenerate pair
//! (standstill of an isotropic rotor) must come with shapes that are not the same
//! (MAC ≤ 0.5) in both paths; at exact degeneracy (1e-10) they are an orthogonal pair
//! (MAC ≤ 1e-6).
//!
//! Sized by case count (see each `cases`), so the whole file runs in a few minutes
//! in the test profile; longer sweeps are in benches/campbell.rs.

use crate::campbell_steps::in_band_steps;
use crate::common::*;

use geared_rotor_monitor::analysis::campbell::RESONANT_DAMPING_LIMIT;
use geared_rotor_monitor::analysis::{campbell, CampbellOptions};
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, mac, ModalOptions, ModalSession, Mode, Solver, Want};
use geared_rotor_monitor::model::Model;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// The models: every machine file in config/, an isotropic single-shaft rotor (exactly
/// degenerate pairs at standstill) and the generated gearbox on both fast paths.
fn models() -> Vec<(String, System)> {
    let mut out = Vec::new();
    let dir = repo_path("config");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("config/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .filter(|p| !p.to_string_lossy().ends_with(".params.yaml"))
        .collect();
    files.sort();
    for f in files {
        let model = Model::from_file(&f).expect("bundled model");
        out.push((
            f.file_name().expect("name").to_string_lossy().into_owned(),
            System::new(&model).expect("assembly"),
        ));
    }
    // Pedestals (extra DOFs), bearing added mass on a speed table, a seal's negative
    // stiffness.
    out.push((
        "rotor on pedestals".into(),
        System::new(
            &Model::from_file(&repo_path("tests/data/supported_rotor.yaml")).expect("data"),
        )
        .expect("assembly"),
    ));
    out.push((
        "isotropic rotor".into(),
        System::new(&isotropic_rotor()).expect("iso"),
    ));
    out.push((
        "free damped rotor".into(),
        System::new(&free_damped_rotor()).expect("free"),
    ));
    for subdivide in [1, 2, 4] {
        let m = model_from_yaml(&crate::gearbox::gearbox_yaml(subdivide));
        out.push((
            format!("gearbox {} DOF", crate::gearbox::dof_count(subdivide)),
            System::new(&m).expect("gearbox"),
        ));
    }
    out
}

/// The bundled single-shaft rotor with isotropic bearings and no cross-coupling: its
/// lateral modes are exactly degenerate pairs at standstill.
fn isotropic_rotor() -> Model {
    let text = std::fs::read_to_string(repo_path("config/single_shaft_rotor.yaml"))
        .expect("single_shaft_rotor.yaml")
        .replace(
            "stiffness: { x_x: 5.0e7, y_y: 7.0e7, x_y: 1.0e7, y_x: -1.0e7, z_z: 2.0e8 }",
            "stiffness: { x_x: 5.0e7, y_y: 5.0e7, z_z: 2.0e8 }",
        )
        .replace(
            "stiffness: { x_x: 5.0e7, y_y: 7.0e7, x_y: 1.0e7, y_x: -1.0e7 }",
            "stiffness: { x_x: 5.0e7, y_y: 5.0e7 }",
        )
        .replace(
            "damping: { x_x: 5.0e4, y_y: 6.0e4 }",
            "damping: { x_x: 5.0e4, y_y: 5.0e4 }",
        );
    assert!(
        !text.contains("7.0e7"),
        "the isotropic edit no longer applies"
    );
    model_from_yaml(&text)
}

/// The bundled single-shaft rotor with every bearing stiffness zero and its dampers
/// kept: six free directions, each one zero root and one real root −c/m (or two zero
/// roots where no damper holds it), so the rigid-body count is the null space of K.
fn free_damped_rotor() -> Model {
    let text = std::fs::read_to_string(repo_path("config/single_shaft_rotor.yaml"))
        .expect("single_shaft_rotor.yaml");
    model_from_yaml(&without_bearing_stiffness(&text))
}

/// A speed grid of `steps` speeds: from 0, from a speed up, through 0 (negative to
/// positive speeds: reverse rotation), down to 0, or descending.
fn grid(kind: u8, a: f64, b: f64, steps: usize) -> Vec<f64> {
    let (from, to) = match kind % 5 {
        0 => (0.0, b),
        1 => (a.min(b), a.max(b) + 1.0),
        2 => (-a, b),
        3 => (b, 0.0),
        _ => (a.max(b) + 1.0, a.min(b)),
    };
    geared_rotor_monitor::analysis::linspace(from, to, steps)
}

/// Each fast mode matches a distinct dense mode (greedy, nearest in frequency) to 1e-6.
fn assert_modes_agree(fast: &[Mode], dense: &[Mode], what: &str) {
    let mut used = vec![false; dense.len()];
    for (k, m) in fast.iter().enumerate() {
        let j = (0..dense.len())
            .filter(|&j| !used[j])
            .min_by(|&a, &b| {
                (dense[a].frequency_hz - m.frequency_hz)
                    .abs()
                    .total_cmp(&(dense[b].frequency_hz - m.frequency_hz).abs())
            })
            .unwrap_or_else(|| panic!("{what}: no dense mode left for fast mode {k}"));
        used[j] = true;
        let d = &dense[j];
        let rel = (m.frequency_hz - d.frequency_hz).abs() / d.frequency_hz.max(1e-300);
        assert!(
            m.rigid_body && d.rigid_body || rel <= 1e-6,
            "{what}: mode {k} at {} Hz, dense {} Hz ({rel:.1e})",
            m.frequency_hz,
            d.frequency_hz
        );
        assert!(
            (m.damping_ratio - d.damping_ratio).abs() <= 1e-6,
            "{what}: mode {k} at {} Hz: ζ {} vs {}",
            m.frequency_hz,
            m.damping_ratio,
            d.damping_ratio
        );
        assert_eq!(
            m.overdamped, d.overdamped,
            "{what}: mode {k} at {} Hz",
            d.frequency_hz
        );
    }
}

/// Oscillating modes within 1e-8 of each other have distinct shapes; exactly
/// degenerate ones (1e-10) orthogonal ones.
fn assert_pairs_split(modes: &[Mode], what: &str) {
    for (i, a) in modes.iter().enumerate() {
        for b in &modes[i + 1..] {
            if a.rigid_body || b.rigid_body || a.overdamped || b.overdamped {
                continue;
            }
            let rel = (a.eigenvalue - b.eigenvalue).norm() / a.eigenvalue.norm();
            if rel <= 1e-8 {
                let m = mac(&a.shape, &b.shape);
                assert!(
                    m <= 0.5,
                    "{what}: pair at {} Hz shares a shape (MAC {m})",
                    a.frequency_hz
                );
                if rel <= 1e-10 {
                    assert!(
                        m <= 1e-6,
                        "{what}: degenerate pair at {} Hz not orthogonal (MAC {m})",
                        a.frequency_hz
                    );
                }
            }
        }
    }
}

/// The session over `speeds`, asked for every mode up to `up_to_hz`, against dense.
/// Returns the dense answer (every mode) at each speed.
fn session_agrees(
    system: &System,
    name: &str,
    speeds: &[f64],
    load: f64,
    up_to_hz: f64,
) -> Vec<Vec<Mode>> {
    let path: Vec<(f64, f64)> = speeds.iter().map(|&n| (n, load)).collect();
    session_agrees_along(system, name, &path, &Want::Cover { up_to_hz })
}

/// The session along `path` ((speed, load) points), asked for `want`, against dense at
/// every point. Returns the dense answer (every mode) at each point.
fn session_agrees_along(
    system: &System,
    name: &str,
    path: &[(f64, f64)],
    want: &Want,
) -> Vec<Vec<Mode>> {
    let mut session = ModalSession::new(Solver::Fast);
    let mut references = Vec::with_capacity(path.len());
    for &(n, load) in path {
        let op = system.operating_point(n, load).expect("op");
        let fast = session
            .solve(system, &op, want)
            .unwrap_or_else(|e| panic!("{name} at {n} rpm: {e}"));
        let dense = modal::solve(system, &op, &ModalOptions::default()).expect("dense");
        let what = format!(
            "{name} at {n:.3} rpm, {load} N·m ({:?})",
            session.last_choice()
        );
        assert!(
            fast.verified,
            "{what}: unverified ({:.1e})",
            fast.worst_residual
        );
        match *want {
            Want::Cover { up_to_hz } => assert!(
                fast.modes.last().is_none_or(|m| m.frequency_hz > up_to_hz)
                    || fast.modes.len() == dense.modes.len(),
                "{what}: does not cover {up_to_hz} Hz"
            ),
            Want::Lowest(count) => assert_eq!(
                fast.modes.len(),
                count.min(dense.modes.len()),
                "{what}: mode count"
            ),
            Want::All => assert_eq!(fast.modes.len(), dense.modes.len(), "{what}"),
        }
        assert_modes_agree(&fast.modes, &dense.modes, &what);
        // As many rigid-body modes as K has null directions, on both paths.
        let rigid = |modes: &[Mode]| modes.iter().filter(|m| m.rigid_body).count();
        let null_space = modal::rigid_body_count(system, &op).expect("rigid-body count");
        assert_eq!(rigid(&dense.modes), null_space, "{what} (dense)");
        assert_eq!(rigid(&fast.modes), null_space, "{what}");
        assert_pairs_split(&fast.modes, &what);
        // The dense reference's pairs where it is the reference: up to the fast
        // answer's last mode. (Far above any band — 100 kHz on the 600-DOF gearbox,
        // whose shafts repeat — dense can leave a pair within 1e-8 unsplit; no answer
        // here is judged by those modes.)
        let compared = fast.modes.len().min(dense.modes.len());
        assert_pairs_split(&dense.modes[..compared], &format!("{what} (dense)"));
        references.push(dense.modes);
    }
    references
}

/// The fast Campbell sweep on `threads` workers against the dense answers `dense` (every
/// mode, one full dense solve per speed: `session_agrees`'s references): at each step
/// the sweep holds exactly the dense modes it must track — oscillating, ζ below
/// [`RESONANT_DAMPING_LIMIT`], damped frequency in [0, `band_hz`] — to 1e-6.
fn campbell_agrees(
    system: &System,
    name: &str,
    speeds: &[f64],
    load: f64,
    band_hz: f64,
    threads: usize,
    dense: &[Vec<Mode>],
) {
    let options = CampbellOptions {
        max_frequency_hz: band_hz,
        ..CampbellOptions::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let fast = pool
        .install(|| campbell(system, load, speeds, &options))
        .expect("fast sweep");
    assert_eq!(
        fast.solver_stats.unverified, 0,
        "{name}: {:?}",
        fast.solver_stats
    );
    let f = in_band_steps(&fast);
    assert_eq!(f.len(), speeds.len(), "{name}: steps");
    assert_eq!(dense.len(), speeds.len(), "{name}: dense references");
    for (k, (a, modes)) in f.iter().zip(dense).enumerate() {
        let what = format!("{name}, {threads} threads, step {k} ({:.2} rpm)", speeds[k]);
        let mut b: Vec<(f64, f64)> = modes
            .iter()
            .filter(|m| {
                !m.rigid_body
                    && !m.overdamped
                    && m.damping_ratio < RESONANT_DAMPING_LIMIT
                    && (0.0..=band_hz).contains(&m.damped_frequency_hz)
            })
            .map(|m| (m.damped_frequency_hz, m.damping_ratio))
            .collect();
        b.sort_by(|x, y| x.0.total_cmp(&y.0));
        assert_eq!(a.len(), b.len(), "{what}: in-band modes {a:?} vs {b:?}");
        for ((fa, za), (fb, zb)) in a.iter().zip(&b) {
            assert!((fa - fb).abs() <= 1e-6 * fb, "{what}: {fa} vs {fb} Hz");
            assert!((za - zb).abs() <= 1e-6, "{what}: ζ {za} vs {zb}");
            assert!(*za < RESONANT_DAMPING_LIMIT);
        }
    }
}

/// Runs `cases` random sweeps of `model` through the session and the Campbell sweep.
fn check(model: usize, cases: u32, max_steps: usize, band_hz: f64) {
    let models = models();
    let (name, system) = &models[model];
    // Deterministic by default, so CI is reproducible; GRM_PROPTEST_SEED (a number)
    // explores other grids.
    let seed: u64 = std::env::var("GRM_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x6772_6d5f_7365_7373);
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes),
    );
    let strategy = (
        0u8..5,
        0.0f64..6000.0,
        100.0f64..10_000.0,
        2usize..=max_steps,
        prop_oneof![Just(1usize), Just(2), Just(4)],
        prop_oneof![Just(0.0f64), Just(200.0), Just(600.0)],
    );
    runner
        .run(&strategy, |(kind, a, b, steps, threads, load)| {
            let speeds = grid(kind, a, b, steps);
            // One dense solve per speed serves both comparisons.
            let dense = session_agrees(system, name, &speeds, load, 1.25 * band_hz);
            campbell_agrees(system, name, &speeds, load, band_hz, threads, &dense);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{name}: {e}"));
}

fn index_of(name: &str) -> usize {
    models()
        .iter()
        .position(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no model {name}"))
}

#[test]
fn rig_12_nodes() {
    // 72 DOF, continuation; the band of mesh 2× at 10 000 rpm.
    check(index_of("double_helical_rig.yaml"), 10, 400, 10_850.0);
}

#[test]
fn single_shaft_rotor() {
    check(index_of("single_shaft_rotor.yaml"), 6, 200, 2_000.0);
}

#[test]
fn rotor_on_pedestals() {
    check(index_of("rotor on pedestals"), 4, 120, 2_000.0);
}

#[test]
fn tapered_sleeved_rotor() {
    // Conical elements and stacked sections (a stiffening sleeve, a mass-only hub on a
    // taper): 120 DOF, continuation. Four grids of up to 120 steps: the dense reference
    // costs ≈ 0.1 s a point here in the test profile (the fast path is 12× faster).
    check(index_of("tapered_sleeved_rotor.yaml"), 4, 120, 2_000.0);
}

#[test]
fn isotropic_rotor_through_standstill() {
    let i = index_of("isotropic rotor");
    check(i, 6, 120, 2_000.0);
    // And exactly at standstill, where every lateral pair is degenerate.
    let (name, system) = &models()[i];
    let _ = session_agrees(system, name, &[0.0, 0.0, 1.0, 0.0], 0.0, 2_500.0);
}

#[test]
fn free_damped_rotor_through_standstill() {
    let i = index_of("free damped rotor");
    check(i, 4, 60, 2_000.0);
    let (name, system) = &models()[i];
    let _ = session_agrees(system, name, &[0.0, 0.0, 1.0, 0.0], 0.0, 2_500.0);
}

#[test]
fn gearbox_on_the_continuation_path() {
    check(
        index_of(&format!("gearbox {} DOF", crate::gearbox::dof_count(1))),
        4,
        60,
        3_000.0,
    );
}

#[test]
fn rig_42_nodes_and_gearbox_on_the_sparse_continuation_path() {
    // 252 and 312 DOF: continued on sparse Jacobians after an Arnoldi first answer;
    // dense is ~0.1–0.3 s a point here, so short grids (the 42-node rig, the paper's
    // own model, gets the most).
    check(index_of("double_helical_rig_fine.yaml"), 5, 8, 3_000.0);
    check(
        index_of(&format!("gearbox {} DOF", crate::gearbox::dof_count(2))),
        2,
        5,
        3_000.0,
    );
}

/// A monitor's path: speed and load both noisy (the speed stepping back by a few rpm,
/// the load moving by a few N·m while the speed does, as on the bundled run-up), up
/// from 0 rpm, through 0 (reverse rotation) and descending, at two load levels. The
/// continuation's predictor fits such points in the plane of speed and load; every
/// point against dense, the lowest 30 modes as the node asks for them.
fn noisy_path() -> Vec<(f64, f64)> {
    // A fixed pseudo-random jitter in [-1, 1) (a linear congruential sequence).
    let mut state = 0x2545_f491_u64;
    let mut jitter = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut path = Vec::new();
    for (from, to, load) in [
        (0.0, 60.0, 200.0),
        (-30.0, 30.0, 600.0),
        (2600.0, 2540.0, 600.0),
    ] {
        for k in 0..8 {
            let speed: f64 = from + (to - from) * k as f64 / 7.0 + 3.0 * jitter();
            let speed = if from == 0.0 { speed.max(0.0) } else { speed };
            path.push((speed, load + 8.0 * jitter()));
        }
    }
    path
}

#[test]
fn noisy_speed_and_load_path_of_a_monitor() {
    for name in [
        "double_helical_rig.yaml".to_string(),
        "double_helical_rig_fine.yaml".to_string(),
        format!("gearbox {} DOF", crate::gearbox::dof_count(1)),
    ] {
        let models = models();
        let (name, system) = &models[index_of(&name)];
        let _ = session_agrees_along(system, name, &noisy_path(), &Want::Lowest(30));
    }
}

#[test]
fn gearbox_past_500_dof_on_the_sparse_continuation_path() {
    // 600 DOF (1200 states): the envelope test at the size of a real rig model — from
    // 0 rpm, through 0 and three loads, every step of the session and of the Campbell
    // sweep equal to the dense answer (~1 s a point here, so two short grids).
    let dof = crate::gearbox::dof_count(4);
    assert!(dof >= 500);
    check(index_of(&format!("gearbox {dof} DOF")), 2, 4, 1_500.0);
}

#[test]
fn isotropic_rotor_past_200_dof_gives_the_continuation_up_for_arnoldi() {
    // The isotropic rotor refined to 246 DOF: its degenerate pairs fail the
    // continuation's cluster check, so past FIRST_ANSWER_ARNOLDI_DOF the session turns
    // to Arnoldi after MAX_FAILED_CONTINUATIONS failures (its references are Arnoldi
    // answers, so no dense solve either way). Every answer, before and after, equals
    // the dense one — up from standstill, and back down.
    let text = std::fs::read_to_string(repo_path("config/single_shaft_rotor.yaml"))
        .expect("single_shaft_rotor.yaml");
    let refined = refined_four_times(&text);
    let model = model_from_yaml(
        &refined
            .replace(
                "stiffness: { x_x: 5.0e7, y_y: 7.0e7, x_y: 1.0e7, y_x: -1.0e7, z_z: 2.0e8 }",
                "stiffness: { x_x: 5.0e7, y_y: 5.0e7, z_z: 2.0e8 }",
            )
            .replace(
                "stiffness: { x_x: 5.0e7, y_y: 7.0e7, x_y: 1.0e7, y_x: -1.0e7 }",
                "stiffness: { x_x: 5.0e7, y_y: 5.0e7 }",
            )
            .replace(
                "damping: { x_x: 5.0e4, y_y: 6.0e4 }",
                "damping: { x_x: 5.0e4, y_y: 5.0e4 }",
            ),
    );
    let system = System::new(&model).expect("assembly");
    assert!(system.dof_count() > modal::session::FIRST_ANSWER_ARNOLDI_DOF);
    let speeds: Vec<f64> = (0..=8)
        .map(|k| 750.0 * f64::from(k))
        .chain((0..8).rev().map(|k| 750.0 * f64::from(k) + 10.0))
        .collect();
    let mut session = ModalSession::new(Solver::Fast);
    for &n in &speeds {
        let op = system.operating_point(n, 0.0).expect("op");
        let fast = session
            .solve(&system, &op, &Want::Lowest(12))
            .unwrap_or_else(|e| panic!("{n} rpm: {e}"));
        let mut dense = modal::solve(&system, &op, &ModalOptions::default()).expect("dense");
        dense.modes.truncate(fast.modes.len());
        assert_modes_agree(
            &fast.modes,
            &dense.modes,
            &format!(
                "refined isotropic rotor at {n} rpm ({:?})",
                session.last_choice()
            ),
        );
    }
    // No dense answer: the continuation's references and its fallbacks are Arnoldi
    // answers past FIRST_ANSWER_ARNOLDI_DOF (with dense references and no giving up,
    // nearly every point after the first fell back to dense).
    let stats = session.stats();
    let dense = stats
        .answers
        .get(&modal::Method::Dense)
        .copied()
        .unwrap_or(0);
    assert_eq!(dense, 0, "dense answers on the fast path: {stats:?}");
    assert!(
        stats
            .continuation_fallbacks
            .iter()
            .filter(|(reason, _)| !matches!(**reason, "drift" | "guard"))
            .map(|(_, count)| count)
            .sum::<u64>()
            <= u64::from(modal::session::MAX_FAILED_CONTINUATIONS),
        "the session kept continuing a model whose clusters defeat it: {stats:?}"
    );
}

/// The single-shaft rotor with every element subdivided 4× as finely (3 → 12, 1 → 4).
fn refined_four_times(text: &str) -> String {
    let out = text.replace("subdivide: 3 }", "subdivide: 12 }").replace(
        "{ length_mm: 150, outer_diameter_mm: 50 }",
        "{ length_mm: 150, outer_diameter_mm: 50, subdivide: 4 }",
    );
    assert!(
        out.contains("subdivide: 12") && out.contains("subdivide: 4"),
        "the refinement no longer applies"
    );
    out
}
