//! Veering versus crossing on a constructed 2-DOF system, through the same tracker
//! and veering test the Campbell sweep uses.
//!
//! Two unit masses; spring k1(N) = k0(0.5 + N/2000) rises with "speed" N (rpm), k2 = k0
//! is fixed, k0 = (2π·100 Hz)²; a coupling spring kc joins them. The uncoupled
//! frequencies cross at N = 1000 rpm. With kc > 0 the 2×2 problem
//! [[k1 + kc, −kc], [−kc, k2 + kc]] at N = 1000 has ω² = k0 and k0 + 2kc: the curves
//! veer with a minimum gap of 100(√(1 + 2kc/k0) − 1) Hz and exchange shapes. With
//! kc = 0 they cross with shapes unchanged.

use geared_rotor_monitor::analysis::campbell::{find_veerings, track_modes, ModeSample};
use geared_rotor_monitor::analysis::linspace;
use geared_rotor_monitor::modal::{ModeKind, Whirl};
use num_complex::Complex64;

const F0: f64 = 100.0;

/// Modes of the 2-DOF system at speed n_rpm: closed-form symmetric 2×2 eigen-solution.
fn modes(n_rpm: f64, kc_over_k0: f64) -> Vec<ModeSample> {
    let k0 = (2.0 * std::f64::consts::PI * F0).powi(2);
    let (k1, k2, kc) = (k0 * (0.5 + n_rpm / 2000.0), k0, kc_over_k0 * k0);
    let (a, b, d) = (k1 + kc, -kc, k2 + kc);
    let mean = 0.5 * (a + d);
    let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
    let mut out: Vec<ModeSample> = [mean - r, mean + r]
        .iter()
        .enumerate()
        .map(|(i, &lambda)| {
            // Eigenvector of [[a, b], [b, d]]: (b, λ − a), or the axes when b = 0.
            // Uncoupled: the lower root belongs to the softer spring (DOF 1 when k1 ≤ k2,
            // which also settles the tie at N = 1000).
            let v = if b.abs() > 0.0 {
                [b, lambda - a]
            } else if (i == 0) == (a <= d) {
                [1.0, 0.0]
            } else {
                [0.0, 1.0]
            };
            let f = lambda.sqrt() / (2.0 * std::f64::consts::PI);
            ModeSample {
                index: i,
                damped_hz: f,
                undamped_hz: f,
                zeta: 0.0,
                whirl: Whirl::None,
                kind: ModeKind::Torsional,
                shape: v.iter().map(|&x| Complex64::new(x, 0.0)).collect(),
            }
        })
        .collect();
    out.sort_by(|x, y| x.damped_hz.total_cmp(&y.damped_hz));
    out
}

#[test]
fn weakly_coupled_crossing_is_a_veering() {
    let speeds = linspace(0.0, 2000.0, 101); // 20 rpm steps
    let kc = 0.02;
    let tracks = track_modes(speeds.iter().map(|&n| modes(n, kc)).collect(), 0.3);
    assert_eq!(tracks.len(), 2);
    // Tracks keep their frequency order (the lower stays lower).
    let (lo, hi) = if tracks[0].frequencies_hz[0] < tracks[1].frequencies_hz[0] {
        (&tracks[0], &tracks[1])
    } else {
        (&tracks[1], &tracks[0])
    };
    assert!((0..speeds.len()).all(|k| lo.frequencies_hz[k] < hi.frequencies_hz[k]));
    let v = find_veerings(&tracks, &speeds, 0.05);
    assert_eq!(v.len(), 1, "{v:?}");
    let expected_gap = F0 * ((1.0 + 2.0 * kc).sqrt() - 1.0); // 1.980 Hz
    assert!((v[0].speed_rpm - 1000.0).abs() < 20.0, "{}", v[0].speed_rpm);
    assert!(
        (v[0].gap_hz - expected_gap).abs() < 0.05 * expected_gap,
        "{} vs {expected_gap}",
        v[0].gap_hz
    );
    assert!((v[0].frequency_hz - 101.0).abs() < 1.0);
    assert!(
        v[0].exchange_mac > 0.9 && v[0].continuity_mac < 0.1,
        "{:?}",
        v[0]
    );
}

#[test]
fn uncoupled_crossing_is_not_a_veering() {
    let speeds = linspace(0.0, 2000.0, 101);
    let tracks = track_modes(speeds.iter().map(|&n| modes(n, 0.0)).collect(), 0.3);
    assert_eq!(tracks.len(), 2);
    // MAC keeps each track on its own shape: the rising one rises through the crossing.
    let rising = tracks
        .iter()
        .find(|t| t.frequencies_hz[100] > t.frequencies_hz[0])
        .expect("a rising track");
    assert!((rising.frequencies_hz[0] - F0 * 0.5f64.sqrt()).abs() < 1e-9);
    assert!((rising.frequencies_hz[100] - F0 * 1.5f64.sqrt()).abs() < 1e-9);
    let flat = tracks
        .iter()
        .find(|t| t.track != rising.track)
        .expect("flat track");
    assert!(flat.frequencies_hz.iter().all(|f| (f - F0).abs() < 1e-9));
    assert!(find_veerings(&tracks, &speeds, 0.05).is_empty());
}
