//! `critical-speeds`: the critical speeds in a speed range with their API 684 / API
//! 617 separation margins and each crossing's severity, and their JSON (also the
//! `critical_speeds` of `campbell`).

use super::{
    assemble_at_load, default_band_hz, json_number, select, speed_range, ModelFile, ReportError,
};
use crate::analysis::{
    campbell::campbell_with_progress,
    critical_speeds_from_campbell, linspace, severities,
    severity::{DEFAULT_MESH_FORCE_THRESHOLD, DEFAULT_UNBALANCE_AMPLIFICATION_THRESHOLD},
    CampbellOptions, CriticalOptions, CriticalSpeed, SeverityKind, SeverityOptions,
};
use crate::modal::Solver;
use serde_json::json;

/// What `critical-speeds` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalSpeedsRequest {
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// First speed of the sweep; `None`: half the minimum operating speed.
    pub from_rpm: Option<f64>,
    /// Last speed; `None`: 1.3 × the trip speed.
    pub to_rpm: Option<f64>,
    /// Speeds (modal solves) of the sweep that brackets each crossing, ≥ 2.
    pub steps: usize,
    /// Excitation order names (`"mesh A 1x"`); empty: every order of the model.
    pub orders: Vec<String>,
    pub solver: Solver,
    /// Upper edge of the natural-frequency band; `None`: 5 % above the highest order
    /// frequency at `to_rpm`.
    pub max_frequency_hz: Option<f64>,
    /// A mesh-order crossing is excited when its resonant dynamic mesh force reaches
    /// this × the gear set's static mesh force at the rated load.
    pub mesh_force_threshold: f64,
    /// A shaft 1× crossing is excited when its unbalance response reaches this × the
    /// unbalance eccentricity U/W.
    pub unbalance_amplification_threshold: f64,
    /// Factor on the machine file's static transmission error.
    pub transmission_error_scale: f64,
}

impl Default for CriticalSpeedsRequest {
    /// The CLI's defaults.
    fn default() -> Self {
        Self {
            load_nm: None,
            from_rpm: None,
            to_rpm: None,
            steps: 101,
            orders: Vec::new(),
            solver: Solver::Fast,
            max_frequency_hz: None,
            mesh_force_threshold: DEFAULT_MESH_FORCE_THRESHOLD,
            unbalance_amplification_threshold: DEFAULT_UNBALANCE_AMPLIFICATION_THRESHOLD,
            transmission_error_scale: 1.0,
        }
    }
}

/// What `critical-speeds` found.
#[derive(Debug, Clone)]
pub struct CriticalSpeedsReport {
    /// Every crossing, with its severity.
    pub critical_speeds: Vec<CriticalSpeed>,
    /// The speed range swept, rpm (the defaults filled in).
    pub from_rpm: f64,
    pub to_rpm: f64,
    /// The load, N·m.
    pub load_nm: f64,
}

/// The critical speeds of `file`'s model. `progress` is called after each speed of the
/// sweep (`steps` times).
pub fn critical_speeds(
    file: &ModelFile,
    req: &CriticalSpeedsRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<CriticalSpeedsReport, ReportError> {
    let model = &file.model;
    let (system, load_nm) = assemble_at_load(file, req.load_nm)?;
    let (from, to) = speed_range(model, req.from_rpm, req.to_rpm, req.steps)?;
    let orders = select(model, &req.orders)?;
    let band = req
        .max_frequency_hz
        .unwrap_or_else(|| default_band_hz(&orders, to));
    let sweep = campbell_with_progress(
        &system,
        load_nm,
        &linspace(from, to, req.steps),
        &CampbellOptions {
            max_frequency_hz: band,
            solver: req.solver,
            ..CampbellOptions::default()
        },
        progress,
    )
    .map_err(ReportError::analysis(format!(
        "Campbell sweep {from}..{to} rpm of {}",
        file.path.display()
    )))?;
    let mut found = critical_speeds_from_campbell(
        &system,
        &sweep,
        &orders,
        &CriticalOptions {
            solver: req.solver,
            ..CriticalOptions::default()
        },
    )
    .map_err(ReportError::analysis("refining critical speeds"))?;
    let judged = severities(
        &system,
        load_nm,
        &found,
        &orders,
        &SeverityOptions {
            transmission_error_scale: req.transmission_error_scale,
            mesh_force_threshold: req.mesh_force_threshold,
            unbalance_amplification_threshold: req.unbalance_amplification_threshold,
            ..SeverityOptions::default()
        },
    )
    .map_err(ReportError::analysis("severity of the critical speeds"))?;
    for (c, s) in found.iter_mut().zip(judged) {
        c.severity = Some(s);
    }
    Ok(CriticalSpeedsReport {
        critical_speeds: found,
        from_rpm: from,
        to_rpm: to,
        load_nm,
    })
}

/// A failing margin that counts: on a crossing its order excites, or whose severity
/// is unknown. A crossing judged not excited is reported and never fails.
pub fn fails(c: &CriticalSpeed) -> bool {
    !c.pass && !c.severity.as_ref().is_some_and(|s| s.not_excited())
}

impl CriticalSpeedsReport {
    /// Whether a margin that counts fails ([`fails`]): the CLI's exit status 2.
    pub fn any_fails(&self) -> bool {
        self.critical_speeds.iter().any(fails)
    }

    /// The JSON of `critical-speeds --format json`.
    pub fn to_json(&self) -> serde_json::Value {
        json!({ "critical_speeds": critical_speeds_json(&self.critical_speeds) })
    }

    /// The text `critical-speeds --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.to_json())
    }
}

/// The documented JSON of a list of critical speeds.
pub fn critical_speeds_json(found: &[CriticalSpeed]) -> serde_json::Value {
    serde_json::Value::Array(
        found
            .iter()
            .map(|c| {
                json!({
                    "order": c.order,
                    "mode": c.mode,
                    "track": c.track,
                    "speed_rpm": json_number(c.speed_rpm),
                    "frequency_hz": json_number(c.frequency_hz),
                    "damping_ratio": json_number(c.damping_ratio),
                    "whirl": c.whirl.as_str(),
                    "kind": c.kind.as_str(),
                    "amplification_factor": json_number(c.amplification_factor),
                    "required_margin_percent": json_number(c.required_margin_percent),
                    "margin_percent": json_number(c.margin_percent),
                    "pass": c.pass,
                    "severity": c.severity.as_ref().map(severity_json),
                })
            })
            .collect(),
    )
}

/// The severity of a crossing in the JSON of `critical-speeds` (units in the names).
pub fn severity_json(s: &crate::analysis::Severity) -> serde_json::Value {
    let of = |kind: SeverityKind, v: f64| {
        if s.kind == kind {
            json_number(v)
        } else {
            serde_json::Value::Null
        }
    };
    json!({
        "kind": s.kind.as_str(),
        "excited": s.excited,
        "ratio": json_number(s.ratio),
        "threshold": json_number(s.threshold),
        "dynamic_mesh_force_n": of(SeverityKind::MeshForce, s.value),
        "direct_mesh_force_n": of(SeverityKind::MeshForce, s.direct),
        "modal_mesh_force_n": of(SeverityKind::MeshForce, s.modal_estimate),
        "transmission_error_m": of(SeverityKind::MeshForce, s.source_amplitude),
        "static_mesh_force_n": of(SeverityKind::MeshForce, s.static_force_n),
        "rated_static_mesh_force_n": of(SeverityKind::MeshForce, s.rated_static_force_n),
        "dynamic_factor": of(SeverityKind::MeshForce, s.dynamic_factor),
        "mesh_energy_share": of(SeverityKind::MeshForce, s.mesh_energy_share),
        "unbalance_response_m": of(SeverityKind::Unbalance, s.value),
        "direct_unbalance_response_m": of(SeverityKind::Unbalance, s.direct),
        "modal_unbalance_response_m": of(SeverityKind::Unbalance, s.modal_estimate),
        "unbalance_kg_m": of(SeverityKind::Unbalance, s.source_amplitude),
        "cluster_size": s.cluster_size,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_crossing_is_in_the_json_with_its_severity_and_the_exit_rule() {
        let file = super::super::tests::rig();
        let req = CriticalSpeedsRequest {
            from_rpm: Some(2000.0),
            to_rpm: Some(2500.0),
            steps: 11,
            orders: vec!["mesh A 1x".into()],
            ..CriticalSpeedsRequest::default()
        };
        let ticks = std::sync::atomic::AtomicUsize::new(0);
        let tick = || {
            ticks.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let report = critical_speeds(&file, &req, &tick).expect("sweep");
        assert_eq!(ticks.into_inner(), 11);
        let json = report.to_json();
        let list = json["critical_speeds"].as_array().expect("a list");
        assert_eq!(list.len(), report.critical_speeds.len());
        assert!(!list.is_empty());
        for (j, c) in list.iter().zip(&report.critical_speeds) {
            assert_eq!(j["order"], "mesh A 1×");
            assert_eq!(j["speed_rpm"], json_number(c.speed_rpm));
            // A mesh order's severity names forces, not the unbalance response.
            assert_eq!(j["severity"]["kind"], "mesh_force");
            assert!(j["severity"]["unbalance_response_m"].is_null());
        }
        assert_eq!(
            report.any_fails(),
            report
                .critical_speeds
                .iter()
                .any(|c| !c.pass && c.severity.as_ref().is_some_and(|s| !s.not_excited()))
        );
    }
}
