//! Summary numbers of a simulated run: contact loss, extreme and RMS values, the
//! onset speed of contact loss, and the labelled spectrum of the dynamic mesh force.
//!
//! Owns the reduction of a [`SimResult`] to a [`Summary`]; it must not run the
//! integrator or touch files.

use super::integrate::SimResult;
use super::spectrum::{self, OrderLine, Peak, Spectrum};
use crate::model::Model;
use serde::Serialize;

/// Per-helix summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HelixSummary {
    pub name: String,
    pub static_force_n: f64,
    pub max_mesh_force_n: f64,
    pub min_mesh_force_n: f64,
    pub rms_dte_um: f64,
    pub contact_loss_fraction: f64,
}

/// What `simulate` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Fraction of recorded samples at which some helix is off its drive flank.
    pub contact_loss_fraction: f64,
    pub max_mesh_force_n: f64,
    /// RMS over the analysed window of the DTE, largest over helices, µm.
    pub rms_dte_um: f64,
    /// Reference speed at the first loss of drive-flank contact; `None` when contact held.
    pub contact_loss_onset_speed_rpm: Option<f64>,
    pub contact_loss_onset_time_s: Option<f64>,
    pub contact_events: u64,
    pub max_bearing_force_n: f64,
    pub input_torque_nm: f64,
    pub output_torque_nm: f64,
    pub time_step_s: f64,
    /// Start of the window the RMS and spectrum use, s (skips the start-up transient).
    pub analysis_start_s: f64,
    pub spectrum_signal: String,
    pub spectrum_resolution_hz: f64,
    pub spectrum_peaks: Vec<Peak>,
    pub helices: Vec<HelixSummary>,
}

/// Order lines of a model for reference speeds from `from_rpm` to `to_rpm` (equal at
/// constant speed): each gear set's mesh frequency z_a n_a / 60 and each shaft's speed.
pub fn order_lines(model: &Model, from_rpm: f64, to_rpm: f64) -> Vec<OrderLine> {
    let mesh = |s: &crate::model::GearSet, rpm: f64| {
        f64::from(s.teeth_a) * (model.shafts[s.shaft_a].speed_ratio * rpm).abs() / 60.0
    };
    let mut lines: Vec<OrderLine> = model
        .gear_sets
        .iter()
        .map(|s| OrderLine {
            name: format!("mesh {}", s.name),
            fundamental_hz: mesh(s, from_rpm),
            fundamental_end_hz: mesh(s, to_rpm),
        })
        .collect();
    lines.extend(model.shafts.iter().map(|s| OrderLine {
        name: format!("shaft {}", s.name),
        fundamental_hz: (s.speed_ratio * from_rpm).abs() / 60.0,
        fundamental_end_hz: (s.speed_ratio * to_rpm).abs() / 60.0,
    }));
    lines
}

/// Sum over helices of the dynamic mesh force (force − static), N.
pub fn total_dynamic_force(r: &SimResult) -> Vec<f64> {
    (0..r.time_s.len())
        .map(|k| {
            r.helices
                .iter()
                .map(|h| h.force_n[k] - h.static_force_n)
                .sum()
        })
        .collect()
}

/// Spectrum of the total dynamic mesh force from sample `start` on.
pub fn force_spectrum(r: &SimResult, start: usize) -> Spectrum {
    let sig = total_dynamic_force(r);
    let dt = if r.time_s.len() > 1 {
        r.time_s[1] - r.time_s[0]
    } else {
        r.time_step_s
    };
    spectrum::amplitude_spectrum(&sig[start.min(sig.len())..], dt)
}

/// Reduces a run. `settle_fraction` of the samples at the start are left out of the
/// RMS and the spectrum (not of the contact counts or extremes).
pub fn summarize(model: &Model, r: &SimResult, settle_fraction: f64, peak_count: usize) -> Summary {
    let n = r.time_s.len();
    let start = ((n as f64) * settle_fraction.clamp(0.0, 0.95)) as usize;
    let lost = (0..n)
        .filter(|&k| r.helices.iter().any(|h| h.contact[k].is_loss()))
        .count();
    let frac = |c: usize| if n > 0 { c as f64 / n as f64 } else { 0.0 };
    let rms = |v: &[f64]| {
        if v.is_empty() {
            0.0
        } else {
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        }
    };
    let helices: Vec<HelixSummary> = r
        .helices
        .iter()
        .map(|h| HelixSummary {
            name: h.name.clone(),
            static_force_n: h.static_force_n,
            max_mesh_force_n: h.force_n.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            min_mesh_force_n: h.force_n.iter().copied().fold(f64::INFINITY, f64::min),
            rms_dte_um: rms(&h.dte_m[start.min(n)..]) * 1e6,
            contact_loss_fraction: frac(h.contact.iter().filter(|c| c.is_loss()).count()),
        })
        .collect();
    let first_loss_sample = (0..n).find(|&k| r.helices.iter().any(|h| h.contact[k].is_loss()));
    let first_event = r.events.iter().find(|e| e.to.is_loss()).copied();
    let (onset_time, onset_speed) = match (first_event, first_loss_sample) {
        (Some(e), _) => (Some(e.time_s), Some(e.speed_rpm)),
        (None, Some(k)) => (Some(r.time_s[k]), Some(r.speed_rpm[k])),
        (None, None) => (None, None),
    };
    let max_bearing = r
        .bearings
        .iter()
        .flat_map(|b| b.fx_n.iter().zip(&b.fy_n).map(|(x, y)| x.hypot(*y)))
        .fold(0.0, f64::max);
    let window = &r.speed_rpm[start.min(n)..];
    let (from_rpm, to_rpm) = (
        window.first().copied().unwrap_or(0.0),
        window.last().copied().unwrap_or(0.0),
    );
    let spec = force_spectrum(r, start);
    let lines = order_lines(model, from_rpm, to_rpm);
    let min_sep = 3.0 * spec.resolution_hz;
    let spectrum_peaks = spectrum::peaks(&spec, peak_count, min_sep, &lines);
    Summary {
        contact_loss_fraction: frac(lost),
        max_mesh_force_n: helices
            .iter()
            .map(|h| h.max_mesh_force_n)
            .fold(f64::NEG_INFINITY, f64::max),
        rms_dte_um: helices.iter().map(|h| h.rms_dte_um).fold(0.0, f64::max),
        contact_loss_onset_speed_rpm: onset_speed,
        contact_loss_onset_time_s: onset_time,
        contact_events: r.event_count,
        max_bearing_force_n: max_bearing,
        input_torque_nm: r.input_torque_nm,
        output_torque_nm: r.output_torque_nm,
        time_step_s: r.time_step_s,
        analysis_start_s: r.time_s.get(start).copied().unwrap_or(0.0),
        spectrum_signal: "total dynamic mesh force (sum over helices of force − static), N"
            .to_string(),
        spectrum_resolution_hz: spec.resolution_hz,
        spectrum_peaks,
        helices,
    }
}
