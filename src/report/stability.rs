//! `stability`: API 684 level I — the log decrement of the first forward (and the
//! lowest lateral) mode against added cross-coupled stiffness Q at a node, at one
//! speed, and its JSON.

use super::{json_number, node_of, ModelFile, ReportError};
use crate::analysis::linspace;
use crate::analysis::stability::{Stability, StabilityOptions};
use crate::fem::System;
use serde_json::json;

/// What `stability` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityRequest {
    /// Speed of the reference (input) shaft, rpm.
    pub speed_rpm: f64,
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// Where Q acts: `SHAFT:NODE` (NODE as in the file's `at:`).
    pub node: String,
    /// Largest Q, N/m (> 0).
    pub q_max: f64,
    /// Number of Q values from 0 to `q_max` (≥ 2).
    pub steps: usize,
}

impl StabilityRequest {
    /// Q at `node` up to the CLI's default 1e7 N/m in 41 steps, at the rated load.
    pub fn new(speed_rpm: f64, node: impl Into<String>) -> Self {
        Self {
            speed_rpm,
            load_nm: None,
            node: node.into(),
            q_max: 1.0e7,
            steps: 41,
        }
    }
}

/// What `stability` found.
#[derive(Debug, Clone)]
pub struct StabilityReport {
    pub stability: Stability,
}

/// Level I stability of `file`'s model. `progress` is not called (one analysis).
pub fn stability(
    file: &ModelFile,
    req: &StabilityRequest,
    _progress: &(dyn Fn() + Sync),
) -> Result<StabilityReport, ReportError> {
    let model = &file.model;
    let system = System::new(model).map_err(ReportError::assembly(format!(
        "assembling {}",
        file.path.display()
    )))?;
    let load_nm = req.load_nm.unwrap_or(model.operating.rated_load_nm);
    let parts: Vec<&str> = req.node.split(':').collect();
    let [shaft, node] = parts[..] else {
        return Err(ReportError::Request(format!(
            "--node {}: expected SHAFT:NODE",
            req.node
        )));
    };
    let (_, node) = node_of(model, shaft, node, &format!("--node {}", req.node))?;
    if !(req.q_max.is_finite() && req.q_max > 0.0) || req.steps < 2 {
        return Err(ReportError::Request(format!(
            "--q-max {} --steps {}: need Q > 0 N/m and at least 2 steps",
            req.q_max, req.steps
        )));
    }
    if !req.speed_rpm.is_finite() || !load_nm.is_finite() {
        return Err(ReportError::Request(
            "--speed-rpm and --load-nm must be finite".into(),
        ));
    }
    let s = crate::analysis::stability::stability(
        &system,
        &StabilityOptions {
            speed_rpm: req.speed_rpm,
            load_nm,
            node,
            q_n_per_m: linspace(0.0, req.q_max, req.steps),
        },
    )
    .map_err(ReportError::analysis(format!(
        "stability of {} at {} rpm",
        file.path.display(),
        req.speed_rpm
    )))?;
    Ok(StabilityReport { stability: s })
}

impl StabilityReport {
    /// The JSON of `stability --format json`.
    pub fn to_json(&self) -> serde_json::Value {
        let s = &self.stability;
        let list = |v: &[f64]| v.iter().map(|&x| json_number(x)).collect::<Vec<_>>();
        json!({
            "speed_rpm": s.speed_rpm,
            "q_n_per_m": s.q_n_per_m,
            "log_dec": list(&s.first_forward.log_dec),
            "frequency_hz": list(&s.first_forward.frequency_hz),
            "lowest_log_dec": list(&s.lowest.log_dec),
            "lowest_frequency_hz": list(&s.lowest.frequency_hz),
            "q_at_log_dec_0_1": s.q_at_log_dec_0_1.map(json_number),
            "q_at_log_dec_0": s.q_at_log_dec_0.map(json_number),
        })
    }

    /// The text `stability --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.to_json())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_json_has_a_log_dec_per_q_and_a_bad_node_is_a_request_error() {
        let file = super::super::tests::rig();
        let req = StabilityRequest {
            q_max: 5e6,
            steps: 3,
            ..StabilityRequest::new(4000.0, "input:3")
        };
        let report = stability(&file, &req, &|| {}).expect("stability");
        let json = report.to_json();
        assert_eq!(json["q_n_per_m"], json!([0.0, 2.5e6, 5e6]));
        assert_eq!(json["log_dec"].as_array().map(Vec::len), Some(3));
        assert_eq!(
            json["log_dec"][0],
            json_number(report.stability.first_forward.log_dec[0])
        );
        let bad = StabilityRequest::new(4000.0, "input");
        let e = stability(&file, &bad, &|| {}).expect_err("no node number");
        assert!(matches!(e, ReportError::Request(_)));
        assert_eq!(e.to_string(), "--node input: expected SHAFT:NODE");
    }
}
