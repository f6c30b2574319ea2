//! API 684 lateral and API 617 torsional separation-margin rules, at the AF = 2.5
//! boundary and on both sides of an envelope [3000, 9000] rpm (upper edge = max
//! continuous speed; a second case measures from trip 9900 rpm).

use geared_rotor_monitor::analysis::margins::*;
use geared_rotor_monitor::modal::ModeKind;
use geared_rotor_monitor::model::{OperatingEnvelope, UpperMarginFrom};

fn envelope(upper: UpperMarginFrom) -> OperatingEnvelope {
    OperatingEnvelope {
        min_speed_rpm: 3000.0,
        max_continuous_speed_rpm: 9000.0,
        trip_speed_rpm: 9900.0,
        upper_margin_from: upper,
        rated_load_nm: 0.0,
    }
}

const MC: UpperMarginFrom = UpperMarginFrom::MaxContinuous;

#[test]
fn amplification_factor_is_half_power_estimate() {
    assert!((amplification_factor(0.05) - 10.0).abs() < 1e-12);
    assert!((amplification_factor(0.2) - 2.5).abs() < 1e-12);
    assert!(amplification_factor(0.0).is_infinite());
}

#[test]
fn af_below_2_5_needs_no_margin_even_inside_the_envelope() {
    // ζ = 0.2001 → AF = 2.4988 < 2.5: no margin, passes at 5000 rpm (inside).
    let a = assess_margin(5000.0, 0.2001, ModeKind::Lateral, &envelope(MC));
    assert!(a.amplification_factor < 2.5);
    assert_eq!(a.required_margin_percent, 0.0);
    assert_eq!(a.region, SpeedRegion::InsideEnvelope);
    assert!(a.pass);
    // ζ = 0.1999 → AF = 2.5013 ≥ 2.5: the formula applies, 17(1 − 1/1.0013) = 0.021 %
    // below the minimum speed; inside the envelope it fails.
    let b = assess_margin(2990.0, 0.1999, ModeKind::Lateral, &envelope(MC));
    let af: f64 = 1.0 / (2.0 * 0.1999);
    let expect = 17.0 * (1.0 - 1.0 / (af - 1.5));
    assert!((b.required_margin_percent - expect).abs() < 1e-9);
    assert!((b.required_margin_percent - 0.02125).abs() < 1e-4);
    assert!((b.margin_percent - 100.0 * 10.0 / 3000.0).abs() < 1e-9);
    assert!(b.pass);
    let c = assess_margin(5000.0, 0.1999, ModeKind::Lateral, &envelope(MC));
    assert!(!c.pass);
    assert!(c.margin_percent < 0.0);
}

#[test]
fn lateral_margins_below_and_above_the_envelope() {
    // ζ = 0.05 → AF = 10: below SM = 17(1 − 1/8.5) = 15.0 %; above 10 + 15.0 = 25.0 %.
    let sm_below = 17.0 * (1.0 - 1.0 / 8.5);
    let below_ok = assess_margin(2500.0, 0.05, ModeKind::Lateral, &envelope(MC));
    assert_eq!(below_ok.region, SpeedRegion::BelowMinimum);
    assert!((below_ok.required_margin_percent - sm_below).abs() < 1e-9);
    assert!((below_ok.margin_percent - 16.6667).abs() < 1e-3);
    assert!(below_ok.pass);
    let below_bad = assess_margin(2600.0, 0.05, ModeKind::Lateral, &envelope(MC));
    assert!((below_bad.margin_percent - 13.3333).abs() < 1e-3);
    assert!(!below_bad.pass);

    let above_bad = assess_margin(11000.0, 0.05, ModeKind::Lateral, &envelope(MC));
    assert_eq!(above_bad.region, SpeedRegion::AboveUpper);
    assert!((above_bad.required_margin_percent - (10.0 + sm_below)).abs() < 1e-9);
    assert!((above_bad.margin_percent - 22.2222).abs() < 1e-3);
    assert!(!above_bad.pass);
    let above_ok = assess_margin(11300.0, 0.05, ModeKind::Lateral, &envelope(MC));
    assert!((above_ok.margin_percent - 25.5556).abs() < 1e-3);
    assert!(above_ok.pass);
    // Measured from trip (9900 rpm): 11300 rpm is only 14.14 % above: fails.
    let from_trip = assess_margin(
        11300.0,
        0.05,
        ModeKind::Lateral,
        &envelope(UpperMarginFrom::Trip),
    );
    assert!((from_trip.margin_percent - 14.1414).abs() < 1e-3);
    assert!(!from_trip.pass);
}

#[test]
fn lightly_damped_margins_hit_the_caps() {
    // ζ = 0.001 → AF = 500: 17(1 − 1/498.5) = 16.97 → capped 16 % below, 26 % above.
    let b = assess_margin(1000.0, 0.001, ModeKind::Coupled, &envelope(MC));
    assert_eq!(b.required_margin_percent, 16.0);
    let a = assess_margin(20000.0, 0.0, ModeKind::Axial, &envelope(MC));
    assert_eq!(a.required_margin_percent, 26.0);
    assert!(a.pass);
}

#[test]
fn torsional_modes_take_ten_percent_without_af() {
    // Torsional: 10 % whatever ζ (even AF < 2.5).
    for zeta in [0.001, 0.3] {
        let ok = assess_margin(2690.0, zeta, ModeKind::Torsional, &envelope(MC));
        assert_eq!(ok.rule, MarginRule::Torsional);
        assert_eq!(ok.required_margin_percent, 10.0);
        assert!((ok.margin_percent - 10.3333).abs() < 1e-3);
        assert!(ok.pass);
        let bad = assess_margin(9850.0, zeta, ModeKind::Torsional, &envelope(MC));
        assert!((bad.margin_percent - 9.4444).abs() < 1e-3);
        assert!(!bad.pass);
        let inside = assess_margin(4000.0, zeta, ModeKind::Torsional, &envelope(MC));
        assert!(!inside.pass);
    }
}
