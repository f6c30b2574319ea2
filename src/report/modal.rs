//! `modal`: the modes at one operating point, and their JSON (with `--shapes` each
//! mode's normalised shape per node and pedestal; with `--timing` the wall times and
//! the method the modal session chose).

use super::{json_number, ms_since, ModelFile, ReportError};
use crate::analysis::shapes::{mode_shape, pedestal_shapes, NodeShape, PedestalShape};
use crate::fem::System;
use crate::modal::{ModalResult, ModalSession, Solver, Want};
use serde_json::json;
use std::time::Instant;

/// What `modal` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalRequest {
    /// Speed of the model's reference (input) shaft, rpm.
    pub speed_rpm: f64,
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// The lowest K modes (rigid-body and overdamped ones counted); wins over
    /// `up_to_hz`.
    pub modes: Option<usize>,
    /// Every mode with |λ|/2π up to this frequency, and the next one above it; must
    /// be > 0 Hz. Neither this nor `modes`: every mode.
    pub up_to_hz: Option<f64>,
    /// `Fast`: the session's choice of method; `Dense`: the full solve.
    pub solver: Solver,
    /// Each mode's complex shape per node (and pedestal) in the JSON.
    pub shapes: bool,
    /// The wall times and the session's method in the report (`timing`).
    pub timing: bool,
}

impl Default for ModalRequest {
    /// Every mode at standstill and the rated load, the session's method.
    fn default() -> Self {
        Self {
            speed_rpm: 0.0,
            load_nm: None,
            modes: None,
            up_to_hz: None,
            solver: Solver::Fast,
            shapes: false,
            timing: false,
        }
    }
}

/// `--timing` of `modal`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalTiming {
    /// Reading, validating and assembling the model, ms.
    pub model_ms: f64,
    /// The modal solve, ms.
    pub solve_ms: f64,
    /// The method the session chose (`dense`, `continuation`, `arnoldi`).
    pub method: Option<&'static str>,
    /// Why it chose it.
    pub reason: Option<&'static str>,
}

/// One mode's shape, normalised as `analysis::shapes` states.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeShapes {
    /// Per FE node, shaft by shaft.
    pub nodes: Vec<NodeShape>,
    /// Per pedestal; `None` when the model has no pedestal (nor `pedestal_shape` in
    /// the JSON).
    pub pedestals: Option<Vec<PedestalShape>>,
}

/// What `modal` found.
#[derive(Debug, Clone)]
pub struct ModalReport {
    pub result: ModalResult,
    /// One per mode of `result` when the request asked for shapes.
    pub shapes: Option<Vec<ModeShapes>>,
    /// Shaft names in model order (the `shaft` of a shape's node).
    pub shaft_names: Vec<String>,
    /// Bearing names in model order (the `bearing` of a pedestal's shape).
    pub bearing_names: Vec<String>,
    /// When the request asked for it.
    pub timing: Option<ModalTiming>,
}

/// The modes of `file`'s model at the request's operating point. `progress` is not
/// called (one solve).
pub fn modal(
    file: &ModelFile,
    req: &ModalRequest,
    _progress: &(dyn Fn() + Sync),
) -> Result<ModalReport, ReportError> {
    let start = Instant::now();
    let model = &file.model;
    let system = System::new(model).map_err(ReportError::assembly("assembling the model"))?;
    let model_ms = file.read_ms + ms_since(start);
    let start = Instant::now();
    let load_nm = req.load_nm.unwrap_or(model.operating.rated_load_nm);
    let op = system
        .operating_point(req.speed_rpm, load_nm)
        .map_err(ReportError::OperatingPoint)?;
    let want = match (req.modes, req.up_to_hz) {
        (Some(count), _) => Want::Lowest(count),
        (None, Some(hz)) if hz.is_finite() && hz > 0.0 => Want::Cover { up_to_hz: hz },
        (None, Some(hz)) => {
            return Err(ReportError::Request(format!(
                "--up-to-hz {hz}: need a frequency > 0 Hz"
            )))
        }
        (None, None) => Want::All,
    };
    let mut session = ModalSession::new(req.solver);
    let result = session
        .solve(&system, &op, &want)
        .map_err(|source| ReportError::Modal {
            context: format!("modal solve at {} rpm, {} N·m", req.speed_rpm, load_nm),
            source,
        })?;
    let solve_ms = ms_since(start);
    let timing = req.timing.then(|| {
        let choice = session.last_choice();
        ModalTiming {
            model_ms,
            solve_ms,
            method: choice.map(|c| c.method.as_str()),
            reason: choice.map(|c| c.reason),
        }
    });
    let shapes = req.shapes.then(|| {
        result
            .modes
            .iter()
            .map(|m| ModeShapes {
                nodes: mode_shape(model, &m.shape),
                pedestals: (model.pedestal_count() > 0).then(|| pedestal_shapes(model, &m.shape)),
            })
            .collect()
    });
    Ok(ModalReport {
        result,
        shapes,
        shaft_names: model.shafts.iter().map(|s| s.name.clone()).collect(),
        bearing_names: model.bearings.iter().map(|b| b.name.clone()).collect(),
        timing,
    })
}

impl ModalReport {
    /// The JSON of `modal --format json`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut out = result_json(&self.result);
        if let (Some(shapes), Some(modes)) = (&self.shapes, out["modes"].as_array_mut()) {
            for (j, s) in modes.iter_mut().zip(shapes) {
                j["shape"] = self.shape_json(&s.nodes);
                if let Some(p) = &s.pedestals {
                    j["pedestal_shape"] = self.pedestal_json(p);
                }
            }
        }
        if let Some(t) = self.timing_json() {
            out["timing"] = t;
        }
        out
    }

    /// The text `modal --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.to_json())
    }

    /// The `timing` object (the line `timing: …` of the other formats), when asked for.
    pub fn timing_json(&self) -> Option<serde_json::Value> {
        self.timing.as_ref().map(|t| {
            json!({
                "model_ms": t.model_ms,
                "solve_ms": t.solve_ms,
                "method": t.method,
                "reason": t.reason,
                "verified": self.result.verified,
                "worst_residual": json_number(self.result.worst_residual),
            })
        })
    }

    /// `[{"shaft", "node", "file_node", "position_m", "x": [re, im], …}]` of a
    /// normalised shape: `node` is the FE node's index along its shaft, `file_node`
    /// the node number of the description file (`at:`, `SHAFT:NODE`) or null for a
    /// node `subdivide` made.
    fn shape_json(&self, shape: &[NodeShape]) -> serde_json::Value {
        let c = |z: num_complex::Complex64| json!([json_number(z.re), json_number(z.im)]);
        serde_json::Value::Array(
            shape
                .iter()
                .map(|n| {
                    json!({
                        "shaft": self.shaft_names.get(n.shaft),
                        "node": n.local_node,
                        "file_node": n.file_node,
                        "position_m": n.position_m,
                        "x": c(n.dofs[0]), "y": c(n.dofs[1]), "z": c(n.dofs[2]),
                        "rx": c(n.dofs[3]), "ry": c(n.dofs[4]), "rz": c(n.dofs[5]),
                    })
                })
                .collect(),
        )
    }

    /// `[{"bearing", "x": [re, im], "y": [re, im]}]`: each pedestal's motion in the
    /// scale of [`Self::shape_json`].
    fn pedestal_json(&self, pedestals: &[PedestalShape]) -> serde_json::Value {
        let c = |z: num_complex::Complex64| json!([json_number(z.re), json_number(z.im)]);
        serde_json::Value::Array(
            pedestals
                .iter()
                .map(|p| {
                    json!({
                        "bearing": self.bearing_names.get(p.bearing),
                        "x": c(p.dofs[0]), "y": c(p.dofs[1]),
                    })
                })
                .collect(),
        )
    }
}

/// The documented JSON shape of a modal result.
fn result_json(r: &ModalResult) -> serde_json::Value {
    json!({
        "speed_rpm": r.speed_rpm,
        "load_nm": r.load_nm,
        "dof": r.dof,
        "verified": r.verified,
        "worst_residual": json_number(r.worst_residual),
        "modes": r.modes.iter().map(|m| json!({
            "index": m.index,
            "frequency_hz": json_number(m.frequency_hz),
            "damped_frequency_hz": json_number(m.damped_frequency_hz),
            "damping_ratio": json_number(m.damping_ratio),
            "log_dec": json_number(m.log_dec),
            "overdamped": m.overdamped,
            "rigid_body": m.rigid_body,
            "whirl": m.whirl.as_str(),
            "forward_fraction": json_number(m.forward_fraction),
            "kind": m.kind.as_str(),
            "relative_residual": json_number(m.relative_residual),
            "componentwise_residual": json_number(m.componentwise_residual),
            "energy": {
                "lateral": json_number(m.energy.lateral),
                "axial": json_number(m.energy.axial),
                "torsional": json_number(m.energy.torsional),
            },
        })).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_json_lists_every_mode_with_its_shape_and_non_finite_numbers_as_null() {
        let file = super::super::tests::rig();
        let req = ModalRequest {
            speed_rpm: 3000.0,
            up_to_hz: Some(800.0),
            shapes: true,
            ..ModalRequest::default()
        };
        let report = modal(&file, &req, &|| {}).expect("modal solve");
        let json = report.to_json();
        let modes = json["modes"].as_array().expect("modes");
        assert_eq!(modes.len(), report.result.modes.len());
        assert!(modes.len() > 2);
        // Every shape has a row per node; the rig has no pedestal.
        for m in modes {
            assert_eq!(
                m["shape"].as_array().map(Vec::len),
                Some(file.model.node_count)
            );
            assert!(m.get("pedestal_shape").is_none());
        }
        // An overdamped mode's log dec is infinite: null in JSON, not a number.
        let overdamped = report
            .result
            .modes
            .iter()
            .position(|m| !m.log_dec.is_finite())
            .expect("the rig has an overdamped mode below 800 Hz");
        assert!(modes[overdamped]["log_dec"].is_null());
        assert!(json.get("timing").is_none());
        assert!(report
            .to_json_pretty()
            .expect("text")
            .starts_with("{\n  \"dof\": 72,"));
    }
}
