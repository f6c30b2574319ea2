//! Separation margins of a critical speed from the operating envelope (API 684
//! lateral rules, API 617 torsional rule). Pure arithmetic on a speed, a damping
//! ratio and a mode kind; knows nothing of how the critical speed was found.

use crate::modal::ModeKind;
use crate::model::OperatingEnvelope;
use serde::Serialize;

/// Below this amplification factor a mode is critically damped and needs no
/// separation margin (API 684).
pub const AF_NO_MARGIN: f64 = 2.5;
/// API 617 torsional separation margin, %.
pub const TORSIONAL_MARGIN_PERCENT: f64 = 10.0;

/// Which rule sets the required margin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MarginRule {
    /// API 684 lateral, from the amplification factor.
    Lateral,
    /// API 617 torsional: 10 % without AF (torsion-dominated modes only).
    Torsional,
}

impl MarginRule {
    /// Torsion-dominated modes ([`ModeKind::Torsional`]) take the torsional rule;
    /// lateral, axial and coupled modes the lateral one.
    pub fn for_kind(kind: ModeKind) -> Self {
        if kind == ModeKind::Torsional {
            MarginRule::Torsional
        } else {
            MarginRule::Lateral
        }
    }
}

/// Where a critical speed lies relative to the envelope [min, upper].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedRegion {
    BelowMinimum,
    InsideEnvelope,
    AboveUpper,
}

/// The verdict on one critical speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MarginAssessment {
    pub rule: MarginRule,
    pub region: SpeedRegion,
    /// Half-power amplification factor (∞ for an undamped mode).
    pub amplification_factor: f64,
    pub required_margin_percent: f64,
    /// Distance from the nearest envelope edge in % of that edge speed; negative
    /// inside the envelope.
    pub margin_percent: f64,
    pub pass: bool,
}

/// Half-power amplification factor of a lightly damped mode, AF ≈ 1/(2ζ)
/// (API 684 §2.8 half-power method with N_c/(N2 − N1) = 1/(2ζ)). ∞ for ζ ≤ 0.
pub fn amplification_factor(damping_ratio: f64) -> f64 {
    if damping_ratio > 0.0 {
        1.0 / (2.0 * damping_ratio)
    } else {
        f64::INFINITY
    }
}

/// Required separation margin, %, for a critical speed in `region` (API 684 lateral:
/// below min SM = min(16, 17(1 − 1/(AF − 1.5))), above upper SM = min(26, 10 + 17(1 −
/// 1/(AF − 1.5))), 0 for AF < 2.5; API 617 torsional: 10 %). Inside the envelope the
/// lateral formula for the nearer side applies (the margin achieved is negative there).
pub fn required_margin_percent(
    rule: MarginRule,
    region: SpeedRegion,
    amplification_factor: f64,
    nearer_edge_is_upper: bool,
) -> f64 {
    match rule {
        MarginRule::Torsional => TORSIONAL_MARGIN_PERCENT,
        MarginRule::Lateral => {
            let af = amplification_factor;
            if af.is_nan() || af < AF_NO_MARGIN {
                return 0.0;
            }
            // AF = ∞ (undamped): 1/(AF − 1.5) → 0, the caps apply.
            let term = 17.0 * (1.0 - 1.0 / (af - 1.5));
            let upper = match region {
                SpeedRegion::BelowMinimum => false,
                SpeedRegion::AboveUpper => true,
                SpeedRegion::InsideEnvelope => nearer_edge_is_upper,
            };
            if upper {
                (10.0 + term).min(26.0)
            } else {
                term.min(16.0)
            }
        }
    }
}

/// Margin assessment of a critical speed against the envelope [min speed, upper
/// speed], the upper speed chosen by the model's `upper_margin_from`.
///
/// A critical inside the envelope fails, unless it is a lateral mode with
/// AF < 2.5 (critically damped: API 684 requires no separation margin for it).
pub fn assess_margin(
    speed_rpm: f64,
    damping_ratio: f64,
    kind: ModeKind,
    envelope: &OperatingEnvelope,
) -> MarginAssessment {
    let rule = MarginRule::for_kind(kind);
    let af = amplification_factor(damping_ratio);
    let lo = envelope.min_speed_rpm;
    let hi = envelope.upper_speed_rpm();
    let pct = |edge: f64, d: f64| {
        if edge > 0.0 {
            100.0 * d / edge
        } else {
            f64::INFINITY
        }
    };
    let (region, margin, nearer_upper) = if speed_rpm < lo {
        (SpeedRegion::BelowMinimum, pct(lo, lo - speed_rpm), false)
    } else if speed_rpm > hi {
        (SpeedRegion::AboveUpper, pct(hi, speed_rpm - hi), true)
    } else {
        let from_lo = pct(lo, speed_rpm - lo);
        let from_hi = pct(hi, hi - speed_rpm);
        if from_hi <= from_lo {
            (SpeedRegion::InsideEnvelope, -from_hi, true)
        } else {
            (SpeedRegion::InsideEnvelope, -from_lo, false)
        }
    };
    let required = required_margin_percent(rule, region, af, nearer_upper);
    let no_margin_needed = rule == MarginRule::Lateral && af < AF_NO_MARGIN;
    let pass = no_margin_needed || (region != SpeedRegion::InsideEnvelope && margin >= required);
    MarginAssessment {
        rule,
        region,
        amplification_factor: af,
        required_margin_percent: required,
        margin_percent: margin,
        pass,
    }
}
