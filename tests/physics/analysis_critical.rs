//! Critical speeds: an analytic Jeffcott rotor, and the root refinement against a
//! fine-grid sweep and against changes of the coarse grid.

use crate::common::*;
use geared_rotor_monitor::analysis::*;
use geared_rotor_monitor::fem::System;

const E: f64 = 2.1e11;
const NU: f64 = 0.3;

/// Jeffcott rotor: a 20 kg rigid disk at midspan of a L = 1 m, d = 50 mm shaft of
/// light material (ρ = 7.8 kg/m³, 10⁻³ of steel: shaft mass m_s = 15.3 g, which by
/// Rayleigh's static-deflection estimate adds 17/35·m_s to the disk) on
/// rigid pinned supports (10¹⁴ N/m). By symmetry the disk does not tilt in the first
/// mode, so neither its diametral nor its polar inertia (gyroscopics) enters and
/// ω is independent of speed: ω² = k/m with the midspan stiffness of a simply
/// supported Timoshenko beam under a central load,
///   1/k = L³/(48 EI) + L/(4 κ G A),   κ = 6(1+ν)/(7+6ν) (solid section),
/// m = 20 kg + 17/35·m_s. The 1× critical speed is N = 60·ω/(2π) = 3744.03 rpm.
/// (Lighter shafts make the state matrix so stiff that the eigenvalues carry ~10⁻³
/// relative round-off, and below 10⁻⁵ of steel the solver's rigid-body threshold
/// swallows the mode.)
#[test]
fn jeffcott_rotor_critical_speed_matches_analytic_within_0_1_percent() {
    let yaml = r#"
name: jeffcott
reference_shaft: s
materials:
  light: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7.8 }
shafts:
  - name: s
    material: light
    elements:
      - { length_mm: 500, outer_diameter_mm: 50, subdivide: 2 }
      - { length_mm: 500, outer_diameter_mm: 50, subdivide: 2 }
disks:
  - { name: disk, at: { shaft: s, node: 1 }, mass_kg: 20.0, diametral_inertia_kg_m2: 0.1, polar_inertia_kg_m2: 0.2 }
bearings:
  - { name: left, at: { shaft: s, node: 0 }, stiffness: { x_x: 1.0e14, y_y: 1.0e14, z_z: 1.0e12 } }
  - { name: right, at: { shaft: s, node: 2 }, stiffness: { x_x: 1.0e14, y_y: 1.0e14 } }
operating: { min_speed_rpm: 1000, max_continuous_speed_rpm: 2000, trip_speed_rpm: 2200 }
excitation: { mesh_harmonics: [], shaft_orders: [1] }
"#;
    let model = model_from_yaml(yaml);
    let system = System::new(&model).expect("assembly");
    let (l, d) = (1.0f64, 0.05f64);
    let i = std::f64::consts::PI * d.powi(4) / 64.0;
    let a = std::f64::consts::PI * d * d / 4.0;
    let m = 20.0 + 17.0 / 35.0 * 7.8 * a * l;
    let g = E / (2.0 * (1.0 + NU));
    let kappa = 6.0 * (1.0 + NU) / (7.0 + 6.0 * NU);
    let k = 1.0 / (l.powi(3) / (48.0 * E * i) + l / (4.0 * kappa * g * a));
    let analytic_rpm = 60.0 * (k / m).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((analytic_rpm - 3744.03).abs() < 0.01, "{analytic_rpm}");

    let orders = excitation_orders(&model);
    assert_eq!(orders.len(), 1);
    assert_eq!(orders[0].name, "s shaft 1×");
    let found = critical_speeds_in_window(
        &system,
        0.0,
        2000.0,
        6000.0,
        &orders,
        &CriticalOptions {
            max_frequency_hz: Some(200.0),
            ..CriticalOptions::default()
        },
    )
    .expect("critical speeds");
    // Forward and backward whirl of the same (speed-independent) mode: two roots at
    // the same speed, both within 0.1 % of the analytic value.
    assert!(!found.is_empty());
    for c in &found {
        let err = (c.speed_rpm - analytic_rpm).abs() / analytic_rpm;
        assert!(
            err < 1e-3,
            "FE {} rpm vs analytic {analytic_rpm} rpm ({:.4} %)",
            c.speed_rpm,
            100.0 * err
        );
        // |g| ≤ |dg/dN|·(bracket width 2·0.004 rpm) = 1.3e-4 Hz, plus eigenvalue noise.
        assert!(
            (c.frequency_hz - c.speed_rpm / 60.0).abs() < 1e-3,
            "{} Hz at {} rpm, track {} solves {}",
            c.frequency_hz,
            c.speed_rpm,
            c.track,
            c.refinement_solves
        );
        assert_eq!(c.region, SpeedRegion::AboveUpper);
    }
}

use crate::common::rig;

/// Root of g on a fine grid by linear interpolation, near `speed`.
fn fine_grid_root(sweep: &Campbell, track: usize, per_rev: f64, near_rpm: f64) -> Option<f64> {
    let t = &sweep.tracks[track];
    let s = &sweep.speeds_rpm;
    let g = |k: usize| t.frequencies_hz[k] - per_rev * s[k] / 60.0;
    (0..s.len() - 1)
        .filter(|&k| t.present(k) && t.present(k + 1) && g(k) * g(k + 1) <= 0.0)
        .map(|k| s[k] + (s[k + 1] - s[k]) * g(k) / (g(k) - g(k + 1)))
        .min_by(|a, b| (a - near_rpm).abs().total_cmp(&(b - near_rpm).abs()))
}

#[test]
fn refined_roots_agree_with_fine_grid_and_do_not_move_with_the_coarse_grid() {
    let system = rig();
    let orders = select_orders(
        &excitation_orders(system.model()),
        &["mesh A 1×".to_string()],
    )
    .expect("order");
    let (lo, hi) = (3000.0, 4800.0);
    let opts = |steps| CriticalOptions {
        coarse_steps: steps,
        max_frequency_hz: Some(2500.0),
        ..CriticalOptions::default()
    };
    let base =
        critical_speeds_in_window(&system, 600.0, lo, hi, &orders, &opts(11)).expect("11 steps");
    // The 1683, 2246, 2327, 2434, 2438 and 2469 Hz families cross the 31× line in
    // 3000–4800 rpm.
    assert!(base.len() >= 5, "{} critical speeds", base.len());

    // Fine grid: 301 steps, 6 rpm apart; linear interpolation between its points.
    let fine = campbell(
        &system,
        600.0,
        &linspace(lo, hi, 301),
        &CampbellOptions {
            max_frequency_hz: 2500.0,
            ..CampbellOptions::default()
        },
    )
    .expect("fine sweep");
    for c in &base {
        // The fine sweep's track with the best MAC against the critical mode at its speed.
        let k = ((c.speed_rpm - lo) / 6.0).round() as usize;
        let track = fine
            .tracks
            .iter()
            .filter(|t| t.present(k))
            .max_by(|a, b| {
                let ma = geared_rotor_monitor::analysis::tracking::mac(
                    a.shapes[k].as_deref().unwrap_or(&[]),
                    &c.shape,
                );
                let mb = geared_rotor_monitor::analysis::tracking::mac(
                    b.shapes[k].as_deref().unwrap_or(&[]),
                    &c.shape,
                );
                ma.total_cmp(&mb)
            })
            .map(|t| t.track)
            .expect("a fine track");
        let grid = fine_grid_root(&fine, track, c.order_per_rev, c.speed_rpm).expect("fine root");
        assert!(
            (grid - c.speed_rpm).abs() < 5.0,
            "refined {} rpm vs fine grid {grid} rpm",
            c.speed_rpm
        );
    }

    for steps in [7, 16] {
        let other = critical_speeds_in_window(&system, 600.0, lo, hi, &orders, &opts(steps))
            .expect("sweep");
        for c in &base {
            let same = other
                .iter()
                .filter(|o| geared_rotor_monitor::analysis::tracking::mac(&o.shape, &c.shape) > 0.9)
                .map(|o| (o.speed_rpm - c.speed_rpm).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(
                same < 0.01,
                "{steps} steps: {} rpm moved by {same} rpm",
                c.speed_rpm
            );
        }
    }
}
