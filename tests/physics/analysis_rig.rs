//! The paper rig (`config/double_helical_rig.yaml`, 12 nodes, 31-tooth pinion):
//! critical speeds on the 31× mesh order in the high band (paper Fig. 7), a torsion-
//! dominated curve insensitive to speed, critical speeds that rise with the mesh
//! stiffness and ones that do not (paper Fig. 9), and the 12/22-node convergence
//! (paper Table 2).

use geared_rotor_monitor::analysis::*;
use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::modal::ModeKind;

use crate::common::rig;

fn mesh_order(system: &System) -> Vec<ExcitationOrder> {
    select_orders(
        &excitation_orders(system.model()),
        &["mesh A 1×".to_string()],
    )
    .expect("order")
}

#[test]
fn excitation_orders_of_the_rig() {
    let s = rig();
    let o = excitation_orders(s.model());
    let names: Vec<&str> = o.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "mesh A 1×",
            "mesh A 2×",
            "input shaft 1×",
            "input shaft 2×",
            "output shaft 1×",
            "output shaft 2×"
        ]
    );
    assert_eq!(o[0].per_rev, 31.0);
    assert_eq!(o[1].per_rev, 62.0);
    assert!((o[4].per_rev - 31.0 / 67.0).abs() < 1e-12);
    // Paper: 3804 rpm on the mesh line is 1965.4 Hz.
    assert!((o[0].frequency_hz(3804.0) - 1965.4).abs() < 0.01);
    assert_eq!(find_order(&o, "mesh A 2x").map(|o| o.per_rev), Some(62.0));
    assert!(select_orders(&o, &["mesh B 1×".to_string()]).is_err());
}

#[test]
fn mesh_order_critical_speeds_in_the_high_band() {
    let s = rig();
    let found = critical_speeds_in_window(
        &s,
        600.0,
        1000.0,
        6000.0,
        &mesh_order(&s),
        &CriticalOptions {
            max_frequency_hz: Some(3000.0),
            ..CriticalOptions::default()
        },
    )
    .expect("critical speeds");
    let high: Vec<&CriticalSpeed> = found
        .iter()
        .filter(|c| (1500.0..=2600.0).contains(&c.frequency_hz))
        .collect();
    // Seven (the paper's Fig. 7 shows five, at other frequencies: the dimensions are
    // assumed, and the bearing damping is the calibrated C = τK of analysis-0002).
    assert_eq!(
        high.len(),
        7,
        "{:?}",
        high.iter()
            .map(|c| (c.speed_rpm, c.frequency_hz))
            .collect::<Vec<_>>()
    );
    for c in &high {
        assert!((c.frequency_hz - 31.0 * c.speed_rpm / 60.0).abs() < 1e-3);
    }
    let expect = [
        (3258.3, 1683.4),
        (4347.8, 2246.4),
        (4503.8, 2327.0),
        (4710.0, 2433.5),
        (4718.9, 2438.1),
        (4778.4, 2468.8),
        (4915.2, 2539.5),
    ];
    for ((n, f), c) in expect.iter().zip(&high) {
        assert!((c.speed_rpm - n).abs() < 1.0, "{} rpm vs {n}", c.speed_rpm);
        assert!(
            (c.frequency_hz - f).abs() < 1.0,
            "{} Hz vs {f}",
            c.frequency_hz
        );
        // Inside the 2000–5000 rpm envelope: every one fails its margin.
        assert_eq!(c.region, SpeedRegion::InsideEnvelope);
        assert!(
            !c.pass,
            "{} rpm (ζ {}) passes",
            c.speed_rpm, c.damping_ratio
        );
    }
}

#[test]
fn a_torsion_dominated_curve_is_flat_over_speed() {
    let s = rig();
    let c = campbell(
        &s,
        600.0,
        &linspace(1000.0, 6000.0, 21),
        &CampbellOptions {
            max_frequency_hz: 3000.0,
            ..CampbellOptions::default()
        },
    )
    .expect("campbell");
    assert!(c.tracks.len() >= 20);
    let torsional: Vec<&Track> = c
        .tracks
        .iter()
        .filter(|t| {
            t.span() == Some((0, 20)) && t.kind.iter().all(|k| *k == Some(ModeKind::Torsional))
        })
        .collect();
    assert!(!torsional.is_empty());
    // The 1116 Hz torsional mode moves by less than 0.01 % over 1000–6000 rpm, while
    // gyroscopic forward/backward pairs split by over 1 %.
    let flat = torsional
        .iter()
        .find(|t| (t.frequencies_hz[10] - 1115.7).abs() < 2.0)
        .expect("1116 Hz torsional track");
    assert!(flat.relative_spread() < 1e-4, "{}", flat.relative_spread());
    assert!(c.tracks.iter().any(|t| t.relative_spread() > 0.01));
}

#[test]
fn mesh_stiffness_moves_some_critical_speeds_and_not_others() {
    let s = rig();
    let map = mesh_map(
        &s,
        600.0,
        &mesh_order(&s),
        &MeshMapOptions {
            factors: vec![0.5, 1.0, 1.5],
            gear_set: None,
            lo_rpm: 3400.0,
            hi_rpm: 5300.0,
            critical: CriticalOptions {
                max_frequency_hz: Some(2800.0),
                ..CriticalOptions::default()
            },
            ripple: true,
        },
    )
    .expect("mesh map");
    let full: Vec<&MeshMapCurve> = map
        .curves
        .iter()
        .filter(|c| c.speeds_rpm.iter().all(|s| s.is_finite()))
        .collect();
    let change = |c: &MeshMapCurve| (c.speeds_rpm[2] - c.speeds_rpm[0]) / c.speeds_rpm[1];
    // The 2540 Hz critical (4915 rpm) rises monotonically, ≈ 3.1 % from ×0.5 to ×1.5.
    let rising = full
        .iter()
        .find(|c| (c.speeds_rpm[1] - 4915.2).abs() < 1.0)
        .expect("4915 rpm curve");
    assert!(
        rising.speeds_rpm[0] < rising.speeds_rpm[1] && rising.speeds_rpm[1] < rising.speeds_rpm[2]
    );
    assert!(change(rising) > 0.02, "{}", change(rising));
    // The 2246 Hz critical (4348 rpm) barely feels the mesh: < 0.1 % (≈ 0.07 %).
    let insensitive = full
        .iter()
        .find(|c| (c.speeds_rpm[1] - 4347.8).abs() < 1.0)
        .expect("4348 rpm curve");
    assert!(change(insensitive).abs() < 1e-3, "{}", change(insensitive));
    assert!(change(rising) > 30.0 * change(insensitive).abs());
    // Ripple ±7.5 % (peak-to-peak 0.15): the 2540 Hz critical becomes a band of ~19 rpm.
    let band = map
        .ripple_bands
        .iter()
        .find(|b| (b.nominal_speed_rpm - 4915.2).abs() < 1.0)
        .expect("ripple band");
    assert!(
        band.speed_at_k_min_rpm < band.nominal_speed_rpm
            && band.nominal_speed_rpm < band.speed_at_k_max_rpm
    );
    let width = band.band_high_rpm - band.band_low_rpm;
    assert!((10.0..25.0).contains(&width), "{width} rpm");
}

#[test]
fn twelve_and_twenty_two_nodes_agree_within_three_percent() {
    let s = rig();
    let st = convergence_study(
        s.model(),
        &ConvergenceOptions {
            refinements: vec![1, 2],
            speed_rpm: 5000.0,
            load_nm: 600.0,
            max_frequency_hz: 2600.0,
        },
    )
    .expect("study");
    assert_eq!(st.node_counts, vec![12, 22]);
    assert!(st.rows.len() >= 15);
    for r in &st.rows {
        assert!(r.mac[0] > 0.99, "mode {} MAC {}", r.mode, r.mac[0]);
        assert_eq!(r.differences_percent[1], 0.0);
    }
    // The coarse model is stiffer: it overestimates; worst ≈ 2.1 % (paper: 1.38 %).
    assert!(
        st.max_difference_percent < 3.0,
        "{}",
        st.max_difference_percent
    );
    assert!(st.rows.iter().all(|r| r.differences_percent[0] >= -1e-6));
}
