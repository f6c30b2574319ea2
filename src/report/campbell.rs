//! `campbell`: the Campbell diagram (MAC-tracked modes over a speed sweep), its
//! veerings and the critical speeds refined from it, and their JSON.

use super::critical_speeds::critical_speeds_json;
use super::{
    assemble_at_load, default_band_hz, ms_since, select, speed_range, ModelFile, ReportError,
};
use crate::analysis::campbell::campbell_with_progress;
use crate::analysis::{
    critical_speeds_from_campbell, linspace, Campbell, CampbellOptions, CriticalOptions,
    CriticalSpeed, ExcitationOrder,
};
use crate::modal::Solver;
use serde_json::json;
use std::time::Instant;

/// What `campbell` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct CampbellRequest {
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// First speed of the sweep; `None`: half the minimum operating speed.
    pub from_rpm: Option<f64>,
    /// Last speed; `None`: 1.3 × the trip speed.
    pub to_rpm: Option<f64>,
    /// Speeds (modal solves) of the sweep, ≥ 2.
    pub steps: usize,
    /// Excitation order names (`"mesh A 1x"`); empty: every order of the model.
    pub orders: Vec<String>,
    pub solver: Solver,
    /// Upper edge of the frequency band; `None`: 5 % above the highest order frequency
    /// at `to_rpm`.
    pub max_frequency_hz: Option<f64>,
    /// Lower edge of the band.
    pub min_frequency_hz: f64,
    /// At most the lowest K modes at each speed (rigid-body ones counted); `None`:
    /// every mode in the band.
    pub modes: Option<usize>,
    /// The wall times and the sweep's solver counts in the report (`timing`).
    pub timing: bool,
}

impl Default for CampbellRequest {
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
            min_frequency_hz: 0.0,
            modes: None,
            timing: false,
        }
    }
}

/// `--timing` of `campbell`.
#[derive(Debug, Clone, PartialEq)]
pub struct CampbellTiming {
    /// Reading, validating and assembling the model, ms.
    pub model_ms: f64,
    /// The sweep: a modal solve per speed and the mode tracking, ms.
    pub solve_ms: f64,
    /// The critical-speed refinement, ms.
    pub critical_speeds_ms: f64,
}

/// What `campbell` found.
#[derive(Debug, Clone)]
pub struct CampbellReport {
    pub campbell: Campbell,
    /// The orders the critical speeds are on (for the diagram's order lines).
    pub orders: Vec<ExcitationOrder>,
    pub critical_speeds: Vec<CriticalSpeed>,
    /// The speed range swept, rpm (the defaults filled in).
    pub from_rpm: f64,
    pub to_rpm: f64,
    /// The load, N·m.
    pub load_nm: f64,
    /// When the request asked for it.
    pub timing: Option<CampbellTiming>,
}

/// The Campbell diagram of `file`'s model. `progress` is called after each speed
/// (`steps` times).
pub fn campbell(
    file: &ModelFile,
    req: &CampbellRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<CampbellReport, ReportError> {
    let start = Instant::now();
    let model = &file.model;
    let (system, load_nm) = assemble_at_load(file, req.load_nm)?;
    let model_ms = file.read_ms + ms_since(start);
    let (from, to) = speed_range(model, req.from_rpm, req.to_rpm, req.steps)?;
    let orders = select(model, &req.orders)?;
    let band = req
        .max_frequency_hz
        .unwrap_or_else(|| default_band_hz(&orders, to));
    let start = Instant::now();
    let c = campbell_with_progress(
        &system,
        load_nm,
        &linspace(from, to, req.steps),
        &CampbellOptions {
            min_frequency_hz: req.min_frequency_hz,
            max_frequency_hz: band,
            solver: req.solver,
            mode_count: req.modes,
            ..CampbellOptions::default()
        },
        progress,
    )
    .map_err(ReportError::analysis(format!(
        "Campbell sweep {from}..{to} rpm of {}",
        file.path.display()
    )))?;
    let solve_ms = ms_since(start);
    let start = Instant::now();
    let found = critical_speeds_from_campbell(
        &system,
        &c,
        &orders,
        &CriticalOptions {
            solver: req.solver,
            ..CriticalOptions::default()
        },
    )
    .map_err(ReportError::analysis("refining critical speeds"))?;
    let timing = req.timing.then(|| CampbellTiming {
        model_ms,
        solve_ms,
        critical_speeds_ms: ms_since(start),
    });
    Ok(CampbellReport {
        campbell: c,
        orders,
        critical_speeds: found,
        from_rpm: from,
        to_rpm: to,
        load_nm,
        timing,
    })
}

impl CampbellReport {
    /// The JSON of `campbell --format json`.
    pub fn to_json(&self) -> serde_json::Value {
        let c = &self.campbell;
        let mut out = json!({
            "speeds_rpm": c.speeds_rpm,
            "load_nm": c.load_nm,
            "tracks": c.tracks.iter().map(|t| json!({
                "track": t.track,
                "modes": t.mode_label(),
                "mode_index": t.mode_index,
                "frequencies_hz": t.frequencies_hz,
                "damping_ratios": t.damping_ratios,
                "whirl": t.whirl,
                "kind": t.kind,
            })).collect::<Vec<_>>(),
            "veerings": c.veerings.iter().map(|v| {
                let mut j = serde_json::to_value(v).unwrap_or_default();
                j["modes"] = json!(c.veering_modes(v));
                j
            }).collect::<Vec<_>>(),
            "critical_speeds": critical_speeds_json(&self.critical_speeds),
        });
        if let Some(t) = self.timing_json() {
            out["timing"] = t;
        }
        out
    }

    /// The text `campbell --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.to_json())
    }

    /// The `timing` object (the line `timing: …` of the other formats), when asked for.
    pub fn timing_json(&self) -> Option<serde_json::Value> {
        self.timing.as_ref().map(|t| {
            json!({
                "model_ms": t.model_ms,
                "solve_ms": t.solve_ms,
                "critical_speeds_ms": t.critical_speeds_ms,
                "solver": &self.campbell.solver_stats,
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_json_has_a_value_per_speed_on_every_track_and_the_timing_when_asked() {
        let file = super::super::tests::rig();
        let req = CampbellRequest {
            from_rpm: Some(0.0),
            to_rpm: Some(3000.0),
            steps: 4,
            max_frequency_hz: Some(800.0),
            timing: true,
            ..CampbellRequest::default()
        };
        let report = campbell(&file, &req, &|| {}).expect("sweep");
        let json = report.to_json();
        assert_eq!(json["speeds_rpm"].as_array().map(Vec::len), Some(4));
        let tracks = json["tracks"].as_array().expect("tracks");
        assert_eq!(tracks.len(), report.campbell.tracks.len());
        for t in tracks {
            assert_eq!(t["frequencies_hz"].as_array().map(Vec::len), Some(4));
        }
        assert_eq!(
            json["critical_speeds"].as_array().map(Vec::len),
            Some(report.critical_speeds.len())
        );
        assert!(json["timing"]["solve_ms"].is_number());
        assert!(json["timing"]["solver"].is_object());
    }
}
