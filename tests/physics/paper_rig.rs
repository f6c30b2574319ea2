//! The seed paper's rig (`config/double_helical_rig.yaml`, 12 nodes, and its
//! 42-node refinement; the literal-damping variant where that reading is the
//! subject): rigid-body mode, whirl pairs, overdamped bearing modes,
//! mesh convergence (the paper: ≤ 1.38 % on 19 modes), eigen residuals.

use crate::common::*;
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::{self, ModalOptions, ModeKind, Whirl};
use geared_rotor_monitor::model::Model;
use num_complex::Complex64;

fn rig() -> Model {
    Model::from_file(&repo_path("config/double_helical_rig.yaml")).expect("rig model")
}

#[test]
fn one_zero_hz_torsional_rigid_body_mode() {
    let r = modes_at(&rig(), 5000.0, 600.0);
    let rigid: Vec<_> = r.modes.iter().filter(|m| m.rigid_body).collect();
    assert_eq!(
        rigid.len(),
        1,
        "no bearing restrains θz: one free torsional motion"
    );
    assert_eq!(rigid[0].frequency_hz, 0.0);
    assert_eq!(rigid[0].index, 0, "sorted first");
    assert_eq!(rigid[0].kind, ModeKind::Torsional);
    assert!(rigid[0].energy.torsional > 0.99);
    assert!(r
        .modes
        .iter()
        .all(|m| m.frequency_hz.is_finite() && m.damping_ratio.is_finite()));
}

/// The literal-damping variant: C = 1 s × K locks the bearings' dynamic motion, so the
/// shaft bends as on rigid, isotropic supports and its lateral modes come in
/// near-degenerate pairs at rest. (On the bundled rig's anisotropic journal bearings
/// with light damping, x and y modes differ by ≈ 2 % at rest, as they should.)
fn literal() -> Model {
    Model::from_file(&repo_path(
        "config/variants/double_helical_rig_literal_damping.yaml",
    ))
    .expect("literal-damping variant")
}

#[test]
fn lateral_modes_come_in_pairs_that_split_into_forward_and_backward_with_speed() {
    let model = literal();
    let at_rest = modes_at(&model, 0.0, 600.0);
    let lateral: Vec<f64> = at_rest
        .modes
        .iter()
        .filter(|m| {
            m.kind == ModeKind::Lateral
                && !m.overdamped
                && m.frequency_hz > 500.0
                && m.frequency_hz < 4000.0
        })
        .map(|m| m.frequency_hz)
        .collect();
    let pairs = lateral
        .windows(2)
        .filter(|w| (w[1] - w[0]) / w[0] < 2e-3)
        .count();
    assert!(
        pairs >= 3,
        "lateral modes at rest {lateral:?}: expected ≥ 3 near-degenerate pairs, got {pairs}"
    );
    // The pair near 2.70 kHz at rest: at 5000 rpm one member whirls forward above, one backward below.
    let near = |r: &geared_rotor_monitor::modal::ModalResult, lo: f64, hi: f64| {
        r.modes
            .iter()
            .filter(|m| m.kind == ModeKind::Lateral && m.frequency_hz > lo && m.frequency_hz < hi)
            .map(|m| (m.damped_frequency_hz, m.whirl))
            .collect::<Vec<_>>()
    };
    let rest_pair = near(&at_rest, 2690.0, 2700.0);
    assert_eq!(rest_pair.len(), 2, "{rest_pair:?}");
    let running = modes_at(&model, 5000.0, 600.0);
    let split = near(&running, 2600.0, 2800.0);
    let fwd: Vec<f64> = split
        .iter()
        .filter(|(_, w)| *w == Whirl::Forward)
        .map(|(f, _)| *f)
        .collect();
    let bwd: Vec<f64> = split
        .iter()
        .filter(|(_, w)| *w == Whirl::Backward)
        .map(|(f, _)| *f)
        .collect();
    let mid = rest_pair[0].0;
    assert!(
        fwd.iter().any(|&f| f > mid * 1.005),
        "forward member rises: {split:?}"
    );
    assert!(
        bwd.iter().any(|&f| f < mid * 0.995),
        "backward member falls: {split:?}"
    );
}

#[test]
fn bearing_modes_are_overdamped_when_damping_equals_stiffness_numerically() {
    let literal = modes_at(&literal(), 5000.0, 600.0);
    let overdamped: Vec<_> = literal.modes.iter().filter(|m| m.overdamped).collect();
    assert!(
        overdamped.len() >= 4,
        "c = k·1 s must give overdamped roots, got {}",
        overdamped.len()
    );
    for m in &overdamped {
        assert_eq!(m.damping_ratio, 1.0);
        assert_eq!(m.damped_frequency_hz, 0.0);
        assert_eq!(m.whirl, Whirl::None);
        assert!(m.log_dec.is_infinite());
    }
    // Light bearing damping (c = 1e-5 s · k): every root oscillates.
    let text = std::fs::read_to_string(repo_path(
        "config/variants/double_helical_rig_literal_damping.yaml",
    ))
    .unwrap();
    let light = text.replace(
        "factor_of_stiffness_s: 1.0",
        "factor_of_stiffness_s: 1.0e-5",
    );
    assert_ne!(light, text);
    let r = modes_at(&model_from_yaml(&light), 5000.0, 600.0);
    assert_eq!(r.modes.iter().filter(|m| m.overdamped).count(), 0);
    assert!(r
        .modes
        .iter()
        .filter(|m| !m.rigid_body)
        .all(|m| m.damping_ratio < 0.3));
}

#[test]
fn twelve_and_forty_two_node_models_agree_on_the_first_19_modes() {
    let coarse = modes_at(&rig(), 5000.0, 600.0);
    let fine_model = Model::from_file(&repo_path("config/double_helical_rig_fine.yaml")).unwrap();
    assert_eq!(fine_model.node_count, 42);
    assert_eq!(rig().node_count, 12);
    let fine = modes_at(&fine_model, 5000.0, 600.0);
    let pick = |r: &geared_rotor_monitor::modal::ModalResult| -> Vec<f64> {
        r.modes
            .iter()
            .filter(|m| !m.rigid_body)
            .take(19)
            .map(|m| m.frequency_hz)
            .collect()
    };
    let (c, f) = (pick(&coarse), pick(&fine));
    let worst = c
        .iter()
        .zip(&f)
        .map(|(a, b)| (a - b).abs() / b)
        .fold(0.0f64, f64::max);
    assert!(
        worst < 0.015,
        "worst difference {:.3} % (paper: 1.38 %)\n12: {c:?}\n42: {f:?}",
        100.0 * worst
    );
}

#[test]
fn every_mode_satisfies_the_quadratic_eigenproblem() {
    let model = rig();
    let system = System::new(&model).unwrap();
    let op = system.operating_point(4000.0, 300.0).unwrap();
    let mats = system.matrices(&op);
    let r = modal::solve(&system, &op, &ModalOptions::default()).unwrap();
    let n = system.dof_count();
    let norm = |m: &faer::Mat<f64>| {
        (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| m[(i, j)].abs())
            .fold(0.0, f64::max)
    };
    let (nm, nd, nk) = (norm(&mats.mass), norm(&mats.damping), norm(&mats.stiffness));
    // Oscillatory roots are simple and accurate; the overdamped ones come in clusters of
    // equal real roots (c = k·1 s at every bearing), whose eigenvectors round-off blurs more.
    let (mut worst, mut worst_overdamped) = (0.0f64, 0.0f64);
    for mode in r.modes.iter().filter(|m| !m.rigid_body) {
        let l = mode.eigenvalue;
        let phi = &mode.shape;
        let mut res = 0.0f64;
        for i in 0..n {
            let acc: Complex64 = phi
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    (l * l * mats.mass[(i, j)] + l * mats.damping[(i, j)] + mats.stiffness[(i, j)])
                        * p
                })
                .sum();
            res = res.max(acc.norm());
        }
        let phi_max = phi.iter().map(|c| c.norm()).fold(0.0, f64::max);
        let scale = (l.norm_sqr() * nm + l.norm() * nd + nk) * phi_max;
        if mode.overdamped {
            worst_overdamped = worst_overdamped.max(res / scale);
        } else {
            worst = worst.max(res / scale);
        }
    }
    assert!(
        worst < 1e-10,
        "worst relative residual ‖(λ²M + λD + K)φ‖ = {worst:e}"
    );
    assert!(
        worst_overdamped < 1e-6,
        "overdamped roots: {worst_overdamped:e}"
    );
}

#[test]
fn mesh_stiffness_follows_the_load_and_moves_a_mesh_mode() {
    let model = rig();
    let system = System::new(&model).unwrap();
    let light = system.operating_point(5000.0, 50.0).unwrap();
    let rated = system.operating_point(5000.0, 600.0).unwrap();
    // ISO 6336 load law: below 100 N/mm line load the stiffness falls as (w/100)^0.25.
    assert!(light.mesh_stiffness_n_per_m[0] < rated.mesh_stiffness_n_per_m[0]);
    assert_eq!(
        light.mesh_stiffness_n_per_m[0], light.mesh_stiffness_n_per_m[1],
        "helices share the load"
    );
    let torsional = |op| -> f64 {
        let r = modal::solve(&system, op, &ModalOptions::default()).unwrap();
        r.modes
            .iter()
            .filter(|m| !m.rigid_body && m.energy.torsional > 0.5)
            .map(|m| m.frequency_hz)
            .fold(f64::NAN, f64::min)
    };
    let (f_light, f_rated) = (torsional(&light), torsional(&rated));
    assert!(
        f_light < f_rated,
        "softer mesh, lower torsional mode: {f_light} vs {f_rated}"
    );
}

/// The oscillating modes only (neither rigid nor overdamped), in frequency order.
/// Measured with the calibrated bearing damping: the first ten agree within 0.08 %,
/// the first seventeen within 1.35 % (a 1.6 kHz bending mode the 12-node mesh
/// resolves coarsely; the paper: 1.38 %), the nineteenth, near 2.2 kHz, differs by
/// 2.75 %.
#[test]
fn twelve_and_forty_two_node_models_agree_on_the_oscillating_modes() {
    let coarse = modes_at(&rig(), 5000.0, 600.0);
    let fine_model = Model::from_file(&repo_path("config/double_helical_rig_fine.yaml")).unwrap();
    let fine = modes_at(&fine_model, 5000.0, 600.0);
    let oscillating = |r: &geared_rotor_monitor::modal::ModalResult| -> Vec<f64> {
        r.modes
            .iter()
            .filter(|m| !m.rigid_body && !m.overdamped)
            .take(20)
            .map(|m| m.frequency_hz)
            .collect()
    };
    let (c, f) = (oscillating(&coarse), oscillating(&fine));
    assert_eq!((c.len(), f.len()), (20, 20));
    let diff: Vec<f64> = c.iter().zip(&f).map(|(a, b)| (a - b).abs() / b).collect();
    let worst = |d: &[f64]| d.iter().copied().fold(0.0f64, f64::max);
    let table: Vec<String> = (c.iter().zip(&f).zip(&diff))
        .map(|((a, b), d)| format!("{a:.1} / {b:.1} Hz ({:.2} %)", 100.0 * d))
        .collect();
    eprintln!("12 / 42 nodes, oscillating modes:\n{}", table.join("\n"));
    assert!(worst(&diff[..10]) < 0.002, "first ten: {table:#?}");
    assert!(worst(&diff[..17]) < 0.015, "first seventeen: {table:#?}");
    assert!(worst(&diff) < 0.03, "first twenty: {table:#?}");
}
