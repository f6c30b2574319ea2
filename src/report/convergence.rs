//! `convergence`: the paper's Table 2 for a model — the modes at one operating point
//! for several mesh refinements and their difference to the finest — and its JSON
//! (the study's own serialisation).

use super::{assemble_at_load, default_band_hz, ModelFile, ReportError};
use crate::analysis::{convergence_study, excitation_orders, ConvergenceOptions, ConvergenceStudy};

/// What `convergence` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceRequest {
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// Refinement factors (every shaft element split into n), each ≥ 1.
    pub refinements: Vec<usize>,
    /// Reference shaft speed; `None`: the maximum continuous speed.
    pub speed_rpm: Option<f64>,
    /// Modes up to this damped natural frequency; `None`: 5 % above the highest order
    /// frequency at that speed.
    pub max_frequency_hz: Option<f64>,
}

impl Default for ConvergenceRequest {
    /// The CLI's defaults: refinements 1, 2 and 4.
    fn default() -> Self {
        Self {
            load_nm: None,
            refinements: vec![1, 2, 4],
            speed_rpm: None,
            max_frequency_hz: None,
        }
    }
}

/// What `convergence` found.
#[derive(Debug, Clone)]
pub struct ConvergenceReport {
    pub study: ConvergenceStudy,
}

/// The convergence study of `file`'s model. `progress` is not called.
pub fn convergence(
    file: &ModelFile,
    req: &ConvergenceRequest,
    _progress: &(dyn Fn() + Sync),
) -> Result<ConvergenceReport, ReportError> {
    let model = &file.model;
    // The assembly of the file as given: the same check as every sweeping command.
    let (_, load_nm) = assemble_at_load(file, req.load_nm)?;
    let speed = req
        .speed_rpm
        .unwrap_or(model.operating.max_continuous_speed_rpm);
    let band = req
        .max_frequency_hz
        .unwrap_or_else(|| default_band_hz(&excitation_orders(model), speed));
    let study = convergence_study(
        model,
        &ConvergenceOptions {
            refinements: req.refinements.clone(),
            speed_rpm: speed,
            load_nm,
            max_frequency_hz: band,
        },
    )
    .map_err(ReportError::analysis("convergence study"))?;
    Ok(ConvergenceReport { study })
}

impl ConvergenceReport {
    /// The JSON of `convergence --format json` as a value (keys in a `Value`'s order;
    /// the printed text keeps the study's field order: [`Self::to_json_pretty`]).
    pub fn to_json(&self) -> serde_json::Value {
        super::value_of(&self.study)
    }

    /// The text `convergence --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.study)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_has_a_value_per_refinement_and_the_finest_differs_by_zero() {
        let file = super::super::tests::rig();
        let req = ConvergenceRequest {
            refinements: vec![1, 2],
            max_frequency_hz: Some(1000.0),
            ..ConvergenceRequest::default()
        };
        let report = convergence(&file, &req, &|| {}).expect("study");
        let json = report.to_json();
        let rows = json["rows"].as_array().expect("rows");
        assert_eq!(rows.len(), report.study.rows.len());
        assert!(!rows.is_empty());
        for r in rows {
            assert_eq!(r["frequencies_hz"].as_array().map(Vec::len), Some(2));
            assert_eq!(r["differences_percent"][1], 0.0);
        }
        let bad = ConvergenceRequest {
            refinements: vec![0, 2],
            ..ConvergenceRequest::default()
        };
        let e = convergence(&file, &bad, &|| {}).expect_err("0 is no refinement");
        assert_eq!(e.to_string(), "convergence study");
        assert!(matches!(e, ReportError::Analysis { .. }));
    }
}
